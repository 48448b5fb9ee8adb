"""Friction identification from a log: ``identify_friction(log, robot=…)``.

Per joint, the friction of eq. (36),

    τ_F(θ̇) = γ1 (tanh γ2 θ̇ − tanh γ3 θ̇) + γ4 tanh γ5 θ̇ + γ6 θ̇,

is fitted with ``scipy.optimize.least_squares`` (bounded, from several starting points) to what
the estimated disturbance leaves after the model's own terms (eq. 3):

    τ_F ≈ ζ̂ − C(θ, θ̇) θ̇ − G(θ) − (M(θ) − Ī) θ̈,

with ζ̂ from the AMB when the log has an accelerometer (otherwise the AKF), θ̈ from the
accelerometer, a = J θ̈ + J̇ θ̇ (otherwise the second derivative of a Savitzky–Golay fit of θ),
and θ̇ the first derivative of that fit (smoother than the backward difference; the velocity the
friction is a function of). Parameters come with 95 % confidence intervals from the Jacobian at
the solution; those the data do not determine are named (γ2 = γ3 makes the Stribeck term vanish
and leaves γ1 free; a velocity range never visited leaves the terms that act there free).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import _core
from .errors import Error
from .estimation import estimate, robot_from
from .logs import Log, LogError, load_log
from .scenario import Scenario

NAMES = ("gamma1", "gamma2", "gamma3", "gamma4", "gamma5", "gamma6")
#: Bounds of (γ1 … γ6): friction torques [N·m] and slopes [N·m·s/rad] non-negative, the tanh
#: rates [s/rad] in [0, 1000].
LOWER = np.zeros(6)
UPPER = np.array([50.0, 1e3, 1e3, 50.0, 1e3, 50.0])
#: Samples used at most (evenly spaced over the log): the fit has six parameters per joint.
MAX_SAMPLES = 20_000
#: Savitzky–Golay window [samples] and polynomial order for θ̇ and θ̈.
SG_WINDOW = 21
SG_ORDER = 3


def friction_torque(v: np.ndarray, g: Sequence[float]) -> np.ndarray:
    """τ_F of eq. (36) for one joint at velocities ``v`` [rad/s], g = (γ1, …, γ6)."""
    g1, g2, g3, g4, g5, g6 = g
    return g1 * (np.tanh(g2 * v) - np.tanh(g3 * v)) + g4 * np.tanh(g5 * v) + g6 * v


def friction_jacobian(v: np.ndarray, g: Sequence[float]) -> np.ndarray:
    """∂τ_F/∂(γ1 … γ6) at velocities ``v``, shape (len(v), 6)."""
    g1, g2, g3, g4, g5, _ = g
    t2, t3, t5 = np.tanh(g2 * v), np.tanh(g3 * v), np.tanh(g5 * v)
    return np.column_stack([
        t2 - t3, g1 * v * (1 - t2**2), -g1 * v * (1 - t3**2), t5, g4 * v * (1 - t5**2), v,
    ])


def _starts(v: np.ndarray, y: np.ndarray) -> list[np.ndarray]:
    """Starting points: a Coulomb + viscous guess from the data with a few tanh rates."""
    fast = np.abs(v) > np.percentile(np.abs(v), 50)
    if fast.sum() >= 2:
        a = np.column_stack([np.sign(v[fast]), v[fast]])
        coulomb, viscous = np.linalg.lstsq(a, y[fast], rcond=None)[0]
    else:
        coulomb, viscous = 0.5, 0.5
    coulomb, viscous = max(abs(coulomb), 1e-3), max(viscous, 0.0)
    vmax = max(float(np.max(np.abs(v))), 1e-6)
    out = []
    for rate in (3.0, 10.0, 30.0, 100.0):
        g5 = min(rate / vmax * 2.0, UPPER[4])
        out.append(np.array([0.2 * coulomb, 4 * g5, g5 / 2, coulomb, g5, viscous]))
        out.append(np.array([0.0, 1.0, 1.0, coulomb, g5, viscous]))
    return [np.clip(s, LOWER, UPPER) for s in out]


@dataclass(eq=False)
class JointFit:
    """The fit of one joint: ``gamma`` (6,), ``ci`` (6, 2) 95 % intervals (NaN where the data
    do not determine a parameter), ``rms`` the residual [N·m], ``velocity_range`` visited."""

    gamma: np.ndarray
    ci: np.ndarray
    rms: float
    velocity_range: tuple[float, float]
    unidentified: list[str]
    v: np.ndarray = field(repr=False)
    target: np.ndarray = field(repr=False)


@dataclass(eq=False)
class FrictionFit:
    """The identified friction: ``joints`` (three JointFit), ``source`` (which ζ̂ and θ̈ were
    used), ``notes`` (what the data cannot identify)."""

    joints: list[JointFit]
    source: dict[str, str]
    notes: list[str]

    def gamma(self, i: int) -> np.ndarray:
        """γ_i (1..6) of the three joints."""
        return np.array([j.gamma[i - 1] for j in self.joints])

    def params(self) -> _core.FrictionParams:
        return _core.FrictionParams(**{n: self.gamma(i + 1) for i, n in enumerate(NAMES)})

    def torque(self, dtheta: np.ndarray) -> np.ndarray:
        """τ_F (n, 3) at joint velocities (n, 3)."""
        d = np.atleast_2d(dtheta)
        return np.column_stack([friction_torque(d[:, j], jf.gamma) for j, jf in
                                enumerate(self.joints)])

    def to_toml(self) -> str:
        """A ``[friction]`` section for a scenario, with the intervals as comments."""
        lines = ["# Identified by deltaest identify: " + self.source["zeta"] + "; " +
                 self.source["ddtheta"], "[friction]"]
        for i, n in enumerate(NAMES):
            vals = ", ".join(repr(float(j.gamma[i])) for j in self.joints)
            cis = "; ".join(
                "free" if not np.isfinite(j.ci[i]).all() else f"{j.ci[i, 0]:.4g}..{j.ci[i, 1]:.4g}"
                for j in self.joints
            )
            lines.append(f"{n} = [{vals}]  # 95 % CI: {cis}")
        return "\n".join(lines) + "\n"

    def summary(self) -> dict[str, Any]:
        return {
            "source": self.source,
            "notes": self.notes,
            "joints": [
                {
                    "gamma": dict(zip(NAMES, map(float, j.gamma), strict=True)),
                    "ci95": {n: [float(a), float(b)] for n, (a, b) in zip(NAMES, j.ci, strict=True)},
                    "residual_rms": j.rms,
                    "velocity_range": list(j.velocity_range),
                    "unidentified": j.unidentified,
                }
                for j in self.joints
            ],
        }

    def figure(self, true: Any = None) -> Any:
        """τ_F against θ̇ per joint: the data, the fit and, if given (FrictionParams or a
        mapping of γ's), the true curve."""
        from matplotlib.figure import Figure

        fig = Figure(figsize=(12, 3.8), layout="constrained")
        axes = fig.subplots(1, 3)
        for j, (ax, jf) in enumerate(zip(axes, self.joints, strict=True)):
            step = max(1, jf.v.size // 4000)
            ax.plot(jf.v[::step], jf.target[::step], ".", ms=1.5, alpha=0.4, color="0.5",
                    label="data")
            lo, hi = jf.velocity_range
            grid = np.linspace(lo, hi, 400)
            ax.plot(grid, friction_torque(grid, jf.gamma), "C0", label="fit")
            if true is not None:
                ax.plot(grid, friction_torque(grid, _gammas(true, j)), "C3--", label="true")
            ax.set_title(f"joint {j + 1}")
            ax.set_xlabel("joint velocity [rad/s]")
            ax.grid(alpha=0.3)
        axes[0].set_ylabel("friction torque τ_F [N m]")
        axes[0].legend(loc="best", fontsize=8)
        return fig


def _gammas(params: Any, joint: int) -> np.ndarray:
    get = params.get if isinstance(params, Mapping) else lambda n: getattr(params, n)
    return np.array([np.broadcast_to(np.asarray(get(n), float), 3)[joint] for n in NAMES])


def _fit_joint(v: np.ndarray, y: np.ndarray) -> JointFit:
    from scipy import optimize, stats  # here, not at import: `import deltaest` stays light

    def residual(g: np.ndarray) -> np.ndarray:
        return friction_torque(v, g) - y

    best = None
    for start in _starts(v, y):
        # lsmr: the trust-region steps without a dense SVD of the (m, 6) Jacobian per iteration
        sol = optimize.least_squares(
            residual, start, jac=lambda g: friction_jacobian(v, g), bounds=(LOWER, UPPER),
            x_scale="jac", tr_solver="lsmr",
        )
        if best is None or sol.cost < best.cost:
            best = sol
    assert best is not None
    m, p = v.size, 6
    rss = 2 * best.cost
    s2 = rss / max(m - p, 1)
    jac = best.jac
    _, sv, vt = np.linalg.svd(jac, full_matrices=False)
    tol = sv[0] * 1e-8 if sv.size else 0.0
    ok = sv > tol
    cov = (vt[ok].T / sv[ok] ** 2) @ vt[ok] * s2
    half = stats.t.ppf(0.975, max(m - p, 1)) * np.sqrt(np.abs(np.diag(cov)))
    # A parameter along a null direction of J is not determined by the data.
    null = vt[~ok]
    free = np.zeros(p, dtype=bool)
    if null.size:
        free |= np.any(np.abs(null) > 0.1, axis=0)
    g = best.x
    rel = half / np.maximum(np.abs(g), 1e-12)
    free |= ~np.isfinite(rel) | (rel > 1.0)
    ci = np.column_stack([g - half, g + half])
    ci[free] = np.nan
    return JointFit(
        gamma=g, ci=ci, rms=float(math.sqrt(rss / m)),
        velocity_range=(float(v.min()), float(v.max())),
        unidentified=[NAMES[i] for i in np.flatnonzero(free)], v=v, target=y,
    )


def identify_friction(
    log: Log | str | Path,
    robot: Any = None,
    config: Mapping[str, Any] | Scenario | None = None,
    *,
    estimator: str | None = None,
    max_samples: int = MAX_SAMPLES,
    window: int = SG_WINDOW,
) -> FrictionFit:
    """Fit eq. (36) per joint (module docstring). ``estimator``: "amb" or "akf" for ζ̂ (None:
    the AMB with an accelerometer, else the AKF). ``config``: [akf] tuning for estimate().
    Raises LogError for a log that cannot be used, deltaest.Error for a bad option."""
    if not isinstance(log, Log):
        log = load_log(log)
    model = robot_from(robot)
    if estimator is None:
        estimator = "amb" if log.accel is not None else "akf"
    if estimator not in ("amb", "akf"):
        raise Error(f"estimator must be 'amb' or 'akf', got {estimator!r}", "estimator")
    if window < SG_ORDER + 2 or window % 2 == 0:
        raise Error(f"window must be odd and at least {SG_ORDER + 2}, got {window!r}", "window")
    if log.n < 4 * window:
        raise LogError(f"has {log.n} rows, too few to identify friction (at least {4 * window})",
                       path=log.source)
    zeta_hat = estimate(log, model, (estimator,), config).estimates[estimator]
    from scipy import signal  # here, not at import: `import deltaest` stays light

    # θ̇, θ̈ from a Savitzky–Golay fit of θ on the sample grid (dropped samples interpolated).
    grid = np.arange(log.samples)
    theta = np.column_stack([np.interp(grid, log.index, log.theta[:, j]) for j in range(3)])
    dtheta = signal.savgol_filter(theta, window, SG_ORDER, deriv=1, delta=log.dt, axis=0)[log.index]
    ddtheta_sg = signal.savgol_filter(theta, window, SG_ORDER, deriv=2, delta=log.dt,
                                      axis=0)[log.index]
    # The SG fit is poor in the half-window at either end: left out.
    keep = np.arange(window, log.n - window)
    if keep.size > max_samples:
        keep = keep[np.linspace(0, keep.size - 1, max_samples).astype(int)]
    inertia = model.nominal_inertia
    target = np.empty((keep.size, 3))
    for row, k in enumerate(keep):
        th, w = log.theta[k], dtheta[k]
        if log.accel is not None:
            jac, jdot = model.jacobian(th), model.jacobian_dot(th, w)
            dd = np.linalg.solve(jac, log.accel[k] - jdot @ w)
        else:
            dd = ddtheta_sg[k]
        m = model.mass_matrix(th)
        target[row] = (
            zeta_hat[k] - model.coriolis(th, w) @ w - model.gravity(th) - (m - inertia * np.eye(3)) @ dd
        )
    v = dtheta[keep]
    source = {
        "zeta": f"zeta_hat of the {estimator.upper()}",
        "ddtheta": "theta_ddot from the accelerometer" if log.accel is not None
        else f"theta_ddot from a Savitzky-Golay fit of theta ({window} samples, order {SG_ORDER})",
        "dtheta": f"theta_dot from a Savitzky-Golay fit of theta ({window} samples)",
    }
    joints = [_fit_joint(v[:, j], target[:, j]) for j in range(3)]
    return FrictionFit(joints=joints, source=source, notes=_notes(joints))


def _notes(joints: list[JointFit]) -> list[str]:
    notes = []
    for j, jf in enumerate(joints, start=1):
        g = jf.gamma
        lo, hi = jf.velocity_range
        stribeck = g[0] * (np.tanh(g[1] * jf.v) - np.tanh(g[2] * jf.v))
        total = friction_torque(jf.v, g)
        small = np.sqrt(np.mean(stribeck**2)) < 0.02 * np.sqrt(np.mean(total**2))
        unidentified = jf.unidentified
        if "gamma1" in jf.unidentified or small:
            unidentified = [n for n in unidentified if n not in NAMES[:3]]
            notes.append(
                f"joint {j}: the Stribeck term γ1(tanh γ2θ̇ − tanh γ3θ̇) vanishes in these data"
                " (γ2 = γ3 or γ1 = 0 describe them as well), so γ1, γ2, γ3 are not"
                " identifiable; the curve τ_F still is"
            )
        if unidentified:
            notes.append(
                f"joint {j}: {', '.join(unidentified)} not determined by these data (the 95 %"
                f" interval is wider than the value, or the data leave the direction free);"
                f" the data visit θ̇ in [{lo:.3g}, {hi:.3g}] rad/s only"
            )
        if lo > -1e-3 or hi < 1e-3:
            notes.append(
                f"joint {j}: the velocity never changes sign ([{lo:.3g}, {hi:.3g}] rad/s): the "
                "odd symmetry of eq. (36) is assumed, not identified"
            )
    return notes
