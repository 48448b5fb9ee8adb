"""deltaest: real-time estimation and compensation of joint disturbances on Delta robots.

The C++ core (``deltaest._core``) holds the robot model, the three estimators of the paper
"Adaptive Disturbance Estimation and Compensation for Delta Robots" (AKF, LFDM, AMB), the
PD controller with adaptive compensation gain and the closed-loop simulator. The plain NumPy
reference implementation it is tested against lives in :mod:`deltaest.reference`.
"""

from __future__ import annotations

from ._core import (
    Akf,
    AkfConfig,
    AkfDecoupled,
    Amb,
    DeltaParams,
    DeltaRobot,
    Friction,
    FrictionParams,
    Lfdm,
    PdController,
    __version__,
    adaptive_gain,
)
from .estimation import EstimationResult, estimate
from .identify import FrictionFit, identify_friction
from .logs import Log, LogError, load_log, save_log
from .scenario import Scenario
from .simulation import SimulationResult, simulate
from .sweeps import sweep

__all__ = [
    "Akf",
    "AkfConfig",
    "AkfDecoupled",
    "Amb",
    "DeltaParams",
    "DeltaRobot",
    "EstimationResult",
    "Friction",
    "FrictionFit",
    "FrictionParams",
    "Lfdm",
    "Log",
    "LogError",
    "PdController",
    "Scenario",
    "SimulationResult",
    "__version__",
    "adaptive_gain",
    "estimate",
    "identify_friction",
    "load_log",
    "save_log",
    "simulate",
    "sweep",
]
