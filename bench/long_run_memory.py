"""Peak memory of a long closed-loop run (docs/simulation.md, "Long runs").

    python bench/long_run_memory.py --duration 3600 --record-every 100 --integrator dormand_prince

runs ``de.simulate`` in a fresh process and prints the run's length, its record's size, the peak
resident set size of the process (ru_maxrss) and the wall time. The process's baseline (Python,
NumPy and deltaest imported, nothing run) is printed beside it, so that what the run adds is
visible. Long: an hour of robot time is 3.6 million samples of the plant.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # kB on Linux


def _child(duration: float, every: int, compensate: str, integrator: str) -> None:
    import deltaest as de

    baseline = _peak_mb()
    start = time.perf_counter()
    run = de.simulate(
        {
            "duration": duration,
            "record_every": every,
            "compensate": compensate,
            "plant": {"integrator": integrator},
        }
    )
    seconds = time.perf_counter() - start
    record = sum(a.nbytes for a in run.arrays().values())
    print(
        json.dumps(
            {
                "duration_s": duration,
                "record_every": every,
                "integrator": integrator,
                "samples": run.samples,
                "recorded_rows": int(run.t.size),
                "record_mb": record / 1e6,
                "baseline_peak_rss_mb": baseline,
                "peak_rss_mb": _peak_mb(),
                "wall_s": seconds,
                "mse_akf": run.mse()["akf"].tolist(),
                "tracking_rms": run.tracking_rms().tolist(),
            }
        )
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="simulated seconds")
    parser.add_argument("--record-every", type=int, default=1, help="record every m-th sample")
    parser.add_argument("--compensate", default="akf")
    parser.add_argument("--integrator", default="rk4", help="[plant] integrator")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        _child(args.duration, args.record_every, args.compensate, args.integrator)
        return
    out = subprocess.run(
        [sys.executable, __file__, "--child", "--duration", str(args.duration),
         "--record-every", str(args.record_every), "--compensate", args.compensate,
         "--integrator", args.integrator],
        check=True, capture_output=True, text=True,
    )
    print(out.stdout.strip())


if __name__ == "__main__":
    main()
