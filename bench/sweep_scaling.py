"""Sweep scaling on Dask: the same 20 runs on a LocalCluster of 1 worker and of 2 workers.

    python bench/sweep_scaling.py [--runs 20] [--duration 2.0]

Each cluster is started and warmed (deltaest imported on every worker) before its sweep is
timed, so the ratio compares the sweeps, not the cluster start-ups. Both are measured in one
invocation; prints the two wall times and their ratio (target ≥ 1.7 on 2 free cores).
"""

from __future__ import annotations

import argparse
import time

from dask.distributed import Client, LocalCluster

from deltaest import sweeps as sw


def _warm() -> bool:
    import deltaest  # noqa: F401  (imports the C++ core on the worker)

    return True


def timed_sweep(spec: dict, workers: int) -> float:
    with (
        LocalCluster(
            n_workers=workers, threads_per_worker=1, host="127.0.0.1", dashboard_address=":0"
        ) as cluster,
        Client(cluster) as client,
    ):
        client.run(_warm)
        start = time.perf_counter()
        result = sw.sweep(spec, scheduler=cluster.scheduler_address, figure=False)
        seconds = time.perf_counter() - start
    failed = len(result.failed)
    if failed:
        raise SystemExit(f"{failed} runs failed: {result.failed[0]['error']}")
    return seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--duration", type=float, default=2.0)
    args = parser.parse_args()
    spec = {
        "scenario": {"duration": args.duration, "compensate": "akf"},
        "random": {"runs": args.runs, "seed": 1, "robot.mp": {"uniform": [0.1, 0.4]}},
    }
    one = timed_sweep(spec, 1)
    two = timed_sweep(spec, 2)
    print(
        f"{args.runs} runs of {args.duration:g} s: 1 worker {one:.2f} s, 2 workers {two:.2f} s, "
        f"ratio {one / two:.2f}"
    )


if __name__ == "__main__":
    main()
