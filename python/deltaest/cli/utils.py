"""What the commands share: argument types, one-line errors, the output directory and its files.

Output safety. A directory "holds an earlier run" when it contains any file the ``deltaest``
command writes (:data:`RUN_FILES`, or a ``.NAME.PID.partial.EXT`` file a killed run left
behind). Such a directory is refused unless ``--force``; with ``--force`` exactly those files
are removed before the run starts, and nothing else in the directory is touched. Every file is
written to a ``.partial`` name in the same directory and renamed when complete, so a failed
write leaves no half-written result.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from ..simulation import SimulationResult

PROG = "deltaest"

#: Arrays of the four main runs of ``reproduce``.
REPRODUCE_NPZ = {
    "pd": "run_estimation.npz",
    "akf": "run_compensation_akf.npz",
    "lfdm": "run_compensation_lfdm.npz",
    "amb": "run_compensation_amb.npz",
}
#: Figures 4–11 of ``reproduce``, by number, and its evidence figure.
REPRODUCE_FIGURES = {
    4: "fig04_tracking_error_no_compensation.png",
    5: "fig05_estimated_disturbance.png",
    6: "fig06_tracking_akf_compensation.png",
    7: "fig07_lambda_akf_compensation.png",
    8: "fig08_tracking_lfdm_compensation.png",
    9: "fig09_lambda_lfdm_compensation.png",
    10: "fig10_tracking_amb_compensation.png",
    11: "fig11_lambda_amb_compensation.png",
}
EVIDENCE_FIGURE = "evidence_sensitivity.png"
#: The figure of reproduce's comparison beyond the paper.
COMPARISON_FIGURE = "comparison_estimators.png"
#: Figures and arrays of ``simulate``.
SIMULATE_FIGURES = ("tracking.png", "estimates.png", "lambda.png")
SIMULATE_NPZ = "run.npz"
RESULTS = "results.json"
#: Files of ``estimate`` and ``identify``.
ESTIMATE_FILES = ("estimates.csv", "summary.json", "estimates.png", "error.png", "consistency.png")
IDENTIFY_FILES = ("friction.toml", "identify.json", "friction.png")
#: Every file name a run of any command writes.
RUN_FILES = frozenset(
    {
        *ESTIMATE_FILES,
        *IDENTIFY_FILES,
        *REPRODUCE_NPZ.values(),
        *REPRODUCE_FIGURES.values(),
        EVIDENCE_FIGURE,
        COMPARISON_FIGURE,
        *SIMULATE_FIGURES,
        SIMULATE_NPZ,
        RESULTS,
    }
)
_PARTIAL = re.compile(r"^\.(?P<stem>[^/]+)\.\d+\.partial(?P<suffix>\.[a-z]+)$")


class CliError(Exception):
    """A problem with the command line or its files; reported in one line, exit status 2."""


def names(text: str, option: str) -> list[str]:
    """A comma-separated list of names ("akf, lfdm"), or CliError for an empty list or name."""
    parts = [part.strip() for part in text.split(",")]
    if not all(parts):
        raise CliError(f"{option} needs comma-separated names, got {text!r}")
    return parts


class Parser(argparse.ArgumentParser):
    """An ArgumentParser that raises :class:`CliError` instead of printing usage and exiting."""

    def error(self, message: str) -> NoReturn:
        raise CliError(message)


# Argument types ------------------------------------------------------------------------------


def finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def positive_float(text: str) -> float:
    value = finite_float(text)
    if not value > 0.0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def nonnegative_float(text: str) -> float:
    value = finite_float(text)
    if not value >= 0.0:
        raise argparse.ArgumentTypeError(f"expected a non-negative number, got {text!r}")
    return value


def _whole(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None


def positive_int(text: str) -> int:
    value = _whole(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected at least 1, got {text!r}")
    return value


def seed(text: str) -> int:
    """A noise seed: the SplitMix64 state, an unsigned 64-bit integer."""
    value = _whole(text)
    if not 0 <= value < 2**64:
        raise argparse.ArgumentTypeError(f"expected a seed in [0, 2**64), got {text!r}")
    return value


def add_output_arguments(parser: argparse.ArgumentParser, default: str) -> None:
    """``--out DIR``, ``--force`` and ``--no-figures``."""
    parser.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        default=Path(default),
        help="output directory (default: %(default)s)",
    )
    parser.add_argument(
        "--force",
        action="store_true",
        help="replace an earlier run in DIR: its files are removed first (other files stay)",
    )
    parser.add_argument("--no-figures", action="store_true", help="write no PNG files")


# The output directory ------------------------------------------------------------------------


def earlier_run_files(out: Path) -> list[Path]:
    """The files of an earlier run in ``out`` (see the module docstring), sorted by name."""
    if not out.is_dir():
        return []
    found = []
    for path in out.iterdir():
        partial = _PARTIAL.match(path.name)
        name = partial["stem"] + partial["suffix"] if partial else path.name
        if name in RUN_FILES and (path.is_file() or path.is_symlink()):
            found.append(path)
    return sorted(found)


def prepare_out(out: Path, force: bool) -> Path:
    """Create ``out``; refuse an earlier run in it unless ``force``, then remove its files."""
    earlier = earlier_run_files(out)
    if earlier and not force:
        names = ", ".join(p.name for p in earlier[:3]) + (", ..." if len(earlier) > 3 else "")
        raise CliError(
            f"--out {out} holds an earlier run ({names}); use --force to replace it "
            "or choose another directory"
        )
    try:
        for path in earlier:
            path.unlink()
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CliError(f"cannot prepare output directory {str(out)!r}: {exc.strerror}") from exc
    return out


# Writing files -------------------------------------------------------------------------------


def write_atomic(path: Path, write: Callable[[Path], None]) -> Path:
    """``write(partial)`` to ``.NAME.PID.partial.EXT`` beside ``path``, flush it to disk, then
    rename it to ``path``; on any failure the partial file is removed and ``path`` is left as it
    was (absent, or the complete earlier file)."""
    partial = path.with_name(f".{path.stem}.{os.getpid()}.partial{path.suffix}")
    try:
        write(partial)
        with open(partial, "rb") as done:
            os.fsync(done.fileno())  # on disk before the name points at it
        os.replace(partial, path)
    except BaseException:
        partial.unlink(missing_ok=True)
        raise
    return path


def json_ready(value: Any) -> Any:
    """NumPy values to plain Python; NaN and inf to None (results.json is strict JSON)."""
    if isinstance(value, Mapping):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_ready(value.tolist())
    if isinstance(value, (np.floating, float)):
        value = float(value)
        return value if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def write_json(path: Path, data: Mapping[str, Any]) -> Path:
    text = json.dumps(json_ready(data), indent=2, allow_nan=False) + "\n"
    return write_atomic(path, lambda p: p.write_text(text))


def write_npz(path: Path, result: SimulationResult) -> Path:
    return write_atomic(path, result.save_npz)


#: zlib level of the PNG files: 3 instead of the default 6 costs about 7 % more bytes and
#: saves about 40 % of the encoding (a PNG is lossless at any level: the pixels are the same).
PNG_COMPRESSION = 3


def write_figure(path: Path, figure: Any) -> Path:
    """Save a ``matplotlib.figure.Figure`` as PNG at the figures' DPI."""
    from ..plotting import DPI

    options = {"compress_level": PNG_COMPRESSION}
    return write_atomic(path, lambda p: figure.savefig(p, dpi=DPI, pil_kwargs=options))


# Messages ------------------------------------------------------------------------------------


def progress(done: int, total: int, label: str, seconds: float) -> None:
    print(f"[{done}/{total}] {label} ... {seconds:.1f} s", file=sys.stderr, flush=True)


def one_line(exc: BaseException) -> str:
    """An exception as one line: ``strerror: file`` for OS errors, else its words joined."""
    if isinstance(exc, OSError) and exc.filename is not None:
        return f"{exc.strerror or exc}: {exc.filename}"
    return " ".join(str(exc).split()) or type(exc).__name__


def fail(message: str, status: int = 2) -> int:
    print(f"{PROG}: error: {message}", file=sys.stderr)
    return status
