"""``python -m deltaest ...``: the same command as the ``deltaest`` console script."""

from __future__ import annotations

import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
