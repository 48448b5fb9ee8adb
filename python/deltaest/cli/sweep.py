"""``deltaest sweep``: one scenario run many times with keys varied, on Dask (docs/sweeps.md)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .. import sweeps
from . import utils

HELP = "run a parameter sweep on Dask"
DESCRIPTION = (
    "Run every point of a sweep specification (a TOML file with [scenario], [grid] and/or "
    "[random]) on a Dask cluster and write results.csv (and results.parquet with pyarrow), "
    "runs.jsonl and summary.png to --out. A rerun into the same --out skips the runs already "
    "done; a failed run is recorded and the sweep goes on."
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("spec", type=Path, metavar="SPEC.toml", help="sweep specification")
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="output directory")
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=utils.positive_int,
        metavar="N",
        help="worker processes of the local cluster (default: the CPU count)",
    )
    where.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="an existing Dask scheduler, e.g. tcp://host:8786 (default: "
        "$DASK_SCHEDULER_ADDRESS, else a local cluster)",
    )
    parser.add_argument("--no-figures", action="store_true", help="skip summary.png")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    spec = sweeps.SweepSpec.from_file(args.spec)  # a bad spec fails before --out is touched
    try:
        result = sweeps.sweep(
            spec,
            args.out,
            workers=args.workers,
            scheduler=args.scheduler,
            progress=not args.no_progress,
            figure=not args.no_figures,
        )
    except RuntimeError as exc:  # Dask missing or the scheduler unreachable
        raise utils.CliError(str(exc)) from exc
    failed = result.failed
    print(
        f"{len(result.rows)} runs ({result.skipped} from an earlier sweep), "
        f"{len(failed)} failed; wrote " + ", ".join(str(p) for p in result.files)
    )
    for row in failed[:5]:
        print(f"  failed: {row['key']}: {row['error']}", file=sys.stderr)
    return 0
