"""Tests of the NumPy reference (deltaest.reference) against facts that need no reference.

Round trips, finite differences, conservation laws and closed-form cases only: the reference is
the yardstick of the C++ core, so it is checked here on its own. Randomised with fixed seeds.
Run with ``PYTHONPATH=python pytest tests/test_reference.py``.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from deltaest import reference as ref
from deltaest.reference import estimators as est
from deltaest.reference import model
from deltaest.reference import simulation as sim
from deltaest.reference import trajectory as trj

P = ref.DeltaParams()
IBAR = ref.nominal_inertia(P)


def reachable_poses(n: int, seed: int) -> list[np.ndarray]:
    """Up to n random poses with |p_xy| ≤ 0.15, p_z ∈ [−0.5, −0.3] that IK and J accept."""
    rng = np.random.default_rng(seed)
    poses = []
    while len(poses) < n:
        r, phi = 0.15 * math.sqrt(rng.uniform()), rng.uniform(0.0, 2.0 * math.pi)
        p = np.array([r * math.cos(phi), r * math.sin(phi), rng.uniform(-0.5, -0.3)])
        try:
            ref.jacobian(P, ref.ik(P, p))
        except ValueError:
            continue
        poses.append(p)
    return poses


POSES = reachable_poses(300, seed=1)


def rk4(
    f: Callable[[np.ndarray, np.ndarray], np.ndarray],
    theta: np.ndarray,
    dtheta: np.ndarray,
    h: float,
) -> tuple[np.ndarray, np.ndarray]:
    """One classical RK4 step on (θ, θ̇) with θ̈ = f(θ, θ̇)."""
    k1t, k1w = dtheta, f(theta, dtheta)
    k2t, k2w = dtheta + 0.5 * h * k1w, f(theta + 0.5 * h * k1t, dtheta + 0.5 * h * k1w)
    k3t, k3w = dtheta + 0.5 * h * k2w, f(theta + 0.5 * h * k2t, dtheta + 0.5 * h * k2w)
    k4t, k4w = dtheta + h * k3w, f(theta + h * k3t, dtheta + h * k3w)
    return (
        theta + h / 6.0 * (k1t + 2.0 * k2t + 2.0 * k3t + k4t),
        dtheta + h / 6.0 * (k1w + 2.0 * k2w + 2.0 * k3w + k4w),
    )


# ------------------------------------------------------------------------------------------
# Parameters
# ------------------------------------------------------------------------------------------


def test_params_validation_names_the_bad_value() -> None:
    with pytest.raises(ValueError, match="la"):
        ref.DeltaParams(la=-0.18)
    with pytest.raises(ValueError, match="mp"):
        ref.DeltaParams(mp=float("nan"))
    with pytest.raises(ValueError, match="f must exceed r"):
        ref.DeltaParams(f=0.05, r=0.06)
    with pytest.raises(ValueError, match="gamma4"):
        ref.FrictionParams(gamma4=-1.0)
    with pytest.raises(ValueError, match="gamma1"):
        ref.FrictionParams(gamma1=(1.0, 2.0))
    assert ref.FrictionParams(gamma6=0.5).gamma6.tolist() == [0.5, 0.5, 0.5]


def test_nominal_inertia_and_home_pose_closed_form() -> None:
    # Ī = kG² Im + La²(ma/3 + me + 2mb/3) = 8.16e-6 + 0.0324 · 0.124
    assert IBAR == pytest.approx(8.16e-6 + 0.0324 * 0.124, rel=1e-14)
    assert IBAR == pytest.approx(4.0258e-3, abs=1e-7)
    # Home: all arms horizontal, c_i = (R + La) u_i, so p = (0, 0, −sqrt(Lb² − (R + La)²)).
    p_home = ref.fk(P, np.zeros(3))
    z_home = -math.sqrt(P.lb**2 - (P.f - P.r + P.la) ** 2)
    np.testing.assert_allclose(p_home, [0.0, 0.0, z_home], atol=1e-15)
    assert z_home == pytest.approx(-0.37229, abs=1e-5)
    np.testing.assert_allclose(ref.ik(P, p_home), np.zeros(3), atol=1e-12)


# ------------------------------------------------------------------------------------------
# Kinematics
# ------------------------------------------------------------------------------------------


def test_fk_ik_round_trips() -> None:
    worst_p = worst_theta = 0.0
    for p in POSES:
        theta = ref.ik(P, p)
        worst_p = max(worst_p, float(np.max(np.abs(ref.fk(P, theta) - p))))
        worst_theta = max(worst_theta, float(np.max(np.abs(ref.ik(P, ref.fk(P, theta)) - theta))))
    assert worst_p < 1e-12
    assert worst_theta < 1e-10


def test_constraints_hold_and_ik_takes_the_elbow_outward_branch() -> None:
    big_r = P.f - P.r
    for p in POSES[:100]:
        theta = ref.ik(P, p)
        for i in range(3):
            u = model.U[i]
            # The other root of A cos θ + B sin θ = C: θ' = 2 atan2(B, A) − θ.
            phase = math.atan2(2 * P.la * p[2], 2 * P.la * (big_r - p @ u))
            for th in (theta[i], 2.0 * phase - theta[i]):
                elbow = P.f * u + P.la * (math.cos(th) * u - math.sin(th) * model.E_Z)
                # Forearm length |E_i − (p + r u_i)| = Lb holds on both branches ...
                assert np.linalg.norm(elbow - (p + P.r * u)) == pytest.approx(P.lb, rel=1e-12)
            # ... and IK's branch has the elbow farther out along u_i.
            assert math.cos(theta[i]) > math.cos(2.0 * phase - theta[i])


def test_jacobian_matches_central_differences_of_fk() -> None:
    h = 1e-6
    worst = 0.0
    for p in POSES[:100]:
        theta = ref.ik(P, p)
        jac = ref.jacobian(P, theta)
        fd = np.empty((3, 3))
        for j in range(3):
            d = np.zeros(3)
            d[j] = h
            fd[:, j] = (ref.fk(P, theta + d) - ref.fk(P, theta - d)) / (2.0 * h)
        worst = max(worst, float(np.max(np.abs(jac - fd)) / np.max(np.abs(jac))))
    assert worst < 1e-8


def test_jacobian_dot_matches_central_differences_along_motion() -> None:
    rng = np.random.default_rng(2)
    s = 1e-6
    worst = 0.0
    for p in POSES[:100]:
        theta = ref.ik(P, p)
        dtheta = rng.uniform(-2.0, 2.0, 3)
        jdot = ref.jacobian_dot(P, theta, dtheta)
        fd = (ref.jacobian(P, theta + s * dtheta) - ref.jacobian(P, theta - s * dtheta)) / (2 * s)
        worst = max(worst, float(np.max(np.abs(jdot - fd)) / np.max(np.abs(jdot))))
    assert worst < 1e-7


def test_unreachable_singular_and_bad_input_raise() -> None:
    with pytest.raises(ValueError, match="unreachable"):
        ref.ik(P, [0.0, 0.0, -0.9])  # below full extension La + Lb
    with pytest.raises(ValueError, match="cannot be assembled"):
        ref.fk(P, [0.125, -0.46, -2.886])  # arm 3 folded up and in
    with pytest.raises(ValueError, match="shape"):
        ref.ik(P, [0.0, -0.4])
    with pytest.raises(ValueError, match="shape"):
        ref.jacobian(P, np.zeros((3, 1)))
    with pytest.raises(ValueError, match="finite"):
        ref.fk(P, [0.0, float("nan"), 0.0])
    with pytest.raises(ValueError, match="finite"):
        ref.forward_dynamics(P, np.zeros(3), [0.0, float("inf"), 0.0], np.zeros(3))

    # Serial singularity: symmetric pose with arm and forearm aligned (b_i = 0), found by
    # bisection on b(t) along θ = (t, t, t).
    lo, hi = math.pi / 2, 1.8  # b = La·R > 0 at π/2; b < 0 just before all forearms are vertical
    assert _b_symmetric(lo) * _b_symmetric(hi) < 0.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _b_symmetric(lo) * _b_symmetric(mid) > 0.0 else (lo, mid)
    with pytest.raises(ValueError, match="serial singularity"):
        ref.jacobian(P, np.full(3, lo))
    with pytest.raises(ValueError, match="serial singularity"):
        est.Amb(P).step(np.full(3, lo), np.zeros(3), np.zeros(3), np.zeros(3))

    # Parallel singularity: all forearms vertical (R + La cos t = 0) puts the three sphere
    # centres on the z axis; FK cannot pick a point of the circle of solutions.
    t_par = math.acos(-(P.f - P.r) / P.la)
    with pytest.raises(ValueError, match="singular"):
        ref.jacobian(P, np.full(3, t_par))


def _b_symmetric(t: float) -> float:
    """b_i of the symmetric pose θ = (t, t, t), computed from its closed-form FK."""
    big_r = P.f - P.r
    rho = big_r + P.la * math.cos(t)
    z = -P.la * math.sin(t) - math.sqrt(P.lb**2 - rho**2)
    a = np.array([-rho, 0.0, z + P.la * math.sin(t)])  # p − c_1
    c_d = P.la * np.array([-math.sin(t), 0.0, -math.cos(t)])
    return float(a @ c_d)


# ------------------------------------------------------------------------------------------
# Dynamics
# ------------------------------------------------------------------------------------------


def test_mass_matrix_symmetric_positive_definite() -> None:
    for p in POSES[:100]:
        m = ref.mass_matrix(P, ref.ik(P, p))
        np.testing.assert_allclose(m, m.T, rtol=0, atol=1e-15)
        assert np.min(np.linalg.eigvalsh(m)) >= IBAR * (1.0 - 1e-12)  # JᵀJ ⪰ 0 adds to Ī I


def test_gravity_is_gradient_of_potential_energy() -> None:
    h = 1e-6
    for p in POSES[:50]:
        theta = ref.ik(P, p)
        grad = np.empty(3)
        for j in range(3):
            d = np.zeros(3)
            d[j] = h
            grad[j] = ref.energy(P, theta + d, np.zeros(3)) - ref.energy(P, theta - d, np.zeros(3))
            grad[j] /= 2.0 * h
        np.testing.assert_allclose(ref.gravity(P, theta), grad, rtol=1e-7, atol=1e-9)


def test_gravity_torque_holds_the_robot_at_rest() -> None:
    fric = ref.FrictionParams()
    for p in POSES[:50]:
        theta = ref.ik(P, p)
        ddtheta = ref.forward_dynamics(P, theta, np.zeros(3), ref.gravity(P, theta), fric)
        assert np.max(np.abs(ddtheta)) < 1e-11


def test_forward_dynamics_reproduces_the_lumped_disturbance_of_eq3() -> None:
    rng = np.random.default_rng(3)
    fric = ref.FrictionParams()
    for p in POSES[:50]:
        theta = ref.ik(P, p)
        dtheta = rng.uniform(-3.0, 3.0, 3)
        tau = rng.uniform(-1.0, 1.0, 3)
        ddtheta = ref.forward_dynamics(P, theta, dtheta, tau, fric)
        m_tilde = ref.mass_matrix(P, theta) - IBAR * np.eye(3)
        zeta_eq3 = (
            ref.coriolis(P, theta, dtheta) @ dtheta
            + ref.gravity(P, theta)
            + ref.friction_torque(fric, dtheta)
            + m_tilde @ ddtheta
        )
        np.testing.assert_allclose(tau - IBAR * ddtheta, zeta_eq3, rtol=1e-10, atol=1e-12)


def test_friction_closed_form() -> None:
    fric = ref.FrictionParams()
    w = np.array([0.3, -0.02, 1.5])
    expected = [
        0.6 * math.tanh(50 * 0.3) + 0.9 * 0.3,  # γ2 = γ3: the Stribeck term vanishes
        0.5 * math.tanh(100 * -0.02) + 0.9 * -0.02,
        0.4 * math.tanh(10 * 1.5) + 0.9 * 1.5,
    ]
    np.testing.assert_allclose(ref.friction_torque(fric, w), expected, rtol=1e-15)
    stribeck = ref.FrictionParams(gamma2=20.0, gamma4=0.0, gamma6=0.0)
    assert ref.friction_torque(stribeck, [0.05, 0.05, 0.05])[0] == pytest.approx(
        0.7 * (math.tanh(1.0) - math.tanh(0.5)), rel=1e-14
    )
    np.testing.assert_array_equal(ref.friction_torque(fric, -w), -ref.friction_torque(fric, w))


def _energy_drift(
    params: ref.DeltaParams,
    theta: np.ndarray,
    dtheta: np.ndarray,
    tau: np.ndarray,
    duration: float,
    h: float,
) -> tuple[float, float, np.ndarray]:
    """Max |E' − E'(0)| and max kinetic energy over a run, E' = E − τᵀθ (τ held constant)."""

    def f(th: np.ndarray, w: np.ndarray) -> np.ndarray:
        return ref.forward_dynamics(params, th, w, tau, None)

    e0 = ref.energy(params, theta, dtheta) - tau @ theta
    drift = kinetic = 0.0
    for _ in range(round(duration / h)):
        theta, dtheta = rk4(f, theta, dtheta, h)
        drift = max(drift, abs(ref.energy(params, theta, dtheta) - tau @ theta - e0))
        kinetic = max(kinetic, 0.5 * dtheta @ ref.mass_matrix(params, theta) @ dtheta)
    return drift, kinetic, theta


def test_energy_conserved_without_torque_and_friction() -> None:
    # τ = 0 under full gravity drops the platform into the parallel singularity within
    # ~0.25 s, so the 1 s free motion runs under weak gravity (g = 0.05): arms still swing
    # by up to 1 rad and Coriolis coupling is strong. RK4 with h = 1e-3 already conserves
    # E to ~1e-14 relative; the tolerance 1e-8 leaves room, any inconsistency between
    # M, C and G gives O(1) drift.
    weak = ref.DeltaParams(g=0.05)
    theta0 = ref.ik(weak, [0.03, -0.02, -0.42])
    drift, kinetic, theta1 = _energy_drift(
        weak, theta0, np.array([0.8, -0.5, 0.3]), np.zeros(3), 1.0, 1e-3
    )
    assert np.max(np.abs(theta1 - theta0)) > 0.5  # the robot really moved
    assert drift < 1e-8 * kinetic


def test_energy_conserved_about_a_gravity_equilibrium() -> None:
    # Full gravity, τ = G(θ0) held: θ0 is a stable equilibrium (∂G/∂θ is positive definite
    # there) and E − τᵀθ is conserved as the robot oscillates about it for 1 s.
    theta0 = ref.ik(P, [0.1, 0.0, -0.45])
    tau = ref.gravity(P, theta0)
    drift, kinetic, _ = _energy_drift(P, theta0, np.array([1.5, -1.0, 0.8]), tau, 1.0, 1e-3)
    assert kinetic > 0.01
    assert drift < 1e-8 * kinetic


def test_energy_check_detects_a_wrong_coriolis_matrix(monkeypatch: pytest.MonkeyPatch) -> None:
    # The energy tests can fail: with C = 0 the same motion loses energy conservation.
    monkeypatch.setattr(model, "_coriolis", lambda params, kin, dtheta: np.zeros((3, 3)))
    weak = ref.DeltaParams(g=0.05)
    theta0 = ref.ik(weak, [0.03, -0.02, -0.42])
    drift, kinetic, _ = _energy_drift(
        weak, theta0, np.array([0.8, -0.5, 0.3]), np.zeros(3), 0.2, 1e-3
    )
    assert drift > 1e-3 * kinetic


# ------------------------------------------------------------------------------------------
# Estimators
# ------------------------------------------------------------------------------------------


def inertia_plant_data(
    n: int, seed: int, noise: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Measurements of Ī θ̈ + ζ = τ sampled at T = 1e-3 with piecewise-constant τ, ζ.

    Returns z (n, 6) = [θ, θ̇] (+ Gaussian noise), u (n, 3) = torque over the interval ending at
    each sample, and ζ (n, 3) over that same interval.
    """
    rng = np.random.default_rng(seed)
    dt = 1e-3
    t = np.arange(n) * dt
    zeta = np.stack([0.3 + 0.1 * np.sin(3 * t), -0.2 + 0.05 * t, 0.5 * np.cos(2 * t)], axis=1)
    u = zeta + 0.2 * np.stack([np.sin(5 * t), np.cos(7 * t), np.sin(11 * t + 1)], axis=1)
    u[0] = zeta[0] = 0.0
    theta, dtheta = np.zeros(3), np.zeros(3)
    z = np.zeros((n, 6))
    for k in range(1, n):
        acc = (u[k] - zeta[k]) / IBAR
        theta = theta + dt * dtheta + 0.5 * dt**2 * acc
        dtheta = dtheta + dt * acc
        z[k] = np.concatenate([theta, dtheta])
    z += noise * rng.standard_normal(z.shape)
    return z, u, zeta


def test_akf_without_adaptation_equals_textbook_kalman() -> None:
    z, u, _ = inertia_plant_data(2000, seed=4, noise=0.03)
    r0 = np.linspace(0.05, 0.15, 6)
    q0 = np.linspace(1e-4, 1e-2, 9)
    p0 = np.linspace(50.0, 150.0, 9)
    x0 = np.linspace(-0.1, 0.1, 9)
    akf = ref.Akf(dt=1e-3, inertia=IBAR, r0=r0, q0=q0, p0=p0, x0=x0, adaptive=False)
    a_d, b_d, h = est.akf_matrices(1e-3, IBAR)
    kf = ref.TextbookKalman(a_d, b_d, h, np.diag(q0), np.diag(r0), x0, np.diag(p0))
    for k in range(len(z)):
        if k % 97 == 50:  # a dropped sample now and then
            akf.predict(u[k])
            kf.predict(u[k])
        else:
            akf.step(z[k], u[k])
            kf.predict(u[k])
            kf.update(z[k])
    assert np.max(np.abs(akf.x - kf.x)) <= 1e-10 * np.max(np.abs(kf.x))
    assert np.max(np.abs(akf.P - kf.P)) <= 1e-10 * np.max(np.abs(kf.P))
    np.testing.assert_array_equal(akf.Q, np.diag(q0))
    np.testing.assert_array_equal(akf.R, np.diag(r0))


def test_akf_tracks_a_disturbance_on_its_own_model() -> None:
    # Noise-free data generated by exactly the filter's model (eq. 7, constant ζ): the
    # estimate must converge to the true disturbance, with and without adaptation.
    a_d, b_d, _ = est.akf_matrices(1e-3, IBAR)
    zeta = np.array([0.3, -0.2, 0.5])
    for adaptive in (False, True):
        akf = ref.Akf(inertia=IBAR, adaptive=adaptive)
        x = np.concatenate([np.zeros(6), zeta])
        for k in range(3000):
            u = np.array([math.sin(5e-3 * k), math.cos(7e-3 * k), 0.5])
            x = a_d @ x + b_d @ u
            zeta_hat = akf.step(x[:6], u)
        np.testing.assert_allclose(zeta_hat, zeta, atol=1e-3)


def test_akf_adaptive_step_keeps_covariances_valid() -> None:
    z, u, _ = inertia_plant_data(300, seed=5, noise=0.03)
    akf = ref.Akf(inertia=IBAR, n_r=1e4, n_q=1e4)  # N ≥ P(0)/R(0); see docs/estimators.md
    for k in range(len(z)):
        akf.step(z[k], u[k])
        assert np.array_equal(akf.P, akf.P.T)
        for cov in (akf.Q, akf.R):
            assert np.array_equal(cov, np.diag(np.diag(cov)))
            assert np.all(np.diag(cov) >= 0.0)
    assert not np.allclose(akf.R, 0.1 * np.eye(6))  # adaptation did change R
    assert not np.allclose(akf.Q, 0.001 * np.eye(9))


def test_akf_joseph_form_equals_the_standard_form() -> None:
    # Eq. (18) and its Joseph form (18J), (I − KH) P⁻ (I − KH)ᵀ + K R Kᵀ, are equal in exact
    # arithmetic for the optimal gain K = P⁻Hᵀ S⁻¹: with adaptation (R_full full, the safeguard
    # acting in the first samples at N_R = 100) and without, full and decoupled.
    z, u, _ = inertia_plant_data(800, seed=8, noise=0.03)
    for cls in (ref.Akf, ref.AkfDecoupled):
        for kwargs in ({"adaptive": False}, {"n_r": 1e4, "n_q": 1e4}, {"n_r": 100, "n_q": 100}):
            standard = cls(inertia=IBAR, **kwargs)
            joseph = cls(inertia=IBAR, joseph=True, **kwargs)
            for k in range(len(z)):
                standard.step(z[k], u[k])
                joseph.step(z[k], u[k])
                assert np.array_equal(joseph.P, joseph.P.T)
                assert np.max(np.abs(joseph.P - standard.P)) <= 1e-9 * np.max(np.abs(standard.P))
                assert np.max(np.abs(joseph.x - standard.x)) <= 1e-9 * np.max(np.abs(standard.x))
            assert joseph.guarded_samples == standard.guarded_samples
            np.testing.assert_allclose(joseph.R, standard.R, rtol=1e-9)
            np.testing.assert_allclose(joseph.Q, standard.Q, rtol=1e-9)


def test_akf_joseph_form_is_positive_definite_for_a_wrong_gain() -> None:
    # What (18J) buys: for any gain K, (I − KH) P⁻ (I − KH)ᵀ + K R Kᵀ is a sum of two
    # congruences of positive definite matrices, so an error in K (here 1e-3 relative, as
    # rounding in float makes it when R ≪ H P⁻ Hᵀ) leaves P positive definite, while
    # (I − K H) P⁻ loses its small eigenvalues.
    a_d, _, h = est.akf_matrices(1e-3, IBAR)
    p_prior = a_d @ np.diag(np.full(9, 1e6)) @ a_d.T + 1e-6 * np.eye(9)
    r = 1e-6 * np.eye(6)
    gain = np.linalg.solve(h @ p_prior @ h.T + r, h @ p_prior).T
    wrong = gain * (1.0 + 1e-3 * np.random.default_rng(3).standard_normal(gain.shape))
    i_kh = np.eye(9) - wrong @ h
    standard = i_kh @ p_prior
    joseph = i_kh @ p_prior @ i_kh.T + wrong @ r @ wrong.T
    assert np.linalg.eigvalsh(0.5 * (standard + standard.T))[0] < 0.0
    assert np.linalg.eigvalsh(joseph)[0] > 0.0


def test_akf_with_huge_windows_approaches_the_fixed_filter() -> None:
    # α → 1 and ΔR, ΔQ → 0 as N_R, N_Q → ∞: the adaptive filter tends to the fixed one.
    z, u, _ = inertia_plant_data(500, seed=6, noise=0.03)
    fixed = ref.Akf(inertia=IBAR, adaptive=False)
    slow = ref.Akf(inertia=IBAR, n_r=1e12, n_q=1e12)
    normal = ref.Akf(inertia=IBAR)
    for k in range(len(z)):
        fixed.step(z[k], u[k])
        slow.step(z[k], u[k])
        normal.step(z[k], u[k])
    scale = np.max(np.abs(fixed.x))
    assert np.max(np.abs(slow.x - fixed.x)) < 1e-7 * scale
    assert np.max(np.abs(normal.x - fixed.x)) > 1e-3 * np.max(np.abs(slow.x - fixed.x))


def test_akf_rejects_bad_config_and_bad_input_without_changing_state() -> None:
    for kwargs in ({"n_r": 1.0}, {"n_q": 0.5}, {"r0": -1.0}, {"q0": [1.0] * 8}, {"dt": 0.0}):
        with pytest.raises(ValueError):
            ref.Akf(**kwargs)
    with pytest.raises(ValueError):
        ref.Akf(inertia=0.0)
    for cls in (ref.Akf, ref.AkfDecoupled):
        akf = cls(inertia=IBAR)
        akf.step(np.full(6, 0.1), np.full(3, 0.2))
        before = (akf.x, akf.P, akf.Q, akf.R, akf.e_bar, akf.omega_bar)
        for z_bad, u_bad in (
            (np.zeros(5), np.zeros(3)),
            (np.zeros(6), np.zeros(4)),
            (np.array([0, 0, float("nan"), 0, 0, 0]), np.zeros(3)),
            (np.zeros(6), np.array([0.0, float("inf"), 0.0])),
        ):
            with pytest.raises(ValueError):
                akf.step(z_bad, u_bad)
        after = (akf.x, akf.P, akf.Q, akf.R, akf.e_bar, akf.omega_bar)
        for b, a in zip(before, after):
            np.testing.assert_array_equal(a, b)


def _run_pair(full: ref.Akf, dec: ref.AkfDecoupled, z: np.ndarray, u: np.ndarray) -> float:
    """Run both filters on the same data; the largest |ζ̂_full − ζ̂_decoupled|."""
    worst = 0.0
    for k in range(len(z)):
        zf = full.step(z[k], u[k])
        zd = dec.step(z[k], u[k])
        worst = max(worst, float(np.max(np.abs(zf - zd))))
    return worst


def test_decoupled_akf_equals_full_filter_when_adaptation_is_off() -> None:
    z, u, _ = inertia_plant_data(1000, seed=7, noise=0.03)
    kw = {"inertia": IBAR, "r0": np.linspace(0.05, 0.15, 6), "adaptive": False}
    full, dec = ref.Akf(**kw), ref.AkfDecoupled(**kw)
    worst = _run_pair(full, dec, z, u)
    assert worst <= 1e-12 * np.max(np.abs(full.x[6:]))
    assert np.max(np.abs(full.P - dec.P)) <= 1e-12 * np.max(np.abs(full.P))


def test_decoupled_akf_is_the_full_filter_without_cross_joint_outer_products() -> None:
    # The claim of docs/estimators.md: dropping the cross-joint blocks of (e − ē)(e − ē)ᵀ and
    # (ω̂ − ω̄)(ω̂ − ω̄)ᵀ from the full filter gives exactly the three per-joint filters.
    z, u, _ = inertia_plant_data(1000, seed=8, noise=0.03)
    a_d, b_d, h = est.akf_matrices(1e-3, IBAR)
    r_mask, q_mask = est.decoupling_masks()
    dec = ref.AkfDecoupled(inertia=IBAR, n_r=1e4, n_q=1e4)
    s = est.AkfState(
        np.zeros(9), 100 * np.eye(9), 1e-3 * np.eye(9), 0.1 * np.eye(6), np.zeros(6), np.zeros(9)
    )
    for k in range(len(z)):
        s = est.akf_step(a_d, b_d, h, s, z[k], u[k], 1e4, 1e4, True, r_mask, q_mask)
        dec.step(z[k], u[k])
    assert np.max(np.abs(s.x - dec.x)) <= 1e-10 * np.max(np.abs(s.x))
    assert np.max(np.abs(s.p - dec.P)) <= 1e-10 * np.max(np.abs(s.p))


def test_decoupled_akf_differs_slightly_from_full_filter_with_adaptation() -> None:
    z, u, zeta = inertia_plant_data(2000, seed=9, noise=0.03)
    full, dec = ref.Akf(inertia=IBAR), ref.AkfDecoupled(inertia=IBAR)
    worst = _run_pair(full, dec, z, u)
    # With the paper's windows N_R = N_Q = 1e6 the dropped cross terms weigh ~1e-6: the two
    # filters differ, but by far less than the estimate itself.
    # Measured: about 1e-8 N·m against |ζ| ≤ 0.5 N·m.
    assert worst > 1e-12 * np.max(np.abs(zeta))
    assert worst < 1e-5 * np.max(np.abs(zeta))


def test_lfdm_is_exact_on_the_inertia_plant_and_the_printed_sign_is_not() -> None:
    # Ī θ̈ + ζ = τ with τ, ζ piecewise constant, integrated exactly: θ̇ is piecewise linear,
    # and the LFDM output must equal Z[ζ], Z(s) = σ/(s + σ), sampled exactly.
    rng = np.random.default_rng(10)
    dt, n = 1e-3, 3000
    sigma = np.array([5.0, 2.0, 20.0])
    a = np.exp(-sigma * dt)
    lfdm = ref.Lfdm(sigma=sigma, dt=dt, inertia=IBAR)
    v = y_zeta = np.zeros(3)
    worst = worst_printed = 0.0
    out = lfdm.step(v, np.zeros(3))  # k = 0: at rest, nothing applied yet
    assert np.array_equal(out, np.zeros(3))
    for _ in range(1, n):
        tau = rng.uniform(-1.0, 1.0, 3)
        zeta = rng.uniform(-1.0, 1.0, 3)
        v = v + dt * (tau - zeta) / IBAR  # exact for constant θ̈
        y_zeta = a * y_zeta + (1.0 - a) * zeta  # exact Z[ζ] for piecewise-constant ζ
        out = lfdm.step(v, tau)
        printed = lfdm.y_tau - sigma * IBAR * v - sigma * IBAR * lfdm.y_v  # eqs. (29), (31)
        worst = max(worst, float(np.max(np.abs(out - y_zeta))))
        worst_printed = max(worst_printed, float(np.max(np.abs(printed - y_zeta))))
    assert worst < 1e-12
    assert worst_printed > 1e-2


def test_lfdm_first_order_hold_is_exact_for_a_velocity_ramp() -> None:
    # v(t) = c t: Z[v](t) = c (t − (1 − e^(−σt))/σ), so with τ = 0 the output is
    # −σĪ v + σĪ Z[v] = −c Ī (1 − e^(−σt)).
    dt, c, sigma = 1e-3, 2.5, 7.0
    lfdm = ref.Lfdm(sigma=sigma, dt=dt, inertia=IBAR)
    for k in range(2000):
        t = k * dt
        out = lfdm.step(np.full(3, c * t), np.zeros(3))
        np.testing.assert_allclose(out, -c * IBAR * (1.0 - math.exp(-sigma * t)), atol=1e-14)


def test_amb_is_exact_on_noise_free_data() -> None:
    rng = np.random.default_rng(11)
    fric = ref.FrictionParams()
    amb = ref.Amb(P)
    for p in POSES[:50]:
        theta = ref.ik(P, p)
        dtheta = rng.uniform(-3.0, 3.0, 3)
        tau = rng.uniform(-1.0, 1.0, 3)
        ddtheta = ref.forward_dynamics(P, theta, dtheta, tau, fric)
        accel = ref.jacobian(P, theta) @ ddtheta + ref.jacobian_dot(P, theta, dtheta) @ dtheta
        np.testing.assert_allclose(
            amb.step(theta, dtheta, accel, tau), tau - IBAR * ddtheta, rtol=1e-10, atol=1e-12
        )


# ------------------------------------------------------------------------------------------
# Control
# ------------------------------------------------------------------------------------------


def test_pd_step_response_matches_the_sampled_continuous_response() -> None:
    # Unit step of e at sample 1 (e_0 = 0): the ZOH-equivalent of k_p + k_d N s/(s + N) gives
    # τ_k = k_p + k_d N e^(−N (k − 1) T), the continuous step response sampled exactly.
    kp, kd, n_bw, dt = np.array([25.0, 10.0, 3.0]), np.array([1.0, 0.5, 2.0]), 100.0, 1e-3
    pd = ref.PdController(kp, kd, n_bw, dt)
    assert np.array_equal(pd.step(np.zeros(3)), np.zeros(3))
    for k in range(1, 200):
        expected = kp + kd * n_bw * math.exp(-n_bw * (k - 1) * dt)
        np.testing.assert_allclose(pd.step(np.ones(3)), expected, rtol=1e-12)


def test_pd_has_no_derivative_kick_and_resets() -> None:
    pd = ref.PdController()
    e = np.array([0.1, -0.2, 0.3])
    for _ in range(5):
        np.testing.assert_allclose(pd.step(e), 25.0 * e, rtol=1e-15)
    pd.step(2 * e)
    pd.reset()
    np.testing.assert_allclose(pd.step(e), 25.0 * e, rtol=1e-15)


def test_adaptive_gain_closed_form() -> None:
    lam = ref.adaptive_gain([0.0, 0.5, -2.0], e_m=1.0, k_t=0.3)
    np.testing.assert_allclose(lam, [1.0, 1.0 - 0.7 * 0.5, 0.3], rtol=1e-15)
    lam = ref.adaptive_gain([0.1, 0.1, 0.1], e_m=[0.2, 1.0, 0.05], k_t=[0.5, 0.3, 0.9])
    np.testing.assert_allclose(lam, [0.75, 0.93, 0.9], rtol=1e-15)
    with pytest.raises(ValueError):
        ref.adaptive_gain([0.0, 0.0, 0.0], k_t=1.5)


# ------------------------------------------------------------------------------------------
# Trajectories
# ------------------------------------------------------------------------------------------

TRAJECTORIES = {
    "paper": ref.PaperTrajectory(P),
    "circle": ref.CircleTrajectory(P),
    "adept": ref.AdeptTrajectory(P),
    "adept_small": ref.AdeptTrajectory(P, scale=0.5, z_low=-0.45),
}


@pytest.mark.parametrize("name", sorted(TRAJECTORIES))
def test_trajectory_derivatives_match_central_differences(name: str) -> None:
    traj = TRAJECTORIES[name]
    h = 1e-5
    for t in np.linspace(0.013, 3.1, 40):
        p, dp, ddp = traj.task(t)
        pp, dpp, _ = traj.task(t + h)
        pm, dpm, _ = traj.task(t - h)
        np.testing.assert_allclose(dp, (pp - pm) / (2 * h), atol=1e-7)
        np.testing.assert_allclose(ddp, (dpp - dpm) / (2 * h), atol=1e-5)
        th, dth, ddth = traj(t)
        thp, dthp, _ = traj(t + h)
        thm, dthm, _ = traj(t - h)
        np.testing.assert_allclose(ref.fk(P, th), p, atol=1e-12)
        np.testing.assert_allclose(dth, (thp - thm) / (2 * h), atol=1e-6)
        np.testing.assert_allclose(ddth, (dthp - dthm) / (2 * h), atol=1e-4)


def test_paper_and_circle_closed_form_points() -> None:
    paper, circle = TRAJECTORIES["paper"], TRAJECTORIES["circle"]
    np.testing.assert_allclose(paper.task(0.0)[0], [0.05, 0.0, -0.42], atol=1e-15)
    np.testing.assert_allclose(paper.task(0.5)[0], [0.0, 0.05, -0.42], atol=1e-15)  # ωt = π/2
    np.testing.assert_allclose(paper.task(0.25)[0][2], -0.42 + 0.02, atol=1e-15)  # sin 2ωt = 1
    np.testing.assert_allclose(circle.task(0.375)[0], [0.0, 0.08, -0.42], atol=1e-15)
    np.testing.assert_allclose(paper.task(2.0)[0], paper.task(0.0)[0], atol=1e-15)
    assert np.array_equal(paper.initial_theta(), np.zeros(3))
    np.testing.assert_allclose(circle.initial_theta(), ref.ik(P, circle.task(0.0)[0]))


def test_adept_cycle_geometry_and_smoothness() -> None:
    adept = TRAJECTORIES["adept"]
    a, b = np.array([-0.1525, 0.0, -0.47]), np.array([0.1525, 0.0, -0.47])
    np.testing.assert_allclose(adept.task(0.0)[0], a, atol=1e-15)
    np.testing.assert_allclose(adept.task(0.7)[0], b, atol=1e-15)  # dwelling at B
    np.testing.assert_allclose(adept.task(0.3)[0], [0.0, 0.0, -0.445], atol=1e-15)  # top, mid
    np.testing.assert_allclose(
        adept.task(1.1)[0], [0.0, 0.0, -0.445], atol=1e-15
    )  # on the way back
    np.testing.assert_allclose(adept.task(1.6 + 0.3)[0], adept.task(0.3)[0], atol=1e-14)
    # C²: position, velocity and acceleration continuous at every phase boundary.
    for t_b in (0.6, 0.8, 1.4, 1.6, 0.18, 0.42, 0.98, 1.22):
        left, right = adept.task(t_b - 1e-9), adept.task(t_b + 1e-9)
        for order, (lft, rgt) in enumerate(zip(left, right)):
            assert np.max(np.abs(lft - rgt)) < 1e-6 * 10.0**order
    assert np.max(np.abs(adept.task(0.1)[2])) > 1.0  # it really accelerates


def test_check_reachable_accepts_defaults_and_names_the_failing_sample() -> None:
    for name in ("paper", "circle", "adept"):
        trj.check_reachable(P, TRAJECTORIES[name], 1.6, 0.01)
    # Scaled by 1.8 and lowered to −0.52 m, the cycle starts inside the workspace and leaves it
    # near the end of the first move, at x ≈ 0.273 m.
    with pytest.raises(ValueError, match=r"t=0\.56 s, p=\[0\.273"):
        trj.check_reachable(P, ref.AdeptTrajectory(P, scale=1.8, z_low=-0.52), 1.6, 0.01)
    with pytest.raises(ValueError, match="unknown"):
        ref.make_trajectory(P, {"kind": "paper", "scale": 2.0})


# ------------------------------------------------------------------------------------------
# Random numbers and the closed loop
# ------------------------------------------------------------------------------------------


def test_splitmix64_matches_published_value_and_box_muller() -> None:
    assert sim.SplitMix64(0).next_u64() == 0xE220A8397B1DCDAF
    g = sim.SplitMix64(12345)
    u = np.array([g.uniform() for _ in range(20000)])
    assert np.all(u > 0.0) and np.all(u <= 1.0)
    assert abs(u.mean() - 0.5) < 0.01
    # Box–Muller pairs: n² + n'² = −2 ln u₁ with u₁ the first uniform of the pair.
    g1, g2 = sim.SplitMix64(7), sim.SplitMix64(7)
    for _ in range(100):
        u1 = g2.uniform()
        u2 = g2.uniform()
        n1, n2 = g1.normal(), g1.normal()
        assert n1**2 + n2**2 == pytest.approx(-2.0 * math.log(u1), rel=1e-12)
        assert math.atan2(n2, n1) % (2 * math.pi) == pytest.approx(2 * math.pi * u2, rel=1e-9)
    normals = np.array([g.normal() for _ in range(20000)])
    assert abs(normals.mean()) < 0.03 and abs(normals.var() - 1.0) < 0.05


# 10 RK4 substeps per sample: these tests check the record, not the integration (the
# convergence tests below do), and the NumPy plant is slow: at 100 substeps this fixture took tens of seconds.
SHORT = {"duration": 0.1, "seed": 3, "substeps": 10, "plant": {"integrator": "rk4"}}


@pytest.fixture(scope="module")
def short_run() -> dict[str, np.ndarray]:
    return ref.simulate(SHORT)


def test_simulation_record_is_consistent(short_run: dict[str, np.ndarray]) -> None:
    r = short_run
    n = 100
    assert set(r) == {*sim.RESULT_KEYS, "failures", "fault_counts"}
    assert r["failures"] == {} and not any(r["fault_counts"].values())
    assert r["t"].shape == (n,)
    assert all(r[k].shape == (n, 3) for k in sim.RESULT_KEYS if k not in ("t", "health"))
    assert r["health"].shape == (n, len(sim.NAMES))
    np.testing.assert_array_equal(r["health"][:, :3], 0)  # no faults: every estimate fresh
    np.testing.assert_array_equal(r["health"][:, 3:], 3)  # the baselines are off
    np.testing.assert_allclose(r["t"], np.arange(n) * 1e-3, rtol=0, atol=0)
    # Sample 0: robot at rest at home, no torque yet, so ζ = −Ī θ̈ of the falling robot.
    np.testing.assert_array_equal(r["theta"][0], np.zeros(3))
    ddtheta0 = ref.forward_dynamics(P, np.zeros(3), np.zeros(3), np.zeros(3))
    np.testing.assert_allclose(r["zeta"][0], -IBAR * ddtheta0, rtol=1e-14)
    for k in (0, 37, 99):
        np.testing.assert_allclose(r["p"][k], ref.fk(P, r["theta"][k]), atol=1e-15)
        np.testing.assert_allclose(r["theta_d"][k], ref.ik(P, r["p_d"][k]), atol=1e-15)
    assert np.all(r["lam"] >= 0.3) and np.all(r["lam"] <= 1.0)
    for name in ("akf", "lfdm", "amb"):
        np.testing.assert_allclose(
            ref.mse(r, name), np.mean((r["zeta"] - r[f"zeta_hat_{name}"]) ** 2, axis=0)
        )


def test_simulation_noise_reaches_only_the_estimators(short_run: dict[str, np.ndarray]) -> None:
    # Without compensation the torque depends on the encoder only, so another seed must give
    # the same motion and different estimates; the same seed must repeat the run exactly.
    other = ref.simulate({**SHORT, "seed": 4})
    np.testing.assert_array_equal(other["theta"], short_run["theta"])
    assert np.max(np.abs(other["zeta_hat_amb"] - short_run["zeta_hat_amb"])) > 1e-3
    assert np.max(np.abs(other["zeta_hat_akf"] - short_run["zeta_hat_akf"])) > 0.0
    again = ref.simulate({**SHORT, "duration": 0.03})
    np.testing.assert_array_equal(again["zeta_hat_akf"], short_run["zeta_hat_akf"][:30])


def test_simulation_integrator_converges() -> None:
    # Fourth-order convergence of the RK4 plant in the closed loop. The first 30 ms contain the
    # largest step-size error: the joint velocities pass through the steep Coulomb term
    # (γ4·γ5 = 50 N·m·s/rad on joint 2), where h = 50 µs (20 substeps) is not yet in RK4's
    # asymptotic range: halving h changes θ by ~6e-7 rad, halving it again by ~1e-8 rad.
    runs = {
        s: ref.simulate({**SHORT, "duration": 0.03, "substeps": s})["theta"] for s in (20, 40, 80)
    }
    d_20_40 = float(np.max(np.abs(runs[20] - runs[40])))
    d_40_80 = float(np.max(np.abs(runs[40] - runs[80])))
    assert d_20_40 < 1e-6
    assert d_40_80 < 2e-8
    assert d_40_80 < d_20_40 / 16.0  # at least fourth order once h is small enough


def test_simulation_rejects_bad_config() -> None:
    with pytest.raises(ValueError, match="unknown"):
        ref.simulate({"duraton": 1.0})
    with pytest.raises(ValueError, match="unknown"):
        ref.simulate({"sensors": {"velocity_noise": 0.1}})
    with pytest.raises(ValueError, match="compensate"):
        ref.simulate({"compensate": "kalman"})
