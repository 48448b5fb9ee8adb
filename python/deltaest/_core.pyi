"""Type stubs of the deltaest C++ extension module."""

from typing import Any, TypeAlias

import numpy as np
from numpy.typing import ArrayLike, NDArray

__version__: str

Array: TypeAlias = NDArray[np.float64]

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
        f: float = 0.1,
        r: float = 0.055,
        la: float = 0.18,
        lb: float = 0.435,
        mp: float = 0.196,
        me: float = 0.024,
        mb: float = 0.055,
        ma: float = 0.190,
        im: float = 81.6e-3,
        kg: float = 0.01,
        g: float = 9.8,
    ) -> None: ...
    def validate(self) -> str: ...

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
        gamma1: ArrayLike | None = None,
        gamma2: ArrayLike | None = None,
        gamma3: ArrayLike | None = None,
        gamma4: ArrayLike | None = None,
        gamma5: ArrayLike | None = None,
        gamma6: ArrayLike | None = None,
    ) -> None: ...
    def validate(self) -> str: ...

class Friction:
    def __init__(self, params: FrictionParams = ...) -> None: ...
    @property
    def params(self) -> FrictionParams: ...
    def torque(self, dtheta: ArrayLike) -> Array: ...

class DeltaRobot:
    def __init__(self, params: DeltaParams = ...) -> None: ...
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
        r0: ArrayLike = 0.1,
        q0: ArrayLike = 0.001,
        p0: ArrayLike = 100.0,
        x0: ArrayLike = 0.0,
        e_bar0: ArrayLike = 0.0,
        omega_bar0: ArrayLike = 0.0,
        n_r: float = 1e6,
        n_q: float = 1e6,
        adaptive: bool = True,
    ) -> None: ...

class Akf:
    def __init__(
        self, config: AkfConfig = ..., *, inertia: float | None = None, dt: float = 1e-3
    ) -> None: ...
    def step(self, z: ArrayLike, u: ArrayLike) -> Array: ...
    def predict(self, u: ArrayLike) -> Array: ...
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
    def estimate(self) -> Array: ...
    @property
    def config(self) -> AkfConfig: ...
    @property
    def inertia(self) -> float: ...
    @property
    def dt(self) -> float: ...

class AkfDecoupled(Akf): ...

class Lfdm:
    def __init__(
        self, sigma: ArrayLike = 5.0, dt: float = 1e-3, inertia: float | None = None
    ) -> None: ...
    def step(self, dtheta: ArrayLike, tau: ArrayLike) -> Array: ...
    def reset(self) -> None: ...
    @property
    def estimate(self) -> Array: ...
    @property
    def sigma(self) -> Array: ...
    @property
    def dt(self) -> float: ...
    @property
    def inertia(self) -> float: ...

class Amb:
    def __init__(self, robot: DeltaRobot) -> None: ...
    def step(
        self, theta: ArrayLike, dtheta: ArrayLike, accel: ArrayLike, tau: ArrayLike
    ) -> Array: ...
    def reset(self) -> None: ...
    @property
    def estimate(self) -> Array: ...

class PdController:
    def __init__(
        self, *, kp: ArrayLike = 25.0, kd: ArrayLike = 1.0, n: float = 100.0, dt: float = 1e-3
    ) -> None: ...
    def step(self, e: ArrayLike) -> Array: ...
    def reset(self) -> None: ...

def adaptive_gain(e: ArrayLike, e_m: ArrayLike = 1.0, k_t: ArrayLike = 0.3) -> Array: ...
def _simulate(config: dict[str, Any]) -> dict[str, Array | int]: ...
def _resolve_scenario(config: dict[str, Any]) -> dict[str, Any]: ...
