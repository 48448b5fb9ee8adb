"""The paper's experiment set (section 6) and the sensitivity runs that explain where we differ.

:func:`reproduce` runs, on the "paper" trajectory of docs/simulation.md,

* the **estimation run**: PD alone, AKF, LFDM and AMB observing side by side (Figure 4,
  Table 5, Figure 5);
* three **compensation runs** with AKF, LFDM or AMB in the loop (Figures 6–11);
* the **evidence**: estimation runs that each vary one suspected cause of a difference from the
  paper (accelerometer noise, velocity noise, the AKF windows N_R = N_Q, the LFDM constant σ, the
  trajectory speed, the friction, the start pose, the noise seed), a compensation run with the
  true disturbance as a reference, and quantities derived from the estimation run's arrays
  without new runs.

It returns a JSON-ready dictionary; :func:`findings` turns the numbers into statements of where
we agree with the paper and where not, each quoting the numbers that support it. Nothing here is
tuned towards the paper's values: every parameter is the paper's, and sweeps only vary one cause
at a time around it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Future, ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import paper
from .scenario import Scenario
from .simulation import ESTIMATORS, SimulationResult, simulate

#: λ start value: the minimum of λ over t < LAMBDA_START_WINDOW (the transient), per joint.
LAMBDA_START_WINDOW = 0.5
#: The start transient for the MSE split: t < TRANSIENT_END.
TRANSIENT_END = 0.5
#: Steady-state tracking RMS is taken over t ≥ STEADY_AFTER (one period of the paper trajectory).
STEADY_AFTER = 2.0
#: RK4 substeps of the evidence runs: 10x cheaper than the default 100, and docs/simulation.md
#: shows the estimator comparison insensitive to it; every reproduce run checks that again.
EVIDENCE_SUBSTEPS = 10
#: The torque of the PD kick used by the one-sample-late AMB variant is compared over this window.
SPIKE_WINDOW = 0.05

METHODS = ("pd", "akf", "lfdm", "amb")

DEFINITIONS: dict[str, str] = {
    "mse": "eq. (38): (1/n) sum over all n samples of (zeta - zeta_hat)^2 per joint, (N m)^2, "
    "from the estimation run (PD alone, no compensation, all three estimators observing)",
    "mse_transient": "the same mean over the samples with t < transient_end only",
    "mse_after_transient": "the same mean over the samples with t >= transient_end only",
    "tracking_rms": "sqrt(mean((theta_d - theta)^2)) per joint over all samples, rad; method pd "
    "is the estimation run, akf/lfdm/amb the run with that estimate compensating",
    "tracking_rms_steady": "the same RMS over the samples with t >= steady_after, rad",
    "lambda_start": "the minimum of lambda (eq. 35) over the samples with t < lambda_start_window "
    "per joint, in the run compensating with that method: the 'starting value in the transient' "
    "that section 6.2 quotes",
    "paper_lambda_start": "values quoted in section 6.2 (null where no value is quoted for that "
    "joint); paper_lambda_start_any_joint: quoted without naming a joint, compared with our "
    "smallest value over the joints",
    "initial_abs_error": "|theta_d(0) - theta(0)| per joint, rad",
    "max_abs_error": "max over the run of |theta_d - theta| per joint, rad",
    "lambda_std_steady": "standard deviation of lambda over the samples with t >= steady_after",
    "estimate_peak_error_transient": "max of |zeta - zeta_hat| per joint over the samples with "
    "t < transient_end, N m (the overshoot of Figure 5)",
}


# ---------------------------------------------------------------------------------------------
# The scenario
# ---------------------------------------------------------------------------------------------


def paper_scenario(duration: float = 10.0, seed: int = 1) -> Scenario:
    """The experiment of section 6 with every value written out (Tables 2–4, eqs. 35–37).

    The paper does not state its trajectory; this is the "paper" trajectory of
    docs/simulation.md, starting at rest at home (θ = 0) with an initial tracking error.
    """
    return Scenario(
        {
            "duration": float(duration),
            "dt": 0.001,
            "substeps": 100,
            "seed": int(seed),
            "compensate": "none",
            "robot": {
                "f": 0.1,
                "r": 0.055,
                "la": 0.18,
                "lb": 0.435,
                "mp": 0.196,
                "me": 0.024,
                "mb": 0.055,
                "ma": 0.190,
                "im": 81.6e-3,
                "kg": 0.01,
                "g": 9.8,
            },
            "friction": {
                "gamma1": [0.7, 0.6, 5.0],
                "gamma2": [10.0, 10.0, 10.0],
                "gamma3": [10.0, 10.0, 10.0],
                "gamma4": [0.6, 0.5, 0.4],
                "gamma5": [50.0, 100.0, 10.0],
                "gamma6": [0.9, 0.9, 0.9],
            },
            "controller": {"kp": 25.0, "kd": 1.0, "n": 100.0, "e_m": 1.0, "k_t": 0.3},
            "akf": {
                "r0": 0.1,
                "q0": 0.001,
                "p0": 100.0,
                "n_r": 1e6,
                "n_q": 1e6,
                "adaptive": True,
                "decoupled": False,
            },
            "lfdm": {"sigma": 5.0},
            "sensors": {
                "velocity_noise_var": 0.001,
                "accel_noise_var": 0.001,
                "encoder_counts": 0,
                "accel_bias": [0.0, 0.0, 0.0],
            },
            "trajectory": {
                "kind": "paper",
                "center": [0.0, 0.0, -0.42],
                "radius": 0.05,
                "height": 0.02,
                "period": 2.0,
                "start": "home",
            },
        }
    )


# ---------------------------------------------------------------------------------------------
# Metrics of one run
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Windows:
    """The time windows of the metrics, shortened for runs shorter than they assume."""

    transient_end: float
    steady_after: float
    lambda_start_window: float

    @classmethod
    def for_duration(cls, duration: float) -> Windows:
        half = 0.5 * duration
        return cls(
            min(TRANSIENT_END, half), min(STEADY_AFTER, half), min(LAMBDA_START_WINDOW, duration)
        )


def mse_between(result: SimulationResult, start: float, end: float) -> dict[str, np.ndarray]:
    """Eq. (38) per joint for each estimator over the samples with start ≤ t < end."""
    mask = (result.t >= start) & (result.t < end)
    return {
        name: np.mean((result.zeta - getattr(result, f"zeta_hat_{name}"))[mask] ** 2, axis=0)
        for name in ESTIMATORS
    }


def lambda_start(result: SimulationResult, window: float = LAMBDA_START_WINDOW) -> np.ndarray:
    """min of λ over t < window per joint (the value λ starts from in the transient)."""
    return result.lam[result.t < window].min(axis=0)


def run_metrics(result: SimulationResult, windows: Windows) -> dict[str, Any]:
    """Every per-run number reported in results.json (lists of three floats per joint)."""
    error = np.abs(result.tracking_error())
    return {
        "compensate": result.scenario.get("compensate", "none"),
        "mse": _lists(result.mse()),
        "mse_transient": _lists(mse_between(result, 0.0, windows.transient_end)),
        "mse_after_transient": _lists(mse_between(result, windows.transient_end, math.inf)),
        "tracking_rms": result.tracking_rms().tolist(),
        "tracking_rms_steady": result.tracking_rms(after=windows.steady_after).tolist(),
        "lambda_start": lambda_start(result, windows.lambda_start_window).tolist(),
        "lambda_std_steady": np.std(result.lam[result.t >= windows.steady_after], axis=0).tolist(),
        "initial_abs_error": error[0].tolist(),
        "max_abs_error": error.max(axis=0).tolist(),
        "time_of_max_abs_error": result.t[error.argmax(axis=0)].tolist(),
        "estimate_peak_error_transient": _lists(peak_estimate_error(result, windows.transient_end)),
    }


def peak_estimate_error(result: SimulationResult, end: float) -> dict[str, np.ndarray]:
    """max |ζ − ζ̂| per joint over t < end for each estimator (the overshoot of Figure 5), N·m."""
    mask = result.t < end
    return {
        name: np.abs(result.zeta - getattr(result, f"zeta_hat_{name}"))[mask].max(axis=0)
        for name in ESTIMATORS
    }


def _lists(values: Mapping[str, np.ndarray]) -> dict[str, list[float]]:
    return {key: np.asarray(value, dtype=float).tolist() for key, value in values.items()}


# ---------------------------------------------------------------------------------------------
# Runs and sweeps
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RunSpec:
    """One simulation: a name, a progress label and the overrides of the base scenario."""

    name: str
    label: str
    overrides: Mapping[str, Any]


MAIN_RUNS: tuple[RunSpec, ...] = (
    RunSpec("pd", "estimation: PD alone, AKF/LFDM/AMB observing", {"compensate": "none"}),
    RunSpec("akf", "compensation: akf", {"compensate": "akf"}),
    RunSpec("lfdm", "compensation: lfdm", {"compensate": "lfdm"}),
    RunSpec("amb", "compensation: amb", {"compensate": "amb"}),
)


@dataclass(frozen=True)
class SweepPoint:
    """One value of a swept cause; ``overrides=None`` means the base estimation run itself."""

    value: float | str
    overrides: Mapping[str, Any] | None


@dataclass(frozen=True)
class Sweep:
    """A set of estimation runs that vary one suspected cause of a difference from the paper."""

    name: str
    parameter: str
    question: str
    points: tuple[SweepPoint, ...]
    numeric: bool = True
    base_value: float | str = field(default="")


def _sweep(
    name: str,
    parameter: str,
    question: str,
    base: float,
    values: Sequence[float],
    make: Callable[[float], Mapping[str, Any]],
) -> Sweep:
    points = tuple(SweepPoint(v, None if v == base else make(v)) for v in values)
    return Sweep(name, parameter, question, points, True, base)


def sweeps(scenario: Scenario) -> tuple[Sweep, ...]:
    """The sensitivity sweeps, each around the paper's value in ``scenario``."""
    seed = int(scenario.get("seed", 1))
    return (
        _sweep(
            "accel_noise",
            "sensors.accel_noise_var [m^2/s^4]",
            "Does the accelerometer noise explain the AMB error?",
            1e-3,
            (1e-5, 1e-3, 1e-1, 10.0),
            lambda v: {"sensors": {"accel_noise_var": v}},
        ),
        _sweep(
            "velocity_noise",
            "sensors.velocity_noise_var [rad^2/s^2]",
            "Is the AKF/LFDM error noise, or model lag?",
            1e-3,
            (1e-5, 1e-3, 1e-1),
            lambda v: {"sensors": {"velocity_noise_var": v}},
        ),
        _sweep(
            "akf_window",
            "akf.n_r = akf.n_q",
            "Does the AKF adapt within 10^4 samples when N_R = N_Q = 10^6?",
            1e6,
            (1e6, 1e4, 1e3, 1e2),
            lambda v: {"akf": {"n_r": v, "n_q": v}},
        ),
        Sweep(
            "akf_adaptation",
            "akf.adaptive",
            "Is the AKF with N_R = N_Q = 10^6 the plain (non-adaptive) Kalman filter?",
            (SweepPoint("adaptive", None), SweepPoint("fixed Q, R", {"akf": {"adaptive": False}})),
            numeric=False,
            base_value="adaptive",
        ),
        _sweep(
            "lfdm_sigma",
            "lfdm.sigma [rad/s]",
            "Is the LFDM error the lag 1/sigma of its low-pass filter?",
            5.0,
            (1.0, 5.0, 20.0, 100.0),
            lambda v: {"lfdm": {"sigma": v}},
        ),
        _sweep(
            "model_la",
            "model.la [m] (the plant's is 0.18)",
            "Does an error in the model the AMB inverts (upper-arm length) explain its error?",
            0.18,
            (0.18, 0.1818, 0.189, 0.198),
            lambda v: {"model": {"la": v}},
        ),
        _sweep(
            "trajectory_period",
            "trajectory.period [s]",
            "How much does the (unstated) trajectory speed matter?",
            2.0,
            (1.0, 2.0, 4.0, 8.0),
            lambda v: {"trajectory": {"period": v}},
        ),
        Sweep(
            "friction",
            "friction",
            "How much of the error comes from the friction's fast changes?",
            (
                SweepPoint("Table 3", None),
                SweepPoint("no Coulomb (gamma4 = 0)", {"friction": {"gamma4": 0.0}}),
                SweepPoint(
                    "no friction (gamma4 = gamma6 = 0)",
                    {"friction": {"gamma4": 0.0, "gamma6": 0.0}},
                ),
            ),
            numeric=False,
            base_value="Table 3",
        ),
        Sweep(
            "start",
            "trajectory.start",
            "How much of the MSE is the start transient from home?",
            (
                SweepPoint("home", None),
                SweepPoint("trajectory", {"trajectory": {"start": "trajectory"}}),
            ),
            numeric=False,
            base_value="home",
        ),
        Sweep(
            "seed",
            "seed",
            "Are the differences larger than the noise realisation's?",
            (SweepPoint(seed, None), SweepPoint(seed + 1, {"seed": seed + 1})),
            numeric=False,
            base_value=seed,
        ),
    )


ProgressFn = Callable[[int, int, str, float], None]


def _run_one(scenario: Scenario, overrides: Mapping[str, Any]) -> tuple[SimulationResult, float]:
    start = time.perf_counter()
    result = simulate(scenario.with_overrides(**overrides))
    return result, time.perf_counter() - start


class _Counter:
    """Numbers the finished runs for the progress messages."""

    def __init__(self, total: int, progress: ProgressFn | None) -> None:
        self.done = 0
        self.total = total
        self.progress = progress

    def report(self, label: str, seconds: float) -> None:
        self.done += 1
        if self.progress:
            self.progress(self.done, self.total, label, seconds)


def _collect(
    futures: Mapping[Future[tuple[SimulationResult, float]], RunSpec],
    counter: _Counter,
    reduce: Callable[[SimulationResult], Any] | None = None,
) -> dict[str, Any]:
    """Wait for ``futures``; name → result (or ``reduce(result)``), or the ValueError raised."""
    out: dict[str, Any] = {}
    for future in as_completed(futures):
        spec = futures[future]
        try:
            result, seconds = future.result()
        except ValueError as exc:
            out[spec.name] = exc
            counter.report(f"{spec.label} failed: {exc}", 0.0)
            continue
        out[spec.name] = result if reduce is None else reduce(result)
        counter.report(spec.label, seconds)
    return out


def execute(
    scenario: Scenario,
    specs: Sequence[RunSpec],
    jobs: int = 2,
    progress: ProgressFn | None = None,
    reduce: Callable[[SimulationResult], Any] | None = None,
) -> dict[str, Any]:
    """Run ``specs`` in ``jobs`` threads (the simulator releases the GIL).

    Returns name → result (or ``reduce(result)``), or the ``ValueError`` the run raised;
    ``progress`` is told of each run as it finishes, with its wall time.
    """
    counter = _Counter(len(specs), progress)
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        futures = {pool.submit(_run_one, scenario, spec.overrides): spec for spec in specs}
        return _collect(futures, counter, reduce)


# ---------------------------------------------------------------------------------------------
# Evidence derived from the estimation run's arrays
# ---------------------------------------------------------------------------------------------


def first_order_lag(signal: np.ndarray, sigma: float, dt: float) -> np.ndarray:
    """Z[x] of the LFDM filter σ/(s + σ) with zero-order hold: y_k = a y_{k−1} + (1 − a) x_k."""
    a = math.exp(-sigma * dt)
    out = np.empty_like(signal)
    y = np.zeros(signal.shape[1])
    for k, x in enumerate(signal):
        y = a * y + (1.0 - a) * x
        out[k] = y
    return out


def lfdm_lag_only(result: SimulationResult, after: float) -> dict[str, Any]:
    """What the LFDM's design lag alone costs, from the true ζ of the run.

    ``lag_only_mse``: MSE of ζ − Z[ζ] (the LFDM error if its only error were its lag).
    For t ≥ ``after``: ``lag_fraction`` = MSE(ζ − Z[ζ]) / var(ζ), and, for a periodic
    trajectory of angular frequency ω, ``sinusoid_fraction`` = ω²/(ω² + σ²), the fraction a
    first-order lag leaves of a sinusoid at ω; ``period_for_paper_mse`` is the trajectory period
    at which a sinusoidal ζ of our variance would give the paper's LFDM MSE.
    """
    scenario = result.scenario
    sigma = float(scenario.get("lfdm", {}).get("sigma", 5.0))
    dt = float(scenario.get("dt", 1e-3))
    lag = first_order_lag(result.zeta, sigma, dt)
    steady = result.t >= after
    variance = np.var(result.zeta[steady], axis=0)
    fraction = np.mean((result.zeta - lag)[steady] ** 2, axis=0) / variance
    out: dict[str, Any] = {
        "sigma": sigma,
        "lag_only_mse": np.mean((result.zeta - lag) ** 2, axis=0).tolist(),
        "lfdm_mse": result.mse()["lfdm"].tolist(),
        "lfdm_minus_lag_only_mse": np.mean((result.zeta_hat_lfdm - lag) ** 2, axis=0).tolist(),
        "zeta_variance": variance.tolist(),
        "lag_fraction": fraction.tolist(),
        "after": after,
    }
    period = scenario.get("trajectory", {}).get("period")
    if period:
        omega = 2.0 * math.pi / float(period)
        ratio = np.asarray(paper.PAPER_MSE["lfdm"]) / variance
        omega_needed = sigma * np.sqrt(ratio / (1.0 - ratio))
        out["trajectory_period"] = float(period)
        out["sinusoid_fraction"] = omega**2 / (omega**2 + sigma**2)
        out["period_for_paper_mse"] = (2.0 * math.pi / omega_needed).tolist()
    return out


def amb_torque_one_sample_late(result: SimulationResult) -> dict[str, Any]:
    """AMB as it would be with the torque computed at t_k instead of the one held before t_k.

    ζ̂_late = ζ̂_amb + τ_k − τ_{k−1}: one sample's misalignment between torque and acceleration.
    """
    tau_prev = np.vstack([np.zeros((1, 3)), result.tau[:-1]])
    late = result.zeta_hat_amb + result.tau - tau_prev
    spike = result.t < SPIKE_WINDOW
    return {
        "mse": np.mean((result.zeta - late) ** 2, axis=0).tolist(),
        "max_abs_error_start": np.abs(result.zeta - late)[spike].max(axis=0).tolist(),
        "amb_max_abs_error_start": np.abs(result.zeta - result.zeta_hat_amb)[spike]
        .max(axis=0)
        .tolist(),
        "window_s": SPIKE_WINDOW,
    }


def velocity_reversals(result: SimulationResult, after: float) -> list[int]:
    """Sign changes of the true θ̇ per joint for t ≥ after (each flips the Coulomb friction)."""
    w = result.dtheta[result.t >= after]
    return [int(np.count_nonzero(np.diff(np.sign(w[:, j])) != 0)) for j in range(3)]


def loglog_fit(x: Sequence[float], y: Sequence[float]) -> tuple[float, float]:
    """Least-squares y = c·x^slope on log scales; returns (slope, c)."""
    slope, intercept = np.polyfit(np.log(np.asarray(x)), np.log(np.asarray(y)), 1)
    return float(slope), float(math.exp(intercept))


# ---------------------------------------------------------------------------------------------
# The whole set
# ---------------------------------------------------------------------------------------------


EVIDENCE_BASE = "evidence/base"


def _sweep_specs(all_sweeps: Sequence[Sweep]) -> list[RunSpec]:
    """The evidence runs: the base estimation run at EVIDENCE_SUBSTEPS, then each sweep point."""
    common = {"compensate": "none", "substeps": EVIDENCE_SUBSTEPS}
    specs = [RunSpec(EVIDENCE_BASE, f"evidence: base, substeps={EVIDENCE_SUBSTEPS}", common)]
    for name in ("true", "amb"):
        specs.append(
            RunSpec(
                f"compensation/{name}",
                f"evidence: compensation {name}, substeps={EVIDENCE_SUBSTEPS}",
                {"compensate": name, "substeps": EVIDENCE_SUBSTEPS},
            )
        )
    for sweep in all_sweeps:
        for i, point in enumerate(sweep.points):
            if point.overrides is not None:
                specs.append(
                    RunSpec(
                        f"{sweep.name}/{i}",
                        f"evidence: {sweep.parameter.split(' ')[0]}={point.value}",
                        {**common, **point.overrides},
                    )
                )
    return specs


def _sweep_table(sweep: Sweep, runs: Mapping[str, Any]) -> dict[str, Any]:
    rows: list[dict[str, Any]] = []
    for i, point in enumerate(sweep.points):
        got = runs[EVIDENCE_BASE if point.overrides is None else f"{sweep.name}/{i}"]
        row: dict[str, Any] = {"value": point.value}
        if isinstance(got, Exception):
            row["error"] = str(got)
        else:
            row.update({key: got[key] for key in ("mse", "mse_after_transient")})
        rows.append(row)
    return {
        "parameter": sweep.parameter,
        "question": sweep.question,
        "numeric": sweep.numeric,
        "paper_value": sweep.base_value,
        "points": rows,
    }


def _substeps_check(
    main: Mapping[str, Any], base: Mapping[str, Any] | Exception, main_substeps: int
) -> dict[str, Any]:
    """How much the coarser integration of the evidence runs changes the MSE (should be ~0)."""
    if isinstance(base, Exception):
        return {"error": str(base)}
    rel = max(
        abs(base["mse"][n][j] / main["mse"][n][j] - 1.0) for n in ESTIMATORS for j in range(3)
    )
    return {
        "main_substeps": main_substeps,
        "evidence_substeps": EVIDENCE_SUBSTEPS,
        "max_relative_mse_difference": rel,
        "evidence_base_mse": base["mse"],
    }


MainRunsFn = Callable[[Mapping[str, SimulationResult]], None]


def reproduce(
    duration: float = 10.0,
    seed: int = 1,
    jobs: int = 2,
    progress: ProgressFn | None = None,
    evidence: bool = True,
    on_main_runs: MainRunsFn | None = None,
) -> tuple[dict[str, Any], dict[str, SimulationResult]]:
    """Run the paper's set (and, unless ``evidence=False``, the sensitivity runs).

    The four main runs use the default integration (``substeps`` of docs/simulation.md); the
    evidence runs use EVIDENCE_SUBSTEPS, and ``evidence["substeps_check"]`` reports how little
    that changes the MSE. ``on_main_runs(main)`` is called in this thread as soon as the main
    runs are done, while the evidence runs go on (e.g. to draw figures meanwhile).

    Returns (results, main runs): ``results`` is the JSON-ready dictionary written to
    results.json (without file names); the main runs are keyed pd, akf, lfdm, amb.
    Raises ``ValueError`` if one of the main runs fails.
    """
    scenario = paper_scenario(duration, seed)
    windows = Windows.for_duration(duration)
    all_sweeps = sweeps(scenario) if evidence else ()
    ev_specs = _sweep_specs(all_sweeps) if evidence else []
    started = time.perf_counter()
    counter = _Counter(len(MAIN_RUNS) + len(ev_specs), progress)
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        main_futures = {pool.submit(_run_one, scenario, s.overrides): s for s in MAIN_RUNS}
        ev_futures = {pool.submit(_run_one, scenario, s.overrides): s for s in ev_specs}
        got = _collect(main_futures, counter)
        failed = [f"{name}: {got[name]}" for name in got if isinstance(got[name], Exception)]
        if failed:
            for future in ev_futures:
                future.cancel()
            raise ValueError("main run failed: " + "; ".join(failed))
        main = {spec.name: got[spec.name] for spec in MAIN_RUNS}
        if on_main_runs is not None:
            on_main_runs(main)
        runs = _collect(ev_futures, counter, lambda r: run_metrics(r, windows))
    metrics = {name: run_metrics(result, windows) for name, result in main.items()}
    results = _assemble(scenario, windows, metrics)
    if evidence:
        results["evidence"] = build_evidence(main["pd"], all_sweeps, runs, windows)
        results["evidence"]["substeps_check"] = _substeps_check(
            metrics["pd"], runs[EVIDENCE_BASE], int(scenario["substeps"])
        )
        results["evidence"]["true_compensation"] = _true_compensation(runs)
    results["findings"] = findings(results)
    results["runtime_s"] = time.perf_counter() - started
    return results, main


def _true_compensation(runs: Mapping[str, Any]) -> dict[str, Any]:
    """Tracking with the true ζ compensating, next to AMB compensation at the same substeps."""
    out: dict[str, Any] = {"substeps": EVIDENCE_SUBSTEPS}
    for name in ("true", "amb"):
        got = runs[f"compensation/{name}"]
        if isinstance(got, Exception):
            out[name] = {"error": str(got)}
        else:
            out[name] = {k: got[k] for k in ("tracking_rms", "tracking_rms_steady")}
    return out


def _assemble(scenario: Scenario, windows: Windows, metrics: Mapping[str, Any]) -> dict[str, Any]:
    from . import __version__

    est = metrics["pd"]
    return {
        "deltaest_version": __version__,
        "scenario": scenario.to_dict(),
        "trajectory_note": "the paper does not state its trajectory; this is the 'paper' "
        "trajectory of docs/simulation.md, starting at rest at home with an initial error",
        "definitions": {**DEFINITIONS, **windows.__dict__},
        "mse": est["mse"],
        "paper_mse": {k: list(v) for k, v in paper.PAPER_MSE.items()},
        "mse_transient": est["mse_transient"],
        "mse_after_transient": est["mse_after_transient"],
        "ranking": {
            "ours": [_ranking(est["mse"], j) for j in range(3)],
            "paper": [paper.paper_ranking(j) for j in range(3)],
        },
        "tracking_rms": {m: metrics[m]["tracking_rms"] for m in METHODS},
        "tracking_rms_steady": {m: metrics[m]["tracking_rms_steady"] for m in METHODS},
        "lambda_start": {m: metrics[m]["lambda_start"] for m in ESTIMATORS},
        "paper_lambda_start": {k: list(v) for k, v in paper.PAPER_LAMBDA_START.items()},
        "paper_lambda_start_any_joint": dict(paper.PAPER_LAMBDA_START_ANY_JOINT),
        "runs": dict(metrics),
    }


def _ranking(mse: Mapping[str, Sequence[float]], joint: int) -> list[str]:
    """Estimators from the smallest to the largest MSE at ``joint`` (0-based)."""
    return sorted(ESTIMATORS, key=lambda name: mse[name][joint])


def build_evidence(
    base: SimulationResult, all_sweeps: Sequence[Sweep], runs: Mapping[str, Any], windows: Windows
) -> dict[str, Any]:
    """The sweeps' tables plus what the estimation run's arrays show without new runs."""
    out: dict[str, Any] = {s.name: _sweep_table(s, runs) for s in all_sweeps}
    out["lfdm_lag_only"] = lfdm_lag_only(base, windows.transient_end)
    out["amb_torque_one_sample_late"] = amb_torque_one_sample_late(base)
    out["velocity_reversals"] = velocity_reversals(base, windows.transient_end)
    out["amb_noise_fit"] = _amb_noise_fit(out["accel_noise"])
    return out


def _amb_noise_fit(table: dict[str, Any]) -> dict[str, Any]:
    """Fit AMB MSE (mean over joints) = c0 + c1·var (independent noises add), relative errors.

    Returns the coefficients and the accelerometer variance at which the fit reaches the
    paper's mean AMB MSE.
    """
    points = [p for p in table["points"] if "mse" in p]
    x = np.array([float(p["value"]) for p in points])
    y = np.array([float(np.mean(p["mse"]["amb"])) for p in points])
    design = np.column_stack([np.ones_like(x), x]) / y[:, None]
    (c0, c1), *_ = np.linalg.lstsq(design, np.ones_like(y), rcond=None)
    paper_mean = float(np.mean(paper.PAPER_MSE["amb"]))
    needed = (paper_mean - c0) / c1
    return {
        "model": "mse = c0 + c1 * accel_noise_var",
        "c0": float(c0),
        "c1": float(c1),
        "max_relative_misfit": float(np.max(np.abs((c0 + c1 * x) / y - 1.0))),
        "paper_mse_mean": paper_mean,
        "variance_for_paper_mse": float(needed),
        "factor_over_stated": float(needed) / float(table["paper_value"]),
    }


# ---------------------------------------------------------------------------------------------
# Findings: where we agree with the paper, where not, and what the evidence shows
# ---------------------------------------------------------------------------------------------


def _mean(values: Sequence[float]) -> float:
    return float(np.mean(values))


def _point(table: Mapping[str, Any], value: float | str) -> Mapping[str, Any]:
    for p in table["points"]:
        if p["value"] == value:
            return p
    raise KeyError(value)


def _ok(points: Sequence[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    return [p for p in points if "mse" in p]


def _ratio(ours: Sequence[float], theirs: Sequence[float]) -> list[float]:
    return [o / t for o, t in zip(ours, theirs, strict=True)]


def _fmt(values: Sequence[float], fmt: str = ".2g") -> str:
    return "/".join(format(v, fmt) for v in values)


def _within_factor_two(ratio: Sequence[float]) -> bool:
    return all(0.5 <= r <= 2.0 for r in ratio)


def findings(results: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Statements comparing our numbers with the paper's, each quoting the numbers behind it.

    Each item: ``topic``, ``agrees`` (bool) and ``text``. Without ``results["evidence"]`` the
    texts state the differences only.
    """
    ev = results.get("evidence")
    return [
        _finding_ranking(results),
        _finding_amb(results, ev),
        _finding_akf(results, ev),
        _finding_lfdm(results, ev),
        _finding_transient(results),
        _finding_lambda(results),
        _finding_compensation(results),
        _finding_lfdm_steady_error(results),
    ]


def _finding_transient(results: Mapping[str, Any]) -> dict[str, Any]:
    """Figure 5's description: AMB 'very high overshoot', AKF best in overshoot."""
    peak = results["runs"]["pd"]["estimate_peak_error_transient"]
    end = results["definitions"]["transient_end"]
    worst = {name: max(values) for name, values in peak.items()}
    order = sorted(ESTIMATORS, key=lambda name: worst[name])
    agrees = order[0] == "akf" and order[-1] == "amb"
    text = (
        f"Start transient (Figure 5): largest |zeta - zeta_hat| over t < {end:g} s, joints "
        "1/2/3: "
        + "; ".join(f"{n.upper()} {_fmt(peak[n], '.2g')} N m" for n in ESTIMATORS)
        + ". The paper reports a 'very high overshoot' of AMB and the AKF best; here "
        f"{order[0].upper()} has the smallest and {order[-1].upper()} the largest start error"
    )
    if order[0] == "amb":
        text += (
            ": our AMB has no transient at all, since it is algebraic in the measurements and "
            "the model it inverts is the plant's (see the AMB MSE for what would produce one)"
        )
    return {"topic": "estimation_transient", "agrees": agrees, "text": text + "."}


def _size_text(name: str, results: Mapping[str, Any]) -> tuple[bool, str]:
    ours, theirs = results["mse"][name], results["paper_mse"][name]
    ratio = _ratio(ours, theirs)
    text = (
        f"{name.upper()} MSE {_fmt(ours)} vs paper {_fmt(theirs)} (joints 1/2/3; "
        f"ours/paper {_fmt(ratio)})."
    )
    return _within_factor_two(ratio), text


def _finding_ranking(results: Mapping[str, Any]) -> dict[str, Any]:
    ours, theirs = results["ranking"]["ours"], results["ranking"]["paper"]
    same = ours == theirs
    parts = [
        f"joint {j + 1} ours {' < '.join(ours[j])}, paper {' < '.join(theirs[j])}" for j in range(3)
    ]
    text = (
        "MSE ranking, best first, "
        + ("agrees with" if same else "differs from")
        + " Table 5: "
        + "; ".join(parts)
        + "."
    )
    return {"topic": "mse_ranking", "agrees": same, "text": text}


def _finding_amb(results: Mapping[str, Any], ev: Mapping[str, Any] | None) -> dict[str, Any]:
    agrees, text = _size_text("amb", results)
    if ev:
        fit, late = ev["amb_noise_fit"], ev["amb_torque_one_sample_late"]
        vel = _ok(ev["velocity_noise"]["points"])
        text += (
            " Our AMB inverts the same model the plant uses, so its error is the sensor noise "
            "mapped through I*J^-1 (and, weakly, the velocity noise through J'*dtheta). Over "
            "the accel_noise sweep the AMB MSE (mean over joints) follows "
            f"{fit['c0']:.2g} + {fit['c1']:.2g}*var within {100 * fit['max_relative_misfit']:.2g} "
            f"%; reaching the paper's mean {fit['paper_mse_mean']:.2g} would take a variance of "
            f"{fit['variance_for_paper_mse']:.2g} m^2/s^4, {fit['factor_over_stated']:.0f} times "
            "the stated 0.001. Velocity-noise variances "
            f"{_fmt([p['value'] for p in vel])} give AMB MSE "
            f"{_fmt([_mean(p['mse']['amb']) for p in vel])}. The stated noise therefore cannot "
            "produce the paper's AMB error or its 'very high overshoot'. One mechanism of the "
            "right size, computed from the same run: pairing the acceleration with the torque of "
            "the same sample instead of the torque held over the preceding interval gives MSE "
            f"{_fmt(late['mse'])} and a start spike of {_fmt(late['max_abs_error_start'])} N m "
            f"(ours: {_fmt(late['amb_max_abs_error_start'])} N m). A model mismatch in the "
            "inversion (absent here: the AMB uses the plant's parameters) would add error too."
        )
    return {"topic": "amb_mse", "agrees": agrees, "text": text}


def _finding_akf(results: Mapping[str, Any], ev: Mapping[str, Any] | None) -> dict[str, Any]:
    agrees, text = _size_text("akf", results)
    if not ev:
        return {"topic": "akf_mse", "agrees": agrees, "text": text}
    ours = results["mse"]["akf"]
    samples = results["scenario"]["duration"] / results["scenario"]["dt"]
    fixed = _point(ev["akf_adaptation"], "fixed Q, R")
    change = (
        max(abs(f / o - 1.0) for f, o in zip(fixed["mse"]["akf"], ours, strict=True))
        if "mse" in fixed
        else math.nan
    )
    vel = _ok(ev["velocity_noise"]["points"])
    windows = ", ".join(
        f"{p['value']:.0e}: "
        + (_fmt(p["mse"]["akf"]) if "mse" in p else "the filter fails at once")
        for p in ev["akf_window"]["points"]
    )
    win_ok = _ok(ev["akf_window"]["points"])
    win_ratio = [_mean(p["mse"]["akf"]) / _mean(win_ok[0]["mse"]["akf"]) for p in win_ok]
    per = _ok(ev["trajectory_period"]["points"])
    fric = ev["friction"]["points"]
    start = _point(ev["start"], "trajectory")
    text += (
        f" With N_R = N_Q = 1e6 and {samples:.0f} samples the adaptation is frozen: fixing Q "
        f"and R changes the AKF MSE by at most {100 * change:.1f} %. The error is not noise: "
        f"velocity-noise variances {_fmt([p['value'] for p in vel])} give AKF MSE "
        f"{_fmt([_mean(p['mse']['akf']) for p in vel])} (mean over joints). It is the lag of "
        "the random-walk disturbance model behind fast changes of zeta: after the start "
        f"transient the MSE is {_fmt(fric[0]['mse_after_transient']['akf'])} with Table 3 "
        "friction"
    )
    if all("mse" in f for f in fric):
        text += (
            f", {_fmt(fric[1]['mse_after_transient']['akf'])} without the Coulomb term "
            f"and {_fmt(fric[2]['mse_after_transient']['akf'])} without friction"
        )
    text += (
        f"; for trajectory periods {_fmt([p['value'] for p in per])} s it is "
        f"{_fmt([_mean(p['mse_after_transient']['akf']) for p in per])} (mean over joints). "
        f"The velocity reverses {_fmt(ev['velocity_reversals'], 'd')} times per joint after the "
        "transient, and the friction turns sharply at each reversal. The start from home adds "
        "its own transient: starting on the trajectory gives "
        f"{_fmt(start['mse']['akf']) if 'mse' in start else 'a failure'}; a slower trajectory "
        f"(period {per[-1]['value']:g} s) gives {_fmt(per[-1]['mse']['akf'])} over the whole "
        f"run. Shorter windows let the adaptation act (N_R = N_Q = {windows}), changing the "
        f"mean MSE by factors {_fmt(win_ratio)}. The paper's smaller AKF MSE fits a slower or "
        "smoother motion and a smaller start transient than ours; it states neither its "
        "trajectory nor its start pose."
    )
    return {"topic": "akf_mse", "agrees": agrees, "text": text}


def _finding_lfdm(results: Mapping[str, Any], ev: Mapping[str, Any] | None) -> dict[str, Any]:
    agrees, text = _size_text("lfdm", results)
    if not ev:
        return {"topic": "lfdm_mse", "agrees": agrees, "text": text}
    lag = ev["lfdm_lag_only"]
    sig = _ok(ev["lfdm_sigma"]["points"])
    slope, _ = loglog_fit([p["value"] for p in sig], [_mean(p["mse"]["lfdm"]) for p in sig])
    text += (
        " The LFDM returns Z[zeta], the disturbance low-pass filtered with sigma = "
        f"{lag['sigma']:g} rad/s (a lag of {1 / lag['sigma']:.2g} s). Filtering the TRUE zeta "
        f"the same way gives MSE {_fmt(lag['lag_only_mse'])}: the whole LFDM error is this "
        f"designed lag (noise adds {_fmt(lag['lfdm_minus_lag_only_mse'])}). After the "
        f"transient the lag removes a fraction {_fmt(lag['lag_fraction'])} of zeta's variance "
        f"{_fmt(lag['zeta_variance'])} (N m)^2"
    )
    if "sinusoid_fraction" in lag:
        text += (
            f"; for a sinusoid at the trajectory's frequency (period {lag['trajectory_period']:g}"
            f" s) a first-order lag leaves omega^2/(omega^2 + sigma^2) = "
            f"{lag['sinusoid_fraction']:.2f} as error (ours is larger because zeta also has "
            "harmonics above the fundamental). A sinusoidal zeta of our variance would give the "
            f"paper's LFDM MSE only at periods of {_fmt(lag['period_for_paper_mse'], '.0f')} s"
        )
    text += (
        f". Over sigma = {_fmt([p['value'] for p in sig])} rad/s the MSE falls as "
        f"sigma^{slope:.2f} ({_fmt([_mean(p['mse']['lfdm']) for p in sig])}). An LFDM as "
        "accurate as the paper's needs a much slower or much smaller disturbance than ours."
    )
    return {"topic": "lfdm_mse", "agrees": agrees, "text": text}


def _finding_lambda(results: Mapping[str, Any]) -> dict[str, Any]:
    runs = results["runs"]
    ctrl = results["scenario"]["controller"]
    e_m, k_t = float(ctrl["e_m"]), float(ctrl["k_t"])
    ours = {m: results["lambda_start"][m] for m in ESTIMATORS}
    e0 = np.asarray(runs["akf"]["initial_abs_error"])
    predicted = np.clip(1.0 - (1.0 - k_t) * e0 / e_m, k_t, 1.0)
    from_start = all(np.allclose(ours[m], predicted, atol=1e-9) for m in ESTIMATORS)
    peak_at_start = all(
        np.allclose(runs[m]["max_abs_error"], runs[m]["initial_abs_error"]) for m in ESTIMATORS
    )
    implied = [
        (1.0 - v) * e_m / (1.0 - k_t) for v in results["paper_lambda_start"]["akf"] if v is not None
    ]
    implied_lfdm = [
        (1.0 - v) * e_m / (1.0 - k_t) for v in results["paper_lambda_start_any_joint"].values()
    ]
    text = (
        f"lambda start values: ours {_fmt(ours['akf'], '.3f')} (AKF), "
        f"{_fmt(ours['lfdm'], '.3f')} (LFDM), {_fmt(ours['amb'], '.3f')} (AMB); paper "
        "AKF 0.87 (joint 1) and 0.38 (joint 2), LFDM 0.35. "
    )
    if from_start:
        text += (
            "Ours all equal 1 - (1 - k_t)|e(0)|/e_m = "
            f"{_fmt(predicted.tolist(), '.3f')} with the initial error |e(0)| = "
            f"{_fmt(e0.tolist(), '.3f')} rad"
        )
        text += (
            ", since in no run does the tracking error exceed its initial value: lambda "
            "starts at its minimum whatever the estimator. "
            if peak_at_start
            else ". "
        )
    text += (
        f"The paper's values mean |e| = {_fmt(implied, '.2f')} rad (AKF) and "
        f"{_fmt(implied_lfdm, '.2f')} rad (LFDM) during its transient, i.e. another start "
        "pose or a large overshoot. They are set by the unstated trajectory and are not "
        "comparable with ours."
    )
    spread = {m: _mean(runs[m]["lambda_std_steady"]) for m in ("akf", "lfdm")}
    calmer = spread["lfdm"] < spread["akf"]
    text += (
        " The paper also finds the LFDM's lambda settling with fewer oscillations than the "
        f"AKF's; here the standard deviation of lambda for t >= "
        f"{results['definitions']['steady_after']:g} s is {spread['akf']:.2g} (AKF) and "
        f"{spread['lfdm']:.2g} (LFDM), "
        + (
            "as in the paper."
            if calmer
            else "the reverse: the "
            "LFDM's lagging compensation leaves the larger tracking error, and lambda follows it."
        )
    )
    return {"topic": "lambda_start", "agrees": False, "text": text}


def _steady_means(results: Mapping[str, Any]) -> dict[str, float]:
    return {m: _mean(v) for m, v in results["tracking_rms_steady"].items()}


def _finding_compensation(results: Mapping[str, Any]) -> dict[str, Any]:
    """Which compensation tracks best (the paper: AKF; AMB 'not recommended')."""
    steady = _steady_means(results)
    order = sorted(METHODS, key=lambda m: steady[m])
    agrees = order[0] == "akf"
    text = (
        "Steady tracking RMS (t >= "
        f"{results['definitions']['steady_after']:g} s, mean over joints, mrad): "
        + ", ".join(f"{m} {1e3 * steady[m]:.3g}" for m in METHODS)
        + f". Best: {order[0]}. The paper finds AKF best and does not recommend AMB."
    )
    ref = results.get("evidence", {}).get("true_compensation", {})
    if order[0] == "amb" and all("tracking_rms_steady" in ref.get(k, {}) for k in ("amb", "true")):
        amb, true = (_mean(ref[k]["tracking_rms_steady"]) for k in ("amb", "true"))
        text += (
            f" Here AMB compensation comes within {100 * abs(amb / true - 1):.1f} % of "
            f"compensating the true disturbance ({1e3 * amb:.3g} vs {1e3 * true:.3g} mrad, "
            f"both at substeps = {ref['substeps']}), because our AMB estimate is exact up "
            "to a small noise (see the AMB MSE)."
        )
    return {"topic": "compensation_ranking", "agrees": agrees, "text": text}


def _finding_lfdm_steady_error(results: Mapping[str, Any]) -> dict[str, Any]:
    """The paper: LFDM compensation 'has steady state error' (Figure 8)."""
    steady = _steady_means(results)
    kept = {m: steady[m] / steady["pd"] for m in ("akf", "lfdm", "amb")}
    agrees = kept["lfdm"] > 2.0 * kept["akf"]
    text = (
        "As the paper says of Figure 8, LFDM compensation leaves a steady-state error"
        if agrees
        else "Unlike the paper's Figure 8, LFDM compensation leaves no larger steady-state error"
    )
    text += (
        f": of the PD-alone steady RMS it keeps {100 * kept['lfdm']:.0f} %, AKF "
        f"{100 * kept['akf']:.0f} %, AMB {100 * kept['amb']:.0f} % (its estimate lags zeta by "
        "1/sigma, see the LFDM MSE)."
    )
    return {"topic": "lfdm_steady_state_error", "agrees": agrees, "text": text}
