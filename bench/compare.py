#!/usr/bin/env python3
"""Compare deltaest's C++ core with the Python alternatives on the same model and data.

Measured in one process, on the same 9-state model and the same recorded measurements:

* the C++ AKF step through the binding (``de.Akf(de.AkfConfig()).step(z, u)``, from Python),
* the batch ``de.Akf(...).run(z, u)``, all samples in one call (per sample; target: within 1.2×
  of BM_AkfStep),
* the NumPy reference step (``deltaest.reference.Akf(...).step(z, u)``),
* filterpy's ``KalmanFilter`` predict + update with F = A_d, B = B_d, H = [I6 0] and the AKF's
  initial Q, R, P held fixed (the filter most Python users would reach for),
* the native C++ per-step times of ``deltaest_bench`` (BM_AkfStep, BM_AkfNaive, …), read from
  ``--benchmark_format=json`` output of the benchmark binary; for the filterpy ratio target,
  filterpy and BM_AkfStep are in addition timed alternately (``--pairs``, default 5) and the
  median of the pairs' ratios is used, so that a shared machine's drift between the Python block
  and the benchmark block does not bias the ratio,
* the experiment set of ``deltaest reproduce`` — the paper's four runs of the default 10 s
  "paper" scenario: PD alone (the estimation run) and AKF / LFDM / AMB compensation — through
  ``de.simulate`` (C++ loop) and through ``deltaest.reference.simulate`` (the NumPy loop). The
  NumPy loop is slow (over a minute per simulated second at the default 100 RK4 substeps), so it
  runs ``--reference-duration`` seconds (default 0.2) of each scenario and both are compared per
  simulated second: the per-sample cost of either loop does not depend on the time. The runs are
  sequential in both cases (one core each), although ``de.simulate`` releases the GIL.

Prints a table of medians, the ratios against the project's targets with PASS/MISS, and with
``--json PATH`` (``-`` for stdout) the same as JSON. Exit status 0 whatever the outcome: this is a
measurement, not a test (wall-clock thresholds do not belong in tests).

    python bench/compare.py --bench-binary build/bench/bench/deltaest_bench
"""

from __future__ import annotations

import argparse
import glob
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parent.parent
DEFAULT_BENCH = REPO / "build" / "bench" / "bench" / "deltaest_bench"
BENCHMARKS = (
    "BM_AkfStep",
    "BM_AkfDecoupledStep",
    "BM_AkfNaive",
    "BM_LfdmStep",
    "BM_AmbStep",
    "BM_ControlStep",
    "BM_ControlStepPath",
    "BM_ControlStepColdCache",
    "BM_PlantStep",
    "BM_PlantStepRk4",
    "BM_Kinematics",
    "BM_MomentumObserverStep",
    "BM_EsoStep",
    "BM_ModelAidedAkfStep",
)
EXPERIMENT_SET = ("none", "akf", "lfdm", "amb")  # PD alone, then the three compensations
CONTROL_BUDGET_NS = 5000.0  # 0.5 % of the 1 ms sample


# ---------------------------------------------------------------------------------------------
# Machine
# ---------------------------------------------------------------------------------------------


def cpu_model() -> str:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        for line in out.splitlines():
            if line.startswith("Model name:"):
                return line.split(":", 1)[1].strip()
    except (OSError, subprocess.CalledProcessError):
        pass
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def cpu_times() -> dict[str, int] | None:
    """The machine-wide CPU time counters of /proc/stat [USER_HZ ticks], or None off Linux.
    `steal` is the time the hypervisor ran something else while this machine's vCPUs were
    ready to run: the interference no code in this process can avoid."""
    try:
        fields = Path("/proc/stat").read_text().splitlines()[0].split()
    except (OSError, IndexError):
        return None
    names = ("user", "nice", "system", "idle", "iowait", "irq", "softirq", "steal")
    return {n: int(v) for n, v in zip(names, fields[1:], strict=False)}


def local_timer_interrupts() -> int | None:
    """Local timer interrupts so far, summed over CPUs (the LOC row of /proc/interrupts), or None
    off Linux. Each one stops whatever runs on that CPU for a few microseconds, longer on a VM."""
    try:
        for line in Path("/proc/interrupts").read_text().splitlines():
            fields = line.split()
            if fields and fields[0] == "LOC:":
                return sum(int(f) for f in fields[1:] if f.isdigit())
    except OSError:
        pass
    return None


def machine_info() -> dict[str, Any]:
    import filterpy

    return {
        "cpu": cpu_model(),
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "filterpy": filterpy.__version__,
        "load_average_1min": os.getloadavg()[0] if hasattr(os, "getloadavg") else None,
    }


# ---------------------------------------------------------------------------------------------
# Data: one closed-loop run, the same z, u for every filter
# ---------------------------------------------------------------------------------------------


def recorded_measurements(samples: int) -> tuple[np.ndarray, np.ndarray]:
    """z = [θ, θ̇ + noise] (samples, 6) and u = τ held over the previous interval (samples, 3),
    from a C++ closed-loop run of the paper scenario with AKF compensation."""
    import deltaest as de

    run = de.simulate({"duration": samples * 1e-3, "compensate": "akf"})
    rng = np.random.default_rng(1)
    dtheta_m = run.dtheta + math.sqrt(0.001) * rng.standard_normal(run.dtheta.shape)
    z = np.ascontiguousarray(np.hstack([run.theta, dtheta_m]))
    u = np.zeros_like(run.tau)
    u[1:] = run.tau[:-1]
    return z, np.ascontiguousarray(u)


# ---------------------------------------------------------------------------------------------
# Python-level per-step timings
# ---------------------------------------------------------------------------------------------


def _median_per_step(run_once: Any, steps: int, repeats: int) -> tuple[float, np.ndarray]:
    times = []
    estimate = np.zeros(3)
    for _ in range(repeats):
        t0 = time.perf_counter()
        estimate = run_once()
        times.append((time.perf_counter() - t0) / steps)
    return statistics.median(times), estimate


def _time_step_filter(
    make: Any, z: np.ndarray, u: np.ndarray, repeats: int
) -> tuple[float, np.ndarray]:
    """Median per-step time of a fresh ``make()`` filter's ``step`` over all samples."""
    zs, us = list(z), list(u)

    def run_once() -> np.ndarray:
        step = make().step
        est = None
        for zk, uk in zip(zs, us):
            est = step(zk, uk)
        return np.asarray(est, dtype=np.float64)

    return _median_per_step(run_once, len(zs), repeats)


def time_binding(z: np.ndarray, u: np.ndarray, repeats: int) -> tuple[float, np.ndarray]:
    import deltaest as de

    return _time_step_filter(lambda: de.Akf(de.AkfConfig()), z, u, repeats)


def time_batch(z: np.ndarray, u: np.ndarray, repeats: int) -> tuple[float, np.ndarray]:
    """Median per-sample time of ``de.Akf(...).run(z, u)``: all samples in one call, the loop in
    C++ (the batch estimation of docs/logs.md)."""
    import deltaest as de

    def run_once() -> np.ndarray:
        return de.Akf(de.AkfConfig()).run(z, u)[-1]

    return _median_per_step(run_once, len(z), repeats)


def time_reference(z: np.ndarray, u: np.ndarray, repeats: int) -> tuple[float, np.ndarray]:
    from deltaest import reference as ref

    return _time_step_filter(lambda: ref.Akf(dt=1e-3, inertia=ref.DEFAULT_INERTIA), z, u, repeats)


def time_filterpy(z: np.ndarray, u: np.ndarray, repeats: int) -> tuple[float, np.ndarray]:
    from filterpy.kalman import KalmanFilter

    from deltaest.reference.estimators import DEFAULT_INERTIA, akf_matrices

    a_d, b_d, h = akf_matrices(1e-3, DEFAULT_INERTIA)
    zs, us = list(z), list(u)

    def run_once() -> np.ndarray:
        kf = KalmanFilter(dim_x=9, dim_z=6, dim_u=3)
        kf.F = a_d.copy()
        kf.B = b_d.copy()
        kf.H = h.copy()
        kf.Q = np.eye(9) * 1e-3  # the AKF's Q(0), R(0), P(0) (Table 4), held fixed
        kf.R = np.eye(6) * 0.1
        kf.P = np.eye(9) * 100.0
        kf.x = np.zeros(9)
        predict, update = kf.predict, kf.update
        for zk, uk in zip(zs, us):
            predict(uk)
            update(zk)
        return np.asarray(kf.x, dtype=np.float64).reshape(-1)[6:9]

    return _median_per_step(run_once, len(zs), repeats)


# ---------------------------------------------------------------------------------------------
# Native C++ benchmarks
# ---------------------------------------------------------------------------------------------


def find_bench_binary(given: str | None) -> Path | None:
    if given:
        p = Path(given)
        return p if p.is_file() else None
    if DEFAULT_BENCH.is_file():
        return DEFAULT_BENCH
    found = sorted(glob.glob(str(REPO / "build" / "**" / "deltaest_bench"), recursive=True))
    found = [f for f in found if os.access(f, os.X_OK) and Path(f).is_file()]
    return Path(found[0]) if found else None


def run_bench(binary: Path, repetitions: int) -> dict[str, Any]:
    """Runs the benchmark binary; per benchmark: median of mean_ns over the repetitions, the
    worst max_ns, median p99_9_ns where reported, and the raw repetitions."""
    cmd = [
        str(binary),
        "--benchmark_format=json",
        "--benchmark_filter=^(" + "|".join(BENCHMARKS) + ")/",
        f"--benchmark_repetitions={repetitions}",
        # Repetitions of different benchmarks interleaved in random order: a slow spell of a
        # shared machine then spreads over all of them instead of biasing one ratio.
        "--benchmark_enable_random_interleaving=true",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=True)
    doc = json.loads(proc.stdout)
    runs: dict[str, list[dict[str, Any]]] = {}
    for b in doc["benchmarks"]:
        if b.get("run_type", "iteration") != "iteration":
            continue
        runs.setdefault(b["name"].split("/")[0], []).append(b)
    out: dict[str, Any] = {"context": doc.get("context", {}), "command": cmd, "results": {}}
    for name, reps in runs.items():
        r = {
            "repetitions": len(reps),
            "iterations": reps[0]["iterations"],
            "mean_ns": statistics.median(b["mean_ns"] for b in reps),
            "max_ns": max(b["max_ns"] for b in reps),
            "max_ns_median": statistics.median(b["max_ns"] for b in reps),
        }
        if all("p99_9_ns" in b for b in reps):
            r["p99_9_ns"] = statistics.median(b["p99_9_ns"] for b in reps)
            r["p50_ns"] = statistics.median(b["p50_ns"] for b in reps)
            r["n_over_5us"] = sum(int(b["n_over_5us"]) for b in reps)
            r["samples"] = sum(int(b["iterations"]) for b in reps)
        if "replays" in reps[0]:
            r["replays"] = int(reps[0]["replays"])
        out["results"][name] = r
    return out


def paired_filterpy_ratios(
    binary: Path, z: np.ndarray, u: np.ndarray, pairs: int
) -> dict[str, Any]:
    """filterpy's predict+update and BM_AkfStep timed alternately, ``pairs`` times: one filterpy
    pass over the samples, then one short run of the benchmark binary. A shared machine's speed
    drifts over minutes; a ratio of two numbers taken seconds apart is not biased by that drift
    the way a ratio of the Python block at the start and the benchmark block later is."""
    cmd = [str(binary), "--benchmark_format=json", "--benchmark_filter=^BM_AkfStep/"]
    filterpy_ns, cpp_ns = [], []
    for _ in range(pairs):
        filterpy_ns.append(time_filterpy(z, u, 1)[0] * 1e9)
        proc = subprocess.run(cmd, capture_output=True, text=True, check=True)
        runs = [
            b
            for b in json.loads(proc.stdout)["benchmarks"]
            if b["name"].split("/")[0] == "BM_AkfStep"
            and b.get("run_type", "iteration") == "iteration"
            and not b.get("error_occurred")
        ]
        if not runs:
            raise RuntimeError(f"{binary}: no BM_AkfStep result")
        cpp_ns.append(float(runs[0]["mean_ns"]))
    ratios = [f / c for f, c in zip(filterpy_ns, cpp_ns)]
    return {
        "pairs": pairs,
        "filterpy_ns": filterpy_ns,
        "cpp_mean_ns": cpp_ns,
        "ratios": ratios,
        "median_ratio": statistics.median(ratios),
    }


# ---------------------------------------------------------------------------------------------
# The experiment set
# ---------------------------------------------------------------------------------------------


def time_experiments(duration: float, reference_duration: float, repeats: int) -> dict[str, Any]:
    import deltaest as de
    from deltaest import reference as ref

    cpp_totals = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for comp in EXPERIMENT_SET:
            de.simulate({"duration": duration, "compensate": comp})
        cpp_totals.append(time.perf_counter() - t0)
    cpp_total = statistics.median(cpp_totals)

    ref_total = 0.0
    agreement = 0.0
    for comp in EXPERIMENT_SET:
        cfg = {"duration": reference_duration, "compensate": comp}
        t0 = time.perf_counter()
        r = ref.simulate(cfg)
        ref_total += time.perf_counter() - t0
        c = de.simulate(cfg)  # the same run in C++: both loops compute the same thing
        agreement = max(agreement, float(np.max(np.abs(c.theta - r["theta"]))))
    runs = len(EXPERIMENT_SET)
    return {
        "runs": list(EXPERIMENT_SET),
        "cpp_duration_s": duration,
        "cpp_wall_s": cpp_total,
        "cpp_s_per_simulated_s": cpp_total / (runs * duration),
        "reference_duration_s": reference_duration,
        "reference_wall_s": ref_total,
        "reference_s_per_simulated_s": ref_total / (runs * reference_duration),
        "reference_extrapolated_full_set_s": ref_total * duration / reference_duration,
        "max_theta_difference_rad": agreement,
    }


# ---------------------------------------------------------------------------------------------
# Report
# ---------------------------------------------------------------------------------------------


def target(
    name: str, value: float | None, threshold: float, kind: str, unit: str
) -> dict[str, Any]:
    if value is None or not math.isfinite(value):
        status = "n/a"
    elif kind == ">=":
        status = "PASS" if value >= threshold else "MISS"
    else:
        status = "PASS" if value < threshold else "MISS"
    return {
        "target": name,
        "value": value,
        "threshold": threshold,
        "kind": kind,
        "unit": unit,
        "status": status,
    }


def fmt_ns(ns: float | None) -> str:
    if ns is None:
        return "n/a"
    if ns >= 1e6:
        return f"{ns / 1e6:.3f} ms"
    if ns >= 1e3:
        return f"{ns / 1e3:.3f} us"
    return f"{ns:.1f} ns"


def positive_int(text: str) -> int:
    """argparse type: an integer ≥ 1 (every count here; 0 would leave nothing to take a median of)."""
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--bench-binary", help=f"deltaest_bench (default {DEFAULT_BENCH} or found under build/)"
    )
    ap.add_argument("--repetitions", type=positive_int, default=5, help="benchmark repetitions (5)")
    ap.add_argument(
        "--samples",
        type=positive_int,
        default=4000,
        help="recorded samples fed to each Python-level filter (4000)",
    )
    ap.add_argument(
        "--repeats", type=positive_int, default=5, help="repeats of each Python timing (5)"
    )
    ap.add_argument(
        "--duration",
        type=float,
        default=10.0,
        help="simulated seconds of each C++ experiment run (10, the paper scenario)",
    )
    ap.add_argument(
        "--reference-duration",
        type=float,
        default=0.2,
        help="simulated seconds of each NumPy-reference run (0.2; at the default 100 RK4 "
        "substeps the NumPy loop needs over a minute per simulated second, so the full 4 x 10 s "
        "would take most of an hour); both loops are compared per simulated second",
    )
    ap.add_argument(
        "--experiment-repeats",
        type=positive_int,
        default=3,
        help="repeats of the C++ experiment set (3; the reference runs once)",
    )
    ap.add_argument(
        "--pairs",
        type=positive_int,
        default=5,
        help="alternating filterpy / BM_AkfStep timings for the filterpy ratio (5)",
    )
    ap.add_argument("--skip-bench", action="store_true", help="do not run deltaest_bench")
    ap.add_argument("--skip-experiments", action="store_true", help="do not run the experiments")
    ap.add_argument(
        "--json",
        metavar="PATH",
        help="also write the results as JSON ('-': stdout, the table then goes to stderr)",
    )
    args = ap.parse_args(argv)
    out = sys.stderr if args.json == "-" else sys.stdout

    def say(*a: Any) -> None:
        print(*a, file=out, flush=True)

    result: dict[str, Any] = {"machine": machine_info()}
    say("measuring Python-level filter steps …")
    z, u = recorded_measurements(args.samples)
    t_bind, est_bind = time_binding(z, u, args.repeats)
    t_run, est_run = time_batch(z, u, args.repeats)
    t_ref, est_ref = time_reference(z, u, args.repeats)
    t_fp, est_fp = time_filterpy(z, u, args.repeats)
    result["python"] = {
        "samples": len(z),
        "repeats": args.repeats,
        "binding_akf_step_ns": t_bind * 1e9,
        "binding_akf_run_per_sample_ns": t_run * 1e9,
        "final_estimate_run_equals_step": bool(np.array_equal(est_run, est_bind)),
        "reference_akf_step_ns": t_ref * 1e9,
        "filterpy_predict_update_ns": t_fp * 1e9,
        "final_estimate_binding_minus_reference": float(np.max(np.abs(est_bind - est_ref))),
        "final_estimate_binding_minus_filterpy": float(np.max(np.abs(est_bind - est_fp))),
    }

    bench: dict[str, Any] = {}
    if not args.skip_bench:
        binary = find_bench_binary(args.bench_binary)
        if binary is None:
            say(
                "deltaest_bench not found: build with -DDELTAEST_BUILD_BENCH=ON and pass "
                "--bench-binary; native C++ rows are n/a"
            )
        else:
            say(f"running {binary} ({args.repetitions} repetitions) …")
            before, loc_before = cpu_times(), local_timer_interrupts()
            bench = run_bench(binary, args.repetitions)
            after, loc_after = cpu_times(), local_timer_interrupts()
            if before and after:
                bench["cpu_ticks_during_bench"] = {k: after[k] - before[k] for k in before}
            if loc_before is not None and loc_after is not None:
                bench["local_timer_interrupts_during_bench"] = loc_after - loc_before
            result["bench"] = bench
            say(f"timing filterpy and BM_AkfStep alternately ({args.pairs} pairs) …")
            try:
                result["paired"] = paired_filterpy_ratios(binary, z, u, args.pairs)
            except (OSError, RuntimeError, ValueError, KeyError, subprocess.SubprocessError) as e:
                say(f"paired timing failed ({e}); the filterpy ratio is the unpaired one")
    results = bench.get("results", {})
    paired = result.get("paired")

    if not args.skip_experiments:
        say(
            f"running the experiment set: {len(EXPERIMENT_SET)} × {args.duration:g} s in C++, "
            f"{len(EXPERIMENT_SET)} × {args.reference_duration:g} s through the NumPy reference …"
        )
        result["experiments"] = time_experiments(
            args.duration, args.reference_duration, args.experiment_repeats
        )
    exp = result.get("experiments")

    def bench_mean(name: str) -> float | None:
        return results.get(name, {}).get("mean_ns")

    def ratio(a: float | None, b: float | None) -> float | None:
        return None if a is None or b is None or b == 0 else a / b

    naive, akf, dec = (
        bench_mean("BM_AkfNaive"),
        bench_mean("BM_AkfStep"),
        bench_mean("BM_AkfDecoupledStep"),
    )
    fp_ns = t_fp * 1e9
    control = results.get("BM_ControlStep", {})
    control_path = results.get("BM_ControlStepPath", {})
    control_cold = results.get("BM_ControlStepColdCache", {})
    targets = [
        target("BM_AkfStep ≥ 5× faster than BM_AkfNaive", ratio(naive, akf), 5, ">=", "×"),
        target(
            "BM_AkfDecoupledStep ≥ 10× faster than BM_AkfNaive", ratio(naive, dec), 10, ">=", "×"
        ),
        target(
            "C++ AKF step (BM_AkfStep) ≥ 100× faster than filterpy predict+update"
            + (" (paired)" if paired else ""),
            paired["median_ratio"] if paired else ratio(fp_ns, akf),
            100,
            ">=",
            "×",
        ),
        target(
            "AKF step from Python (binding) ≥ 10× faster than filterpy predict+update",
            ratio(fp_ns, t_bind * 1e9),
            10,
            ">=",
            "×",
        ),
        target(
            "Akf.run from Python, per sample, within 1.2× of BM_AkfStep",
            ratio(t_run * 1e9, akf),
            1.2,
            "<",
            "×",
        ),
        target(
            "one full control step, code path with warm caches (BM_ControlStepPath max) < 5 us",
            control_path.get("max_ns"),
            CONTROL_BUDGET_NS,
            "<",
            "ns",
        ),
        target(
            "the same, L1d/L2 data evicted before every sample (BM_ControlStepColdCache) < 5 us",
            control_cold.get("max_ns"),
            CONTROL_BUDGET_NS,
            "<",
            "ns",
        ),
        target(
            "one full control step, raw worst case on this machine (BM_ControlStep) < 5 us",
            control.get("max_ns"),
            CONTROL_BUDGET_NS,
            "<",
            "ns",
        ),
        target(
            "experiment set in C++ ≥ 300× faster than the NumPy-reference loop (per "
            "simulated second)",
            ratio(exp["reference_s_per_simulated_s"], exp["cpp_s_per_simulated_s"])
            if exp
            else None,
            300,
            ">=",
            "×",
        ),
    ]
    result["targets"] = targets

    # ---- the table ----
    m = result["machine"]
    ctx = bench.get("context", {})
    say("")
    say(
        f"machine: {m['cpu']}, {m['cores']} cores, load {m['load_average_1min']:.2f}; "
        f"Python {m['python']}, NumPy {m['numpy']}, filterpy {m['filterpy']}"
    )
    if ctx:
        say(
            f"deltaest_bench: {ctx.get('deltaest_compiler', '?')}, build type "
            f"{ctx.get('deltaest_build_type', '?')}, ISA flags "
            f"{ctx.get('deltaest_arch_flags', '?')}, {args.repetitions} repetitions, clock "
            f"overhead {ctx.get('deltaest_clock_overhead_ns', '?')} ns subtracted"
        )
    say("")
    say(f"{'per-step time (median)':<52} {'mean':>12} {'worst':>12} {'p99.9':>12}")
    for name in BENCHMARKS:
        r = results.get(name)
        if r is None:
            continue
        say(
            f"  C++ {name:<48} {fmt_ns(r['mean_ns']):>12} {fmt_ns(r['max_ns']):>12} "
            f"{fmt_ns(r.get('p99_9_ns')):>12}"
        )
    py = result["python"]
    say(f"  {'Python → C++ binding de.Akf.step':<52} {fmt_ns(py['binding_akf_step_ns']):>12}")
    say(
        f"  {'Python → C++ batch de.Akf.run, per sample':<52} "
        f"{fmt_ns(py['binding_akf_run_per_sample_ns']):>12}"
    )
    say(f"  {'NumPy reference ref.Akf.step':<52} {fmt_ns(py['reference_akf_step_ns']):>12}")
    say(
        f"  {'filterpy KalmanFilter predict+update':<52} "
        f"{fmt_ns(py['filterpy_predict_update_ns']):>12}"
    )
    say(
        f"  (same {py['samples']} samples for all three; final ζ̂ differs by "
        f"{py['final_estimate_binding_minus_reference']:.1e} N·m binding vs reference, "
        f"{py['final_estimate_binding_minus_filterpy']:.1e} N·m vs filterpy, whose Q, R are "
        "not adapted)"
    )
    if paired:
        say(
            f"  (C++ against filterpy, timed alternately in {paired['pairs']} pairs: ratios "
            f"{min(paired['ratios']):.1f}–{max(paired['ratios']):.1f}×, median "
            f"{paired['median_ratio']:.1f}×; filterpy "
            f"{fmt_ns(min(paired['filterpy_ns']))}–{fmt_ns(max(paired['filterpy_ns']))}, "
            f"BM_AkfStep {fmt_ns(min(paired['cpp_mean_ns']))}–{fmt_ns(max(paired['cpp_mean_ns']))})"
        )
    if exp:
        say("")
        say("experiment set (the paper's 4 runs: PD alone, AKF, LFDM, AMB compensation):")
        say(
            f"  C++ de.simulate:        {exp['cpp_wall_s']:8.3f} s for 4 × {exp['cpp_duration_s']:g}"
            f" s  = {exp['cpp_s_per_simulated_s'] * 1e3:8.3f} ms per simulated second"
        )
        say(
            f"  NumPy ref.simulate:     {exp['reference_wall_s']:8.3f} s for 4 × "
            f"{exp['reference_duration_s']:g} s  = {exp['reference_s_per_simulated_s'] * 1e3:8.3f}"
            f" ms per simulated second (scaled: the full set would take "
            f"~{exp['reference_extrapolated_full_set_s']:.0f} s)"
        )
        say(f"  the two loops agree on θ to {exp['max_theta_difference_rad']:.1e} rad")
    say("")
    say(f"{'target':<92} {'measured':>10}  result")
    for t in targets:
        v = t["value"]
        shown = "n/a" if v is None else (f"{v:.1f}×" if t["unit"] == "×" else fmt_ns(v))
        say(f"  {t['target']:<90} {shown:>10}  {t['status']}")
    if control.get("samples"):
        ticks = bench.get("cpu_ticks_during_bench", {})
        total = sum(ticks.values()) or None
        context = []
        if "local_timer_interrupts_during_bench" in bench:
            context.append(f"{bench['local_timer_interrupts_during_bench']} local timer interrupts")
        if total and "steal" in ticks:
            context.append(f"vCPU steal {100 * ticks['steal'] / total:.2f} % of CPU time")
        during = (
            f"; during the benchmark run, machine-wide: {', '.join(context)}" if context else ""
        )
        replays = int(control_path.get("replays", 0)) or "several"
        say(
            f"  (raw control step: {control['n_over_5us']} of {control['samples']} samples at or "
            f"over 5 us, p99.9 {fmt_ns(control.get('p99_9_ns'))}{during}. The raw maximum "
            "includes interrupts, preemption and the hypervisor. BM_ControlStepPath keeps each "
            f"sample's fastest of {replays} replays: that removes them but also lets the later "
            "replays run with caches and branch predictors trained on that very sample, so it "
            "is an optimistic estimate of the code path's worst case; BM_ControlStepColdCache "
            "evicts the data caches before every replay. See docs/realtime.md)"
        )

    if args.json:
        text = json.dumps(result, indent=2, default=float)
        if args.json == "-":
            print(text)
        else:
            Path(args.json).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
