"""The sweep registry: estimation runs that each vary one suspected cause of a difference.

Every sweep is centred on the value the base scenario holds (the paper's setting); ``None``
among a sweep's values stands for that base value, which is never retyped here.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..scenario import Scenario
from ..simulation import failure_lines
from .data import scalar
from .runner import RunSpec

#: Name of the evidence runs' base estimation run: the paper's settings, the main estimation
#: run itself (the evidence runs use the main runs' plant, so the runner shares that run).
EVIDENCE_BASE = "evidence/base"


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
    numeric: bool
    base_value: float | str


def _numeric(
    name: str,
    parameter: str,
    question: str,
    base: float,
    values: Sequence[float | None],
    make: Callable[[float], Mapping[str, Any]],
) -> Sweep:
    """A numeric sweep; ``None`` in ``values`` is the base value (the base run, not a new one)."""
    points = tuple(SweepPoint(base, None) if v is None else SweepPoint(v, make(v)) for v in values)
    return Sweep(name, parameter, question, points, True, base)


def _variants(
    name: str, parameter: str, question: str, base: float | str, variants: Mapping[str, Any]
) -> Sweep:
    """A sweep over named variants: the base run first, then each ``label: overrides``."""
    points = (SweepPoint(base, None), *(SweepPoint(k, v) for k, v in variants.items()))
    return Sweep(name, parameter, question, points, False, base)


def _power_of_ten(value: float) -> str:
    """``10^6`` for 1e6; other values as ``%g``."""
    exponent = round(math.log10(value)) if value > 0 else 0
    return f"10^{exponent}" if value == 10.0**exponent else f"{value:g}"


def _noise_sweeps(sensors: Mapping[str, Any]) -> tuple[Sweep, ...]:
    return (
        _numeric(
            "accel_noise",
            "sensors.accel_noise_var [m^2/s^4]",
            "Does the accelerometer noise explain the AMB error?",
            sensors["accel_noise_var"],
            (1e-5, None, 1e-1, 10.0),
            lambda v: {"sensors": {"accel_noise_var": v}},
        ),
        _numeric(
            "velocity_noise",
            "sensors.velocity_noise_var [rad^2/s^2]",
            "Is the AKF/LFDM error noise, or model lag?",
            sensors["velocity_noise_var"],
            (1e-5, None, 1e-1),
            lambda v: {"sensors": {"velocity_noise_var": v}},
        ),
    )


def _estimator_sweeps(scenario: Scenario) -> tuple[Sweep, ...]:
    akf = scenario["akf"]
    window = _power_of_ten(akf["n_r"]) if akf["n_r"] == akf["n_q"] else "theirs"
    samples = _power_of_ten(round(scenario["duration"] / scenario["dt"]))
    return (
        _numeric(
            "akf_window",
            "akf.n_r = akf.n_q",
            f"Does the AKF adapt within {samples} samples when N_R = N_Q = {window}?",
            akf["n_r"],
            (None, 1e4, 1e3, 1e2),
            lambda v: {"akf": {"n_r": v, "n_q": v}},
        ),
        _variants(
            "akf_adaptation",
            "akf.adaptive",
            f"Is the AKF with N_R = N_Q = {window} the plain (non-adaptive) Kalman filter?",
            "adaptive",
            {"fixed Q, R": {"akf": {"adaptive": False}}},
        ),
        _numeric(
            "lfdm_sigma",
            "lfdm.sigma [rad/s]",
            "Is the LFDM error the lag 1/sigma of its low-pass filter?",
            scalar(scenario["lfdm"]["sigma"]),
            (1.0, None, 20.0, 100.0),
            lambda v: {"lfdm": {"sigma": v}},
        ),
    )


def _model_la_sweep(scenario: Scenario) -> Sweep:
    """The model's upper-arm length 1, 5 and 10 % longer than the plant's."""
    la = scenario["robot"]["la"]
    return _numeric(
        "model_la",
        f"model.la [m] (the plant's is {la:g})",
        "Does an error in the model the AMB inverts (upper-arm length) explain its error?",
        la,
        (None, *(round(la * factor, 12) for factor in (1.01, 1.05, 1.10))),
        lambda v: {"model": {"la": v}},
    )


def _motion_sweeps(scenario: Scenario) -> tuple[Sweep, ...]:
    seed = int(scenario["seed"])
    return (
        _numeric(
            "trajectory_period",
            "trajectory.period [s]",
            "How much does the (unstated) trajectory speed matter?",
            scenario["trajectory"]["period"],
            (1.0, None, 4.0, 8.0),
            lambda v: {"trajectory": {"period": v}},
        ),
        _variants(
            "friction",
            "friction",
            "How much of the error comes from the friction's fast changes?",
            "Table 3",
            {
                "no Coulomb (gamma4 = 0)": {"friction": {"gamma4": 0.0}},
                "no friction (gamma4 = gamma6 = 0)": {"friction": {"gamma4": 0.0, "gamma6": 0.0}},
            },
        ),
        _variants(
            "start",
            "trajectory.start",
            "How much of the MSE is the start transient from home?",
            scenario["trajectory"]["start"],
            {"trajectory": {"trajectory": {"start": "trajectory"}}},
        ),
        Sweep(
            "seed",
            "seed",
            "Are the differences larger than the noise realisation's?",
            (SweepPoint(seed, None), SweepPoint(seed + 1, {"seed": seed + 1})),
            False,
            seed,
        ),
    )


def sweeps(scenario: Scenario) -> tuple[Sweep, ...]:
    """The sensitivity sweeps, each around the paper's value in ``scenario``."""
    return (
        *_noise_sweeps(scenario["sensors"]),
        *_estimator_sweeps(scenario),
        _model_la_sweep(scenario),
        *_motion_sweeps(scenario),
    )


def sweep_specs(all_sweeps: Sequence[Sweep]) -> list[RunSpec]:
    """The evidence runs: the base estimation run, the true-ζ and AMB compensation runs, then
    each sweep point that is not the base, all on the main runs' plant."""
    common = {"compensate": "none"}
    specs = [RunSpec(EVIDENCE_BASE, "evidence: base", common)]
    for name in ("true", "amb"):
        specs.append(
            RunSpec(f"compensation/{name}", f"evidence: compensation {name}", {"compensate": name})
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


def sweep_table(sweep: Sweep, runs: Mapping[str, Any]) -> dict[str, Any]:
    """A sweep's results (run metrics or the ValueError of a failed run) as JSON-ready rows. A
    run in which an estimator failed (docs/simulation.md, "Faults") counts as failed too, its
    ``error`` saying which estimator, when and why, and ``kept`` holds the MSE of the others."""
    rows: list[dict[str, Any]] = []
    for i, point in enumerate(sweep.points):
        got = runs[EVIDENCE_BASE if point.overrides is None else f"{sweep.name}/{i}"]
        row: dict[str, Any] = {"value": point.value}
        keys = ("mse", "mse_after_transient")
        if isinstance(got, Exception):
            row["error"] = str(got)
        elif failures := got.get("failures"):
            row["error"] = "; ".join(failure_lines(failures))
            row["kept"] = {
                key: {n: v for n, v in got[key].items() if n not in failures} for key in keys
            }
        else:
            row.update({key: got[key] for key in keys})
        rows.append(row)
    return {
        "parameter": sweep.parameter,
        "question": sweep.question,
        "numeric": sweep.numeric,
        "paper_value": sweep.base_value,
        "points": rows,
    }
