"""The observers deltaest compares the paper's estimators with, written for clarity.

- :class:`MomentumObserver`: the generalised momentum observer on the Delta's M, C, G, its
  residual turned into an estimate of the paper's ζ; :class:`MomentumObserverN` the same on any
  number of joints with M, C, G from the caller;
- :class:`Eso`: Gao's linear extended state observer per joint, as a current observer;
- :class:`ModelAidedAkf`: the paper's AKF whose random walk only follows what the robot model
  leaves out.

All estimate the ζ of Ī θ̈ + ζ = τ (eq. 2) and take, at sample k, the torque held over
[t_{k−1}, t_k]. docs/estimators.md derives them; this module is an independent transcription
(matrix exponentials, Ackermann's formula and the model's forward dynamics where the C++ core
uses closed forms).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from .estimators import Akf
from .model import (
    Array,
    DeltaParams,
    FrictionParams,
    as_per_joint,
    as_vector,
    coriolis,
    forward_dynamics,
    gravity,
    mass_matrix,
    nominal_inertia,
)


def _positive(value: float, name: str) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be finite and positive, got {value!r}")
    return value


def _residual(
    r: Array, prev: tuple[Array, Array] | None, p: Array, beta: Array, tau: Array,
    gain: Array | float, dt: float,
) -> Array:
    """The residual after a sample with momentum p = M θ̇ and β = G − Cᵀθ̇: the trapezoidal
    momentum balance d = τ − (β_prev + β)/2 − (p − p_prev)/T filtered as r_k = a r_{k−1} +
    (1 − a) d_k, a = e^{−K_O T}; r unchanged when there is no previous sample (``prev``)."""
    if prev is None:
        return r
    p_prev, beta_prev = prev
    d = tau - 0.5 * (beta_prev + beta) - (p - p_prev) / dt
    a = np.exp(-gain * dt)
    return a * r + (1.0 - a) * d


class MomentumObserver:
    """Generalised momentum observer with first-order residual dynamics ṙ = K_O (d − r).

    p = M(θ) θ̇ obeys ṗ = τ − β − d with β = G − Cᵀθ̇; per sample (d held, β trapezoidal)
    d_k = τ − (β_{k−1} + β_k)/2 − (p_k − p_{k−1})/T and r_k = e^(−K_O T) r_{k−1} +
    (1 − e^(−K_O T)) d_k. The estimate of ζ is τ − Ī θ̈ with θ̈ the model's forward dynamics
    under τ − r. The first step only records p and β.

    Args:
        params: the robot model; gain: K_O [1/s], a scalar or one per joint; dt: T [s].
    """

    def __init__(
        self, params: DeltaParams | None = None, gain: ArrayLike = 100.0, dt: float = 1e-3
    ) -> None:
        self.params = DeltaParams() if params is None else params
        self.gain = as_per_joint(gain, "gain", positive=True)
        self.dt = _positive(dt, "dt")
        self.inertia = nominal_inertia(self.params)
        self.reset()

    def reset(self) -> None:
        self.r = np.zeros(3)
        self.zeta_hat = np.zeros(3)
        self._prev: tuple[Array, Array] | None = None  # (p, β) of the last sample

    def step(self, theta: ArrayLike, dtheta: ArrayLike, tau: ArrayLike) -> Array:
        """θ [rad], θ̇ [rad/s] at t_k and τ held over the last interval [N·m] → ζ̂ [N·m]."""
        theta = as_vector(theta, 3, "theta")
        dtheta = as_vector(dtheta, 3, "dtheta")
        tau = as_vector(tau, 3, "tau")
        p = mass_matrix(self.params, theta) @ dtheta
        beta = gravity(self.params, theta) - coriolis(self.params, theta, dtheta).T @ dtheta
        r = _residual(self.r, self._prev, p, beta, tau, self.gain, self.dt)
        zeta = tau - self.inertia * forward_dynamics(self.params, theta, dtheta, tau - r)
        self.r, self._prev, self.zeta_hat = r, (p, beta), zeta
        return zeta.copy()

    def skip(self) -> Array:
        """A sample without θ or θ̇: r and ζ̂ held; the next step records p and β afresh."""
        self._prev = None
        return self.zeta_hat.copy()


class MomentumObserverN:
    """The momentum observer of any robot of ``joints`` joints, with the model from the caller.

    At every sample the caller gives M(θ_k), C(θ_k, θ̇_k) and G(θ_k); the equations are
    :class:`MomentumObserver`'s, with β = G − Cᵀθ̇ and ζ̂ = τ − Ī θ̈, θ̈ the solution of
    M θ̈ = τ − C θ̇ − G − r (one nominal Ī_j per joint).

    Args:
        joints: n; inertia: Ī [kg·m²], a scalar or one per joint (the Table 2 robot's by
        default); gain: K_O [1/s], a scalar or one per joint; dt: T [s].
    """

    def __init__(
        self,
        joints: int = 3,
        inertia: ArrayLike | None = None,
        gain: ArrayLike = 100.0,
        dt: float = 1e-3,
    ) -> None:
        self.joints = joints
        default = nominal_inertia(DeltaParams()) if inertia is None else inertia
        self.inertia = as_per_joint(default, "inertia", positive=True, joints=joints)
        self.gain = as_per_joint(gain, "gain", positive=True, joints=joints)
        self.dt = _positive(dt, "dt")
        self.reset()

    def reset(self) -> None:
        self.r = np.zeros(self.joints)
        self.zeta_hat = np.zeros(self.joints)
        self._prev: tuple[Array, Array] | None = None  # (p, β) of the last sample

    def step(
        self, dtheta: ArrayLike, tau: ArrayLike, M: ArrayLike, C: ArrayLike, G: ArrayLike
    ) -> Array:
        """θ̇ [rad/s] at t_k, τ held over the last interval, M, C, G at the sample → ζ̂ [N·m]."""
        n = self.joints
        dtheta = as_vector(dtheta, n, "dtheta")
        tau = as_vector(tau, n, "tau")
        G = as_vector(G, n, "G")
        M = np.array(M, dtype=np.float64)
        C = np.array(C, dtype=np.float64)
        for name, m in (("M", M), ("C", C)):
            if m.shape != (n, n) or not np.all(np.isfinite(m)):
                raise ValueError(f"{name} must be a finite ({n}, {n}) matrix, got {m!r}")
        if np.abs(M - M.T).max() > 1000 * np.finfo(np.float64).eps * np.abs(M).max():
            raise ValueError(f"M must be symmetric, got {M!r}")
        p = M @ dtheta
        beta = G - C.T @ dtheta
        r = _residual(self.r, self._prev, p, beta, tau, self.gain, self.dt)
        ddtheta = np.linalg.solve(M, tau - C @ dtheta - G - r)
        zeta = tau - self.inertia * ddtheta
        self.r, self._prev, self.zeta_hat = r, (p, beta), zeta
        return zeta.copy()

    def skip(self) -> Array:
        """A sample without θ̇ or the model: r and ζ̂ held; the next step records p and β afresh."""
        self._prev = None
        return self.zeta_hat.copy()


def eso_matrices(dt: float, inertia: float) -> tuple[Array, Array]:
    """Φ, Γ of x = [θ, θ̇, ζ] under Ī θ̈ + ζ = τ, ζ̇ = 0, with τ held (zero-order hold).

    From the matrix exponential of [[A, B], [0, 0]]·T, A = [[0, 1, 0], [0, 0, −1/Ī], [0, 0, 0]],
    B = [0, 1/Ī, 0].
    """
    m = np.zeros((4, 4))
    m[0, 1] = 1.0
    m[1, 2] = -1.0 / inertia
    m[1, 3] = 1.0 / inertia
    e = scipy.linalg.expm(m * dt)
    return e[:3, :3], e[:3, 3]


def eso_gain(dt: float, inertia: float, bandwidth: float) -> Array:
    """Current-observer gain L with det(zI − (I − L H) Φ) = (z − e^(−ω_o T))³, H = [1 0 0].

    Ackermann's formula for the pair (Φ, HΦ): L = q(Φ) O⁻¹ e₃, O = [HΦ; HΦ²; HΦ³].
    """
    phi, _ = eso_matrices(dt, inertia)
    beta = math.exp(-bandwidth * dt)
    h = np.array([1.0, 0.0, 0.0])
    c = h @ phi
    obs = np.vstack([c, c @ phi, c @ phi @ phi])
    q = np.linalg.matrix_power(phi - beta * np.eye(3), 3)
    return q @ np.linalg.solve(obs, np.array([0.0, 0.0, 1.0]))


class Eso:
    """Linear extended state observer per joint on Ī θ̈ + ζ = τ, θ measured (current form).

    x⁻ = Φ x + Γ τ, x = x⁻ + L (θ_m − θ⁻), per joint, L from :func:`eso_gain`. The first step
    sets x = [θ_m, 0, 0].

    Args:
        bandwidth: ω_o [rad/s], a scalar or one per joint; inertia: Ī [kg·m²], a scalar or one
        per joint; dt: T [s]; joints: the number of joints n (3, the Delta's, by default).
    """

    def __init__(
        self,
        bandwidth: ArrayLike = 200.0,
        inertia: float | ArrayLike | None = None,
        dt: float = 1e-3,
        joints: int = 3,
    ) -> None:
        self.joints = joints
        self.bandwidth = as_per_joint(bandwidth, "bandwidth", positive=True, joints=joints)
        self.inertia = nominal_inertia(DeltaParams()) if inertia is None else inertia
        if np.ndim(self.inertia) == 0:
            self.inertia = _positive(float(self.inertia), "inertia")  # type: ignore[arg-type]
            per_joint = np.full(joints, self.inertia)
        else:
            per_joint = as_per_joint(self.inertia, "inertia", positive=True, joints=joints)
            self.inertia = per_joint
        self.dt = _positive(dt, "dt")
        self.phi, self.gamma = eso_matrices(self.dt, float(per_joint[0]))
        self.matrices = [eso_matrices(self.dt, float(i)) for i in per_joint]
        self.gains = [eso_gain(self.dt, float(i), w) for i, w in zip(per_joint, self.bandwidth)]
        self.reset()

    def reset(self) -> None:
        self.x = np.zeros((self.joints, 3))  # row j: [θ̂_j, θ̂̇_j, ζ̂_j]
        self.started = False

    @property
    def zeta_hat(self) -> Array:
        return self.x[:, 2].copy()

    def step(self, theta: ArrayLike, tau: ArrayLike) -> Array:
        """θ_m at t_k [rad] and τ held over the last interval [N·m] → ζ̂ [N·m]."""
        theta = as_vector(theta, self.joints, "theta")
        tau = as_vector(tau, self.joints, "tau")
        x = np.zeros((self.joints, 3))
        if not self.started:
            x[:, 0] = theta
        else:
            for j in range(self.joints):
                phi, gamma = self.matrices[j]
                prior = phi @ self.x[j] + gamma * tau[j]
                x[j] = prior + self.gains[j] * (theta[j] - prior[0])
        self.x, self.started = x, True
        return self.zeta_hat

    def predict(self, tau: ArrayLike) -> Array:
        """A sample without θ_m: x = Φ x + Γ τ per joint (nothing before the first step)."""
        tau = as_vector(tau, self.joints, "tau")
        if self.started:
            self.x = np.array(
                [m[0] @ self.x[j] + m[1] * tau[j] for j, m in enumerate(self.matrices)]
            )
        return self.zeta_hat


class ModelAidedAkf:
    """The paper's AKF on [θ, θ̇, ζ_r] with input Ī θ̈_model in place of τ.

    θ̈_model is the robot model's forward dynamics (with ``friction`` when given) at the last
    posterior (θ̂, θ̂̇) under the torque held over the next interval; the output is
    ζ̂ = τ − Ī θ̈_model(x̂_k, τ) + ζ̂_r. Before the first step the input is τ itself.

    Args:
        params: the robot model; friction: a friction model or None; dt: T [s]; the other
        keyword arguments are those of :class:`~deltaest.reference.estimators.Akf`.
    """

    def __init__(
        self,
        params: DeltaParams | None = None,
        friction: FrictionParams | None = None,
        dt: float = 1e-3,
        **akf_args: object,
    ) -> None:
        self.params = DeltaParams() if params is None else params
        self.friction = friction
        self.inertia = nominal_inertia(self.params)
        self.akf = Akf(dt=dt, inertia=self.inertia, **akf_args)  # type: ignore[arg-type]
        self._posterior: tuple[Array, Array] | None = None
        self.zeta_hat = np.zeros(3)
        self.model_part = np.zeros(3)

    def _model_accel(self, posterior: tuple[Array, Array], tau: Array) -> Array:
        theta, dtheta = posterior
        return forward_dynamics(self.params, theta, dtheta, tau, self.friction)

    def step(self, z: ArrayLike, u: ArrayLike) -> Array:
        """z = [θ_m, θ̇_m] (6), u = τ held over the last interval (3) → ζ̂ (3)."""
        return self._advance(as_vector(z, 6, "z"), u)

    def predict(self, u: ArrayLike) -> Array:
        """A dropped sample: the inner AKF predicts only, and its prediction stands for the
        posterior at which the model is evaluated."""
        return self._advance(None, u)

    def _advance(self, z: Array | None, u: ArrayLike) -> Array:
        u = as_vector(u, 3, "u")
        u_model = u if self._posterior is None else self.inertia * self._model_accel(
            self._posterior, u
        )
        # restored if the model cannot be evaluated at the new posterior
        saved = (self.akf._s, self.akf.guarded_samples)
        if z is None:
            self.akf.predict(u_model)
        else:
            self.akf.step(z, u_model)
        posterior = (self.akf.x[0:3], self.akf.x[3:6])
        try:
            model_part = u - self.inertia * self._model_accel(posterior, u)
        except ValueError:
            self.akf._s, self.akf.guarded_samples = saved
            raise
        self._posterior = posterior
        self.model_part = model_part
        self.zeta_hat = model_part + self.akf.zeta_hat
        return self.zeta_hat.copy()

    @property
    def guarded_samples(self) -> int:
        """The inner AKF's count of steps whose R_full needed the safeguard."""
        return self.akf.guarded_samples
