"""deltaest: real-time estimation and compensation of joint disturbances on Delta robots.

The C++ core (``deltaest._core``) holds the robot model, the three estimators of the paper
"Adaptive Disturbance Estimation and Compensation for Delta Robots" (AKF, LFDM, AMB), the
PD controller with adaptive compensation gain and the closed-loop simulator; every
configuration struct of it is a class here (``AkfConfig``, ``DeltaParams``, ...). The plain
NumPy reference implementation it is tested against lives in :mod:`deltaest.reference`.
Every bad value raises :class:`Error` (a ``ValueError``) naming the key or argument.
"""

from __future__ import annotations

from ._core import (
    AdaptiveGainConfig,
    Akf,
    AkfConfig,
    AkfDecoupled,
    Amb,
    ControlLoopConfig,
    DeltaParams,
    DeltaRobot,
    DriveConfig,
    Eso,
    EsoConfig,
    FaultConfig,
    Friction,
    FrictionParams,
    Lfdm,
    LfdmConfig,
    ModelAidedAkf,
    MomentumObserver,
    MomentumObserverConfig,
    PdConfig,
    PdController,
    PlantConfig,
    SensorConfig,
    SimulationConfig,
    Status,
    TrajectoryConfig,
    __version__,
    adaptive_gain,
)
from .errors import Error
from .estimation import EstimationResult, estimate
from .identify import FrictionFit, identify_friction
from .logs import Log, LogChunk, LogError, LogStream, iter_log, load_log, save_log
from .scenario import Scenario
from .simulation import SimulationResult, simulate
from .streaming import EstimateChunk, EstimationStream, estimate_stream
from .sweeps import sweep

__all__ = [
    "AdaptiveGainConfig",
    "Akf",
    "AkfConfig",
    "AkfDecoupled",
    "Amb",
    "ControlLoopConfig",
    "DeltaParams",
    "DeltaRobot",
    "DriveConfig",
    "Error",
    "Eso",
    "EsoConfig",
    "EstimateChunk",
    "EstimationResult",
    "EstimationStream",
    "FaultConfig",
    "Friction",
    "FrictionFit",
    "FrictionParams",
    "Lfdm",
    "LfdmConfig",
    "Log",
    "LogChunk",
    "LogError",
    "LogStream",
    "ModelAidedAkf",
    "MomentumObserver",
    "MomentumObserverConfig",
    "PdConfig",
    "PdController",
    "PlantConfig",
    "Scenario",
    "SensorConfig",
    "SimulationConfig",
    "SimulationResult",
    "Status",
    "TrajectoryConfig",
    "__version__",
    "adaptive_gain",
    "estimate",
    "estimate_stream",
    "identify_friction",
    "iter_log",
    "load_log",
    "save_log",
    "simulate",
    "sweep",
]
