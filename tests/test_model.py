"""The C++ robot model against the NumPy reference, and the facts that need no reference."""

from __future__ import annotations

import numpy as np
import pytest

import deltaest as de
from deltaest import reference as ref

REL = 1e-12


def random_poses(rng: np.random.Generator, count: int) -> list[np.ndarray]:
    """Reachable platform positions spread over the working space."""
    robot = de.DeltaRobot()
    poses: list[np.ndarray] = []
    while len(poses) < count:
        p = np.array([*rng.uniform(-0.15, 0.15, 2), rng.uniform(-0.52, -0.3)])
        if np.hypot(p[0], p[1]) > 0.15:
            continue
        try:
            robot.ik(p)
        except ValueError:
            continue
        poses.append(p)
    return poses


@pytest.fixture(scope="module")
def configurations() -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """A few hundred (θ, θ̇, τ) across the reachable workspace."""
    rng = np.random.default_rng(7)
    robot = de.DeltaRobot()
    return [
        (robot.ik(p), rng.uniform(-3, 3, 3), rng.uniform(-2, 2, 3)) for p in random_poses(rng, 300)
    ]


def assert_rel(actual: np.ndarray, expected: np.ndarray, rel: float = REL) -> None:
    scale = max(np.max(np.abs(expected)), 1e-300)
    assert np.max(np.abs(np.asarray(actual) - expected)) <= rel * scale, (actual, expected)


def test_model_equals_reference(configurations) -> None:
    robot, params = de.DeltaRobot(), ref.DeltaParams()
    friction, fparams = de.Friction(), ref.FrictionParams()
    assert robot.nominal_inertia == pytest.approx(ref.nominal_inertia(params), rel=1e-15)
    for theta, dtheta, tau in configurations:
        p = ref.fk(params, theta)
        assert_rel(robot.fk(theta), p)
        assert_rel(robot.ik(p), ref.ik(params, p))
        assert_rel(robot.jacobian(theta), ref.jacobian(params, theta))
        assert_rel(robot.jacobian_dot(theta, dtheta), ref.jacobian_dot(params, theta, dtheta))
        assert_rel(robot.mass_matrix(theta), ref.mass_matrix(params, theta))
        assert_rel(robot.coriolis(theta, dtheta), ref.coriolis(params, theta, dtheta))
        assert_rel(robot.gravity(theta), ref.gravity(params, theta))
        assert_rel(
            robot.forward_dynamics(theta, dtheta, tau),
            ref.forward_dynamics(params, theta, dtheta, tau),
        )
        assert_rel(
            robot.forward_dynamics(theta, dtheta, tau, friction),
            ref.forward_dynamics(params, theta, dtheta, tau, fparams),
        )
        assert_rel(friction.torque(dtheta), ref.friction_torque(fparams, dtheta))


def test_non_default_parameters_equal_reference(rng) -> None:
    kw = {
        "f": 0.12,
        "r": 0.04,
        "la": 0.2,
        "lb": 0.5,
        "mp": 0.3,
        "me": 0.03,
        "mb": 0.06,
        "ma": 0.2,
        "im": 0.05,
        "kg": 0.02,
    }
    robot, params = de.DeltaRobot(de.DeltaParams(**kw)), ref.DeltaParams(**kw)
    theta = np.array([0.3, 0.1, 0.5])
    assert_rel(robot.fk(theta), ref.fk(params, theta))
    assert_rel(robot.mass_matrix(theta), ref.mass_matrix(params, theta))
    assert_rel(robot.gravity(theta), ref.gravity(params, theta))
    g = {
        "gamma1": [0.2, 0.3, 0.4],
        "gamma2": [20, 5, 10],
        "gamma3": [3, 4, 5],
        "gamma4": 0.1,
        "gamma5": [1, 2, 3],
        "gamma6": [0.1, 0.2, 0.3],
    }
    dtheta = rng.uniform(-2, 2, 3)
    friction = de.Friction(de.FrictionParams(**{k: np.broadcast_to(v, 3) for k, v in g.items()}))
    assert_rel(friction.torque(dtheta), ref.friction_torque(ref.FrictionParams(**g), dtheta))


def test_round_trips_and_constraints(configurations) -> None:
    robot = de.DeltaRobot()
    q = robot.params
    for theta, _, _ in configurations:
        p = robot.fk(theta)
        np.testing.assert_allclose(robot.ik(p), theta, atol=1e-12)
        np.testing.assert_allclose(robot.fk(robot.ik(p)), p, atol=1e-12)
        for i, phi in enumerate(np.deg2rad([0.0, 120.0, 240.0])):
            u = np.array([np.cos(phi), np.sin(phi), 0.0])
            elbow = q.f * u + q.la * (np.cos(theta[i]) * u - np.sin(theta[i]) * np.array([0, 0, 1]))
            assert np.linalg.norm(elbow - (p + q.r * u)) == pytest.approx(q.lb, abs=1e-12)
        assert p[2] < 0


def test_jacobian_and_its_derivative_match_finite_differences(configurations) -> None:
    robot, h = de.DeltaRobot(), 1e-6
    for theta, dtheta, _ in configurations[:100]:
        J = robot.jacobian(theta)
        fd = np.column_stack(
            [(robot.fk(theta + h * e) - robot.fk(theta - h * e)) / (2 * h) for e in np.eye(3)]
        )
        np.testing.assert_allclose(J, fd, atol=1e-8)
        Jdot = robot.jacobian_dot(theta, dtheta)
        fd_dot = (robot.jacobian(theta + h * dtheta) - robot.jacobian(theta - h * dtheta)) / (2 * h)
        np.testing.assert_allclose(Jdot, fd_dot, atol=1e-7 * (1 + np.abs(Jdot).max()))


def test_mass_matrix_symmetric_positive_definite(configurations) -> None:
    robot = de.DeltaRobot()
    for theta, _, _ in configurations:
        M = robot.mass_matrix(theta)
        np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-15)
        assert np.linalg.eigvalsh(M).min() >= robot.nominal_inertia * (1 - 1e-12)


def test_gravity_torque_holds_the_robot(configurations) -> None:
    robot = de.DeltaRobot()
    for theta, _, _ in configurations:
        np.testing.assert_allclose(
            robot.forward_dynamics(theta, np.zeros(3), robot.gravity(theta)), 0.0, atol=1e-9
        )


def test_energy_is_conserved_without_torque_or_friction() -> None:
    """E = ½θ̇ᵀMθ̇ + V stays constant to 1e-8 relative over 1 s (RK4, h = 1e-4 s), τ = 0.

    Under full gravity an unactuated robot falls into the stretched-out (serial-singular) pose
    within ~0.25 s, so 1 s of free motion needs weaker gravity: g = 0.2 m/s² still converts a
    third of the potential energy into kinetic energy over the second."""
    robot, params = de.DeltaRobot(de.DeltaParams(g=0.2)), ref.DeltaParams(g=0.2)
    theta, dtheta = robot.ik([0.03, -0.02, -0.42]), np.array([0.3, -0.2, 0.1])
    e0 = ref.energy(params, theta, dtheta)
    ke0 = 0.5 * dtheta @ robot.mass_matrix(theta) @ dtheta
    h, zero = 1e-4, np.zeros(3)

    def f(th, w):
        return robot.forward_dynamics(th, w, zero)

    drift = 0.0
    for _ in range(10_000):
        k1t, k1w = dtheta, f(theta, dtheta)
        k2t, k2w = dtheta + h / 2 * k1w, f(theta + h / 2 * k1t, dtheta + h / 2 * k1w)
        k3t, k3w = dtheta + h / 2 * k2w, f(theta + h / 2 * k2t, dtheta + h / 2 * k2w)
        k4t, k4w = dtheta + h * k3w, f(theta + h * k3t, dtheta + h * k3w)
        theta = theta + h / 6 * (k1t + 2 * k2t + 2 * k3t + k4t)
        dtheta = dtheta + h / 6 * (k1w + 2 * k2w + 2 * k3w + k4w)
        drift = max(drift, abs(ref.energy(params, theta, dtheta) - e0))
    ke1 = 0.5 * dtheta @ robot.mass_matrix(theta) @ dtheta
    assert ke1 > 10 * ke0  # energy really moved between kinetic and potential
    assert drift <= 1e-8 * abs(e0)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda r: r.ik([0.0, 0.0, 0.1]), "out of reach"),
        (lambda r: r.ik([0.5, 0.0, -0.3]), "out of reach"),
        (lambda r: r.ik([0.0, 0.0]), "shape"),
        (lambda r: r.ik([[0.0, 0.0, -0.4]]), "shape"),
        (lambda r: r.ik([0.0, np.nan, -0.4]), "finite"),
        (lambda r: r.ik("abc"), "array of real numbers"),
        (lambda r: r.fk([0.0, 0.0, np.inf]), "finite"),
        (lambda r: r.fk([0.0, 0.0, 3.0]), "out of reach"),
        (lambda r: r.jacobian([0.0, 0.0]), "shape"),
        (lambda r: r.forward_dynamics([0, 0, 0], [0, 0, 0], [0, np.nan, 0]), "finite"),
    ],
)
def test_bad_input_raises_value_error(call, message) -> None:
    with pytest.raises(ValueError, match=message):
        call(de.DeltaRobot())


def test_singular_configuration_is_reported() -> None:
    """On the workspace boundary arm and forearm align: J is singular, never NaN."""
    robot = de.DeltaRobot()
    lo, hi = 0.0, 0.5
    for _ in range(200):
        mid = (lo + hi) / 2
        try:
            robot.ik([mid, 0.0, -0.4])
            lo = mid
        except ValueError:
            hi = mid
    theta = robot.ik([lo, 0.0, -0.4])
    for call in (robot.jacobian, robot.mass_matrix, robot.gravity):
        with pytest.raises(ValueError, match="singular"):
            call(theta)


@pytest.mark.parametrize("field", ["f", "r", "la", "lb", "mp", "me", "mb", "ma", "im", "kg", "g"])
def test_invalid_parameter_names_the_value(field) -> None:
    for value, text in ((-1.0, "-1"), (float("nan"), "nan")):
        with pytest.raises(
            de.Error, match=f"^{field} must be finite and positive, got {text}$"
        ) as e:
            de.DeltaParams(**{field: value})
        assert e.value.field == field and e.value.status is de.Status.INVALID_CONFIG


def test_unassemblable_parameters_rejected() -> None:
    with pytest.raises(de.Error, match="^f must be greater than the moving-platform radius r"):
        de.DeltaParams(r=0.2)
    with pytest.raises(de.Error, match=r"^gamma5\[1\] must be finite and non-negative, got -1$"):
        de.FrictionParams(gamma5=[1.0, -1.0, 1.0])


def test_version_is_the_single_source() -> None:
    import re
    from pathlib import Path

    cmake = (Path(__file__).parents[1] / "CMakeLists.txt").read_text()
    assert de.__version__ == re.search(r"project\(deltaest VERSION ([0-9.]+)", cmake).group(1)
