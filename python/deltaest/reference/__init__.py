"""Independent plain-NumPy reference implementation of deltaest, written for clarity.

The yardstick the C++ core is tested against: every equation of docs/conventions.md,
docs/simulation.md and docs/estimators.md transcribed straightforwardly, with the paper's
equation numbers in the docstrings. It imports nothing from deltaest outside this package.
"""

from __future__ import annotations

from .control import PdController, adaptive_gain
from .estimators import (
    DEFAULT_INERTIA,
    Akf,
    AkfDecoupled,
    Amb,
    Lfdm,
    TextbookKalman,
)
from .model import (
    SINGULARITY_EPS,
    DeltaParams,
    FrictionParams,
    coriolis,
    energy,
    fk,
    forward_dynamics,
    friction_torque,
    gravity,
    ik,
    jacobian,
    jacobian_dot,
    mass_matrix,
    nominal_inertia,
)
from .observers import Eso, ModelAidedAkf, MomentumObserver, MomentumObserverN
from .simulation import SplitMix64, mse, simulate
from .trajectory import (
    AdeptTrajectory,
    CircleTrajectory,
    PaperTrajectory,
    Trajectory,
    check_reachable,
    make_trajectory,
)

__all__ = [
    "DEFAULT_INERTIA",
    "SINGULARITY_EPS",
    "AdeptTrajectory",
    "Akf",
    "AkfDecoupled",
    "Amb",
    "CircleTrajectory",
    "DeltaParams",
    "Eso",
    "FrictionParams",
    "Lfdm",
    "ModelAidedAkf",
    "MomentumObserver",
    "MomentumObserverN",
    "PaperTrajectory",
    "PdController",
    "SplitMix64",
    "TextbookKalman",
    "Trajectory",
    "adaptive_gain",
    "check_reachable",
    "coriolis",
    "energy",
    "fk",
    "forward_dynamics",
    "friction_torque",
    "gravity",
    "ik",
    "jacobian",
    "jacobian_dot",
    "make_trajectory",
    "mass_matrix",
    "mse",
    "nominal_inertia",
    "simulate",
]
