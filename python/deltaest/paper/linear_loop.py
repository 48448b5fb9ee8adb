"""The compensated loop of one joint, linearised: where its poles are, and why compensating an
exact ζ can make the loop oscillate (docs/results.md, "Why an exact compensation can oscillate").

One joint of the Delta about a pose, without gravity and Coriolis terms, is the inertia m of
M(θ) along that joint with a viscous damping b standing for the friction's slope,
m θ̈ = τ − b θ̇. The paper's model (eq. 2) calls everything but Ī θ̈ the disturbance, so here
ζ = τ − Ī θ̈ = (1 − Ī/m) τ + (Ī/m) b θ̇: mostly a part of the drive's own torque. Compensating
it closes a second loop around the PD, τ_k = τ_PD,k + λ ζ̂_k, through the estimator.

The loop of this module is the one ControlLoop runs, sample for sample: the plant held at τ_k over
each period (exact discretisation), the measurement [θ_k, θ̇_k] without noise, the AKF of one
joint (eqs. 9–18 with the steady-state gain its Q and R reach, which is what the paper's filter
is with its adaptation frozen, N_R = N_Q = 10⁶), the PD with its filtered derivative (eq. 37),
and the compensation of the estimate, or of the exact ζ one sample late (ζ_k = (1 − Ī/m) τ_{k−1}
+ (Ī/m) b θ̇_k: the torque the plant saw over the last period). The poles are the eigenvalues of the loop's
transition matrix; |z| > 1 is an unstable loop, a complex pair at angle φ oscillates at
φ/(2πT) Hz.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .. import AkfConfig, DeltaRobot, PdConfig

#: The loop's state: the plant (θ, θ̇), the AKF's estimate x̂ = [θ̂, θ̂̇, ζ̂] of the last sample,
#: the PD's derivative term and error of the last sample, and the last torque.
STATE = ("theta", "dtheta", "theta_hat", "dtheta_hat", "zeta_hat", "d", "e", "tau")


@dataclass(frozen=True)
class Pole:
    """The loop's pole of largest modulus, and its least damped complex pair."""

    largest: float  #: max |z| over the poles
    frequency: float  #: [Hz] of the complex pair of largest |z| (0 when every pole is real)
    damping: float  #: its damping ratio, −ln|z| / |ln z| (negative: it grows)
    modulus: float  #: its |z|

    @property
    def stable(self) -> bool:
        return self.largest < 1.0


def akf_model(inertia: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """One joint's AKF model (eqs. 6–7): A = [[1, T, 0], [0, 1, −T/Ī], [0, 0, 1]] and
    B = [0, T/Ī, 0] for the state [θ, θ̇, ζ]."""
    a = np.array([[1.0, dt, 0.0], [0.0, 1.0, -dt / inertia], [0.0, 0.0, 1.0]])
    return a, np.array([0.0, dt / inertia, 0.0])


def akf_gain(inertia: float, dt: float, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """The steady-state gain K (3×2) of one joint's AKF (:func:`akf_model`, H = [[1, 0, 0],
    [0, 1, 0]], Q = diag(q), R = diag(r)): from the discrete algebraic Riccati equation of the
    prior covariance."""
    a, _ = akf_model(inertia, dt)
    h = np.eye(2, 3)
    p = scipy.linalg.solve_discrete_are(a.T, h.T, np.diag(q), np.diag(r))
    return p @ h.T @ np.linalg.inv(h @ p @ h.T + np.diag(r))


def transition(
    inertia_plant: float,
    *,
    compensate: str = "akf",
    lam: float = 1.0,
    joint: int = 0,
    dt: float = 1e-3,
    pd: PdConfig | None = None,
    akf: AkfConfig | None = None,
    inertia_model: float | None = None,
    damping: float = 0.0,
) -> np.ndarray:
    """The loop's transition matrix (8×8, state :data:`STATE`) for one joint of inertia
    ``inertia_plant`` [kg·m²], compensating ``"akf"`` (its estimate), ``"true"`` (the exact ζ,
    one sample late) or ``"none"``, with the weight ``lam`` (λ of eq. 35, 1 once the error is
    small). ``pd`` and ``akf`` default to the library's (Table 4, eq. 37 of the paper);
    ``inertia_model`` to the Table 2 robot's Ī; ``damping`` is b [N·m·s/rad] (0: no friction)."""
    if compensate not in ("akf", "true", "none"):
        raise ValueError(f"compensate must be 'akf', 'true' or 'none', got {compensate!r}")
    if not inertia_plant > 0:
        raise ValueError(f"inertia_plant must be positive, got {inertia_plant!r}")
    if not damping >= 0:
        raise ValueError(f"damping must be non-negative, got {damping!r}")
    pd = pd if pd is not None else PdConfig()
    akf = akf if akf is not None else AkfConfig()
    ibar = float(inertia_model) if inertia_model is not None else float(DeltaRobot().nominal_inertia)
    kp, kd, n = float(pd.kp[joint]), float(pd.kd[joint]), float(pd.n)
    pole = np.exp(-n * dt)
    q = np.asarray(akf.q0)[[joint, 3 + joint, 6 + joint]]
    r = np.asarray(akf.r0)[[joint, 3 + joint]]
    gain = akf_gain(ibar, dt, q, r)

    size = len(STATE)
    unit = np.eye(size)
    th, w, xh, d_prev, e_prev, tau_prev = unit[0], unit[1], unit[2:5], unit[5], unit[6], unit[7]
    a, b = akf_model(ibar, dt)
    # The AKF's step at sample k: x⁻ = A x̂ + B τ_{k−1}, x̂_k = x⁻ + K (z_k − H x⁻).
    x_prior = a @ xh + np.outer(b, tau_prev)
    x_post = x_prior + gain @ (np.vstack([th, w]) - x_prior[:2])
    zeta_hat = {
        "akf": x_post[2],
        "true": (1.0 - ibar / inertia_plant) * tau_prev + ibar / inertia_plant * damping * w,
        "none": np.zeros(size),
    }[compensate]
    e = -th  # θ_d = 0: the loop's own dynamics
    d = pole * d_prev + n * kd * (e - e_prev)
    tau = kp * e + d + lam * zeta_hat
    # The plant over one period with τ_k held: the exact discretisation of
    # d/dt [θ, θ̇] = [[0, 1], [0, −b/m]] [θ, θ̇] + [0, 1/m] τ.
    cont = np.zeros((3, 3))
    cont[0, 1] = 1.0
    cont[1, 1] = -damping / inertia_plant
    cont[1, 2] = 1.0 / inertia_plant
    disc = scipy.linalg.expm(cont * dt)
    out = np.zeros((size, size))
    out[0] = disc[0, 0] * th + disc[0, 1] * w + disc[0, 2] * tau
    out[1] = disc[1, 0] * th + disc[1, 1] * w + disc[1, 2] * tau
    out[2:5] = x_post
    out[5], out[6], out[7] = d, e, tau
    return out


def poles(inertia_plant: float, *, dt: float = 1e-3, **options: object) -> Pole:
    """The largest pole and the least damped oscillation of :func:`transition`'s loop."""
    z = np.linalg.eigvals(transition(inertia_plant, dt=dt, **options))  # type: ignore[arg-type]
    pairs = z[np.abs(z.imag) > 1e-12]
    if pairs.size == 0:
        return Pole(float(np.max(np.abs(z))), 0.0, 1.0, 0.0)
    top = pairs[np.argmax(np.abs(pairs))]
    log = np.log(top)
    return Pole(
        largest=float(np.max(np.abs(z))),
        frequency=float(abs(log.imag) / (2.0 * np.pi * dt)),
        damping=float(-log.real / abs(log)),
        modulus=float(abs(top)),
    )
