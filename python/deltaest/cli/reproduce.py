"""``deltaest reproduce``: the paper's experiment set, its figures, arrays and results.json."""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Mapping
from concurrent.futures import Executor, Future, ThreadPoolExecutor
from pathlib import Path

from .. import paper
from ..paper.metrics import Windows
from ..simulation import SimulationResult, check_memory
from . import utils

HELP = "run the paper's experiment set (section 6)"
DESCRIPTION = (
    "Run the paper's estimation and compensation experiments on the 'paper' trajectory, the "
    "sensitivity runs that explain the differences, a comparison of every estimator beyond the "
    "paper, and write figures, arrays and results.json."
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--seed", type=utils.seed, default=1, metavar="N", help="noise seed (default: 1)"
    )
    parser.add_argument(
        "--duration",
        type=utils.positive_float,
        default=10.0,
        metavar="S",
        help="length of every run in s (default: 10, as in the paper)",
    )
    parser.add_argument(
        "--jobs",
        type=utils.positive_int,
        default=min(4, os.cpu_count() or 1),
        metavar="N",
        help="simulations run in parallel (default: %(default)s)",
    )
    parser.add_argument(
        "--no-evidence",
        action="store_true",
        help="skip the sensitivity runs (the explanations then lack evidence)",
    )
    parser.add_argument(
        "--no-comparison",
        action="store_true",
        help="skip the comparison beyond the paper (every estimator on three trajectories)",
    )
    utils.add_output_arguments(parser, "deltaest-reproduce")


def write_main_runs(
    out: Path,
    runs: Mapping[str, SimulationResult],
    window: float,
    figures: bool,
    writer: Executor | None = None,
) -> list[Path | Future[Path]]:
    """The arrays of the four main runs and (``figures``) Figures 4–11 drawn from them; the
    arrays in ``writer`` where given (their futures returned): compressing them releases the
    GIL, so they are written while the figures are drawn."""
    paths: list[Path | Future[Path]] = [
        utils.write_npz(out / name, runs[run]) if writer is None
        else writer.submit(utils.write_npz, out / name, runs[run])
        for run, name in utils.REPRODUCE_NPZ.items()
    ]
    if figures:
        from ..paper.figures import paper_figures

        for number, figure in paper_figures(runs, window):
            paths.append(utils.write_figure(out / utils.REPRODUCE_FIGURES[number], figure))
    return paths


def run(args: argparse.Namespace) -> int:
    """Runs, Figures 4–11 while the evidence runs go on, the evidence figure, results.json."""
    check_memory(paper.paper_scenario(args.duration, args.seed))  # before anything is written
    out = utils.prepare_out(args.out, args.force)
    started = time.perf_counter()
    window = Windows.for_duration(args.duration).lambda_start_window
    written: list[Path | Future[Path]] = []
    writer = ThreadPoolExecutor(max_workers=1)

    def on_main_runs(runs: Mapping[str, SimulationResult]) -> None:
        written.extend(write_main_runs(out, runs, window, not args.no_figures, writer))

    with writer:
        results, _ = paper.reproduce(
            args.duration,
            args.seed,
            args.jobs,
            utils.progress,
            evidence=not args.no_evidence,
            on_main_runs=on_main_runs,
            comparison=not args.no_comparison,
        )
    files = [p.result() if isinstance(p, Future) else p for p in written]
    if "evidence" in results and not args.no_figures:
        from ..paper.figures import evidence

        figure = evidence(results["evidence"])
        files.append(utils.write_figure(out / utils.EVIDENCE_FIGURE, figure))
    if "comparison" in results and not args.no_figures:
        from ..paper.figures import comparison

        files.append(utils.write_figure(out / utils.COMPARISON_FIGURE,
                                        comparison(results["comparison"])))
    results["files"] = {
        "npz": dict(utils.REPRODUCE_NPZ),
        "figures": [p.name for p in files if p.suffix == ".png"],
    }
    results["runtime_s"] = time.perf_counter() - started
    files.append(utils.write_json(out / utils.RESULTS, results))
    print(paper.reproduce_summary(results))
    print(f"\nwrote {len(files)} files to {out} in {results['runtime_s']:.1f} s")
    return 0
