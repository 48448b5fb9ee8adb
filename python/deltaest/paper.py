"""The numbers the paper publishes for its experiments (section 6), for side-by-side comparison.

Only values printed in the paper are stored here; nothing is read off its plots. Joints are
indexed 1, 2, 3 in the paper and 0, 1, 2 in the tuples below.
"""

from __future__ import annotations

from typing import Final

#: Estimators compared in the paper, in the order of Table 5.
ESTIMATORS: Final = ("akf", "lfdm", "amb")

#: Table 5: MSE of ζ̂ (eq. 38) over the estimation run (PD alone, all three observing), (N·m)².
PAPER_MSE: Final[dict[str, tuple[float, float, float]]] = {
    "akf": (0.0003, 0.0028, 0.0011),
    "lfdm": (0.0004, 0.0042, 0.0034),
    "amb": (0.0028, 0.0042, 0.0027),
}

#: Section 6.2: the value λ (eq. 35) "starts with ... in the period of the transient response",
#: per joint; ``None`` where the paper quotes no value for that joint.
PAPER_LAMBDA_START: Final[dict[str, tuple[float | None, float | None, float | None]]] = {
    "akf": (0.87, 0.38, None),
    "lfdm": (None, None, None),
    "amb": (None, None, None),
}

#: Section 6.2 on Figure 9: "The tuned gain ... starts from a value of 0.35" (LFDM), without
#: naming a joint; compared with the smallest start value over the three joints.
PAPER_LAMBDA_START_ANY_JOINT: Final[dict[str, float]] = {"lfdm": 0.35}

#: Paper figures reproduced by ``deltaest reproduce`` and what each shows.
PAPER_FIGURES: Final[dict[int, str]] = {
    4: "Trajectory response without disturbance compensation",
    5: "Estimated disturbance of the three joints using the three methods (a-f, with zooms)",
    6: "Trajectory tracking with disturbance compensation using AKF",
    7: "The tuning gain with disturbance compensation using AKF",
    8: "Trajectory tracking with disturbance compensation using LFDM",
    9: "The tuning gain with disturbance compensation using LFDM",
    10: "Trajectory response with disturbance compensation using AMB",
    11: "The tuning gain with disturbance compensation using AMB",
}

#: The experiment's stated settings (sections 6, 6.1, 6.2, Tables 2-4).
PAPER_SETTINGS: Final[dict[str, object]] = {
    "dt": 0.001,
    "noise_variance": 0.001,  # Gaussian, on the measured acceleration and the pseudo-velocity
    "controller": {"kp": 25.0, "kd": 1.0, "n": 100.0, "e_m": 1.0, "k_t": 0.3},
    "akf": {"r0": 0.1, "q0": 0.001, "p0": 100.0, "n_r": 1e6, "n_q": 1e6},
    "lfdm": {"sigma": 5.0},
}


def paper_ranking(joint: int) -> list[str]:
    """Estimators ordered from the smallest to the largest Table 5 MSE at ``joint`` (0-based).

    Ties (joint 2: LFDM and AMB both 0.0042) keep the Table 5 order.
    """
    return sorted(ESTIMATORS, key=lambda name: PAPER_MSE[name][joint])
