"""Desired trajectories: analytic task-space paths mapped to joint space by IK.

Every trajectory gives p_d(t), ṗ_d(t), p̈_d(t) in closed form; the joint reference is
θ_d = IK(p_d), θ̇_d = J⁻¹ ṗ_d, θ̈_d = J⁻¹ (p̈_d − J̇ θ̇_d) (eq. 32 solved for θ̈).
"""

from __future__ import annotations

import inspect
import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .model import Array, DeltaParams, _jacobian_dot, as_vector, ik, kinematics

Triple = tuple[Array, Array, Array]


def joint_reference(params: DeltaParams, p: Array, dp: Array, ddp: Array) -> Triple:
    """(θ, θ̇, θ̈) of a platform motion (p, ṗ, p̈): θ = IK(p), θ̇ = J⁻¹ṗ, θ̈ = J⁻¹(p̈ − J̇θ̇)."""
    theta = ik(params, p)
    kin = kinematics(params, theta)
    dtheta = np.linalg.solve(kin.jac, dp)
    ddtheta = np.linalg.solve(kin.jac, ddp - _jacobian_dot(kin, dtheta) @ dtheta)
    return theta, dtheta, ddtheta


class Trajectory:
    """Base class: subclasses implement :meth:`task`; calling the object gives joint space.

    ``start`` is ``"home"`` (the robot starts at rest at θ = 0) or ``"trajectory"`` (at rest at
    IK(p_d(0))); :meth:`initial_theta` returns the corresponding θ(0).
    """

    def __init__(self, params: DeltaParams, start: str) -> None:
        if start not in ("home", "trajectory"):
            raise ValueError(f"start must be 'home' or 'trajectory', got {start!r}")
        self.params = params
        self.start = start

    def task(self, t: float) -> Triple:
        """(p_d, ṗ_d, p̈_d) at time t (s), m, m/s, m/s²."""
        raise NotImplementedError

    def __call__(self, t: float) -> Triple:
        """(θ_d, θ̇_d, θ̈_d) at time t (s), rad, rad/s, rad/s²."""
        return joint_reference(self.params, *self.task(t))

    def initial_theta(self) -> Array:
        """θ(0): zeros for ``start="home"``, IK(p_d(0)) for ``start="trajectory"``."""
        if self.start == "home":
            return np.zeros(3)
        return ik(self.params, self.task(0.0)[0])


def _positive(value: float, name: str) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be finite and positive, got {value!r}")
    return value


class PaperTrajectory(Trajectory):
    """p_d(t) = c + (a cos ωt, a sin ωt, h sin 2ωt), ω = 2π/period (the default experiment).

    Defaults: c = (0, 0, −0.42) m, a = 0.05 m, h = 0.02 m, period 2 s, start at home.
    """

    def __init__(
        self,
        params: DeltaParams,
        center: ArrayLike = (0.0, 0.0, -0.42),
        radius: float = 0.05,
        height: float = 0.02,
        period: float = 2.0,
        start: str = "home",
    ) -> None:
        super().__init__(params, start)
        self.center = as_vector(center, 3, "center")
        self.radius = float(radius)
        self.height = float(height)
        self.period = _positive(period, "period")
        self.omega = 2.0 * math.pi / self.period

    def task(self, t: float) -> Triple:
        a, h, w = self.radius, self.height, self.omega
        c, s = math.cos(w * t), math.sin(w * t)
        c2, s2 = math.cos(2.0 * w * t), math.sin(2.0 * w * t)
        p = self.center + np.array([a * c, a * s, h * s2])
        dp = np.array([-a * w * s, a * w * c, 2.0 * h * w * c2])
        ddp = np.array([-a * w**2 * c, -a * w**2 * s, -4.0 * h * w**2 * s2])
        return p, dp, ddp


class CircleTrajectory(Trajectory):
    """p_d(t) = c + ρ (cos ωt, sin ωt, 0), ω = 2π/period.

    Defaults: c = (0, 0, −0.42) m, ρ = 0.08 m, period 1.5 s, start at IK(p_d(0)).
    """

    def __init__(
        self,
        params: DeltaParams,
        center: ArrayLike = (0.0, 0.0, -0.42),
        radius: float = 0.08,
        period: float = 1.5,
        start: str = "trajectory",
    ) -> None:
        super().__init__(params, start)
        self.center = as_vector(center, 3, "center")
        self.radius = float(radius)
        self.period = _positive(period, "period")
        self.omega = 2.0 * math.pi / self.period

    def task(self, t: float) -> Triple:
        rho, w = self.radius, self.omega
        c, s = math.cos(w * t), math.sin(w * t)
        p = self.center + np.array([rho * c, rho * s, 0.0])
        dp = np.array([-rho * w * s, rho * w * c, 0.0])
        ddp = np.array([-rho * w**2 * c, -rho * w**2 * s, 0.0])
        return p, dp, ddp


def quintic(s: float) -> tuple[float, float, float]:
    """q(s) = 10s³ − 15s⁴ + 6s⁵ and its first two derivatives (rest-to-rest, C² at 0 and 1)."""
    q = 10.0 * s**3 - 15.0 * s**4 + 6.0 * s**5
    dq = 30.0 * s**2 - 60.0 * s**3 + 30.0 * s**4
    ddq = 60.0 * s - 180.0 * s**2 + 120.0 * s**3
    return q, dq, ddq


class AdeptTrajectory(Trajectory):
    """Industrial Adept cycle: 25 mm up, 305 mm across, 25 mm down, and back (× ``scale``).

    In the plane y = 0 between A = (−0.1525·scale, 0, z_low) and B = (+0.1525·scale, 0, z_low).
    One period: A→B in ``move_time``, dwell, B→A in ``move_time``, dwell (defaults 0.6 s and
    0.2 s, period 1.6 s), repeated. Within a move, s = (t − t0)/move_time and
    x = x_from + (x_to − x_from) q(s),
    z = z_low + H (q(min(1, s/0.3)) − q(max(0, (s − 0.7)/0.3))), H = 0.025·scale,
    with the quintic q of :func:`quintic`; the path is C². Starts at rest at IK(p_d(0)).
    """

    def __init__(
        self,
        params: DeltaParams,
        scale: float = 1.0,
        z_low: float = -0.47,
        move_time: float = 0.6,
        dwell: float = 0.2,
        start: str = "trajectory",
    ) -> None:
        super().__init__(params, start)
        self.scale = _positive(scale, "scale")
        self.z_low = float(z_low)
        self.move_time = _positive(move_time, "move_time")
        self.dwell = float(dwell)
        if not (math.isfinite(self.dwell) and self.dwell >= 0.0):
            raise ValueError(f"dwell must be finite and non-negative, got {dwell!r}")
        self.half_width = 0.1525 * self.scale
        self.lift = 0.025 * self.scale
        self.period = 2.0 * (self.move_time + self.dwell)

    def _move(self, tau: float, x_from: float, x_to: float) -> Triple:
        """One move, τ = time since its start, 0 ≤ τ ≤ move_time."""
        tm = self.move_time
        s = tau / tm
        q, dq, ddq = quintic(s)
        x = x_from + (x_to - x_from) * q
        dx = (x_to - x_from) * dq / tm
        ddx = (x_to - x_from) * ddq / tm**2
        # Lift over the first 30 % of the move, lower over the last 30 %.
        if s < 0.3:
            q1, dq1, ddq1 = quintic(s / 0.3)
        else:
            q1, dq1, ddq1 = 1.0, 0.0, 0.0
        if s > 0.7:
            q2, dq2, ddq2 = quintic((s - 0.7) / 0.3)
        else:
            q2, dq2, ddq2 = 0.0, 0.0, 0.0
        z = self.z_low + self.lift * (q1 - q2)
        dz = self.lift * (dq1 - dq2) / (0.3 * tm)
        ddz = self.lift * (ddq1 - ddq2) / (0.3 * tm) ** 2
        return np.array([x, 0.0, z]), np.array([dx, 0.0, dz]), np.array([ddx, 0.0, ddz])

    def task(self, t: float) -> Triple:
        tm, dw = self.move_time, self.dwell
        x_a, x_b = -self.half_width, self.half_width
        tc = math.fmod(t, self.period)
        if tc < 0.0:
            tc += self.period
        rest = np.zeros(3)
        if tc < tm:
            return self._move(tc, x_a, x_b)
        if tc < tm + dw:
            return np.array([x_b, 0.0, self.z_low]), rest, rest.copy()
        if tc < 2.0 * tm + dw:
            return self._move(tc - tm - dw, x_b, x_a)
        return np.array([x_a, 0.0, self.z_low]), rest, rest.copy()


TRAJECTORY_KINDS = {
    "paper": PaperTrajectory,
    "circle": CircleTrajectory,
    "adept": AdeptTrajectory,
}


def make_trajectory(params: DeltaParams, cfg: dict[str, Any] | None = None) -> Trajectory:
    """Build a trajectory from a config dict ``{"kind": "paper" | "circle" | "adept", ...}``.

    The other keys are the constructor arguments of the chosen class (center, radius, height,
    period, scale, z_low, move_time, dwell, start); unknown keys raise ``ValueError``.
    """
    cfg = dict(cfg or {})
    kind = cfg.pop("kind", "paper")
    if kind not in TRAJECTORY_KINDS:
        raise ValueError(f"trajectory kind must be one of {sorted(TRAJECTORY_KINDS)}, got {kind!r}")
    cls = TRAJECTORY_KINDS[kind]
    allowed = set(inspect.signature(cls.__init__).parameters) - {"self", "params"}
    unknown = set(cfg) - allowed
    if unknown:
        raise ValueError(
            f"unknown {kind} trajectory keys {sorted(unknown)}; allowed {sorted(allowed)}"
        )
    return cls(params, **cfg)


def sample_times(duration: float, dt: float) -> Array:
    """t_k = k·dt for k = 0 … n − 1 with n = round(duration/dt)."""
    n = round(duration / dt)
    return np.arange(n) * dt


def check_reachable(params: DeltaParams, traj: Trajectory, duration: float, dt: float) -> None:
    """Evaluate θ_d, θ̇_d, θ̈_d at every sample t_k; raise ``ValueError`` naming the first t, p
    where IK fails or J is singular."""
    for t in sample_times(duration, dt):
        p, dp, ddp = traj.task(float(t))
        try:
            joint_reference(params, p, dp, ddp)
        except ValueError as exc:
            raise ValueError(
                f"trajectory leaves the workspace at t={float(t):.6g} s, p={p.tolist()}: {exc}"
            ) from exc
