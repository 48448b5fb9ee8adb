"""Type stubs of the deltaest C++ extension module (tests/test_stubs.py checks them against it)."""

from enum import IntEnum
from typing import Any, Self, TypeAlias

import numpy as np
from numpy.typing import ArrayLike, NDArray

__version__: str

Array: TypeAlias = NDArray[np.float64]

class Status(IntEnum):
    OK = 0
    NON_FINITE_INPUT = 1
    UNREACHABLE = 2
    SINGULAR = 3
    NUMERICAL_FAILURE = 4
    INVALID_CONFIG = 5

class DeltaParams:
    f: float
    r: float
    la: float
    lb: float
    mp: float
    me: float
    mb: float
    ma: float
    im: float
    kg: float
    g: float
    def __init__(
        self,
        *,
        f: float = ...,
        r: float = ...,
        la: float = ...,
        lb: float = ...,
        mp: float = ...,
        me: float = ...,
        mb: float = ...,
        ma: float = ...,
        im: float = ...,
        kg: float = ...,
        g: float = ...,
    ) -> None: ...
    def __copy__(self) -> Self: ...
    def __deepcopy__(self, memo: dict[int, Any]) -> Self: ...

class FrictionParams:
    gamma1: Array
    gamma2: Array
    gamma3: Array
    gamma4: Array
    gamma5: Array
    gamma6: Array
    def __init__(
        self,
        *,
        gamma1: ArrayLike = ...,
        gamma2: ArrayLike = ...,
        gamma3: ArrayLike = ...,
        gamma4: ArrayLike = ...,
        gamma5: ArrayLike = ...,
        gamma6: ArrayLike = ...,
    ) -> None: ...
    def __copy__(self) -> Self: ...
    def __deepcopy__(self, memo: dict[int, Any]) -> Self: ...

class AkfConfig:
    r0: Array
    q0: Array
    p0: Array
    x0: Array
    e_bar0: Array
    omega_bar0: Array
    n_r: float
    n_q: float
    adaptive: bool
    def __init__(
        self,
        *,
        r0: ArrayLike = ...,
        q0: ArrayLike = ...,
        p0: ArrayLike = ...,
        x0: ArrayLike = ...,
        e_bar0: ArrayLike = ...,
        omega_bar0: ArrayLike = ...,
        n_r: float = ...,
        n_q: float = ...,
        adaptive: bool = ...,
    ) -> None: ...
    def __copy__(self) -> Self: ...
    def __deepcopy__(self, memo: dict[int, Any]) -> Self: ...

class LfdmConfig:
    sigma: Array
    def __init__(self, *, sigma: ArrayLike = ...) -> None: ...
    def __copy__(self) -> Self: ...
    def __deepcopy__(self, memo: dict[int, Any]) -> Self: ...

class PdConfig:
    kp: Array
    kd: Array
    n: float
    def __init__(self, *, kp: ArrayLike = ..., kd: ArrayLike = ..., n: float = ...) -> None: ...
    def __copy__(self) -> Self: ...
    def __deepcopy__(self, memo: dict[int, Any]) -> Self: ...

class AdaptiveGainConfig:
    e_m: Array
    k_t: Array
    def __init__(self, *, e_m: ArrayLike = ..., k_t: ArrayLike = ...) -> None: ...
    def __copy__(self) -> Self: ...
    def __deepcopy__(self, memo: dict[int, Any]) -> Self: ...

class SensorConfig:
    velocity_noise_var: float
    accel_noise_var: float
    encoder_counts: int
    accel_bias: Array
    accel_cutoff_hz: float
    accel_latency: int
    def __init__(
        self,
        *,
        velocity_noise_var: float = ...,
        accel_noise_var: float = ...,
        encoder_counts: int = ...,
        accel_bias: ArrayLike = ...,
        accel_cutoff_hz: float = ...,
        accel_latency: int = ...,
    ) -> None: ...
    def __copy__(self) -> Self: ...
    def __deepcopy__(self, memo: dict[int, Any]) -> Self: ...

class DriveConfig:
    delay: int
    torque_noise_var: float
    payload_change: float
    payload_time: float
    def __init__(
        self,
        *,
        delay: int = ...,
        torque_noise_var: float = ...,
        payload_change: float = ...,
        payload_time: float = ...,
    ) -> None: ...
    def __copy__(self) -> Self: ...
    def __deepcopy__(self, memo: dict[int, Any]) -> Self: ...

class TrajectoryConfig:
    kind: str
    center: Array
    radius: float
    height: float
    period: float
    scale: float
    z_low: float
    move_time: float
    dwell: float
    start: str
    def __init__(
        self,
        *,
        kind: str = ...,
        center: ArrayLike = ...,
        radius: float = ...,
        height: float = ...,
        period: float = ...,
        scale: float = ...,
        z_low: float = ...,
        move_time: float = ...,
        dwell: float = ...,
        start: str = ...,
    ) -> None: ...
    def __copy__(self) -> Self: ...
    def __deepcopy__(self, memo: dict[int, Any]) -> Self: ...
    @staticmethod
    def keys_of(kind: str) -> tuple[str, ...]: ...

class ControlLoopConfig:
    akf: AkfConfig
    akf_decoupled: bool
    lfdm: LfdmConfig
    pd: PdConfig
    gain: AdaptiveGainConfig
    compensation: str
    fade_samples: int
    torque_limit: Array
    def __init__(
        self,
        *,
        akf: AkfConfig | dict[str, Any] = ...,
        akf_decoupled: bool = ...,
        lfdm: LfdmConfig | dict[str, Any] = ...,
        pd: PdConfig | dict[str, Any] = ...,
        gain: AdaptiveGainConfig | dict[str, Any] = ...,
        compensation: str = ...,
        fade_samples: int = ...,
        torque_limit: ArrayLike = ...,
    ) -> None: ...
    def __copy__(self) -> Self: ...
    def __deepcopy__(self, memo: dict[int, Any]) -> Self: ...

class FaultConfig:
    dropout_prob: float
    nan_prob: float
    accel_dropout_prob: float
    stuck_encoder: list[float]
    torque_limit: Array
    def __init__(
        self,
        *,
        dropout_prob: float = ...,
        nan_prob: float = ...,
        accel_dropout_prob: float = ...,
        stuck_encoder: list[float] | tuple[float, float, float] = ...,
        torque_limit: ArrayLike = ...,
    ) -> None: ...
    def __copy__(self) -> Self: ...
    def __deepcopy__(self, memo: dict[int, Any]) -> Self: ...

class PlantConfig:
    integrator: str
    substeps: int
    tolerance: float
    max_steps: int
    def __init__(
        self,
        *,
        integrator: str = ...,
        substeps: int = ...,
        tolerance: float = ...,
        max_steps: int = ...,
    ) -> None: ...
    def __copy__(self) -> Self: ...
    def __deepcopy__(self, memo: dict[int, Any]) -> Self: ...

class SimulationConfig:
    duration: float
    dt: float
    substeps: int
    seed: int
    compensate: str
    plant: PlantConfig
    robot: DeltaParams
    model: DeltaParams | None
    friction: FrictionParams
    control: ControlLoopConfig
    sensors: SensorConfig
    drive: DriveConfig
    trajectory: TrajectoryConfig
    faults: FaultConfig
    def __init__(
        self,
        *,
        duration: float = ...,
        dt: float = ...,
        substeps: int = ...,
        seed: int = ...,
        compensate: str = ...,
        plant: PlantConfig | dict[str, Any] = ...,
        robot: DeltaParams | dict[str, Any] = ...,
        model: DeltaParams | dict[str, Any] | None = ...,
        friction: FrictionParams | dict[str, Any] = ...,
        control: ControlLoopConfig | dict[str, Any] = ...,
        sensors: SensorConfig | dict[str, Any] = ...,
        drive: DriveConfig | dict[str, Any] = ...,
        trajectory: TrajectoryConfig | dict[str, Any] = ...,
        faults: FaultConfig | dict[str, Any] = ...,
    ) -> None: ...
    def __copy__(self) -> Self: ...
    def __deepcopy__(self, memo: dict[int, Any]) -> Self: ...

class Friction:
    def __init__(self, params: FrictionParams = ...) -> None: ...
    def __copy__(self) -> Self: ...
    def __deepcopy__(self, memo: dict[int, Any]) -> Self: ...
    @property
    def params(self) -> FrictionParams: ...
    def torque(self, dtheta: ArrayLike) -> Array: ...

class DeltaRobot:
    def __init__(self, params: DeltaParams = ...) -> None: ...
    def __copy__(self) -> Self: ...
    def __deepcopy__(self, memo: dict[int, Any]) -> Self: ...
    @property
    def params(self) -> DeltaParams: ...
    @property
    def nominal_inertia(self) -> float: ...
    def ik(self, p: ArrayLike) -> Array: ...
    def fk(self, theta: ArrayLike) -> Array: ...
    def jacobian(self, theta: ArrayLike) -> Array: ...
    def jacobian_dot(self, theta: ArrayLike, dtheta: ArrayLike) -> Array: ...
    def mass_matrix(self, theta: ArrayLike) -> Array: ...
    def coriolis(self, theta: ArrayLike, dtheta: ArrayLike) -> Array: ...
    def gravity(self, theta: ArrayLike) -> Array: ...
    def forward_dynamics(
        self, theta: ArrayLike, dtheta: ArrayLike, tau: ArrayLike, friction: Friction | None = None
    ) -> Array: ...

class Akf:
    def __init__(
        self,
        config: AkfConfig = ...,
        *,
        robot: DeltaRobot | None = None,
        inertia: float | None = None,
        dt: float = 1e-3,
    ) -> None: ...
    def __copy__(self) -> Self: ...
    def __deepcopy__(self, memo: dict[int, Any]) -> Self: ...
    def step(self, z: ArrayLike, u: ArrayLike) -> Array: ...
    def predict(self, u: ArrayLike) -> Array: ...
    def run(
        self,
        z: ArrayLike,
        u: ArrayLike,
        dropped: ArrayLike | None = None,
        *,
        state: bool = False,
        innovations: bool = False,
        truth: ArrayLike | None = None,
    ) -> Array | dict[str, Array]: ...
    def reset(self) -> None: ...
    @property
    def x(self) -> Array: ...
    @property
    def P(self) -> Array: ...
    @property
    def Q(self) -> Array: ...
    @property
    def R(self) -> Array: ...
    @property
    def e_bar(self) -> Array: ...
    @property
    def omega_bar(self) -> Array: ...
    @property
    def estimate(self) -> Array: ...
    @property
    def config(self) -> AkfConfig: ...
    @property
    def inertia(self) -> float: ...
    @property
    def dt(self) -> float: ...

class AkfDecoupled:
    def __init__(
        self,
        config: AkfConfig = ...,
        *,
        robot: DeltaRobot | None = None,
        inertia: float | None = None,
        dt: float = 1e-3,
    ) -> None: ...
    def __copy__(self) -> Self: ...
    def __deepcopy__(self, memo: dict[int, Any]) -> Self: ...
    def step(self, z: ArrayLike, u: ArrayLike) -> Array: ...
    def predict(self, u: ArrayLike) -> Array: ...
    def run(
        self,
        z: ArrayLike,
        u: ArrayLike,
        dropped: ArrayLike | None = None,
        *,
        state: bool = False,
        innovations: bool = False,
        truth: ArrayLike | None = None,
    ) -> Array | dict[str, Array]: ...
    def reset(self) -> None: ...
    @property
    def x(self) -> Array: ...
    @property
    def P(self) -> Array: ...
    @property
    def Q(self) -> Array: ...
    @property
    def R(self) -> Array: ...
    @property
    def e_bar(self) -> Array: ...
    @property
    def omega_bar(self) -> Array: ...
    @property
    def estimate(self) -> Array: ...
    @property
    def config(self) -> AkfConfig: ...
    @property
    def inertia(self) -> float: ...
    @property
    def dt(self) -> float: ...

class Lfdm:
    def __init__(
        self,
        sigma: ArrayLike = 5.0,
        *,
        robot: DeltaRobot | None = None,
        inertia: float | None = None,
        dt: float = 1e-3,
    ) -> None: ...
    def __copy__(self) -> Self: ...
    def __deepcopy__(self, memo: dict[int, Any]) -> Self: ...
    def step(self, dtheta: ArrayLike, tau: ArrayLike) -> Array: ...
    def run(self, dtheta: ArrayLike, tau: ArrayLike) -> Array: ...
    def reset(self) -> None: ...
    @property
    def estimate(self) -> Array: ...
    @property
    def sigma(self) -> Array: ...
    @property
    def config(self) -> LfdmConfig: ...
    @property
    def dt(self) -> float: ...
    @property
    def inertia(self) -> float: ...

class Amb:
    def __init__(self, robot: DeltaRobot) -> None: ...
    def __copy__(self) -> Self: ...
    def __deepcopy__(self, memo: dict[int, Any]) -> Self: ...
    def step(
        self, theta: ArrayLike, dtheta: ArrayLike, accel: ArrayLike, tau: ArrayLike
    ) -> Array: ...
    def run(
        self, theta: ArrayLike, dtheta: ArrayLike, accel: ArrayLike, tau: ArrayLike
    ) -> Array: ...
    def reset(self) -> None: ...
    @property
    def estimate(self) -> Array: ...
    @property
    def robot(self) -> DeltaRobot: ...
    @property
    def inertia(self) -> float: ...

class PdController:
    def __init__(self, config: PdConfig = ..., *, dt: float = 1e-3) -> None: ...
    def __copy__(self) -> Self: ...
    def __deepcopy__(self, memo: dict[int, Any]) -> Self: ...
    def step(self, e: ArrayLike) -> Array: ...
    def reset(self) -> None: ...
    @property
    def config(self) -> PdConfig: ...
    @property
    def dt(self) -> float: ...

def adaptive_gain(e: ArrayLike, config: AdaptiveGainConfig = ...) -> Array: ...
def _simulate(config: SimulationConfig) -> dict[str, Any]: ...
