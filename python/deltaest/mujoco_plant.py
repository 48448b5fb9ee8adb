"""The multibody plant: the Delta robot as a MuJoCo model with its closed chains.

``[plant] kind = "mujoco"`` runs the closed loop of :func:`deltaest.simulate` on this plant
instead of the analytic model of eq. (1) (docs/simulation.md, "The multibody plant"). The C++
loop (sensors, faults, drive, controller, estimators, record) is the same; it calls the plant
through :class:`deltaest._core.ExternalPlant`.

The model (generated MJCF, :func:`model_xml`), per chain i at φ_i = 0°, 120°, 240°:

- the arm, a uniform rod of mass m_a and length L_a on a hinge at f·u_i about v_i (angle θ_i,
  docs/conventions.md), with the reflected motor inertia k_G² I_m as the hinge's armature and the
  elbow mass m_e at its end;
- the forearm, a rigid body on a universal joint at the elbow (a hinge about v_i, then one about
  the arm's axis), of mass m_b: ``forearm = "lumped"`` puts 2/3 of it at the elbow and 1/3 at
  the platform end (a rod with two end masses, which is exactly what eq. (1) assumes);
  ``"uniform"`` spreads it evenly along the rod (centre of mass at L_b/2, inertia m_b L_b²/12);
- a ``connect`` equality between the forearm's end and the platform's attachment point
  p + r·u_i: the closed chain;

and the platform of mass m_p on three slide joints (it only translates). The joint friction of
eq. (36) acts at the three hinges, evaluated at every integration stage. The state is
integrated by classical RK4 (``mujoco_substeps`` equal steps per sample) on MuJoCo's forward
dynamics; the constraints are as stiff as MuJoCo allows (impedance 0.9999, time constant
``constraint_timeconst``, by default two RK4 steps).

The J̇·q̇ term of the constraint acceleration, J q̈ + J̇ q̇ = 0: MuJoCo 3.7 and later compute
it for connect constraints; older versions leave it out, and the plant adds it to the
constraints' reference acceleration itself. Which applies is measured on the model when the
plant is built (:attr:`MujocoPlant.mujoco_adds_jdot`). ``jdot = false`` takes the term out, to
measure what it is worth.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from . import _core
from .errors import Error

#: MuJoCo's largest constraint impedance: the hardest constraint it solves.
IMPEDANCE = 0.9999
#: Inertia given to directions a body has none in (a rod about its own axis) [kg·m²]; MuJoCo
#: needs every principal inertia positive. Its kinetic energy is below 1e-12 J here.
NEGLIGIBLE_INERTIA = 1e-12
#: Rotational inertia of the platform, which never rotates (three slide joints) [kg·m²].
PLATFORM_INERTIA = 1e-6

_HINGES = np.array([0, 3, 6])  # qpos/qvel index of θ_i: each chain is (θ_i, α_i, β_i)
_PLATFORM = np.array([9, 10, 11])  # qpos/qvel index of the platform position


def import_mujoco() -> Any:
    """The ``mujoco`` module, or :class:`Error` saying how to install it."""
    try:
        import mujoco
    except ImportError as exc:
        raise Error(
            f"plant.kind = mujoco needs the MuJoCo package ({exc}): "
            "install deltaest[mujoco] (pip install 'deltaest[mujoco]')",
            "plant.kind",
        ) from None
    return mujoco


def _num(x: float) -> str:
    return repr(float(x))


def _chain_axes(i: int) -> tuple[np.ndarray, np.ndarray]:
    phi = 2 * math.pi / 3 * i
    u = np.array([math.cos(phi), math.sin(phi), 0.0])
    return u, np.array([-u[1], u[0], 0.0])


def forearm_inertia(params: _core.DeltaParams, forearm: str) -> tuple[float, float]:
    """Centre of mass (distance from the elbow) [m] and inertia about it, perpendicular to the
    rod [kg·m²], of one forearm of mass m_b and length L_b."""
    mb, lb = params.mb, params.lb
    if forearm == "lumped":  # 2 m_b/3 at the elbow, m_b/3 at the platform end
        return lb / 3, 2 * mb / 3 * (lb / 3) ** 2 + mb / 3 * (2 * lb / 3) ** 2
    if forearm == "uniform":
        return lb / 2, mb * lb**2 / 12
    raise Error(f"plant.forearm must be lumped or uniform, got {forearm!r}", "plant.forearm")


def model_xml(
    params: _core.DeltaParams, forearm: str = "lumped", timestep: float = 1e-4,
    timeconst: float = 2e-4,
) -> str:
    """The MJCF of the Delta robot `params` (docs/simulation.md, "The multibody plant"):
    arms on hinges ``theta0..2``, forearms on universal joints ``alpha_i``, ``beta_i``, the
    platform on slides ``px, py, pz``, connected by equalities at the sites ``tip_i`` and
    ``attach_i``. At qpos = 0 the chains are not assembled: :meth:`MujocoPlant.set_state` puts
    them together."""
    com, inertia = forearm_inertia(params, forearm)
    la, lb, tiny = params.la, params.lb, NEGLIGIBLE_INERTIA
    arm_inertia = params.ma * la**2 / 12  # uniform rod about its centre, across the rod
    chains, attach, equality = [], [], []
    for i in range(3):
        u, _ = _chain_axes(i)
        phi = 2 * math.pi / 3 * i
        chains.append(f"""
    <body name="arm{i}" pos="{_num(params.f * u[0])} {_num(params.f * u[1])} 0"
          quat="{_num(math.cos(phi / 2))} 0 0 {_num(math.sin(phi / 2))}">
      <joint name="theta{i}" type="hinge" axis="0 1 0" armature="{_num(params.kg**2 * params.im)}"/>
      <inertial pos="{_num(la / 2)} 0 0" mass="{_num(params.ma)}"
                diaginertia="{tiny} {_num(arm_inertia)} {_num(arm_inertia)}"/>
      <body name="elbow{i}" pos="{_num(la)} 0 0">
        <inertial pos="0 0 0" mass="{_num(params.me)}" diaginertia="{tiny} {tiny} {tiny}"/>
      </body>
      <body name="forearm{i}" pos="{_num(la)} 0 0">
        <joint name="alpha{i}" type="hinge" axis="0 1 0"/>
        <joint name="beta{i}" type="hinge" axis="1 0 0"/>
        <inertial pos="0 0 {_num(-com)}" mass="{_num(params.mb)}"
                  diaginertia="{_num(inertia)} {_num(inertia)} {tiny}"/>
        <site name="tip{i}" pos="0 0 {_num(-lb)}"/>
      </body>
    </body>""")
        x, y = _num(params.r * u[0]), _num(params.r * u[1])
        attach.append(f'\n      <site name="attach{i}" pos="{x} {y} 0"/>')
        equality.append(
            f'\n    <connect site1="tip{i}" site2="attach{i}" solref="{_num(timeconst)} 1" '
            f'solimp="{IMPEDANCE} {IMPEDANCE} 0.001"/>'
        )
    p = PLATFORM_INERTIA
    return f"""<mujoco model="delta">
  <option timestep="{_num(timestep)}" gravity="0 0 {_num(-params.g)}">
    <flag contact="disable" warmstart="disable"/>
  </option>
  <worldbody>{"".join(chains)}
    <body name="platform">
      <joint name="px" type="slide" axis="1 0 0"/>
      <joint name="py" type="slide" axis="0 1 0"/>
      <joint name="pz" type="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="{_num(params.mp)}" diaginertia="{p} {p} {p}"/>{"".join(attach)}
    </body>
  </worldbody>
  <equality>{"".join(equality)}
  </equality>
</mujoco>
"""


def rk4(
    accel: Any, q: np.ndarray, v: np.ndarray, h: float, steps: int
) -> tuple[np.ndarray, np.ndarray]:
    """`steps` classical RK4 steps of length `h` of q̈ = accel(q, q̇): the rule of the analytic
    plant (rk4_interval, simulation/integrator.hpp)."""
    for _ in range(steps):
        a1 = accel(q, v)
        v2 = v + (h / 2) * a1
        a2 = accel(q + (h / 2) * v, v2)
        v3 = v + (h / 2) * a2
        a3 = accel(q + (h / 2) * v2, v3)
        v4 = v + h * a3
        a4 = accel(q + h * v3, v4)
        q = q + (h / 6) * (v + 2 * v2 + 2 * v3 + v4)
        v = v + (h / 6) * (a1 + 2 * a2 + 2 * a3 + a4)
    return q, v


def analytic_angles(
    theta0: Any, taus: np.ndarray, dt: float, substeps: int,
    robot: _core.DeltaRobot | None = None, friction: _core.Friction | None = None,
) -> np.ndarray:
    """θ at t = 0, T, …, nT of eq. (1) with the friction of eq. (36), at rest at `theta0`, under
    the torques `taus` (n, 3) held one sample each, by the RK4 steps of :class:`MujocoPlant`
    (`substeps` per sample): what the lumped plant is compared with, step for step."""
    robot = robot if robot is not None else _core.DeltaRobot()
    friction = friction if friction is not None else _core.Friction()
    th, w = np.array(theta0, dtype=np.float64).reshape(3), np.zeros(3)
    out = [th.copy()]
    for u in np.asarray(taus, dtype=np.float64):
        th, w = rk4(lambda t, v, u=u: robot.forward_dynamics(t, v, u, friction), th, w,
                    dt / substeps, substeps)
        out.append(th.copy())
    return np.array(out)


class MujocoPlant(_core.ExternalPlant):
    """The Delta robot `robot` with the joint friction `friction` as a MuJoCo multibody plant,
    stepped one sample `dt` [s] at a time with the torque held, as set by `config` (the
    multibody fields of :class:`deltaest.PlantConfig`: forearm, mujoco_substeps, jdot,
    constraint_timeconst). simulate() drives it through :class:`deltaest._core.ExternalPlant`;
    it can also be stepped by hand: :meth:`set_state`, :meth:`step`, :meth:`sample`.
    """

    def __init__(
        self,
        robot: _core.DeltaParams | None = None,
        friction: _core.FrictionParams | None = None,
        dt: float = 1e-3,
        config: _core.PlantConfig | None = None,
    ) -> None:
        super().__init__()
        mujoco = import_mujoco()
        self._mj = mujoco
        self.params = robot if robot is not None else _core.DeltaParams()
        self.config = config if config is not None else _core.PlantConfig(kind="mujoco")
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise Error(f"dt must be finite and positive, got {dt!r}", "dt")
        self.dt = float(dt)
        self.substeps = int(self.config.mujoco_substeps)
        self.h = self.dt / self.substeps
        timeconst = float(self.config.constraint_timeconst) or 2 * self.h
        self.robot = _core.DeltaRobot(self.params)  # the kinematics that assemble the chains
        self.friction = _core.Friction(friction if friction is not None else _core.FrictionParams())
        self.xml = model_xml(self.params, str(self.config.forearm), self.h, timeconst)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._platform_body = m.body("platform").id
        self._tips = [(m.site(f"tip{i}").id, m.body(f"forearm{i}").id) for i in range(3)]
        self._attach = [m.site(f"attach{i}").id for i in range(3)]
        self._jac = np.zeros((3, m.nv))
        self._jac2 = np.zeros((3, m.nv))
        self._q = np.zeros(m.nq)
        self._v = np.zeros(m.nv)
        self._evaluations = 0
        self._steps = 0
        self.set_state(np.zeros(3), np.zeros(3))
        #: Whether this MuJoCo computes J̇ q̇ for the connect constraints itself (3.7 and later).
        self.mujoco_adds_jdot = self._probe_jdot()
        # The term is wanted and MuJoCo adds it, or unwanted and it does not: mj_forward as is.
        self._adjust = 0.0 if self.config.jdot == self.mujoco_adds_jdot else (
            -1.0 if self.config.jdot else 1.0)

    # ---- the ExternalPlant interface ---------------------------------------------------------

    def set_state(self, theta: Any, dtheta: Any) -> None:
        """The chains assembled at joint angles `theta` [rad] (the forward kinematics of
        docs/conventions.md), moving with joint velocities `dtheta` [rad/s]."""
        theta = np.asarray(theta, dtype=np.float64).reshape(3)
        dtheta = np.asarray(dtheta, dtype=np.float64).reshape(3)
        q = self._assemble(theta)
        v = self._velocities(q, dtheta)
        self._q, self._v = q, v

    def step(self, tau: Any) -> None:
        """Advances one sample under the joint torque `tau` [N·m], held: `mujoco_substeps`
        classical RK4 steps."""
        tau = np.asarray(tau, dtype=np.float64).reshape(3)
        q, v = rk4(lambda q, v: self._acceleration(q, v, tau), self._q, self._v, self.h,
                   self.substeps)
        self._evaluations += 4 * self.substeps
        self._steps += self.substeps
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            raise Error(
                f"the MuJoCo plant diverged (theta = {self._q[_HINGES]}); try more "
                "plant.mujoco_substeps",
                "plant.mujoco_substeps",
                _core.Status.NUMERICAL_FAILURE,
            )
        self._q, self._v = q, v

    def set_robot(self, params: _core.DeltaParams) -> None:
        """The payload change of [drive]: only m_p may differ from the robot being simulated."""
        for key in type(params)._fields:
            if key != "mp" and getattr(params, key) != getattr(self.params, key):
                raise Error(
                    f"the MuJoCo plant can change only robot.mp during a run, not robot.{key}",
                    f"robot.{key}",
                )
        self.model.body_mass[self._platform_body] = params.mp
        self.params = params

    def sample(self, tau: Any) -> tuple[np.ndarray, ...]:
        """(θ, θ̇, θ̈, p, p̈) now, θ̈ and the platform acceleration p̈ [m/s²] under the torque
        `tau` held over the interval that ends now."""
        a = self._acceleration(self._q, self._v, np.asarray(tau, dtype=np.float64).reshape(3))
        q, v = self._q, self._v
        return q[_HINGES].copy(), v[_HINGES].copy(), a[_HINGES], q[_PLATFORM].copy(), a[_PLATFORM]

    def stats(self) -> tuple[int, int, int]:
        """(model evaluations, RK4 steps, 0 rejected steps) since the plant was built."""
        return self._evaluations, self._steps, 0

    # ---- what a test or a study reads ---------------------------------------------------------

    @property
    def theta(self) -> np.ndarray:
        return self._q[_HINGES].copy()

    @property
    def dtheta(self) -> np.ndarray:
        return self._v[_HINGES].copy()

    @property
    def qpos(self) -> np.ndarray:
        """MuJoCo's generalized coordinates (θ_i, α_i, β_i per chain, then p)."""
        return self._q.copy()

    @property
    def qvel(self) -> np.ndarray:
        return self._v.copy()

    def constraint_violation(self) -> float:
        """Largest distance between a forearm's end and its attachment point now [m]."""
        self._load(self._q, self._v)
        self._mj.mj_kinematics(self.model, self.data)
        return self._gap()

    def energy(self) -> float:
        """Kinetic plus gravitational potential energy now, by MuJoCo [J]."""
        mj, m, d = self._mj, self.model, self.data
        self._load(self._q, self._v)
        mj.mj_fwdPosition(m, d)
        mj.mj_energyPos(m, d)
        mj.mj_energyVel(m, d)
        return float(d.energy[0] + d.energy[1])

    def holding_torque(self) -> np.ndarray:
        """The joint torque [N·m] that holds the robot at rest in its current pose, from
        MuJoCo's gravity forces and constraint Jacobian: B τ + Jᵀ λ = g(q) solved for τ and
        the constraint forces λ (B picks the hinges)."""
        mj, m, d = self._mj, self.model, self.data
        self._load(self._q, np.zeros(m.nv))
        mj.mj_fwdPosition(m, d)
        mj.mj_fwdVelocity(m, d)  # qfrc_bias at rest: gravity alone
        A = np.zeros((m.nv, m.nv))
        A[_HINGES, np.arange(3)] = 1.0
        A[:, 3:] = self._constraint_jacobian().T
        return np.linalg.solve(A, d.qfrc_bias.copy())[:3]

    def jdot_qdot(self) -> np.ndarray:
        """J̇ q̇ of the nine constraint rows now [m/s²]: the acceleration of each forearm's end
        relative to its attachment point when q̈ = 0."""
        self._load(self._q, self._v)
        self._mj.mj_fwdPosition(self.model, self.data)
        self._mj.mj_fwdVelocity(self.model, self.data)
        return self._jdotv()

    # ---- internals ---------------------------------------------------------------------------

    def _load(self, q: np.ndarray, v: np.ndarray) -> None:
        self.data.qpos[:] = q
        self.data.qvel[:] = v

    def _acceleration(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """q̈ under the joint torque `tau` and the friction of eq. (36) at the hinges."""
        mj, m, d = self._mj, self.model, self.data
        self._load(q, v)
        d.qfrc_applied[_HINGES] = tau - self.friction.torque(v[_HINGES])
        if self._adjust == 0.0:
            mj.mj_forward(m, d)
        else:
            mj.mj_fwdPosition(m, d)
            mj.mj_fwdVelocity(m, d)
            d.efc_aref[:9] += self._adjust * self._jdotv()
            mj.mj_fwdActuation(m, d)
            mj.mj_fwdAcceleration(m, d)
            mj.mj_fwdConstraint(m, d)
        return d.qacc.copy()

    def _jdotv(self) -> np.ndarray:
        """J̇ q̇ per constraint row, at the state in `data` (after mj_fwdVelocity)."""
        mj, m, d = self._mj, self.model, self.data
        out = np.zeros(9)
        for i, ((tip, body), attach) in enumerate(zip(self._tips, self._attach)):
            mj.mj_jacDot(m, d, self._jac, None, d.site_xpos[tip], body)
            mj.mj_jacDot(m, d, self._jac2, None, d.site_xpos[attach], self._platform_body)
            out[3 * i : 3 * i + 3] = (self._jac - self._jac2) @ d.qvel
        return out

    def _constraint_jacobian(self) -> np.ndarray:
        """The 9×nv Jacobian of (forearm end − attachment point), chains in order."""
        mj, m, d = self._mj, self.model, self.data
        J = np.zeros((9, m.nv))
        for i, ((tip, _), attach) in enumerate(zip(self._tips, self._attach)):
            mj.mj_jacSite(m, d, self._jac, None, tip)
            mj.mj_jacSite(m, d, self._jac2, None, attach)
            J[3 * i : 3 * i + 3] = self._jac - self._jac2
        return J

    def _assemble(self, theta: np.ndarray) -> np.ndarray:
        """qpos with the chains closed at joint angles `theta`: p = FK(θ), and each forearm's
        universal-joint angles pointing it from its elbow to p + r u_i."""
        p = self.robot.fk(theta)
        q = np.zeros(self.model.nq)
        q[_PLATFORM] = p
        f, r, la, lb = self.params.f, self.params.r, self.params.la, self.params.lb
        ez = np.array([0.0, 0.0, 1.0])
        for i in range(3):
            u, v = _chain_axes(i)
            c, s = math.cos(theta[i]), math.sin(theta[i])
            x_arm, z_arm = c * u - s * ez, s * u + c * ez  # the arm's frame (y = v)
            d = (p + r * u - (f * u + la * x_arm)) / lb  # the forearm's direction
            # The rod points along R_y(α) R_x(β) (0, 0, −1) = (−sin α cos β, sin β, −cos α cos β).
            beta = math.asin(float(np.clip(d @ v, -1.0, 1.0)))
            alpha = math.atan2(-float(d @ x_arm), -float(d @ z_arm))
            q[3 * i : 3 * i + 3] = theta[i], alpha, beta
        self._load(q, np.zeros(self.model.nv))
        self._mj.mj_kinematics(self.model, self.data)
        gap = self._gap()
        if not gap < 1e-9:
            raise Error(
                f"the MuJoCo model does not close at theta = {theta} (gap {gap:.3g} m)", "theta"
            )
        return q

    def _gap(self) -> float:
        """Largest forearm-end to attachment distance at the kinematics in `data` [m]."""
        x = self.data.site_xpos
        pairs = zip(self._tips, self._attach)
        return max(float(np.linalg.norm(x[t] - x[a])) for (t, _), a in pairs)

    def _velocities(self, q: np.ndarray, dtheta: np.ndarray) -> np.ndarray:
        """qvel with hinge velocities `dtheta` that keeps the chains closed: J v = 0."""
        v = np.zeros(self.model.nv)
        v[_HINGES] = dtheta
        if not np.any(dtheta):
            return v
        self._load(q, v)
        self._mj.mj_kinematics(self.model, self.data)
        self._mj.mj_comPos(self.model, self.data)
        J = self._constraint_jacobian()
        rest = np.setdiff1d(np.arange(self.model.nv), _HINGES)
        v[rest] = np.linalg.solve(J[:, rest], -J[:, _HINGES] @ dtheta)
        return v

    def _probe_jdot(self) -> bool:
        """Whether mj_forward's constraint reference acceleration holds −J̇ q̇: its part even
        in q̇, −(a(v) + a(−v) − 2 a(0))/2, equals J̇ q̇ (MuJoCo 3.7 and later) or is zero."""
        mj, m, d = self._mj, self.model, self.data
        q = self._assemble(np.array([0.2, -0.1, 0.3]))
        v = self._velocities(q, np.array([2.0, -3.0, 1.5]))
        aref = []
        for s in (1.0, -1.0, 0.0):
            self._load(q, s * v)
            mj.mj_fwdPosition(m, d)
            mj.mj_fwdVelocity(m, d)
            aref.append(d.efc_aref[:9].copy())
        self._load(q, v)
        mj.mj_fwdPosition(m, d)
        mj.mj_fwdVelocity(m, d)
        jdv = self._jdotv()
        even = -(aref[0] + aref[1] - 2 * aref[2]) / 2
        scale = float(np.abs(jdv).max())
        if np.abs(even - jdv).max() <= 1e-6 * scale:
            return True
        if np.abs(even).max() <= 1e-6 * scale:
            return False
        raise Error(
            "cannot tell whether this MuJoCo includes Jdot*qdot in the constraint reference "
            f"(even part {even}, Jdot*qdot {jdv})",
            "plant.jdot",
        )
