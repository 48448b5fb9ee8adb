"""The multibody plant (deltaest.mujoco_plant, docs/simulation.md "The multibody plant").

With the forearm mass split as eq. (1) assumes (2/3 at the elbow, 1/3 at the platform) the
MuJoCo model is the analytic model, so it must agree with the analytic plant; the facts that
need no analytic model (energy, the gravity holding torque of the uniform rods, J̇ q̇ by finite
differences) check it on their own. The tests that need MuJoCo are skipped without it.
"""

from __future__ import annotations

import importlib.util
import sys

import numpy as np
import pytest

import deltaest as de
from deltaest import _core

HAS_MUJOCO = importlib.util.find_spec("mujoco") is not None
needs_mujoco = pytest.mark.skipif(
    not HAS_MUJOCO, reason="MuJoCo is not installed (pip install 'deltaest[mujoco]')"
)
DT = 1e-3
THETA0 = np.array([0.1, -0.2, 0.3])


def _plant(forearm: str = "lumped", friction: de.FrictionParams | None = None, **config):
    from deltaest.mujoco_plant import MujocoPlant

    cfg = de.PlantConfig(kind="mujoco", forearm=forearm, **config)
    return MujocoPlant(de.DeltaParams(), friction or de.FrictionParams(), DT, cfg)


def _no_friction() -> de.FrictionParams:
    return de.FrictionParams(gamma1=0.0, gamma4=0.0, gamma6=0.0)


def _analytic_rk4(robot, friction, theta0, taus, substeps):
    """The analytic model of eq. (1) integrated by the same RK4 as the MuJoCo plant."""
    from deltaest.mujoco_plant import analytic_angles

    return analytic_angles(theta0, taus, DT, substeps, robot, friction)


def _torque_profile(seconds: float) -> np.ndarray:
    """G(θ0) plus 1 N·m sines: a motion of about 0.17 rad against the friction of eq. (36)."""
    t = np.arange(int(round(seconds / DT))) * DT
    G0 = de.DeltaRobot().gravity(THETA0)
    return G0 + np.sin(2 * np.pi * np.outer(t, [1.0, 1.3, 0.7]) + [0.0, 1.0, 2.0])


def _open_loop(plant, taus) -> np.ndarray:
    plant.set_state(THETA0, np.zeros(3))
    out = [plant.theta]
    for u in taus:
        plant.step(u)
        out.append(plant.theta)
    return np.array(out)


# ---- without MuJoCo -------------------------------------------------------------------------


def test_without_mujoco_the_scenario_says_what_to_install(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco raises ImportError
    with pytest.raises(de.Error, match=r"install deltaest\[mujoco\]") as info:
        de.simulate({"duration": 0.01, "plant": {"kind": "mujoco"}})
    assert info.value.field == "plant.kind"


@pytest.mark.parametrize(
    ("plant", "field", "message"),
    [
        ({"kind": "multibody"}, "plant.kind", "analytic, mujoco"),
        ({"forearm": "rigid"}, "plant.forearm", "lumped, uniform"),
        ({"jdot": "yes"}, "plant.jdot", "yes"),
    ],
)
def test_bad_plant_keys_name_the_key(plant, field, message) -> None:
    with pytest.raises(de.Error, match=message) as info:
        de.Scenario({"plant": plant})
    assert info.value.field == field


def test_plant_keys_round_trip_and_default_to_the_analytic_plant() -> None:
    resolved = de.Scenario({}).resolved()["plant"]
    assert resolved["kind"] == "analytic" and resolved["forearm"] == "lumped"
    s = de.Scenario({"plant": {"kind": "mujoco", "forearm": "uniform", "mujoco_substeps": 20}})
    assert de.Scenario(s.resolved().to_dict()) == s
    assert s.config.plant.forearm == "uniform" and s.config.plant.mujoco_substeps == 20


class _Recorder(_core.ExternalPlant):
    """A Python plant: a free unit inertia per joint (θ̈ = τ), exact over a sample."""

    def __init__(self, fail_at: int = -1) -> None:
        super().__init__()
        self.th, self.w, self.steps, self.fail_at = np.zeros(3), np.zeros(3), 0, fail_at

    def set_state(self, theta, dtheta):
        self.th, self.w = np.array(theta), np.array(dtheta)

    def step(self, tau):
        if self.steps == self.fail_at:
            raise ZeroDivisionError("plant failed on purpose")
        self.th = self.th + DT * self.w + DT**2 / 2 * tau
        self.w = self.w + DT * tau
        self.steps += 1

    def set_robot(self, params):
        pass

    def sample(self, tau):
        return self.th, self.w, np.array(tau), np.array([0.0, 0.0, -0.4]), np.array([1.0, 2.0, 3.0])

    def stats(self):
        return 4 * self.steps, self.steps, 0


def test_a_python_plant_is_what_the_loop_reads() -> None:
    cfg = de.Scenario({"duration": 0.05, "compensate": "amb"}).config
    plant = _Recorder()
    r = de.SimulationResult(_core._simulate_external(cfg, plant), de.Scenario({}))
    assert plant.steps == 49 and r.plant_evaluations == 4 * 49
    # The record is the plant's: θ̈ = τ held, so ζ = τ_{k−1} − Ī τ_{k−1}; p and the
    # accelerometer (noise 0.001 variance around the plant's [1, 2, 3]).
    inertia = de.DeltaRobot().nominal_inertia
    np.testing.assert_allclose(r.zeta[1:], (1 - inertia) * r.tau[:-1], rtol=1e-14, atol=0)
    np.testing.assert_array_equal(r.p, np.tile([0.0, 0.0, -0.4], (50, 1)))
    assert np.abs(r.accel_m - [1.0, 2.0, 3.0]).max() < 0.2


def test_an_exception_of_the_plant_reaches_the_caller() -> None:
    cfg = de.Scenario({"duration": 0.05}).config
    with pytest.raises(ZeroDivisionError, match="on purpose"):
        _core._simulate_external(cfg, _Recorder(fail_at=3))


# ---- the MuJoCo model -----------------------------------------------------------------------


def test_bad_multibody_settings_are_refused() -> None:
    with pytest.raises(de.Error, match="^mujoco_substeps must be at least 1, got 0") as info:
        de.PlantConfig(kind="mujoco", mujoco_substeps=0)
    assert info.value.field == "mujoco_substeps"
    with pytest.raises(de.Error, match="plant.constraint_timeconst must be finite") as info:
        de.Scenario({"plant": {"kind": "mujoco", "constraint_timeconst": -1.0}})
    assert info.value.field == "plant.constraint_timeconst"


@needs_mujoco
@pytest.mark.parametrize("forearm", ["lumped", "uniform"])
def test_the_chains_close_and_the_velocities_keep_them_closed(forearm) -> None:
    plant = _plant(forearm)
    plant.set_state(THETA0, np.array([1.0, -2.0, 0.5]))
    assert plant.constraint_violation() < 1e-12
    np.testing.assert_allclose(plant.qpos[[9, 10, 11]], de.DeltaRobot().fk(THETA0), atol=1e-15)
    # ṗ = J θ̇ (docs/conventions.md): the platform moves as the analytic kinematics say.
    J = de.DeltaRobot().jacobian(THETA0)
    np.testing.assert_allclose(plant.qvel[[9, 10, 11]], J @ plant.dtheta, atol=1e-12)


@needs_mujoco
@pytest.mark.parametrize("theta", [[0.0, 0.0, 0.0], [0.1, -0.2, 0.3], [0.6, 0.2, -0.3]])
def test_gravity_holding_torque(theta) -> None:
    lumped, uniform = _plant("lumped"), _plant("uniform")
    for p in (lumped, uniform):
        p.set_state(theta, np.zeros(3))
    # Lumped: MuJoCo's gravity forces through its constraint Jacobian are G(θ) of eq. (1).
    np.testing.assert_allclose(lumped.holding_torque(), de.DeltaRobot().gravity(theta), atol=1e-12)
    # Uniform rods: half of m_b at each end for gravity (the centre of mass at L_b/2), the robot
    # of eq. (1) with m_e − m_b/6 at the elbow and m_p + m_b/2 on the platform.
    q = de.DeltaParams()
    resplit = de.DeltaRobot(de.DeltaParams(me=q.me - q.mb / 6, mp=q.mp + q.mb / 2))
    np.testing.assert_allclose(uniform.holding_torque(), resplit.gravity(theta), atol=1e-12)
    # At home (arms level) each elbow drops as fast as the platform, so moving mass between
    # them changes nothing; elsewhere it does.
    if np.any(theta):
        assert np.abs(uniform.holding_torque() - lumped.holding_torque()).max() > 1e-4


@needs_mujoco
def test_held_at_gravity_the_robot_stays() -> None:
    plant = _plant()
    plant.set_state(THETA0, np.zeros(3))
    G = de.DeltaRobot().gravity(THETA0)
    for _ in range(100):
        plant.step(G)
    assert np.abs(plant.theta - THETA0).max() < 1e-9


@needs_mujoco
@pytest.mark.parametrize("forearm", ["lumped", "uniform"])
def test_energy_balance_without_friction(forearm) -> None:
    """Under a constant torque τ and no friction, E − τ·θ is conserved (the work of τ)."""
    plant = _plant(forearm, _no_friction())
    plant.set_state(THETA0, np.zeros(3))
    tau = de.DeltaRobot().gravity(THETA0 + [0.05, -0.05, 0.05])  # released off equilibrium
    e0 = plant.energy() - tau @ plant.theta
    drift = 0.0
    for _ in range(500):
        plant.step(tau)
        drift = max(drift, abs(plant.energy() - tau @ plant.theta - e0))
    assert np.abs(plant.theta - THETA0).max() > 0.02  # it moved
    assert drift < 1e-9, drift  # measured 3e-11 J (lumped) and 5e-11 J (uniform)


@needs_mujoco
def test_lumped_plant_is_the_analytic_plant_open_loop() -> None:
    """The same torque sequence over 2 s, the same RK4 steps: the models agree to 1e-6 rad."""
    taus = _torque_profile(2.0)
    robot, friction = de.DeltaRobot(), de.Friction()
    reference = _analytic_rk4(robot, friction, THETA0, taus, 10)
    theta = _open_loop(_plant(mujoco_substeps=10), taus)
    assert np.abs(reference - THETA0).max() > 0.1  # a real motion
    assert np.abs(theta - reference).max() < 1e-6


@needs_mujoco
def test_lumped_plant_is_the_analytic_plant_closed_loop() -> None:
    """The paper's 2 s closed loop with AKF compensation on both plants: 1e-6 rad."""
    scenario = {"duration": 2.0, "compensate": "akf"}
    analytic = de.simulate(scenario)
    mujoco = de.simulate({**scenario, "plant": {"kind": "mujoco", "mujoco_substeps": 40}})
    assert np.abs(mujoco.theta - analytic.theta).max() < 1e-6
    assert np.abs(mujoco.p - analytic.p).max() < 1e-6
    # The accelerometer reads MuJoCo's platform acceleration (eq. 32 on the analytic side): the
    # same to the floor of MuJoCo's soft constraints, 1e-4 of the largest acceleration (about
    # 150 m/s² at the start; 4e-5 of it measured).
    peak = np.abs(analytic.accel_m).max()
    assert np.abs(mujoco.accel_m - analytic.accel_m).max() < 1e-4 * peak


@needs_mujoco
def test_jdot_qdot_is_the_derivative_of_the_constraint_velocity() -> None:
    plant = _plant()
    plant.set_state(THETA0, np.array([2.0, -1.0, 1.5]))
    q, v = plant.qpos, plant.qvel
    jdv = plant.jdot_qdot()
    assert np.abs(jdv).max() > 0.1

    def constraint_velocity(qq):
        plant._load(qq, v)
        plant._mj.mj_fwdPosition(plant.model, plant.data)
        return plant._constraint_jacobian() @ v

    eps = 1e-6
    fd = (constraint_velocity(q + eps * v) - constraint_velocity(q - eps * v)) / (2 * eps)
    np.testing.assert_allclose(jdv, fd, atol=1e-7)


@needs_mujoco
def test_without_the_jdot_term_the_chains_drift() -> None:
    """Leaving J̇ q̇ out costs agreement and constraint violation; with it both stay small."""
    taus = _torque_profile(0.5)
    reference = _analytic_rk4(de.DeltaRobot(), de.Friction(), THETA0, taus, 10)
    err = {}
    for jdot in (True, False):
        plant = _plant(jdot=jdot, constraint_timeconst=0.02)  # MuJoCo's default solref
        err[jdot] = np.abs(_open_loop(plant, taus) - reference).max()
    assert err[False] > 10 * err[True]
    assert err[True] < 1e-6


@needs_mujoco
def test_uniform_forearms_change_the_motion_by_a_measured_amount() -> None:
    scenario = {"duration": 1.0}
    lumped = de.simulate({**scenario, "plant": {"kind": "mujoco"}})
    uniform = de.simulate({**scenario, "plant": {"kind": "mujoco", "forearm": "uniform"}})
    diff = np.abs(uniform.theta - lumped.theta).max()
    assert 1e-5 < diff < 1e-2, diff
    # ζ differs by far more than the motion: the uniform rods' torques are in it.
    assert np.abs(uniform.zeta - lumped.zeta).max() > 1e-3


@needs_mujoco
def test_payload_change_on_the_multibody_plant() -> None:
    plant = _plant()
    plant.set_state(THETA0, np.zeros(3))
    heavier = de.DeltaParams(mp=0.296)
    plant.set_robot(heavier)
    np.testing.assert_allclose(
        plant.holding_torque(), de.DeltaRobot(heavier).gravity(THETA0), atol=1e-12
    )
    with pytest.raises(de.Error, match="robot.la") as info:
        plant.set_robot(de.DeltaParams(la=0.2))
    assert info.value.field == "robot.la"
