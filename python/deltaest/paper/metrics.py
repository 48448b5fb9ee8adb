"""The numbers of one run: eq. (38) MSE, tracking RMS and λ start values, over named windows."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..simulation import SimulationResult

#: λ start value: the minimum of λ over t < LAMBDA_START_WINDOW (the transient), per joint.
LAMBDA_START_WINDOW = 0.5
#: The start transient for the MSE split: t < TRANSIENT_END.
TRANSIENT_END = 0.5
#: Steady-state tracking RMS is taken over t ≥ STEADY_AFTER (one period of the paper trajectory).
STEADY_AFTER = 2.0

#: The methods of the tracking tables: PD alone (the estimation run), then each compensation.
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
    return result.mse(start, end)


def lambda_start(result: SimulationResult, window: float = LAMBDA_START_WINDOW) -> np.ndarray:
    """min of λ over t < window per joint (the value λ starts from in the transient)."""
    return result.lambda_min(before=window)


def peak_estimate_error(result: SimulationResult, end: float) -> dict[str, np.ndarray]:
    """max |ζ − ζ̂| per joint over t < end for each estimator (the overshoot of Figure 5), N·m."""
    mask = result.t < end
    return {
        name: np.abs(result.zeta - getattr(result, f"zeta_hat_{name}"))[mask].max(axis=0)
        for name in result.estimators
    }


def run_metrics(result: SimulationResult, windows: Windows) -> dict[str, Any]:
    """Every per-run number reported in results.json (lists of three floats per joint). A run
    recorded with ``record_every`` > 1 reports the metrics its block statistics give over every
    sample (MSE, tracking RMS, λ start, the initial error) and null for the others."""
    error = np.abs(result.tracking_error())
    every_sample = result.record_every == 1
    return {
        "compensate": result.scenario.get("compensate", "none"),
        "mse": _lists(result.mse()),
        "mse_transient": _lists(mse_between(result, 0.0, windows.transient_end)),
        "mse_after_transient": _lists(mse_between(result, windows.transient_end, math.inf)),
        "tracking_rms": result.tracking_rms().tolist(),
        "tracking_rms_steady": result.tracking_rms(after=windows.steady_after).tolist(),
        "lambda_start": lambda_start(result, windows.lambda_start_window).tolist(),
        "lambda_std_steady": np.std(result.lam[result.t >= windows.steady_after], axis=0).tolist()
        if every_sample
        else None,
        "initial_abs_error": error[0].tolist(),
        "max_abs_error": error.max(axis=0).tolist() if every_sample else None,
        "time_of_max_abs_error": result.t[error.argmax(axis=0)].tolist() if every_sample else None,
        "estimate_peak_error_transient": _lists(peak_estimate_error(result, windows.transient_end))
        if every_sample
        else None,
    }


def _lists(values: Mapping[str, np.ndarray]) -> dict[str, list[float]]:
    return {key: np.asarray(value, dtype=float).tolist() for key, value in values.items()}
