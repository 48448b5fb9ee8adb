"""Peak memory of a long closed-loop run (docs/simulation.md, "Long runs") and of ``deltaest
estimate`` on a long log (docs/logs.md, "Memory").

    python bench/long_run_memory.py --duration 3600 --record-every 100 --integrator dormand_prince
    python bench/long_run_memory.py --log 3600 --format csv --dir /tmp

The first runs ``de.simulate`` in a fresh process and prints the run's length, its record's size,
the peak resident set size of the process (ru_maxrss) and the wall time. The process's baseline
(Python, NumPy and deltaest imported, nothing run) is printed beside it, so that what the run adds
is visible. Long: an hour of robot time is 3.6 million samples of the plant.

The second writes a log of ``--log`` seconds at 1 kHz in ``--dir`` (16 columns: t, θ, τ, θ̇, a,
ζ), then runs ``deltaest estimate`` on it (the paper's three estimators, figures included) under
``/usr/bin/time -v`` and prints its peak RSS ("Maximum resident set size") and wall time, beside
those of ``python -c "import deltaest"``. The log is a ``--source`` seconds simulation (Adept
cycle, AKF compensation) repeated with its times continued, written chunk by chunk: what matters
is its length, not the jumps where one copy meets the next. The log and the output are deleted
afterwards (unless ``--keep``). An hour as CSV is about 1.3 GB of disk.
"""

from __future__ import annotations

import argparse
import json
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path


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


def _write_log(path: Path, duration: float, source: float) -> int:
    """A log of ``duration`` s: a ``source`` s simulated log, repeated with its times continued.
    Written chunk by chunk (CSV or Parquet by the suffix); returns the rows."""
    import numpy as np

    import deltaest as de

    base = de.simulate({"duration": source, "compensate": "akf",
                        "trajectory": {"kind": "adept", "start": "trajectory"}}).to_log()
    cols = base.columns()
    span = base.n * base.dt
    copies = int(np.ceil(duration / span))
    rows = 0
    if path.suffix == ".csv":
        with path.open("w") as f:
            f.write(f"# deltaest log (docs/logs.md)\n# dt = {base.dt!r}\n" + ",".join(cols) + "\n")
            for k in range(copies):
                data = np.column_stack([cols["t"] + k * span] + list(cols.values())[1:])
                np.savetxt(f, data, delimiter=",", fmt="%.17g")
                rows += base.n
    else:
        import pyarrow as pa
        import pyarrow.parquet as pq

        schema = pa.schema([(c, pa.float64()) for c in cols], metadata={"dt": repr(base.dt)})
        with pq.ParquetWriter(path, schema) as writer:
            for k in range(copies):
                writer.write_table(pa.table({**cols, "t": cols["t"] + k * span}, schema=schema))
                rows += base.n
    return rows


def _time_v(command: list[str]) -> dict[str, float]:
    """Peak RSS [MB] and wall time [s] of ``command`` under /usr/bin/time -v."""
    out = subprocess.run(["/usr/bin/time", "-v", *command], check=True, capture_output=True,
                         text=True)
    peak = re.search(r"Maximum resident set size \(kbytes\): (\d+)", out.stderr)
    wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): ([\d:.]+)", out.stderr)
    assert peak is not None and wall is not None, out.stderr
    seconds = sum(float(p) * 60**i for i, p in enumerate(reversed(wall.group(1).split(":"))))
    return {"peak_rss_mb": int(peak.group(1)) / 1024, "wall_s": seconds}


def _log_memory(args: argparse.Namespace) -> None:
    directory = Path(tempfile.mkdtemp(prefix="deltaest-long-log-", dir=args.dir))
    path = directory / f"log.{args.format}"
    try:
        start = time.perf_counter()
        rows = _write_log(path, args.log, args.source)
        written = time.perf_counter() - start
        size = path.stat().st_size
        baseline = _time_v([sys.executable, "-c", "import deltaest"])
        run = _time_v([sys.executable, "-m", "deltaest", "estimate", str(path), "--out",
                       str(directory / "out"), "--force"])
        summary = json.loads((directory / "out" / "summary.json").read_text())
        print(json.dumps({
            "log_s": args.log, "format": args.format, "rows": rows, "file_mb": size / 1e6,
            "write_s": written, "baseline_peak_rss_mb": baseline["peak_rss_mb"],
            "estimate_peak_rss_mb": run["peak_rss_mb"], "estimate_wall_s": run["wall_s"],
            "summary_rows": summary["log"]["rows"], "mse": summary["mse"],
            "nis_mean": summary["consistency"]["nis"]["mean"],
        }))
    finally:
        if not args.keep:
            shutil.rmtree(directory, ignore_errors=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="simulated seconds")
    parser.add_argument("--record-every", type=int, default=1, help="record every m-th sample")
    parser.add_argument("--compensate", default="akf")
    parser.add_argument("--integrator", default="rk4", help="[plant] integrator")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--log", type=float, metavar="S",
                        help="instead: write a log of S seconds and measure deltaest estimate")
    parser.add_argument("--format", choices=("csv", "parquet"), default="csv")
    parser.add_argument("--source", type=float, default=60.0,
                        help="seconds simulated for the log, repeated to its length")
    parser.add_argument("--dir", default=None, help="where to write the log (default: TMPDIR)")
    parser.add_argument("--keep", action="store_true", help="keep the log and the output")
    args = parser.parse_args()
    if args.log is not None:
        _log_memory(args)
        return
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
