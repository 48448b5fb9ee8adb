"""The paper's own numbers (section 6): the one table every comparison and finding reads.

Only values printed in the paper are stored here; nothing is read off its plots. Joints are
indexed 1, 2, 3 in the paper and 0, 1, 2 in the tuples below. The experiment's settings
(Tables 2–4, the noise, T) are the library's defaults, which live in the C++ headers:
:func:`paper_scenario` writes them out rather than repeating them here.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..scenario import Scenario
from ..simulation import ESTIMATORS

PerJoint = tuple[float, float, float]
Quoted = tuple[float | None, float | None, float | None]


@dataclass(frozen=True)
class PaperNumbers:
    """What the paper publishes about its experiment."""

    #: Table 5: MSE of ζ̂ (eq. 38) over the estimation run (PD alone, all three observing), (N·m)².
    mse: Mapping[str, PerJoint]
    #: Section 6.2: the value λ (eq. 35) "starts with ... in the period of the transient
    #: response", per joint; ``None`` where the paper quotes no value for that joint.
    lambda_start: Mapping[str, Quoted]
    #: Section 6.2 on Figure 9: "The tuned gain ... starts from a value of 0.35" (LFDM), without
    #: naming a joint; compared with the smallest start value over the three joints.
    lambda_start_any_joint: Mapping[str, float]
    #: Section 6.1: variance of the Gaussian noise on the measured acceleration and on the
    #: pseudo-velocity.
    noise_variance: float


PAPER = PaperNumbers(
    mse={
        "akf": (0.0003, 0.0028, 0.0011),
        "lfdm": (0.0004, 0.0042, 0.0034),
        "amb": (0.0028, 0.0042, 0.0027),
    },
    lambda_start={
        "akf": (0.87, 0.38, None),
        "lfdm": (None, None, None),
        "amb": (None, None, None),
    },
    lambda_start_any_joint={"lfdm": 0.35},
    noise_variance=0.001,
)


def paper_ranking(joint: int) -> list[str]:
    """Estimators ordered from the smallest to the largest Table 5 MSE at ``joint`` (0-based).

    Ties (joint 2: LFDM and AMB both 0.0042) keep the Table 5 order.
    """
    return sorted(ESTIMATORS, key=lambda name: PAPER.mse[name][joint])


def quoted_lambda_text() -> str:
    """The λ start values the paper quotes, e.g. "AKF 0.87 (joint 1) and 0.38 (joint 2), LFDM
    0.35"."""
    parts = []
    for name, values in PAPER.lambda_start.items():
        joints = [f"{v:g} (joint {j + 1})" for j, v in enumerate(values) if v is not None]
        if joints:
            parts.append(f"{name.upper()} " + " and ".join(joints))
    parts += [f"{name.upper()} {v:g}" for name, v in PAPER.lambda_start_any_joint.items()]
    return ", ".join(parts)


def paper_scenario(duration: float = 10.0, seed: int = 1) -> Scenario:
    """The experiment of section 6 with every value written out (Tables 2–4, eqs. 35–37).

    These are the library's defaults. The paper does not state its trajectory; this is the
    "paper" trajectory of docs/simulation.md, starting at rest at home (θ = 0) with an initial
    tracking error.
    """
    return Scenario({"duration": float(duration), "seed": int(seed)}).resolved()


def plant_label(scenario: Mapping[str, Any]) -> str:
    """How a resolved scenario's plant integrates a sample, as the report names it."""
    plant = scenario["plant"]
    if plant["integrator"] == "rk4":
        return f"RK4 at {scenario['substeps']} substeps"
    tolerance = f"{plant['tolerance']:g}".replace("e-0", "e-")
    return f"Dormand–Prince 5(4) at tolerance {tolerance}"


def scalar(value: Any) -> Any:
    """A per-joint value written out as three equal numbers, as one number; others unchanged."""
    if isinstance(value, (list, tuple)) and value and all(v == value[0] for v in value):
        return value[0]
    return value
