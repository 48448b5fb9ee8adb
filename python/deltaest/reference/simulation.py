"""Closed-loop simulation of docs/simulation.md, step for step, written for clarity.

The plant is the full model of eq. (1) with the friction of eq. (36), integrated with the torque
held over each sample by classical RK4 or by the adaptive Dormand–Prince 5(4) pair; AKF, LFDM
and AMB observe the same run side by side (with the momentum observer, the ESO and the
model-aided AKF when asked) and at most one of them compensates (eqs. 35, 37).
"""

from __future__ import annotations

import copy
import math
from dataclasses import replace
from typing import Any

import numpy as np

from .control import PdController, adaptive_gain
from .estimators import Akf, AkfDecoupled, Amb, Lfdm
from .observers import Eso, ModelAidedAkf, MomentumObserver
from .model import (
    Array,
    DeltaParams,
    FrictionParams,
    _jacobian_dot,
    as_per_joint,
    as_vector,
    forward_dynamics,
    kinematics,
    nominal_inertia,
)
from .trajectory import Trajectory, make_trajectory

MASK64 = (1 << 64) - 1


class SplitMix64:
    """SplitMix64 generator with uniforms in (0, 1] and Box–Muller normals (docs/simulation.md)."""

    def __init__(self, seed: int) -> None:
        self.state = int(seed) & MASK64
        self._spare: float | None = None

    def next_u64(self) -> int:
        """Next 64-bit output."""
        self.state = (self.state + 0x9E3779B97F4A7C15) & MASK64
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK64
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK64
        return z ^ (z >> 31)

    def uniform(self) -> float:
        """u = ((z >> 11) + 1)·2^−53 ∈ (0, 1]."""
        return ((self.next_u64() >> 11) + 1) * 2.0**-53

    def normal(self) -> float:
        """Standard normal; Box–Muller pairs r cos 2πu₂ then r sin 2πu₂, r = sqrt(−2 ln u₁)."""
        if self._spare is not None:
            n, self._spare = self._spare, None
            return n
        u1 = self.uniform()
        u2 = self.uniform()
        r = math.sqrt(-2.0 * math.log(u1))
        self._spare = r * math.sin(2.0 * math.pi * u2)
        return r * math.cos(2.0 * math.pi * u2)


# --------------------------------------------------------------------------------------------
# Configuration
# --------------------------------------------------------------------------------------------

COMPENSATE = ("none", "akf", "lfdm", "amb", "true", "momentum", "eso", "akf_model")
#: The estimators of the record: the paper's three, then the baselines (the health columns).
NAMES = ("akf", "lfdm", "amb", "momentum", "eso", "akf_model")
BASELINES = NAMES[3:]

_TOP_KEYS = {
    "duration",
    "dt",
    "substeps",
    "plant",
    "seed",
    "compensate",
    "robot",
    "model",
    "friction",
    "controller",
    "akf",
    "lfdm",
    "momentum",
    "eso",
    "akf_model_friction",
    "sensors",
    "drive",
    "trajectory",
    "faults",
}
_CONTROLLER_DEFAULTS: dict[str, Any] = {
    "kp": 25.0,
    "kd": 1.0,
    "n": 100.0,
    "e_m": 1.0,
    "k_t": 0.3,
    "fade_samples": 50,
    "torque_limit": 0.0,
    "observers": (),
}
_FAULT_DEFAULTS: dict[str, Any] = {
    "dropout_prob": 0.0,
    "nan_prob": 0.0,
    "accel_dropout_prob": 0.0,
    "stuck_encoder": (-1, 0.0, 0.0),
    "torque_limit": 0.0,
}
#: The fault draws' generator starts from the scenario seed plus this constant (mod 2⁶⁴).
FAULT_SEED_OFFSET = 0xFA0175EED
#: The health of an estimate: fresh (took this sample), held (its measurements were missing),
#: failed (failed numerically at this or an earlier sample).
FRESH, HELD, FAILED = 0, 1, 2
#: The health of a baseline the loop does not run.
OFF = 3
_SENSOR_DEFAULTS: dict[str, Any] = {
    "velocity_noise_var": 0.001,
    "accel_noise_var": 0.001,
    "encoder_counts": 0,
    "accel_bias": (0.0, 0.0, 0.0),
    "accel_cutoff_hz": 0.0,
    "accel_latency": 0,
}
_DRIVE_DEFAULTS: dict[str, Any] = {
    "delay": 0,
    "torque_noise_var": 0.0,
    "payload_change": 0.0,
    "payload_time": 0.0,
}
#: XOR-ed into the seed for the drive's torque noise (a stream of its own).
DRIVE_NOISE_STREAM = 0xD1B54A32D192ED03
_PLANT_DEFAULTS: dict[str, Any] = {
    "kind": "analytic",
    "integrator": "dormand_prince",
    "tolerance": 1e-8,
    "max_steps": 1000,
    # The multibody plant's settings: read, and only the analytic plant accepted (the reference
    # has no multibody model).
    "forearm": "lumped",
    "mujoco_substeps": 20,
    "jdot": True,
    "constraint_timeconst": 0.0,
}
INTEGRATORS = ("rk4", "dormand_prince")
_AKF_KEYS = {"r0", "q0", "p0", "x0", "e_bar0", "omega_bar0", "n_r", "n_q", "adaptive", "decoupled"}


def _section(cfg: dict[str, Any], name: str, allowed: set[str]) -> dict[str, Any]:
    sec = cfg.get(name) or {}
    if not isinstance(sec, dict):
        raise TypeError(f"config section {name!r} must be a dict, got {type(sec).__name__}")
    unknown = set(sec) - allowed
    if unknown:
        raise ValueError(f"unknown keys {sorted(unknown)} in config section {name!r}")
    return dict(sec)


class AccelerometerBand:
    """The accelerometer's bandwidth and latency: y_k = y_{k−1} + α (a_k − y_{k−1}) with
    α = 1 − exp(−2π f_c T) (f_c = 0: y = a), y_0 = a_0, and the reading at k is y_{k−d}
    (y_0 before the run's first d samples)."""

    def __init__(self, cutoff_hz: float, latency: int, dt: float) -> None:
        if not (cutoff_hz >= 0 and math.isfinite(cutoff_hz)):
            raise ValueError(f"accel_cutoff_hz must be finite and >= 0, got {cutoff_hz}")
        if not 0 <= latency <= 64:
            raise ValueError(f"accel_latency must be between 0 and 64, got {latency}")
        self.filtered = cutoff_hz > 0
        self.alpha = 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * dt)
        self.latency = latency
        self.history: list[Array] = []

    def read(self, accel: Array) -> Array:
        if not self.filtered and self.latency == 0:
            return accel
        if self.filtered and self.history:
            y = self.history[-1] + self.alpha * (accel - self.history[-1])
        else:
            y = accel
        self.history.append(y)
        k = len(self.history) - 1
        return self.history[max(k - self.latency, 0)]


def encoder(theta: Array, counts: int) -> Array:
    """Encoder reading: θ rounded to the nearest multiple of 2π/counts (half away from zero);
    counts = 0 means exact."""
    if counts == 0:
        return theta.copy()
    q = 2.0 * math.pi / counts
    x = theta / q
    return q * np.sign(x) * np.floor(np.abs(x) + 0.5)


def rk4_step(
    params: DeltaParams, friction: FrictionParams, theta: Array, dtheta: Array, tau: Array, h: float
) -> tuple[Array, Array]:
    """One classical RK4 step of length h on (θ, θ̇) with the torque held."""

    def f(th: Array, w: Array) -> Array:
        return forward_dynamics(params, th, w, tau, friction)

    k1_t, k1_w = dtheta, f(theta, dtheta)
    k2_t, k2_w = dtheta + 0.5 * h * k1_w, f(theta + 0.5 * h * k1_t, dtheta + 0.5 * h * k1_w)
    k3_t, k3_w = dtheta + 0.5 * h * k2_w, f(theta + 0.5 * h * k2_t, dtheta + 0.5 * h * k2_w)
    k4_t, k4_w = dtheta + h * k3_w, f(theta + h * k3_t, dtheta + h * k3_w)
    theta_new = theta + (h / 6.0) * (k1_t + 2.0 * k2_t + 2.0 * k3_t + k4_t)
    dtheta_new = dtheta + (h / 6.0) * (k1_w + 2.0 * k2_w + 2.0 * k3_w + k4_w)
    return theta_new, dtheta_new


class DormandPrince:
    """Adaptive Dormand–Prince 5(4) over one sample with the torque held (docs/simulation.md).

    Works on the first-order state y = (θ, θ̇) with f(y) = (θ̇, θ̈). Every sample starts with a
    fresh evaluation (the torque jumps at the boundary) and with the step the controller last
    proposed; the step that reaches the sample's end is stretched (by at most 10 %) or shortened
    to land on it exactly. Error: err = max_i |y5_i − y4_i| / (ε (1 + max(|y_i|, |y_new,i|)));
    accept when err ≤ 1; the next step is h·clip(0.9 err^(−1/5), 0.2, 5), at most h after a
    rejection; a shortened last step keeps the larger proposal for the next sample.
    """

    C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0])
    A = np.array(
        [
            [0, 0, 0, 0, 0, 0],
            [1 / 5, 0, 0, 0, 0, 0],
            [3 / 40, 9 / 40, 0, 0, 0, 0],
            [44 / 45, -56 / 15, 32 / 9, 0, 0, 0],
            [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0, 0],
            [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0],
            [35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84],
        ]
    )
    B5 = np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0])
    B4 = np.array([5179 / 57600, 0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40])

    def __init__(self, tolerance: float = 1e-8, max_steps: int = 1000) -> None:
        if not (math.isfinite(tolerance) and 16 * np.finfo(float).eps <= tolerance < 1.0):
            raise ValueError(
                "plant.tolerance must be finite, at least 16 machine epsilons and below 1, "
                f"got {tolerance!r}"
            )
        if max_steps < 1:
            raise ValueError(f"plant.max_steps must be at least 1, got {max_steps}")
        self.tolerance = float(tolerance)
        self.max_steps = int(max_steps)
        self.h = 0.0  # the step proposed for the next sample (0: none yet)
        self.evaluations = self.accepted = self.rejected = 0

    def advance(self, f: Any, y: Array, T: float) -> Array:
        """y = (θ, θ̇) after one sample of length T; f(y) -> dy/dt."""

        def rhs(y_: Array) -> Array:
            self.evaluations += 1
            return f(y_)

        k = np.zeros((7, y.size))
        k[0] = rhs(y)
        h = self.h if 0.0 < self.h < T else T
        t, rejected_last = 0.0, False
        for _ in range(self.max_steps):
            last = T - t <= 1.1 * h
            s = T - t if last else h
            for i in range(1, 7):
                k[i] = rhs(y + s * (self.A[i, :i] @ k[:i]))
            y5 = y + s * (self.B5 @ k)  # = the argument of the seventh stage (FSAL)
            y4 = y + s * (self.B4 @ k)
            scale = self.tolerance * (1.0 + np.maximum(np.abs(y), np.abs(y5)))
            err = float(np.max(np.abs(y5 - y4) / scale))
            if not math.isfinite(err):
                raise FloatingPointError("Dormand–Prince error estimate is not finite")
            grow = 1.0 if rejected_last else 5.0
            fac = min(grow, max(0.2, 0.9 * err**-0.2)) if err > 0.0 else grow
            if err <= 1.0:
                self.accepted += 1
                y, k[0] = y5, k[6]
                rejected_last = False
                if last:
                    self.h = min(max(h, s * fac) if s < h else s * fac, T)
                    return y
                t += s
                h = s * fac
            else:
                self.rejected += 1
                rejected_last = True
                h = s * fac
        raise FloatingPointError(f"Dormand–Prince needs more than {self.max_steps} steps")


# --------------------------------------------------------------------------------------------
# Faults (docs/simulation.md, "Faults") and the controller's answer (docs/realtime.md, "Faults")
# --------------------------------------------------------------------------------------------


def _limits(values: Any, name: str) -> Array:
    """A per-joint torque limit: 0 or inf means none (returned as inf)."""
    lim = as_per_joint(values, name)
    if np.any(np.isnan(lim)) or np.any(lim < 0.0):
        raise ValueError(f"{name} must be non-negative (0 or inf = none), got {lim}")
    return np.where(lim == 0.0, math.inf, lim)


class Faults:
    """The fault injector: its own SplitMix64 stream (seed + FAULT_SEED_OFFSET), eleven uniforms
    a sample (dropout, the nine channels θ, θ̇, a for NaN, the accelerometer dropout), a fault of
    probability p hitting when u < p; the stuck encoder freezes a joint's reading over
    [start, stop) at the reading of the last sample before start."""

    def __init__(self, cfg: dict[str, Any], seed: int) -> None:
        for key in ("dropout_prob", "nan_prob", "accel_dropout_prob"):
            p = float(cfg[key])
            if not 0.0 <= p <= 1.0:
                raise ValueError(f"faults.{key} must be a probability in [0, 1], got {p!r}")
        self.p_drop = float(cfg["dropout_prob"])
        self.p_nan = float(cfg["nan_prob"])
        self.p_accel = float(cfg["accel_dropout_prob"])
        joint, start, stop = cfg["stuck_encoder"]
        self.joint, self.start, self.stop = int(joint), float(start), float(stop)
        if self.joint not in (-1, 0, 1, 2):
            raise ValueError(f"faults.stuck_encoder joint must be 0, 1, 2 or -1, got {joint!r}")
        self.limit = _limits(cfg["torque_limit"], "faults.torque_limit")
        self.rng = SplitMix64((int(seed) + FAULT_SEED_OFFSET) & MASK64)
        self.frozen: float | None = None
        self.counts = dict.fromkeys(
            ("dropped", "nan_channels", "accel_dropped", "stuck", "saturated"), 0
        )

    def measure(
        self, t: float, theta: Array, dtheta: Array, accel: Array
    ) -> tuple[bool, Array, Array, Array]:
        """(valid, θ_m, θ̇_m, a_m) of sample t after the faults."""
        theta, dtheta, accel = theta.copy(), dtheta.copy(), accel.copy()
        if self.joint >= 0:
            if t < self.start or self.frozen is None:
                self.frozen = float(theta[self.joint])
            if self.start <= t < self.stop:
                theta[self.joint] = self.frozen
                self.counts["stuck"] += 1
        u = [self.rng.uniform() for _ in range(11)]
        if u[0] < self.p_drop:
            self.counts["dropped"] += 1
            nan = np.full(3, math.nan)
            return False, nan, nan.copy(), nan.copy()
        channels = np.concatenate([theta, dtheta, accel])
        hit = np.array(u[1:10]) < self.p_nan
        channels[hit] = math.nan
        self.counts["nan_channels"] += int(hit.sum())
        theta, dtheta, accel = channels[:3], channels[3:6], channels[6:]
        if u[10] < self.p_accel:
            accel = np.full(3, math.nan)
            self.counts["accel_dropped"] += 1
        return True, theta, dtheta, accel

    def drive(self, tau: Array) -> Array:
        """The torque the saturated drives deliver."""
        out = np.clip(tau, -self.limit, self.limit)
        self.counts["saturated"] += int(np.any(out != tau))
        return out


def _attempt(estimator: Any, call: Any) -> tuple[bool, Array | None]:
    """(True, ``call()``), or (False, None) with ``estimator`` put back as it was when the call
    raises or leaves anything of the estimator's state non-finite (it has failed). An overflow
    inside the call is no warning: its inf or NaN in the state is the failure."""
    saved = copy.deepcopy(estimator.__dict__)
    try:
        with np.errstate(over="ignore", invalid="ignore"):
            out = call()
        ok = bool(np.all(np.isfinite(out))) and all(
            np.all(np.isfinite(np.asarray(v, dtype=np.float64)))
            for v in _numbers(estimator.__dict__)
        )
    except (ValueError, FloatingPointError, np.linalg.LinAlgError):
        ok, out = False, None
    if not ok:
        estimator.__dict__.clear()
        estimator.__dict__.update(saved)
        return False, None
    return True, out


def _numbers(state: Any) -> list[Any]:
    """The arrays and floats in an estimator's state (tuples and lists searched too)."""
    if isinstance(state, dict):
        return [x for v in state.values() for x in _numbers(v)]
    if isinstance(state, (tuple, list)):
        return [x for v in state for x in _numbers(v)]
    if isinstance(state, (np.ndarray, float)):
        return [state]
    return []


# --------------------------------------------------------------------------------------------
# The loop
# --------------------------------------------------------------------------------------------

RESULT_KEYS = (
    "t",
    "theta",
    "theta_d",
    "dtheta",
    "tau",
    "zeta",
    "zeta_hat_akf",
    "zeta_hat_lfdm",
    "zeta_hat_amb",
    "lam",
    "p",
    "p_d",
    "theta_m",
    "dtheta_m",
    "accel_m",
    "health",
)


def simulate(cfg: dict[str, Any] | None = None) -> dict[str, Array]:
    """Run the closed loop of docs/simulation.md and return the record.

    ``cfg`` keys (all optional): duration (10 s), dt (1e-3 s), substeps (100: RK4 steps per
    sample, RK4 only), plant ({integrator="dormand_prince" | "rk4", tolerance=1e-8,
    max_steps=1000}),
    seed (1),
    compensate ("none" | "akf" | "lfdm" | "amb" | "true" | "momentum" | "eso" | "akf_model"),
    akf_model_friction (True: the model-aided AKF knows the [friction] model), robot ({DeltaParams fields}: the
    plant), model ({DeltaParams fields}: the controller's model, the plant's values where not
    given; without it the model is the plant),
    friction ({FrictionParams fields}), controller ({kp, kd, n, e_m, k_t}),
    akf ({Akf arguments except dt/inertia, plus decoupled=False}), lfdm ({sigma}),
    momentum ({gain}), eso ({bandwidth}),
    sensors ({velocity_noise_var=0.001, accel_noise_var=0.001, encoder_counts=0,
    accel_bias=[0, 0, 0], accel_cutoff_hz=0, accel_latency=0}), drive ({delay=0,
    torque_noise_var=0, payload_change=0, payload_time=0}), trajectory ({kind="paper", ...} see
    ``make_trajectory``), faults ({dropout_prob=0, nan_prob=0, accel_dropout_prob=0,
    stuck_encoder=(-1, 0, 0), torque_limit=0}: docs/simulation.md "Faults"); controller also
    takes fade_samples (50) and torque_limit (0 = none), the fault policy of docs/realtime.md
    "Faults", and observers (()): the baselines run beside the paper's three.

    Returns float64 arrays: ``t`` (n) and, each (n, 3), ``theta`` (true θ), ``theta_d``,
    ``dtheta`` (true θ̇), ``tau`` (torque applied from t_k on), ``zeta`` (true ζ, eq. 2),
    ``zeta_hat_akf``, ``zeta_hat_lfdm``, ``zeta_hat_amb``, ``lam`` (eq. 35), ``p`` (FK(θ)),
    ``p_d``, ``theta_m``, ``dtheta_m``, ``accel_m`` (what the loop saw, NaN where missing),
    ``health`` (n, 6) int8 (0 fresh, 1 held, 2 failed, 3 off; columns :data:`NAMES`), and
    ``zeta_hat_momentum``, ``zeta_hat_eso``, ``zeta_hat_akf_model`` for the baselines that run
    (``controller.observers`` names them, or they compensate); n =
    round(duration/dt), t_k = k·dt. Besides: ``failures`` (estimator name → the sample at which
    it failed) and ``fault_counts`` (what the injector did).
    """
    cfg = dict(cfg or {})
    unknown = set(cfg) - _TOP_KEYS
    if unknown:
        raise ValueError(f"unknown config keys {sorted(unknown)}")
    duration = float(cfg.get("duration", 10.0))
    dt = float(cfg.get("dt", 1e-3))
    substeps = int(cfg.get("substeps", 100))
    seed = int(cfg.get("seed", 1))
    compensate = cfg.get("compensate", "none")
    if not (math.isfinite(duration) and duration > 0.0):
        raise ValueError(f"duration must be finite and positive, got {duration!r}")
    if not (math.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt must be finite and positive, got {dt!r}")
    if substeps < 1:
        raise ValueError(f"substeps must be at least 1, got {substeps}")
    if compensate not in COMPENSATE:
        raise ValueError(f"compensate must be one of {COMPENSATE}, got {compensate!r}")

    robot_keys = set(DeltaParams.__dataclass_fields__)
    robot_cfg = _section(cfg, "robot", robot_keys)
    params = DeltaParams(**robot_cfg)  # the plant
    # The controller's model: θ_d, the AMB's kinematics, Ī of the estimators and of ζ (eq. 2).
    model = (
        DeltaParams(**{**robot_cfg, **_section(cfg, "model", robot_keys)})
        if "model" in cfg
        else params
    )
    friction = FrictionParams(**_section(cfg, "friction", set(FrictionParams.__dataclass_fields__)))
    ctrl = {**_CONTROLLER_DEFAULTS, **_section(cfg, "controller", set(_CONTROLLER_DEFAULTS))}
    sens = {**_SENSOR_DEFAULTS, **_section(cfg, "sensors", set(_SENSOR_DEFAULTS))}
    faults = Faults({**_FAULT_DEFAULTS, **_section(cfg, "faults", set(_FAULT_DEFAULTS))}, seed)
    fade = int(ctrl["fade_samples"])
    if fade < 1:
        raise ValueError(f"controller.fade_samples must be at least 1, got {fade}")
    tau_limit = _limits(ctrl["torque_limit"], "controller.torque_limit")
    plant_cfg = {**_PLANT_DEFAULTS, **_section(cfg, "plant", set(_PLANT_DEFAULTS))}
    drive = {**_DRIVE_DEFAULTS, **_section(cfg, "drive", set(_DRIVE_DEFAULTS))}
    delay = int(drive["delay"])
    if not 0 <= delay <= 64:
        raise ValueError(f"drive.delay must be between 0 and 64, got {delay}")
    sigma_tau = math.sqrt(float(drive["torque_noise_var"]))
    payload_change, payload_time = float(drive["payload_change"]), float(drive["payload_time"])
    params_after = replace(params, mp=params.mp + payload_change)
    if plant_cfg["kind"] != "analytic":
        raise ValueError(
            f"plant.kind = {plant_cfg['kind']!r}: the reference simulates the analytic plant only"
        )
    if plant_cfg["integrator"] not in INTEGRATORS:
        raise ValueError(
            f"plant.integrator must be one of {INTEGRATORS}, got {plant_cfg['integrator']!r}"
        )
    dopri = (
        DormandPrince(float(plant_cfg["tolerance"]), int(plant_cfg["max_steps"]))
        if plant_cfg["integrator"] == "dormand_prince"
        else None
    )
    akf_cfg = _section(cfg, "akf", _AKF_KEYS)
    lfdm_cfg = _section(cfg, "lfdm", {"sigma"})
    traj_cfg = cfg.get("trajectory") or {}
    if not isinstance(traj_cfg, dict):
        raise TypeError("config section 'trajectory' must be a dict")

    inertia = nominal_inertia(model)
    traj: Trajectory = make_trajectory(model, traj_cfg)
    pd = PdController(ctrl["kp"], ctrl["kd"], ctrl["n"], dt)
    e_m = as_per_joint(ctrl["e_m"], "e_m", positive=True)
    k_t = as_per_joint(ctrl["k_t"], "k_t", positive=True)
    decoupled = bool(akf_cfg.pop("decoupled", False))
    akf = (AkfDecoupled if decoupled else Akf)(dt=dt, inertia=inertia, **akf_cfg)
    lfdm = Lfdm(dt=dt, inertia=inertia, **lfdm_cfg)
    amb = Amb(model)
    observers = ctrl["observers"]
    if isinstance(observers, str) or any(name not in BASELINES for name in observers):
        raise ValueError(
            f"controller.observers must be a list among {BASELINES}, got {observers!r}"
        )
    # The baselines run when named or when they compensate, after the paper's three.
    running = tuple(
        name for name in NAMES if name in NAMES[:3] or name in observers or name == compensate
    )
    if decoupled and "akf_model" in running:
        raise ValueError("akf.decoupled must be false when the model-aided AKF runs")
    momentum = MomentumObserver(model, **_section(cfg, "momentum", {"gain"}), dt=dt)
    eso = Eso(**_section(cfg, "eso", {"bandwidth"}), inertia=inertia, dt=dt)
    known_friction = friction if bool(cfg.get("akf_model_friction", True)) else None
    akf_model = ModelAidedAkf(model, known_friction, dt=dt, **akf_cfg)
    sigma_v = math.sqrt(float(sens["velocity_noise_var"]))
    sigma_a = math.sqrt(float(sens["accel_noise_var"]))
    counts = int(sens["encoder_counts"])
    if counts < 0:
        raise ValueError(f"encoder_counts must be >= 0, got {counts}")
    bias = as_vector(sens["accel_bias"], 3, "accel_bias")
    accel_sensor = AccelerometerBand(
        float(sens["accel_cutoff_hz"]), int(sens["accel_latency"]), dt
    )
    rng = SplitMix64(seed)

    n = round(duration / dt)
    h = dt / substeps
    rec: dict[str, Any] = {key: np.zeros((n, 3)) for key in RESULT_KEYS if key != "t"}
    rec["t"] = np.arange(n) * dt

    theta = traj.initial_theta()
    dtheta = np.zeros(3)  # the robot starts at rest
    tau_prev = np.zeros(3)
    theta_m_prev = encoder(theta, counts)
    rec["health"] = np.full((n, len(NAMES)), OFF, dtype=np.int8)
    health = {name: FRESH if name in running else OFF for name in NAMES}
    held = {name: np.zeros(3) for name in NAMES}
    held["akf"] = akf.zeta_hat
    for name in running[3:]:
        rec[f"zeta_hat_{name}"] = np.zeros((n, 3))
    failures: dict[str, int] = {}
    level = fade  # the fade weight is level / fade_samples
    theta_used = akf.x[:3].copy()

    drive_rng = SplitMix64(seed ^ DRIVE_NOISE_STREAM)
    commands: list[Array] = []  # every command so far: the delay line

    for k in range(n):
        t_k = k * dt
        # The drive: the command of d samples ago (the first one before that) plus noise, then
        # the drives' saturation (docs/simulation.md, "Drive effects").
        applied = tau_prev
        if k > 0 and (delay > 0 or sigma_tau > 0):
            commands.append(tau_prev)
            applied = commands[max(len(commands) - 1 - delay, 0)]
            if sigma_tau > 0:
                applied = applied + sigma_tau * np.array([drive_rng.normal() for _ in range(3)])
        applied = faults.drive(applied)
        if k > 0:  # plant over [t_{k−1}, t_k], the delivered torque held (zero-order hold)
            if dopri is None:
                for _ in range(substeps):
                    theta, dtheta = rk4_step(params, friction, theta, dtheta, applied, h)
            else:
                y = dopri.advance(
                    lambda y_, tau=applied: np.concatenate(
                        [y_[3:], forward_dynamics(params, y_[:3], y_[3:], tau, friction)]
                    ),
                    np.concatenate([theta, dtheta]),
                    dt,
                )
                theta, dtheta = y[:3], y[3:]
        if payload_change != 0.0 and t_k >= payload_time:  # the payload changes from t_k on
            params, payload_change = params_after, 0.0
        ddtheta = forward_dynamics(params, theta, dtheta, applied, friction)
        # True ζ, eq. (2), with the model's Ī, against the torque the estimators are given.
        zeta = tau_prev - inertia * ddtheta

        noise = np.array([rng.normal() for _ in range(6)])
        theta_m = encoder(theta, counts)
        dtheta_m = (theta_m - theta_m_prev) / dt + sigma_v * noise[:3]
        theta_m_prev = theta_m
        kin = kinematics(params, theta)
        accel = kin.jac @ ddtheta + _jacobian_dot(kin, dtheta) @ dtheta
        accel_m = accel_sensor.read(accel) + bias + sigma_a * noise[3:]

        valid, theta_m, dtheta_m, accel_m = faults.measure(t_k, theta_m, dtheta_m, accel_m)

        # Each estimator that has not failed takes the sample if its inputs are all finite;
        # otherwise the AKF predicts only and the LFDM and the AMB keep their estimate.
        has_z = valid and bool(np.all(np.isfinite(np.concatenate([theta_m, dtheta_m]))))
        has_v = valid and bool(np.all(np.isfinite(dtheta_m)))
        has_t = valid and bool(np.all(np.isfinite(theta_m)))
        has_a = has_z and bool(np.all(np.isfinite(accel_m)))
        wanted = {
            "akf": (
                has_z,
                (lambda: akf.step(np.concatenate([theta_m, dtheta_m]), tau_prev))
                if has_z
                else (lambda: akf.predict(tau_prev)),
                akf,
            ),
            "lfdm": (has_v, lambda: lfdm.step(dtheta_m, tau_prev), lfdm),
            "amb": (has_a, lambda: amb.step(theta_m, dtheta_m, accel_m, tau_prev), amb),
            # The baselines: the momentum observer holds (and restarts its momentum difference),
            # the ESO (θ only) and the model-aided AKF predict only.
            "momentum": (
                has_z,
                (lambda: momentum.step(theta_m, dtheta_m, tau_prev))
                if has_z
                else momentum.skip,
                momentum,
            ),
            "eso": (
                has_t,
                (lambda: eso.step(theta_m, tau_prev)) if has_t else (lambda: eso.predict(tau_prev)),
                eso,
            ),
            "akf_model": (
                has_z,
                (lambda: akf_model.step(np.concatenate([theta_m, dtheta_m]), tau_prev))
                if has_z
                else (lambda: akf_model.predict(tau_prev)),
                akf_model,
            ),
        }
        for name, (fresh, call, est) in wanted.items():
            if health[name] in (FAILED, OFF):
                continue
            if name in ("akf", "momentum", "eso", "akf_model") or fresh:
                ok, out = _attempt(est, call)
                if not ok:
                    health[name] = FAILED
                    failures[name] = k
                    continue
                held[name] = out
            health[name] = FRESH if fresh else HELD
        z_akf, z_lfdm, z_amb = held["akf"], held["lfdm"], held["amb"]

        # The angles the PD acts on: the measured ones where finite, else the AKF's prediction
        # (the last angles used, once the AKF has failed).
        theta_pd = theta_m.copy()
        for j in range(3):
            if not (valid and math.isfinite(theta_m[j])):
                theta_pd[j] = akf.x[j] if health["akf"] != FAILED else theta_used[j]
        theta_used = theta_pd
        theta_d, _, _ = traj(t_k)
        e = theta_d - theta_pd
        lam = adaptive_gain(e, e_m, k_t)
        comp = {"none": np.zeros(3), "true": zeta, **held}
        if compensate in NAMES:
            level = min(level + 1, fade) if health[compensate] == FRESH else max(level - 1, 0)
        tau = pd.step(e) + lam * (level / fade) * comp[compensate]
        tau = np.clip(tau, -tau_limit, tau_limit)
        for i, name in enumerate(NAMES):
            rec["health"][k, i] = health[name]
        for name in running[3:]:
            rec[f"zeta_hat_{name}"][k] = held[name]

        rec["theta"][k] = theta
        rec["theta_d"][k] = theta_d
        rec["dtheta"][k] = dtheta
        rec["tau"][k] = tau
        rec["zeta"][k] = zeta
        rec["zeta_hat_akf"][k] = z_akf
        rec["zeta_hat_lfdm"][k] = z_lfdm
        rec["zeta_hat_amb"][k] = z_amb
        rec["lam"][k] = lam
        rec["p"][k] = kin.p
        rec["p_d"][k] = traj.task(t_k)[0]
        rec["theta_m"][k] = theta_m
        rec["dtheta_m"][k] = dtheta_m
        rec["accel_m"][k] = accel_m
        tau_prev = tau
    rec["failures"] = failures
    rec["fault_counts"] = faults.counts
    return rec


def mse(result: dict[str, Array], name: str) -> Array:
    """MSE(j) = (1/n) Σ_i (ζ_i(j) − ζ̂_i(j))² per joint over all samples (eq. 38).

    ``name`` is "akf", "lfdm" or "amb" (or a full key such as "zeta_hat_akf").
    """
    key = name if name.startswith("zeta_hat_") else f"zeta_hat_{name}"
    if key not in result:
        raise ValueError(f"no estimate {key!r} in the result")
    return np.mean((result["zeta"] - result[key]) ** 2, axis=0)
