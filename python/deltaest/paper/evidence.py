"""Evidence derived without new runs: from the estimation run's arrays and the sweeps' tables."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..simulation import SimulationResult
from .data import PAPER, plant_label, scalar
from .metrics import Windows
from .sweeps import Sweep, sweep_table

#: The torque of the PD kick used by the one-sample-late AMB variant is compared over this window.
SPIKE_WINDOW = 0.05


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
    sigma = float(scalar(scenario["lfdm"]["sigma"]))
    dt = float(scenario["dt"])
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
    period = scenario["trajectory"].get("period")
    if period:
        omega = 2.0 * math.pi / float(period)
        ratio = np.asarray(PAPER.mse["lfdm"]) / variance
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


def amb_noise_fit(table: Mapping[str, Any]) -> dict[str, Any]:
    """Fit AMB MSE (mean over joints) = c0 + c1·var (independent noises add), relative errors.

    Returns the coefficients and the accelerometer variance at which the fit reaches the
    paper's mean AMB MSE.
    """
    points = [p for p in table["points"] if "mse" in p]
    x = np.array([float(p["value"]) for p in points])
    y = np.array([float(np.mean(p["mse"]["amb"])) for p in points])
    design = np.column_stack([np.ones_like(x), x]) / y[:, None]
    (c0, c1), *_ = np.linalg.lstsq(design, np.ones_like(y), rcond=None)
    paper_mean = float(np.mean(PAPER.mse["amb"]))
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


def true_compensation(runs: Mapping[str, Any], plant: str) -> dict[str, Any]:
    """Tracking with the true ζ compensating, next to AMB compensation on the same ``plant``."""
    out: dict[str, Any] = {"plant": plant}
    for name in ("true", "amb"):
        got = runs[f"compensation/{name}"]
        if isinstance(got, Exception):
            out[name] = {"error": str(got)}
        else:
            out[name] = {k: got[k] for k in ("tracking_rms", "tracking_rms_steady")}
    return out


def build_evidence(
    base: SimulationResult,
    all_sweeps: Sequence[Sweep],
    runs: Mapping[str, Any],
    windows: Windows,
) -> dict[str, Any]:
    """The sweeps' tables, what the estimation run's arrays show without new runs and the
    true-ζ compensation reference."""
    out: dict[str, Any] = {s.name: sweep_table(s, runs) for s in all_sweeps}
    out["lfdm_lag_only"] = lfdm_lag_only(base, windows.transient_end)
    out["amb_torque_one_sample_late"] = amb_torque_one_sample_late(base)
    out["velocity_reversals"] = velocity_reversals(base, windows.transient_end)
    out["amb_noise_fit"] = amb_noise_fit(out["accel_noise"])
    out["true_compensation"] = true_compensation(
        runs, plant_label(base.scenario.resolved().to_dict())
    )
    return out
