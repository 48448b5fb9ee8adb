"""Beyond the paper (ours, not in the paper): every estimator on three trajectories.

The paper compares its three estimators on one run. :func:`comparison_specs` adds, on the
"paper", "circle" and "adept" trajectories of docs/simulation.md, an estimation run in which
every estimator observes (the paper's three and the baselines of docs/estimators.md) and one
compensation run per estimator: the AKF, the decoupled AKF, the LFDM, the AMB, the momentum
observer, the ESO and the model-aided AKF. The decoupled AKF's estimate in the estimation run
is its filter replayed over the run's measured signals (``de.estimate``), which is the filter
the loop would have run, since an observing estimator changes nothing in the run. Two model
errors (the model's la and mp both ±10 %) repeat the paper trajectory's AKF and model-aided AKF
runs (:data:`MODEL_ERRORS`). :func:`step_costs` times each estimator's C++ step on the recorded signals of the paper
run. A compensation run with the true ζ on each trajectory is the reference of what an exact
estimate gives, and the model-aided AKF also runs with the rigid-body terms alone
(``akf_model_friction = false``). Every run uses the main runs' plant, so the paper trajectory's
compensation runs of the paper's three estimators are the main runs themselves (the runner runs
them once).
"""

from __future__ import annotations

import math
import os
import statistics
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from .. import _core
from ..estimation import (
    estimate,
    make_akf,
    make_akf_model,
    make_eso,
    make_lfdm,
    make_momentum,
    robot_from,
)
from ..scenario import Scenario
from ..simulation import OBSERVERS, SimulationResult, display_name
from .data import plant_label
from .metrics import Windows, peak_estimate_error
from .runner import RunSpec

#: The estimators compared, in the order of the table.
COMPARED = ("akf", "akf_decoupled", "lfdm", "amb", "momentum", "eso", "akf_model")
#: The trajectories (docs/simulation.md, "Reference trajectories").
TRAJECTORIES = ("paper", "circle", "adept")
#: The model errors of the model-aided AKF against the AKF: factor on the model's la and mp.
MODEL_ERRORS = (0.9, 1.1)
#: "Beats the AKF": a mean over the joints below this fraction of the AKF's.
BEATS = 0.99
#: Repeats of each estimator's timed batch run; the median is reported.
COST_REPEATS = 7
PREFIX = "comparison"

NOTE = (
    "not in the paper: every estimator on the paper, circle and adept trajectories, each "
    "trajectory one estimation run (PD alone, all estimators observing) and one compensation "
    "run per estimator"
)
DEFINITIONS: dict[str, str] = {
    "mse": "eq. (38) per joint over all samples of the trajectory's estimation run, (N m)^2",
    "mse_after_transient": "the same over the samples with t >= transient_end",
    "estimate_peak_error_transient": "max |zeta - zeta_hat| per joint over t < transient_end "
    "in the estimation run, N m: the worst error of the estimator's start transient",
    "tracking_rms": "sqrt(mean((theta_d - theta)^2)) per joint over all samples of the run "
    "compensating with that estimator (pd: the estimation run), rad",
    "tracking_rms_steady": "the same over the samples with t >= steady_after, rad",
    "max_abs_error_after_transient": "max |theta_d - theta| per joint over t >= transient_end "
    "in the compensation run, rad: the worst tracking error once the start is over (on the "
    "paper trajectory the start from home sets max |e| for every method alike)",
    "ns_per_step": "C++ cost of one estimator step, ns: the median over the repeats of the "
    "wall time of one batch run() call (the loop in C++) over the recorded samples, divided "
    "by their number; measured in this run on this machine, with no simulation running",
}


def _compensation(name: str) -> dict[str, Any]:
    """The overrides of the run compensating with ``name`` ("true": the true ζ, a reference)."""
    if name == "akf_decoupled":
        return {"compensate": "akf", "akf": {"decoupled": True}}
    return {"compensate": name}


def trajectory_scenario(scenario: Scenario, kind: str) -> Scenario:
    """``scenario`` on the trajectory ``kind`` (its default keys), everything else kept."""
    data = scenario.to_dict()
    if data.get("trajectory", {}).get("kind") != kind:
        data["trajectory"] = {"kind": kind}
    return Scenario(data).resolved()


def _model_error(scenario: Scenario, factor: float) -> dict[str, Any]:
    robot = scenario["robot"]
    return {"model": {"la": robot["la"] * factor, "mp": robot["mp"] * factor}}


def _label(factor: float) -> str:
    return f"{100 * (factor - 1):+.0f}%"


def _model_key(factor: float) -> str:
    return f"{PREFIX}/model/{'exact' if factor == 1.0 else _label(factor)}"


def comparison_specs(scenario: Scenario) -> tuple[list[RunSpec], list[RunSpec]]:
    """(estimation runs, compensation runs) of the comparison around ``scenario``."""
    observe = {"compensate": "none", "controller": {"observers": list(OBSERVERS)}}
    rigid = {"akf_model_friction": False}
    estimation, compensation = [], []
    for kind in TRAJECTORIES:
        base = trajectory_scenario(scenario, kind)
        estimation.append(RunSpec(f"{PREFIX}/{kind}/estimation", f"comparison: {kind}, all "
                                  "observing", observe, base))
        for name in (*COMPARED, "true"):
            compensation.append(RunSpec(f"{PREFIX}/{kind}/{name}", f"comparison: {kind}, "
                                        f"compensate {name}", _compensation(name), base))
    for factor in (1.0, *MODEL_ERRORS):
        model = {} if factor == 1.0 else _model_error(scenario, factor)
        key = _model_key(factor)
        label = f"comparison: model {'exact' if factor == 1.0 else _label(factor)}"
        if factor != 1.0:  # the exact model's are the paper trajectory's runs
            estimation.append(RunSpec(f"{key}/estimation", label,
                                      {**observe, **model}))
            for name in ("akf", "akf_model"):
                compensation.append(RunSpec(f"{key}/{name}", f"{label}, compensate {name}",
                                            {"compensate": name, **model}))
        estimation.append(RunSpec(f"{key}/estimation_rigid", f"{label}, no friction model",
                                  {**observe, **model, **rigid}))
        compensation.append(RunSpec(f"{key}/akf_model_rigid", f"{label}, compensate akf_model, "
                                    "no friction model",
                                    {"compensate": "akf_model", **model, **rigid}))
    return estimation, compensation


def decoupled_estimate(result: SimulationResult) -> np.ndarray:
    """The decoupled AKF over the measured signals of an estimation run: the run's own [akf]
    tuning and robot model (``de.estimate``; the full AKF so replayed equals the run's)."""
    sc = result.scenario.resolved().to_dict()
    model = {**sc["robot"], **sc.get("model", {})}
    config = {"akf": {**sc["akf"], "decoupled": True}}
    return estimate(result.to_log(), robot=model, estimators=("akf",), config=config).estimates[
        "akf"
    ]


def estimation_metrics(result: SimulationResult, windows: Windows) -> dict[str, dict[str, Any]]:
    """Per estimator of the run (and the decoupled AKF): MSE, MSE after the start transient and
    the peak estimation error of the start transient."""
    est = {name: getattr(result, f"zeta_hat_{name}") for name in result.estimators}
    est["akf_decoupled"] = decoupled_estimate(result)
    late = result.t >= windows.transient_end
    peak = peak_estimate_error(result, windows.transient_end)
    early = result.t < windows.transient_end
    peak["akf_decoupled"] = np.abs(result.zeta - est["akf_decoupled"])[early].max(axis=0)
    out = {}
    for name, z in est.items():
        err = (result.zeta - z) ** 2
        out[name] = {
            "mse": err.mean(axis=0).tolist(),
            "mse_after_transient": err[late].mean(axis=0).tolist(),
            "estimate_peak_error_transient": np.asarray(peak[name]).tolist(),
        }
    return out


def tracking_metrics(result: SimulationResult, windows: Windows) -> dict[str, Any]:
    """Tracking RMS (whole run and steady), the worst error after the start, and the failures."""
    error = np.abs(result.tracking_error())[result.t >= windows.transient_end]
    return {
        "tracking_rms": result.tracking_rms().tolist(),
        "tracking_rms_steady": result.tracking_rms(after=windows.steady_after).tolist(),
        "max_abs_error_after_transient": error.max(axis=0).tolist(),
        "failures": result.fault_report()["failures"],
    }


def step_costs(result: SimulationResult, repeats: int = COST_REPEATS) -> dict[str, Any]:
    """Each compared estimator's C++ cost per step over the measured signals of ``result``
    (an estimation run): ``repeats`` batch run() calls, each on a fresh estimator, timed with
    time.perf_counter; the median and every repeat in ns per step."""
    sc = result.scenario.resolved().to_dict()
    model = robot_from({**sc["robot"], **sc.get("model", {})})
    log = result.to_log()
    inertia, dt = model.nominal_inertia, log.dt
    theta, v, tau, accel = log.theta, log.velocity(), log.tau, log.accel
    z = np.hstack([theta, v])
    friction = _core.Friction(result.scenario.config.friction) if sc["akf_model_friction"] else None
    akf = {**sc["akf"], "decoupled": False}
    # name -> (a fresh estimator, the arguments of its run())
    make: dict[str, Callable[[], tuple[Any, tuple[np.ndarray, ...]]]] = {
        "akf": lambda: (make_akf(akf, inertia, dt), (z, tau)),
        "akf_decoupled": lambda: (make_akf({**akf, "decoupled": True}, inertia, dt), (z, tau)),
        "lfdm": lambda: (make_lfdm(sc["lfdm"], inertia, dt), (v, tau)),
        "amb": lambda: (_core.Amb(model), (theta, v, accel, tau)),
        "momentum": lambda: (make_momentum(sc["momentum"], model, dt), (theta, v, tau)),
        "eso": lambda: (make_eso(sc["eso"], inertia, dt), (theta, tau)),
        "akf_model": lambda: (make_akf_model(akf, model, friction, dt), (z, tau)),
    }
    per_step: dict[str, list[float]] = {}
    for name in COMPARED:
        per_step[name] = []
        for _ in range(repeats):
            estimator, args = make[name]()
            start = time.perf_counter()
            estimator.run(*args)
            per_step[name].append(1e9 * (time.perf_counter() - start) / log.n)
    return {
        "method": f"median of {repeats} batch run() calls over the {log.n} recorded samples of "
        "the paper trajectory's estimation run, a fresh estimator each, timed with "
        "time.perf_counter around the C++ loop (one Python call per run, its array conversion "
        "included), after every simulation has ended",
        "samples": log.n,
        "repeats": repeats,
        "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        "cpus": os.cpu_count(),
        "ns_per_step": {n: statistics.median(v) for n, v in per_step.items()},
        "ns_per_step_repeats": per_step,
    }


def build_comparison(
    estimation: Mapping[str, SimulationResult | Exception],
    compensation: Mapping[str, Any],
    windows: Windows,
    scenario: Scenario,
    metrics: Mapping[str, Mapping[str, Any]] | None = None,
) -> dict[str, Any]:
    """The comparison's record: per trajectory and estimator the numbers of :data:`DEFINITIONS`
    (``compensation`` holds :func:`tracking_metrics` or the ValueError of a failed run) and the
    model-error runs, around the resolved ``scenario`` (its plant named). ``metrics``: the
    :func:`estimation_metrics` of estimation runs already computed, by run name (the rest are
    computed here)."""
    known = {} if metrics is None else metrics

    def estimation_metrics_of(name: str, run: SimulationResult) -> dict[str, Any]:
        return dict(known[name]) if name in known else estimation_metrics(run, windows)

    trajectories: dict[str, dict[str, Any]] = {}
    for kind in TRAJECTORIES:
        run = estimation[f"{PREFIX}/{kind}/estimation"]
        if isinstance(run, Exception):
            trajectories[kind] = {"error": str(run)}
            continue
        est = estimation_metrics_of(f"{PREFIX}/{kind}/estimation", run)
        rows: dict[str, Any] = {"pd": tracking_metrics(run, windows)}
        for name in (*COMPARED, "true"):
            rows[name] = {**est.get(name, {}), **_tracking(compensation[f"{PREFIX}/{kind}/{name}"])}
        trajectories[kind] = rows
    model_error: dict[str, Any] = {}
    for factor in (1.0, *MODEL_ERRORS):
        key = _model_key(factor)
        rows = {}
        if factor == 1.0:
            rows = {n: trajectories.get("paper", {}).get(n, {}) for n in ("pd", "akf", "akf_model")}
        else:
            run = estimation[f"{key}/estimation"]
            est = {} if isinstance(run, Exception) else estimation_metrics_of(
                f"{key}/estimation", run)
            rows["pd"] = ({"error": str(run)} if isinstance(run, Exception)
                          else tracking_metrics(run, windows))
            for name in ("akf", "akf_model"):
                rows[name] = {**est.get(name, {}), **_tracking(compensation[f"{key}/{name}"])}
        run = estimation[f"{key}/estimation_rigid"]
        est = {} if isinstance(run, Exception) else estimation_metrics_of(
            f"{key}/estimation_rigid", run)
        rows["akf_model_rigid"] = {**est.get("akf_model", {}),
                                   **_tracking(compensation[f"{key}/akf_model_rigid"])}
        model_error["exact" if factor == 1.0 else _label(factor)] = rows
    out: dict[str, Any] = {
        "note": NOTE,
        "plant": plant_label(scenario.to_dict()),
        "trajectories": list(TRAJECTORIES),
        "estimators": list(COMPARED),
        "definitions": {**DEFINITIONS, **windows.__dict__},
        "runs": trajectories,
        "model_error": {
            "parameter": "the model's la and mp (model.la, model.mp: the controller's model; "
            "the plant keeps Table 2), paper trajectory; akf_model_rigid: the model-aided AKF "
            "with akf_model_friction = false (rigid-body terms only), akf_model with the "
            "plant's friction model",
            "rows": model_error,
        },
    }
    return out


def _tracking(got: Any) -> dict[str, Any]:
    """A compensation run's :func:`tracking_metrics`, or the error of a failed run."""
    return {"error": str(got)} if isinstance(got, Exception) else dict(got)


def mean(values: Sequence[float] | None) -> float:
    """The mean over the joints (NaN when missing)."""
    return math.nan if values is None else float(np.mean(values))


def beats_akf(comparison: Mapping[str, Any]) -> list[str]:
    """Plain sentences: on each trajectory, the estimators with an MSE smaller than the paper's
    AKF's by more than 1 % (:data:`BEATS`), and those whose compensation tracks better than
    PD + AKF by as much (steady RMS); means over the joints."""
    out = []
    for kind, rows in comparison["runs"].items():
        if "akf" not in rows or "tracking_rms_steady" not in rows["akf"]:
            continue
        akf = rows["akf"]
        others = [n for n in COMPARED if n != "akf" and "mse" in rows.get(n, {})]
        mse = [n for n in others if mean(rows[n]["mse"]) < BEATS * mean(akf["mse"])]
        rms = [n for n in others if "tracking_rms_steady" in rows[n]
               and mean(rows[n]["tracking_rms_steady"]) < BEATS * mean(akf["tracking_rms_steady"])]

        def listed(names: list[str], key: str, scale: float, fmt: str) -> str:
            if not names:
                return "none"
            return ", ".join(f"{display_name(n)} {scale * mean(rows[n][key]):{fmt}}" for n in names)

        out.append(
            f"{kind}: MSE smaller than the AKF's ({mean(akf['mse']):.2e}): "
            f"{listed(mse, 'mse', 1.0, '.2e')}; steady tracking better than PD + AKF's "
            f"({1e3 * mean(akf['tracking_rms_steady']):.2f} mrad): "
            f"{listed(rms, 'tracking_rms_steady', 1e3, '.2f')}"
        )
    return out


