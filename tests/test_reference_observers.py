"""deltaest.reference.observers from first principles: the closed-form ESO gain and poles, zero
steady-state error for constant disturbances, and the momentum residual's first-order answer to
a step of external torque on the exactly integrated rigid-body model."""

from __future__ import annotations

import math

import numpy as np

from deltaest import reference as ref
from deltaest.reference import observers as obs


def test_eso_gain_is_the_closed_form_and_places_a_triple_pole() -> None:
    for w, inertia, dt in ((50.0, 4e-3, 1e-3), (300.0, 1e-2, 5e-4)):
        beta = math.exp(-w * dt)
        gain = obs.eso_gain(dt, inertia, w)
        expected = [
            1 - beta**3,
            1.5 * (1 - beta) ** 2 * (1 + beta) / dt,
            -inertia * (1 - beta) ** 3 / dt**2,
        ]
        np.testing.assert_allclose(gain, expected, rtol=1e-9)
        phi, _ = obs.eso_matrices(dt, inertia)
        e = (np.eye(3) - np.outer(gain, [1.0, 0.0, 0.0])) @ phi
        np.testing.assert_allclose(np.poly(e), np.poly([beta] * 3), rtol=0, atol=1e-12)


def test_eso_matrices_are_the_exact_zero_order_hold() -> None:
    dt, inertia = 1e-3, 4e-3
    phi, gamma = obs.eso_matrices(dt, inertia)
    np.testing.assert_allclose(
        phi, [[1, dt, -(dt**2) / (2 * inertia)], [0, 1, -dt / inertia], [0, 0, 1]], atol=1e-15
    )
    np.testing.assert_allclose(gamma, [dt**2 / (2 * inertia), dt / inertia, 0], atol=1e-15)


def test_eso_recovers_a_constant_disturbance() -> None:
    inertia, dt, zeta = 4e-3, 1e-3, np.array([0.3, -0.2, 0.1])
    eso = obs.Eso(bandwidth=60.0, inertia=inertia, dt=dt)
    theta, dtheta, tau_prev = np.zeros(3), np.zeros(3), np.zeros(3)
    for k in range(1000):
        if k:
            acc = (tau_prev - zeta) / inertia
            theta = theta + dt * dtheta + 0.5 * dt * dt * acc
            dtheta = dtheta + dt * acc
        eso.step(theta, tau_prev)
        tau_prev = np.array([0.1 * math.sin(5 * k * dt), 0.0, 0.2])
    np.testing.assert_allclose(eso.zeta_hat, zeta, atol=1e-9)


def test_momentum_residual_answers_a_torque_step_as_a_first_order_lag() -> None:
    """The friction-free plant under PD + gravity feed-forward and a constant external torque d
    from t = 0 (the plant receives τ − d): r_k = (1 − e^(−K_O t_k)) d, and ζ̂ → ζ."""
    params, dt, gain = ref.DeltaParams(), 1e-3, np.array([20.0, 50.0, 80.0])
    no_friction = ref.FrictionParams(*(np.zeros(3) for _ in range(6)))
    d = np.array([0.3, -0.2, 0.25])
    observer = obs.MomentumObserver(params, gain=gain, dt=dt)
    pd = ref.PdController(25.0, 1.0, 100.0, dt)
    theta0 = ref.ik(params, [0.02, -0.01, -0.42])
    theta, dtheta, tau_prev = theta0.copy(), np.zeros(3), np.zeros(3)
    inertia = ref.nominal_inertia(params)
    worst = 0.0
    for k in range(600):
        if k:
            for _ in range(5):
                theta, dtheta = ref.simulation.rk4_step(
                    params, no_friction, theta, dtheta, tau_prev - d, dt / 5
                )
        zeta_hat = observer.step(theta, dtheta, tau_prev)
        worst = max(worst, float(np.max(np.abs(observer.r - d * (1 - np.exp(-gain * k * dt))))))
        zeta = tau_prev - inertia * ref.forward_dynamics(params, theta, dtheta, tau_prev - d)
        theta_d = theta0 + 0.2 * np.sin(2 * math.pi * k * dt * np.array([1.0, 1.3, 0.7]))
        tau_prev = pd.step(theta_d - theta) + ref.gravity(params, theta)
    assert worst < 2e-5 * 0.3  # the trapezoidal rule's O(T²) error of ∫β
    # After 0.6 s the slowest lag (K_O = 20) has decayed to e^(−12) ≈ 6e-6 of d.
    assert np.max(np.abs(zeta_hat - zeta)) < 1e-5


def test_model_aided_akf_recovers_a_constant_external_torque_at_rest() -> None:
    params = ref.DeltaParams()
    theta0 = ref.ik(params, [0.03, 0.02, -0.4])
    g = ref.gravity(params, theta0)
    d = np.array([0.4, -0.3, 0.2])
    tau = g + d  # held at rest: θ̈ = 0, ζ = τ
    f = obs.ModelAidedAkf(params)
    z = np.concatenate([theta0, np.zeros(3)])
    for _ in range(3000):
        f.step(z, tau)
    np.testing.assert_allclose(f.zeta_hat, tau, atol=1e-4)
    remainder = ref.nominal_inertia(params) * np.linalg.solve(ref.mass_matrix(params, theta0), d)
    np.testing.assert_allclose(f.akf.zeta_hat, remainder, atol=1e-4)
