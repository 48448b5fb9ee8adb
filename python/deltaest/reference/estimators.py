"""Disturbance estimators AKF, LFDM and AMB, written for clarity (paper section 4).

All three estimate the lumped disturbance ζ of the nominal model Ī θ̈ + ζ = τ (eqs. 2–3), with
the scalar nominal inertia Ī = ``nominal_inertia(params)`` and sample time T. See
docs/estimators.md for the derivations, defaults and costs.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .model import (
    Array,
    DeltaParams,
    _jacobian_dot,
    as_per_joint,
    as_vector,
    cholesky_solve,
    kinematics,
    nominal_inertia,
)

#: Ī with the Table 2 defaults, the default ``inertia`` of the filters (4.02576e-3 kg·m²).
DEFAULT_INERTIA = nominal_inertia(DeltaParams())


def _diagonal(values: ArrayLike, n: int, name: str) -> Array:
    """A positive diagonal given as a scalar or an n-vector, returned as an n-vector."""
    a = np.array(values, dtype=np.float64)
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise ValueError(f"{name} must be a scalar or have shape ({n},), got shape {a.shape}")
    if not np.all(np.isfinite(a)) or not np.all(a > 0.0):
        raise ValueError(f"{name} must be finite and positive, got {a}")
    return a


def _check_positive(value: float, name: str) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be finite and positive, got {value!r}")
    return value


def _check_window(value: float, name: str) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 1.0):
        raise ValueError(f"{name} must be finite and greater than 1, got {value!r}")
    return value


def akf_matrices(
    dt: float, inertia: float | ArrayLike, joints: int = 3
) -> tuple[Array, Array, Array]:
    """A_d, B_d and H of eq. (8) for ``joints`` joints, state [θ, θ̇, ζ], measurement [θ, θ̇].

    A_d = [[I, T I, 0], [0, I, −T Ī⁻¹], [0, 0, I]], B_d = [0; T Ī⁻¹; 0], H = [I 0], with
    Ī = diag(Ī_j); ``inertia`` is one Ī for every joint or one per joint.
    """
    n = joints
    eye = np.eye(n)
    zero = np.zeros((n, n))
    b = np.diag(dt / np.broadcast_to(np.asarray(inertia, dtype=np.float64), (n,)))
    a_d = np.block(
        [
            [eye, dt * eye, zero],
            [zero, eye, -b],
            [zero, zero, eye],
        ]
    )
    b_d = np.vstack([zero, b, zero])
    h = np.hstack([np.eye(2 * n), np.zeros((2 * n, n))])
    return a_d, b_d, h


class AkfState(NamedTuple):
    """Everything the adaptive Kalman filter carries from one sample to the next."""

    x: Array  # state estimate [θ, θ̇, ζ]
    p: Array  # error covariance P
    q: Array  # process noise covariance Q (diagonal matrix)
    r: Array  # measurement noise covariance R (diagonal matrix)
    e_bar: Array  # mean innovation ē
    omega_bar: Array  # mean state correction ω̄
    guarded: bool = False  # the last step replaced an indefinite R_full (see akf_step)


def akf_predict(a_d: Array, b_d: Array, s: AkfState, u: Array) -> AkfState:
    """Eqs. (9)–(10) only: x⁻ = A_d x + B_d u, P⁻ = A_d P A_dᵀ + Q (a dropped sample)."""
    x_prior = a_d @ s.x + b_d @ u
    p_prior = a_d @ s.p @ a_d.T + s.q
    return s._replace(x=x_prior, p=p_prior)


def akf_step(
    a_d: Array,
    b_d: Array,
    h: Array,
    s: AkfState,
    z: Array,
    u: Array,
    n_r: float,
    n_q: float,
    adaptive: bool,
    r_outer_mask: Array | None = None,
    q_outer_mask: Array | None = None,
    joseph: bool = False,
) -> AkfState:
    """One sample of the adaptive Kalman filter, eqs. (9)–(23), (23R) in the paper's order.

    A pure function: it returns the new state and leaves ``s`` untouched. ``r_outer_mask`` and
    ``q_outer_mask`` (0/1 matrices, default all ones) multiply the outer products of eqs. (14)
    and (21) element-wise; they exist only to show that the decoupled filter is the full filter
    with the cross-joint blocks of those outer products dropped.
    Where eq. (15)'s R_full is not positive definite (its smallest eigenvalue is not positive),
    the sample drops the −H P⁻ Hᵀ/N_R term of eq. (14) and uses α₁R + (e − ē)(e − ē)ᵀ/(N_R − 1)
    (the Sage–Husa safeguard, a departure from the paper; docs/estimators.md, Numerics); the
    returned state's ``guarded`` says whether it did.
    ``joseph``: eq. (18) in the Joseph form P = (I − K H) P⁻ (I − K H)ᵀ + K R Kᵀ, equal to
    (I − K H) P⁻ in exact arithmetic and positive semi-definite for any gain K; the C++ filters
    use it in ``float`` (docs/estimators.md, Numerics).
    Raises ``ValueError`` if the innovation covariance S is not positive definite.
    """
    # (9), (10): prediction with the current (diagonal) Q.
    x_prior = a_d @ s.x + b_d @ u
    p_prior = a_d @ s.p @ a_d.T + s.q
    # (11): innovation.
    e = z - h @ x_prior
    # (12): forgetting factors.
    alpha1 = (n_r - 1.0) / n_r
    alpha2 = (n_q - 1.0) / n_q
    # (13)–(15): measurement noise covariance.
    if adaptive:
        e_bar = alpha1 * s.e_bar + e / n_r
        outer_r = np.outer(e - e_bar, e - e_bar)
        if r_outer_mask is not None:
            outer_r = outer_r * r_outer_mask
        delta_r = outer_r / (n_r - 1.0) - (h @ p_prior @ h.T) / n_r
        r_full = alpha1 * s.r + delta_r
        guarded = not np.linalg.eigvalsh(r_full)[0] > 0.0
        if guarded:
            r_full = alpha1 * s.r + outer_r / (n_r - 1.0)
    else:
        e_bar = s.e_bar
        r_full = s.r
        guarded = False
    # (16): gain K = P⁻ Hᵀ S⁻¹ with S = H P⁻ Hᵀ + R; S symmetric, so Kᵀ = S⁻¹ H P⁻.
    s_mat = h @ p_prior @ h.T + r_full
    gain = cholesky_solve(s_mat, h @ p_prior.T).T
    # (17), (18): correction; P kept symmetric.
    x_post = x_prior + gain @ e
    i_kh = np.eye(len(x_post)) - gain @ h
    if joseph:
        p_post = i_kh @ p_prior @ i_kh.T + gain @ r_full @ gain.T
    else:
        p_post = i_kh @ p_prior
    p_post = 0.5 * (p_post + p_post.T)
    # (19)–(23), (23R): process noise covariance, then both covariances reduced to |diag|.
    if adaptive:
        omega_hat = x_post - x_prior
        omega_bar = alpha2 * s.omega_bar + omega_hat / n_q
        outer_q = np.outer(omega_hat - omega_bar, omega_hat - omega_bar)
        if q_outer_mask is not None:
            outer_q = outer_q * q_outer_mask
        delta_q = (p_post - a_d @ p_post @ a_d.T) / n_q + outer_q / (n_q - 1.0)
        q_full = alpha2 * s.q + delta_q
        q_new = np.diag(np.abs(np.diag(q_full)))
        r_new = np.diag(np.abs(np.diag(r_full)))
    else:
        omega_bar = s.omega_bar
        q_new = s.q
        r_new = s.r
    return AkfState(x_post, p_post, q_new, r_new, e_bar, omega_bar, guarded)


class Akf:
    """Adaptive Kalman filter on the augmented state x = [θ, θ̇, ζ] (eqs. 6–25).

    Args:
        dt: sample time T, s.
        inertia: nominal inertia Ī, kg·m²: one number, or one per joint.
        r0, q0, p0: diagonals of R(0) (2n), Q(0) (3n), P(0) (3n); scalars are broadcast.
        x0: initial state (3n); e_bar0: ē(0) (2n); omega_bar0: ω̄(0) (3n).
        n_r, n_q: adaptation windows N_R, N_Q (> 1).
        adaptive: False freezes Q and R (the filter is then a standard Kalman filter).
        joseph: eq. (18) in the Joseph form (see :func:`akf_step`), as the C++ ``float`` filters.
        joints: the number of joints n (3, the Delta's, by default); nothing in the filter is
            specific to a Delta but the default Ī.

    Attributes ``x`` (3n), ``P`` (3n×3n), ``Q`` (3n×3n, diagonal), ``R`` (2n×2n, diagonal),
    ``e_bar`` (2n), ``omega_bar`` (3n) hold the current values; ``guarded_samples`` counts the
    steps in which eq. (14)'s R_full was not positive definite (see :func:`akf_step`).
    """

    def __init__(
        self,
        dt: float = 1e-3,
        inertia: float = DEFAULT_INERTIA,
        r0: ArrayLike = 0.1,
        q0: ArrayLike = 0.001,
        p0: ArrayLike = 100.0,
        x0: ArrayLike | None = None,
        e_bar0: ArrayLike | None = None,
        omega_bar0: ArrayLike | None = None,
        n_r: float = 1e6,
        n_q: float = 1e6,
        adaptive: bool = True,
        joseph: bool = False,
        joints: int = 3,
    ) -> None:
        if isinstance(joints, bool) or not isinstance(joints, int) or joints < 1:
            raise ValueError(f"joints must be a positive integer, got {joints!r}")
        self.joints = n = joints
        self.dt = _check_positive(dt, "dt")
        if np.ndim(inertia) == 0:
            self.inertia: float | Array = _check_positive(float(inertia), "inertia")
        else:
            self.inertia = _diagonal(inertia, n, "inertia")
        self.n_r = _check_window(n_r, "n_r")
        self.n_q = _check_window(n_q, "n_q")
        self.adaptive = bool(adaptive)
        self.joseph = bool(joseph)
        self.A, self.B, self.H = akf_matrices(self.dt, self.inertia, n)
        self._s = AkfState(
            x=np.zeros(3 * n) if x0 is None else as_vector(x0, 3 * n, "x0"),
            p=np.diag(_diagonal(p0, 3 * n, "p0")),
            q=np.diag(_diagonal(q0, 3 * n, "q0")),
            r=np.diag(_diagonal(r0, 2 * n, "r0")),
            e_bar=np.zeros(2 * n) if e_bar0 is None else as_vector(e_bar0, 2 * n, "e_bar0"),
            omega_bar=(
                np.zeros(3 * n)
                if omega_bar0 is None
                else as_vector(omega_bar0, 3 * n, "omega_bar0")
            ),
        )
        self.guarded_samples = 0

    @property
    def x(self) -> Array:
        return self._s.x.copy()

    @property
    def P(self) -> Array:
        return self._s.p.copy()

    @property
    def Q(self) -> Array:
        return self._s.q.copy()

    @property
    def R(self) -> Array:
        return self._s.r.copy()

    @property
    def e_bar(self) -> Array:
        return self._s.e_bar.copy()

    @property
    def omega_bar(self) -> Array:
        return self._s.omega_bar.copy()

    @property
    def zeta_hat(self) -> Array:
        """Current disturbance estimate ζ̂ = x[2n:3n] (x[6:9] for the Delta), N·m."""
        return self._s.x[2 * self.joints :].copy()

    def step(self, z: ArrayLike, u: ArrayLike) -> Array:
        """Process one sample: z = [θ_m, θ̇_m] (2n), u = τ held over the last interval (n).

        Returns ζ̂ (n). Raises ``ValueError`` (state unchanged) on a bad input or a failed
        factorisation.
        """
        z = as_vector(z, 2 * self.joints, "z")
        u = as_vector(u, self.joints, "u")
        self._s = akf_step(
            self.A, self.B, self.H, self._s, z, u, self.n_r, self.n_q, self.adaptive,
            joseph=self.joseph,
        )
        self.guarded_samples += int(self._s.guarded)
        return self.zeta_hat

    def predict(self, u: ArrayLike) -> Array:
        """A dropped sample: eqs. (9)–(10) only; Q, R, ē, ω̄ unchanged. Returns ζ̂ (n)."""
        u = as_vector(u, self.joints, "u")
        self._s = akf_predict(self.A, self.B, self._s, u)
        return self.zeta_hat


def joint_indices(j: int, joints: int = 3) -> tuple[list[int], list[int]]:
    """Indices of joint j of ``joints`` in the full state [θ, θ̇, ζ] and in the measurement [θ, θ̇]."""
    n = joints
    return [j, n + j, 2 * n + j], [j, n + j]


def decoupling_masks() -> tuple[Array, Array]:
    """0/1 masks (6×6, 9×9) keeping only the same-joint entries of the outer products."""
    joint_of_meas = np.array([0, 1, 2, 0, 1, 2])
    joint_of_state = np.array([0, 1, 2, 0, 1, 2, 0, 1, 2])
    r_mask = (joint_of_meas[:, None] == joint_of_meas[None, :]).astype(np.float64)
    q_mask = (joint_of_state[:, None] == joint_of_state[None, :]).astype(np.float64)
    return r_mask, q_mask


class AkfDecoupled:
    """Independent 3-state adaptive Kalman filters, one per joint (three, the Delta's, or ``joints``).

    Joint j has the state [θ_j, θ̇_j, ζ_j], the measurement [θ_j, θ̇_j] and
    A_j = [[1, T, 0], [0, 1, −T/Ī_j], [0, 0, 1]]; each runs eqs. (9)–(23), (23R) with its own 2×2 R_j
    and 3×3 Q_j. This equals :class:`Akf` with the cross-joint blocks of the outer products in
    eqs. (14) and (21) dropped. Same arguments as :class:`Akf` (``inertia`` one number or one per
    joint); ``x``, ``P``, ``Q``, ``R``, ``e_bar``, ``omega_bar`` are assembled in the full filter's
    ordering [θ, θ̇, ζ]. Each joint's R_j has the safeguard of :func:`akf_step` of its own;
    ``guarded_samples`` counts the steps in which it acted on some joint. ``joseph`` as for
    :class:`Akf`.
    """

    def __init__(
        self,
        dt: float = 1e-3,
        inertia: float = DEFAULT_INERTIA,
        r0: ArrayLike = 0.1,
        q0: ArrayLike = 0.001,
        p0: ArrayLike = 100.0,
        x0: ArrayLike | None = None,
        e_bar0: ArrayLike | None = None,
        omega_bar0: ArrayLike | None = None,
        n_r: float = 1e6,
        n_q: float = 1e6,
        adaptive: bool = True,
        joseph: bool = False,
        joints: int = 3,
    ) -> None:
        if isinstance(joints, bool) or not isinstance(joints, int) or joints < 1:
            raise ValueError(f"joints must be a positive integer, got {joints!r}")
        self.joints = n = joints
        self.dt = _check_positive(dt, "dt")
        if np.ndim(inertia) == 0:
            self.inertia: float | Array = _check_positive(float(inertia), "inertia")
        else:
            self.inertia = _diagonal(inertia, n, "inertia")
        self.n_r = _check_window(n_r, "n_r")
        self.n_q = _check_window(n_q, "n_q")
        self.adaptive = bool(adaptive)
        self.joseph = bool(joseph)
        inertias = np.broadcast_to(self.inertia, (n,))
        # A_j, B_j, H_j of eq. (8) for one joint of inertia Ī_j
        self._matrices = [akf_matrices(self.dt, float(i), joints=1) for i in inertias]
        r0 = _diagonal(r0, 2 * n, "r0")
        q0 = _diagonal(q0, 3 * n, "q0")
        p0 = _diagonal(p0, 3 * n, "p0")
        x0 = np.zeros(3 * n) if x0 is None else as_vector(x0, 3 * n, "x0")
        e_bar0 = np.zeros(2 * n) if e_bar0 is None else as_vector(e_bar0, 2 * n, "e_bar0")
        omega_bar0 = (
            np.zeros(3 * n) if omega_bar0 is None else as_vector(omega_bar0, 3 * n, "omega_bar0")
        )
        self._joints: list[AkfState] = []
        for j in range(n):
            si, mi = joint_indices(j, n)
            self._joints.append(
                AkfState(
                    x=x0[si].copy(),
                    p=np.diag(p0[si]),
                    q=np.diag(q0[si]),
                    r=np.diag(r0[mi]),
                    e_bar=e_bar0[mi].copy(),
                    omega_bar=omega_bar0[si].copy(),
                )
            )
        self.guarded_samples = 0

    def _assemble_vector(self, name: str, state: bool) -> Array:
        """The joints' vectors ``name`` in the full ordering: of the state (3n) or measurement (2n)."""
        n = self.joints
        out = np.zeros(3 * n if state else 2 * n)
        for j, s in enumerate(self._joints):
            out[joint_indices(j, n)[0 if state else 1]] = getattr(s, name)
        return out

    def _assemble_matrix(self, name: str, state: bool) -> Array:
        n = self.joints
        out = np.zeros((3 * n, 3 * n) if state else (2 * n, 2 * n))
        for j, s in enumerate(self._joints):
            idx = joint_indices(j, n)[0 if state else 1]
            out[np.ix_(idx, idx)] = getattr(s, name)
        return out

    @property
    def x(self) -> Array:
        return self._assemble_vector("x", state=True)

    @property
    def P(self) -> Array:
        return self._assemble_matrix("p", state=True)

    @property
    def Q(self) -> Array:
        return self._assemble_matrix("q", state=True)

    @property
    def R(self) -> Array:
        return self._assemble_matrix("r", state=False)

    @property
    def e_bar(self) -> Array:
        return self._assemble_vector("e_bar", state=False)

    @property
    def omega_bar(self) -> Array:
        return self._assemble_vector("omega_bar", state=True)

    @property
    def zeta_hat(self) -> Array:
        """Current disturbance estimate ζ̂ (n), N·m."""
        return np.array([s.x[2] for s in self._joints])

    def step(self, z: ArrayLike, u: ArrayLike) -> Array:
        """Process one sample, z = [θ_m, θ̇_m] (2n), u = τ (n); returns ζ̂ (n)."""
        n = self.joints
        z = as_vector(z, 2 * n, "z")
        u = as_vector(u, n, "u")
        new = []
        for j, s in enumerate(self._joints):
            _, mi = joint_indices(j, n)
            a, b, h = self._matrices[j]
            new.append(
                akf_step(
                    a,
                    b,
                    h,
                    s,
                    z[mi],
                    u[j : j + 1],
                    self.n_r,
                    self.n_q,
                    self.adaptive,
                    joseph=self.joseph,
                )
            )
        self._joints = new  # only after every joint succeeded: state unchanged on failure
        self.guarded_samples += int(any(s.guarded for s in new))
        return self.zeta_hat

    def predict(self, u: ArrayLike) -> Array:
        """A dropped sample: eqs. (9)–(10) only, per joint. Returns ζ̂ (n)."""
        u = as_vector(u, self.joints, "u")
        self._joints = [
            akf_predict(a, b, s, u[j : j + 1])
            for (a, b, _), (j, s) in zip(self._matrices, enumerate(self._joints), strict=True)
        ]
        return self.zeta_hat


class TextbookKalman:
    """The standard linear Kalman filter, written from the textbook (no adaptation).

    predict: x = F x + B u, P = F P Fᵀ + Q.  update: S = H P Hᵀ + R, K = P Hᵀ S⁻¹,
    x = x + K (z − H x), P = (I − K H) P. Used to check :class:`Akf` with ``adaptive=False``.
    """

    def __init__(
        self,
        F: ArrayLike,
        B: ArrayLike,
        H: ArrayLike,
        Q: ArrayLike,
        R: ArrayLike,
        x0: ArrayLike,
        P0: ArrayLike,
    ) -> None:
        self.F = np.array(F, dtype=np.float64)
        self.B = np.array(B, dtype=np.float64)
        self.H = np.array(H, dtype=np.float64)
        self.Q = np.array(Q, dtype=np.float64)
        self.R = np.array(R, dtype=np.float64)
        self.x = np.array(x0, dtype=np.float64)
        self.P = np.array(P0, dtype=np.float64)

    def predict(self, u: ArrayLike) -> None:
        self.x = self.F @ self.x + self.B @ np.asarray(u, dtype=np.float64)
        self.P = self.F @ self.P @ self.F.T + self.Q

    def update(self, z: ArrayLike) -> None:
        s = self.H @ self.P @ self.H.T + self.R
        k = np.linalg.solve(s.T, (self.P @ self.H.T).T).T  # K = P Hᵀ S⁻¹
        self.x = self.x + k @ (np.asarray(z, dtype=np.float64) - self.H @ self.x)
        self.P = (np.eye(len(self.x)) - k @ self.H) @ self.P


class Lfdm:
    """Low-pass filtered dynamic model (eqs. 24–31, sign corrected; see docs/estimators.md).

    ζ_f = Z[τ] − σĪ θ̇ + σĪ Z[θ̇] with Z(s) = σ/(s + σ) per joint, i.e. Z[ζ] without θ̈.
    Exact discretisation with a = e^(−σT): zero-order hold for τ,
    y_τ ← a y_τ + (1 − a) τ; first-order hold for θ̇,
    y_v ← a y_v + (1 − a) v_prev + (v − v_prev)(1 − (1 − a)/(σT)).

    Args:
        sigma: filter constant σ, rad/s (scalar or one per joint).
        dt: sample time T, s.
        inertia: nominal inertia Ī, kg·m² (scalar or one per joint).
        joints: the number of joints n (3, the Delta's, by default).
    """

    def __init__(
        self,
        sigma: ArrayLike = 5.0,
        dt: float = 1e-3,
        inertia: float | ArrayLike = DEFAULT_INERTIA,
        joints: int = 3,
    ) -> None:
        self.joints = joints
        self.sigma = as_per_joint(sigma, "sigma", positive=True, joints=joints)
        self.dt = _check_positive(dt, "dt")
        if np.ndim(inertia) == 0:
            self.inertia: float | Array = _check_positive(float(inertia), "inertia")
        else:
            self.inertia = as_per_joint(inertia, "inertia", positive=True, joints=joints)
        self.a = np.exp(-self.sigma * self.dt)
        self.reset()

    def reset(self) -> None:
        """Filter states and the previous velocity back to zero (θ̇(0) = 0)."""
        self.y_tau = np.zeros(self.joints)
        self.y_v = np.zeros(self.joints)
        self.v_prev = np.zeros(self.joints)

    def step(self, dtheta: ArrayLike, tau: ArrayLike) -> Array:
        """dtheta: θ̇ at this sample (n); tau: torque held over the last interval (n).

        Returns the filtered disturbance ζ_f = Z[ζ] (n), N·m.
        """
        v = as_vector(dtheta, self.joints, "dtheta")
        tau = as_vector(tau, self.joints, "tau")
        a, sigma, dt = self.a, self.sigma, self.dt
        self.y_tau = a * self.y_tau + (1.0 - a) * tau
        self.y_v = (
            a * self.y_v
            + (1.0 - a) * self.v_prev
            + (v - self.v_prev) * (1.0 - (1.0 - a) / (sigma * dt))
        )
        self.v_prev = v
        s_i = sigma * self.inertia
        return self.y_tau - s_i * v + s_i * self.y_v


class Amb:
    """Acceleration-measurement-based estimate, eq. (33): ζ̂ = τ − Ī J⁻¹ (a − J̇ θ̇).

    J and J̇ are evaluated at the measured θ, θ̇; a is the measured platform acceleration
    (eq. 32: a = J θ̈ + J̇ θ̇). Stateless.
    """

    def __init__(self, params: DeltaParams | None = None) -> None:
        self.params = DeltaParams() if params is None else params
        self.inertia = nominal_inertia(self.params)

    def step(self, theta: ArrayLike, dtheta: ArrayLike, accel: ArrayLike, tau: ArrayLike) -> Array:
        """theta, dtheta: measured joint state (3); accel: platform acceleration (3), m/s²;
        tau: torque (3). Returns ζ̂ (3). Raises ``ValueError`` at a singular configuration."""
        kin = kinematics(self.params, theta)
        dtheta = as_vector(dtheta, 3, "dtheta")
        accel = as_vector(accel, 3, "accel")
        tau = as_vector(tau, 3, "tau")
        jdot = _jacobian_dot(kin, dtheta)
        return tau - self.inertia * np.linalg.solve(kin.jac, accel - jdot @ dtheta)
