"""The reproduction of the paper's section 6: its numbers, the runs, the evidence, the findings.

    from deltaest import paper
    results, runs = paper.reproduce(duration=10.0, seed=1, jobs=2)
    print(paper.reproduce_summary(results))

Modules, each one concern:

* :mod:`.data` — the paper's own numbers (Table 5, the quoted λ values, the stated noise),
  the one table every comparison reads, and :func:`paper_scenario`;
* :mod:`.metrics` — the numbers of one run (eq. 38 MSE, tracking RMS, λ start) and their
  definitions;
* :mod:`.runner` — many runs of one scenario in a thread pool;
* :mod:`.sweeps` — the registry of sensitivity sweeps; :mod:`.evidence` — what the runs'
  arrays show without new runs;
* :mod:`.findings` — the registry of the paper's statements and how each is judged;
* :mod:`.reproduction` — :func:`reproduce`, the whole set;
* :mod:`.report` — the printed tables; :mod:`.figures` — Figures 4–11 and the evidence figure
  (imported on use: it needs matplotlib).
"""

from __future__ import annotations

from .data import PAPER, paper_scenario
from .findings import FINDINGS
from .report import reproduce_summary
from .reproduction import MAIN_RUNS, reproduce

__all__ = [
    "FINDINGS",
    "MAIN_RUNS",
    "PAPER",
    "paper_scenario",
    "reproduce",
    "reproduce_summary",
]
