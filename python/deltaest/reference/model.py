"""Delta robot model: kinematics, dynamics and friction, written for clarity.

Plain-NumPy transcription of docs/conventions.md (paper eqs. 1–3 and 36). SI units, angles in
radians, base frame O at the centre of the fixed platform with z up. Every function takes the
parameters first and returns float64 arrays of shape (3,) or (3, 3). Unreachable poses and
singular configurations raise ``ValueError`` with the reason; no function returns NaN.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]

#: Relative threshold of the singularity tests (docs/conventions.md, "Singularities").
SINGULARITY_EPS = 1e-9
# The serial test's threshold on |b_i|/(|a_i| La): 16√ε = 2⁻²². Near arm–forearm alignment IK's
# acos has a double root, so angles are resolved only to about √(2ε) (docs/conventions.md).
SERIAL_SINGULARITY_EPS = 2.0**-22

#: Chain angles φ_i = 0°, 120°, 240° about z.
CHAIN_ANGLES = np.array([0.0, 2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0])
#: Rows u_i = (cos φ_i, sin φ_i, 0): the outward direction of chain i.
U = np.stack([np.cos(CHAIN_ANGLES), np.sin(CHAIN_ANGLES), np.zeros(3)], axis=1)
#: Rows v_i = e_z × u_i = (−sin φ_i, cos φ_i, 0): the actuated hinge axis of chain i.
V = np.stack([-np.sin(CHAIN_ANGLES), np.cos(CHAIN_ANGLES), np.zeros(3)], axis=1)
E_Z = np.array([0.0, 0.0, 1.0])


def cross(a: Array, b: Array) -> Array:
    """Cross product a × b of two 3-vectors (written out; np.cross is slow for one pair)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


# --------------------------------------------------------------------------------------------
# Input checking
# --------------------------------------------------------------------------------------------


def as_vector(x: ArrayLike, n: int, name: str) -> Array:
    """Return ``x`` as a finite float64 array of shape (n,), or raise ``ValueError``."""
    a = np.array(x, dtype=np.float64)
    if a.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {a}")
    return a


def as_per_joint(x: ArrayLike, name: str, *, positive: bool = False, joints: int = 3) -> Array:
    """Return a scalar or ``joints``-vector as a finite float64 array of shape (joints,)."""
    a = np.array(x, dtype=np.float64)
    if a.ndim == 0:
        a = np.full(joints, float(a))
    if a.shape != (joints,):
        raise ValueError(f"{name} must be a scalar or have shape ({joints},), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {a}")
    if positive and not np.all(a > 0.0):
        raise ValueError(f"{name} must be positive, got {a}")
    return a


def cholesky_solve(m: Array, rhs: Array) -> Array:
    """Solve ``m @ x = rhs`` for symmetric positive definite ``m`` by Cholesky (L Lᵀ).

    ``rhs`` may be a vector or a matrix (one right-hand side per column). Forward and back
    substitution are written out so that only NumPy is needed. Raises ``ValueError`` when ``m``
    is not positive definite.
    """
    try:
        lower = np.linalg.cholesky(m)
    except np.linalg.LinAlgError as exc:
        raise ValueError("matrix is not positive definite (Cholesky factorisation failed)") from exc
    n = m.shape[0]
    y = np.array(rhs, dtype=np.float64, copy=True)
    for i in range(n):  # L y = rhs
        y[i] = (y[i] - lower[i, :i] @ y[:i]) / lower[i, i]
    for i in range(n - 1, -1, -1):  # Lᵀ x = y
        y[i] = (y[i] - lower[i + 1 :, i] @ y[i + 1 :]) / lower[i, i]
    return y


# --------------------------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class DeltaParams:
    """Geometry and masses of the robot (paper Table 2). Lengths in m, masses in kg.

    Attributes: ``f`` fixed-platform radius, ``r`` moving-platform radius, ``la``/``lb`` lengths of
    the arm (link a) and forearm (link b), ``mp``/``me``/``mb``/``ma`` masses of the platform,
    elbow, forearm and arm, ``im`` motor inertia (kg·m²), ``kg`` gear ratio constant, ``g`` gravity.
    Validated once at construction: every value finite and positive, and f > r.
    """

    f: float = 0.1
    r: float = 0.055
    la: float = 0.18
    lb: float = 0.435
    mp: float = 0.196
    me: float = 0.024
    mb: float = 0.055
    ma: float = 0.190
    im: float = 81.6e-3
    kg: float = 0.01
    g: float = 9.8

    def __post_init__(self) -> None:
        for fl in fields(self):
            value = float(getattr(self, fl.name))
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(
                    f"DeltaParams.{fl.name} must be finite and positive, got {value!r}"
                )
            object.__setattr__(self, fl.name, value)
        if not self.f > self.r:
            raise ValueError(
                f"DeltaParams: f must exceed r (f={self.f!r}, r={self.r!r}); no pose can be assembled"
            )


@dataclass
class FrictionParams:
    """Per-joint constants γ1…γ6 of the friction model, eq. (36) (paper Table 3).

    Each field accepts a scalar or a 3-vector and is stored as a float64 array of shape (3,).
    Validated at construction: finite and non-negative (zero switches a term off).
    """

    gamma1: np.ndarray = field(default_factory=lambda: np.array((0.7, 0.6, 5.0)))
    gamma2: np.ndarray = field(default_factory=lambda: np.array((10.0, 10.0, 10.0)))
    gamma3: np.ndarray = field(default_factory=lambda: np.array((10.0, 10.0, 10.0)))
    gamma4: np.ndarray = field(default_factory=lambda: np.array((0.6, 0.5, 0.4)))
    gamma5: np.ndarray = field(default_factory=lambda: np.array((50.0, 100.0, 10.0)))
    gamma6: np.ndarray = field(default_factory=lambda: np.array((0.9, 0.9, 0.9)))

    def __post_init__(self) -> None:
        for fl in fields(self):
            value = as_per_joint(getattr(self, fl.name), f"FrictionParams.{fl.name}")
            if not np.all(value >= 0.0):
                raise ValueError(f"FrictionParams.{fl.name} must be non-negative, got {value}")
            setattr(self, fl.name, value)


def nominal_inertia(params: DeltaParams) -> float:
    """Nominal joint inertia Ī = k_G² I_m + La² (m_a/3 + m_e + 2 m_b/3) (eqs. 1–2), kg·m²."""
    p = params
    return p.kg**2 * p.im + p.la**2 * (p.ma / 3.0 + p.me + 2.0 * p.mb / 3.0)


def arm_mass(params: DeltaParams) -> float:
    """m = m_a + m_e + 2 m_b/3, the mass moving with one arm (after eq. 1)."""
    return params.ma + params.me + 2.0 * params.mb / 3.0


def arm_gamma(params: DeltaParams) -> float:
    """γ = La (m_a/2 + m_e + 2 m_b/3) / m, the arm's centre-of-mass distance (after eq. 1)."""
    p = params
    return p.la * (p.ma / 2.0 + p.me + 2.0 * p.mb / 3.0) / arm_mass(p)


# --------------------------------------------------------------------------------------------
# Kinematics
# --------------------------------------------------------------------------------------------


def _sphere_centres(params: DeltaParams, theta: Array) -> tuple[Array, Array, Array]:
    """Rows c_i, c_i' = dc_i/dθ_i and c_i'' = d²c_i/dθ_i², each (3, 3).

    c_i(θ_i) = (R + La cos θ_i) u_i − La sin θ_i e_z with R = f − r: the elbow shifted by −r u_i.
    """
    big_r = params.f - params.r
    la = params.la
    cos_t = np.cos(theta)[:, None]
    sin_t = np.sin(theta)[:, None]
    c = (big_r + la * cos_t) * U - la * sin_t * E_Z
    c_d = la * (-sin_t * U - cos_t * E_Z)
    c_dd = la * (-cos_t * U + sin_t * E_Z)
    return c, c_d, c_dd


def ik(params: DeltaParams, p: ArrayLike) -> Array:
    """Inverse kinematics θ = IK(p), closed form per chain (docs/conventions.md).

    A_i cos θ_i + B_i sin θ_i = C_i with A_i = 2 La (R − x_i), B_i = 2 La z,
    C_i = Lb² − La² − (R − x_i)² − y_i² − z², and θ_i = atan2(B_i, A_i) + acos(C_i/ρ_i),
    ρ_i = sqrt(A_i² + B_i²) (elbow-outward branch). Raises ``ValueError`` if |C_i| > ρ_i.
    """
    p = as_vector(p, 3, "p")
    big_r = params.f - params.r
    la, lb = params.la, params.lb
    theta = np.empty(3)
    for i in range(3):
        x_i = float(p @ U[i])
        y_i = float(p @ V[i])
        z = float(p[2])
        a_i = 2.0 * la * (big_r - x_i)
        b_i = 2.0 * la * z
        c_i = lb**2 - la**2 - (big_r - x_i) ** 2 - y_i**2 - z**2
        rho = math.sqrt(a_i**2 + b_i**2)
        if rho == 0.0 or abs(c_i) > rho:
            raise ValueError(
                f"ik: pose p={p.tolist()} is unreachable for chain {i + 1} "
                f"(|C|={abs(c_i):.6g} > rho={rho:.6g})"
            )
        theta[i] = math.atan2(b_i, a_i) + math.acos(c_i / rho)
    return theta


def fk(params: DeltaParams, theta: ArrayLike) -> Array:
    """Forward kinematics p = FK(θ), closed-form intersection of the three spheres |p − c_i| = Lb.

    The planes 2(c_j − c_1)·p = |c_j|² − |c_1|² (j = 2, 3) meet in the line p = p₀ + t n,
    n = (c_2 − c_1) × (c_3 − c_1), p₀ ⊥ n; |p − c_1|² = Lb² is then a quadratic in t and the
    root with the lower p_z is taken. Raises ``ValueError`` for a negative discriminant
    (cannot be assembled) or |n| ≤ ε La² (sphere centres nearly collinear: singular).
    """
    theta = as_vector(theta, 3, "theta")
    c, _, _ = _sphere_centres(params, theta)
    return _fk_from_centres(params, theta, c)


def _fk_from_centres(params: DeltaParams, theta: Array, c: Array) -> Array:
    d2 = c[1] - c[0]
    d3 = c[2] - c[0]
    n = cross(d2, d3)
    n_norm = math.sqrt(float(n @ n))
    if n_norm <= SINGULARITY_EPS * params.la**2:
        raise ValueError(
            f"fk: singular configuration theta={theta.tolist()} "
            f"(sphere centres nearly collinear, |n|={n_norm:.3g})"
        )
    lhs = np.stack([2.0 * d2, 2.0 * d3, n])
    rhs = np.array([c[1] @ c[1] - c[0] @ c[0], c[2] @ c[2] - c[0] @ c[0], 0.0])
    p0 = np.linalg.solve(lhs, rhs)
    w = p0 - c[0]
    qa = float(n @ n)
    qb = 2.0 * float(n @ w)
    qc = float(w @ w) - params.lb**2
    disc = qb**2 - 4.0 * qa * qc
    if disc < 0.0:
        raise ValueError(
            f"fk: theta={theta.tolist()} cannot be assembled (negative discriminant {disc:.3g})"
        )
    sq = math.sqrt(disc)
    p_a = p0 + ((-qb - sq) / (2.0 * qa)) * n
    p_b = p0 + ((-qb + sq) / (2.0 * qa)) * n
    return p_a if p_a[2] <= p_b[2] else p_b


class Kinematics(NamedTuple):
    """Everything the Jacobian-based functions share at one configuration θ."""

    theta: Array  # joint angles (3,)
    p: Array  # platform position FK(θ) (3,)
    c: Array  # rows c_i (3, 3)
    c_d: Array  # rows c_i' (3, 3)
    c_dd: Array  # rows c_i'' (3, 3)
    a: Array  # A, rows a_i = p − c_i (3, 3)
    b: Array  # diagonal of B, b_i = (p − c_i)·c_i' (3,)
    jac: Array  # J = A⁻¹ B (3, 3)


def kinematics(params: DeltaParams, theta: ArrayLike) -> Kinematics:
    """FK, constraint gradients and Jacobian at θ, with the singularity tests.

    a_iᵀ ṗ = b_i θ̇_i, so ṗ = J θ̇ with J = A⁻¹ B. Parallel singularity:
    |det A| ≤ ε |a_1||a_2||a_3| (ε = 1e-9); serial singularity: |b_i| ≤ ε_s |a_i| La
    (ε_s = 2⁻²², SERIAL_SINGULARITY_EPS).
    """
    theta = as_vector(theta, 3, "theta")
    c, c_d, c_dd = _sphere_centres(params, theta)
    p = _fk_from_centres(params, theta, c)
    a = p - c
    b = np.sum(a * c_d, axis=1)
    a_norms = np.sqrt(np.sum(a * a, axis=1))
    det_a = float(a[0] @ cross(a[1], a[2]))  # det A as the triple product a_1·(a_2 × a_3)
    if abs(det_a) <= SINGULARITY_EPS * float(np.prod(a_norms)):
        raise ValueError(
            f"singular configuration theta={theta.tolist()}: parallel singularity "
            f"(|det A|={abs(det_a):.3g})"
        )
    for i in range(3):
        if abs(b[i]) <= SERIAL_SINGULARITY_EPS * a_norms[i] * params.la:
            raise ValueError(
                f"singular configuration theta={theta.tolist()}: serial singularity of chain "
                f"{i + 1} (arm and forearm aligned, b={b[i]:.3g})"
            )
    jac = np.linalg.solve(a, np.diag(b))
    return Kinematics(theta, p, c, c_d, c_dd, a, b, jac)


def jacobian(params: DeltaParams, theta: ArrayLike) -> Array:
    """Jacobian J(θ) = A⁻¹ B with ṗ = J θ̇ (docs/conventions.md), shape (3, 3)."""
    return kinematics(params, theta).jac


def _jacobian_dot(kin: Kinematics, dtheta: Array) -> Array:
    """J̇ = A⁻¹ (Ḃ − Ȧ J) with Ȧ rows (ṗ − c_i' θ̇_i)ᵀ and
    Ḃ_ii = (ṗ − c_i' θ̇_i)·c_i' + (p − c_i)·c_i'' θ̇_i, ṗ = J θ̇."""
    dp = kin.jac @ dtheta
    a_dot = dp - kin.c_d * dtheta[:, None]
    b_dot = np.sum(a_dot * kin.c_d, axis=1) + np.sum(kin.a * kin.c_dd, axis=1) * dtheta
    return np.linalg.solve(kin.a, np.diag(b_dot) - a_dot @ kin.jac)


def jacobian_dot(params: DeltaParams, theta: ArrayLike, dtheta: ArrayLike) -> Array:
    """Time derivative of the Jacobian J̇(θ, θ̇), so that p̈ = J θ̈ + J̇ θ̇ (eq. 32), (3, 3)."""
    kin = kinematics(params, theta)
    return _jacobian_dot(kin, as_vector(dtheta, 3, "dtheta"))


# --------------------------------------------------------------------------------------------
# Dynamics (eq. 1): M(θ) θ̈ + C(θ, θ̇) θ̇ + G(θ) + τ_F = τ
# --------------------------------------------------------------------------------------------


def _mass_matrix(params: DeltaParams, kin: Kinematics) -> Array:
    return (params.mp + params.mb) * kin.jac.T @ kin.jac + nominal_inertia(params) * np.eye(3)


def _coriolis(params: DeltaParams, kin: Kinematics, dtheta: Array) -> Array:
    return (params.mp + params.mb) * kin.jac.T @ _jacobian_dot(kin, dtheta)


def _gravity(params: DeltaParams, kin: Kinematics) -> Array:
    gravity_vec = np.array([0.0, 0.0, -params.g])
    platform = -kin.jac.T @ ((params.mp + params.mb) * gravity_vec)
    arms = arm_gamma(params) * arm_mass(params) * params.g * np.cos(kin.theta)
    return platform - arms


def mass_matrix(params: DeltaParams, theta: ArrayLike) -> Array:
    """M(θ) = (m_p + m_b) JᵀJ + Ī I₃ (after eq. 1), kg·m²."""
    return _mass_matrix(params, kinematics(params, theta))


def coriolis(params: DeltaParams, theta: ArrayLike, dtheta: ArrayLike) -> Array:
    """C(θ, θ̇) = (m_p + m_b) Jᵀ J̇ (after eq. 1); the Coriolis torque is C θ̇."""
    return _coriolis(params, kinematics(params, theta), as_vector(dtheta, 3, "dtheta"))


def gravity(params: DeltaParams, theta: ArrayLike) -> Array:
    """G(θ) = −Jᵀ (m_p + m_b)(0, 0, −g) − γ m g (cos θ_1, cos θ_2, cos θ_3) (after eq. 1), N·m."""
    return _gravity(params, kinematics(params, theta))


def friction_torque(fparams: FrictionParams, dtheta: ArrayLike) -> Array:
    """Joint friction, eq. (36): τ_F = γ1 (tanh γ2 θ̇ − tanh γ3 θ̇) + γ4 tanh γ5 θ̇ + γ6 θ̇."""
    w = as_vector(dtheta, 3, "dtheta")
    fp = fparams
    return (
        fp.gamma1 * (np.tanh(fp.gamma2 * w) - np.tanh(fp.gamma3 * w))
        + fp.gamma4 * np.tanh(fp.gamma5 * w)
        + fp.gamma6 * w
    )


def forward_dynamics(
    params: DeltaParams,
    theta: ArrayLike,
    dtheta: ArrayLike,
    tau: ArrayLike,
    friction: FrictionParams | None = None,
) -> Array:
    """Joint acceleration θ̈ = M⁻¹ (τ − C θ̇ − G − τ_F) from eq. (1), solved by Cholesky.

    ``friction=None`` means τ_F = 0.
    """
    kin = kinematics(params, theta)
    dtheta = as_vector(dtheta, 3, "dtheta")
    tau = as_vector(tau, 3, "tau")
    tau_f = np.zeros(3) if friction is None else friction_torque(friction, dtheta)
    rhs = tau - _coriolis(params, kin, dtheta) @ dtheta - _gravity(params, kin) - tau_f
    ddtheta = cholesky_solve(_mass_matrix(params, kin), rhs)
    if not np.all(np.isfinite(ddtheta)):
        raise ValueError(f"forward_dynamics: non-finite acceleration at theta={kin.theta.tolist()}")
    return ddtheta


def energy(params: DeltaParams, theta: ArrayLike, dtheta: ArrayLike) -> float:
    """Total energy E = ½ θ̇ᵀ M θ̇ + (m_p + m_b) g p_z − γ m g Σ sin θ_i, J.

    Conserved when τ = 0 and τ_F = 0 (dE/dt = θ̇ᵀ(τ − τ_F)).
    """
    kin = kinematics(params, theta)
    dtheta = as_vector(dtheta, 3, "dtheta")
    kinetic = 0.5 * float(dtheta @ _mass_matrix(params, kin) @ dtheta)
    potential = (params.mp + params.mb) * params.g * float(kin.p[2]) - arm_gamma(params) * arm_mass(
        params
    ) * params.g * float(np.sum(np.sin(kin.theta)))
    return kinetic + potential
