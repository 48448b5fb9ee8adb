"""The momentum observer on N joints with the model from the caller (the library compiles N = 1,
3, 6): dispatch on ``joints=``, the C++ observer against the NumPy reference on coupled,
moving models, a planar two-link arm with a step of external torque (the residual answers as
1 − e^(−K_O t), a fact needing no reference), ``run``, pickling and copying, and errors that
name the argument and leave the state as it was."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import deltaest as de
from deltaest.reference import observers as ref

DT = 1e-3


def random_models(
    n: int, steps: int, seed: int = 5
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(dtheta, tau, M, C, G) per sample: M symmetric positive definite and coupled, moving
    smoothly from sample to sample; C, G, dtheta and tau smooth too."""
    rng = np.random.default_rng(seed)
    t = DT * np.arange(steps)[:, None]
    phase = rng.uniform(0, 2 * np.pi, (1, n))
    dtheta = 0.5 * np.sin(3.0 * t + phase)
    tau = 0.2 * np.cos(2.0 * t + phase) + rng.normal(0.0, 0.01, (steps, n))
    G = 0.3 * np.cos(1.5 * t + 2 * phase)
    base = rng.normal(0.0, 0.05, (n, n))
    wobble = rng.normal(0.0, 0.02, (n, n))
    M = np.empty((steps, n, n))
    C = np.empty((steps, n, n))
    for k in range(steps):
        a = base + np.sin(2.0 * t[k, 0]) * wobble
        M[k] = a @ a.T + np.diag(4e-3 * 2.0 ** -np.arange(n))
        C[k] = 0.01 * np.cos(t[k, 0]) * (base - wobble.T)
    return dtheta, tau, M, C, G


@pytest.mark.parametrize("n", [1, 3, 6])
def test_joints_dispatches_to_the_observer_on_the_callers_model(n: int) -> None:
    obs = de.MomentumObserver(joints=n, inertia=[1e-3] * n, gain=50.0)
    assert type(obs).__name__ == f"MomentumObserver{n}" and obs.joints == n
    assert obs.estimate.shape == (n,) and obs.poles.shape == (n,)
    np.testing.assert_array_equal(obs.inertias, np.full(n, 1e-3))
    np.testing.assert_array_equal(obs.poles, np.exp(-50.0 * DT))
    config = de.MomentumObserverConfig(joints=n)
    assert config.joints == n and config.gain.shape == (n,) and np.all(config.gain == 100.0)
    # Without joints= the observer is the Delta's, on its own model.
    assert type(de.MomentumObserver()) is de.MomentumObserver
    with pytest.raises(de.Error, match="robot= gives the Delta's own model") as info:
        de.MomentumObserver(de.DeltaRobot(), joints=n)
    assert info.value.field == "robot"
    # Every joint count has its per-joint inertias as an array, three joints too.
    np.testing.assert_array_equal(obs.inertia, np.full(n, 1e-3))


@pytest.mark.parametrize("cls", [de.MomentumObserver, de.MomentumObserverConfig])
@pytest.mark.parametrize("joints", [0, 2, 7, 2.5, "6", True, 2**70])
def test_an_unsupported_joint_count_is_named(cls: type, joints: object) -> None:
    with pytest.raises(de.Error, match="joints must be one of 1, 3, 6") as info:
        cls(joints=joints)
    assert info.value.field == "joints"


@pytest.mark.parametrize("n", [1, 3, 6])
def test_cpp_equals_the_reference(n: int) -> None:
    dtheta, tau, M, C, G = random_models(n, 400)
    inertia = 4e-3 * 2.0 ** -np.arange(n)
    gain = 30.0 + 10.0 * np.arange(n)
    obs = de.MomentumObserver(joints=n, inertia=inertia, gain=gain, dt=DT)
    r = ref.MomentumObserverN(joints=n, inertia=inertia, gain=gain, dt=DT)
    scale = 0.0
    for k in range(len(tau)):
        if k == 200:  # a sample without a measurement: both start the momentum afresh
            held = obs.estimate
            obs.skip()
            np.testing.assert_array_equal(obs.estimate, held)  # ζ̂ held
            np.testing.assert_allclose(held, r.skip(), rtol=0, atol=1e-12 * max(scale, 1.0))
            continue
        got = obs.step(dtheta[k], tau[k], M[k], C[k], G[k])
        want = r.step(dtheta[k], tau[k], M[k], C[k], G[k])
        scale = max(scale, float(np.abs(want).max()))
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * max(scale, 1.0), err_msg=f"{k}")
        np.testing.assert_allclose(obs.residual, r.r, rtol=0, atol=1e-12 * max(scale, 1.0))
    assert scale > 0.05
    # C given through its products gives the same estimates.
    products = de.MomentumObserver(joints=n, inertia=inertia, gain=gain, dt=DT)
    fresh = ref.MomentumObserverN(joints=n, inertia=inertia, gain=gain, dt=DT)
    for k in range(50):
        got = products.step_products(
            dtheta[k], tau[k], M[k], C[k] @ dtheta[k], C[k].T @ dtheta[k], G[k]
        )
        want = fresh.step(dtheta[k], tau[k], M[k], C[k], G[k])
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * max(scale, 1.0))


# ---- a planar two-link arm (joints 0, 1) and a free joint (2) ---------------------------------

M1, M2, L1, LC1, LC2, I1, I2, I3, GRAV = 1.2, 0.8, 0.3, 0.15, 0.12, 0.02, 0.01, 0.005, 9.81


def arm_model(q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M(q), C(q, q̇) (from the Christoffel symbols, so Ṁ = C + Cᵀ) and G(q) of the arm."""
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    M = np.zeros((3, 3))
    M[0, 0] = I1 + I2 + M1 * LC1**2 + M2 * (L1**2 + LC2**2 + 2 * L1 * LC2 * c2)
    M[0, 1] = M[1, 0] = I2 + M2 * (LC2**2 + L1 * LC2 * c2)
    M[1, 1] = I2 + M2 * LC2**2
    M[2, 2] = I3
    h = -M2 * L1 * LC2 * s2
    C = np.zeros((3, 3))
    C[0, 0], C[0, 1] = h * dq[1], h * (dq[0] + dq[1])
    C[1, 0] = -h * dq[0]
    G = np.zeros(3)
    G[1] = M2 * LC2 * GRAV * np.cos(q[0] + q[1])
    G[0] = (M1 * LC1 + M2 * L1) * GRAV * np.cos(q[0]) + G[1]
    return M, C, G


def test_the_arm_model_satisfies_the_momentum_identity() -> None:
    """Ṁ = C + Cᵀ, by central differences along a motion: what β = G − Cᵀq̇ needs."""
    q, dq = np.array([0.3, -0.7, 0.1]), np.array([1.1, -0.6, 0.4])
    h = 1e-6
    dM = (arm_model(q + h * dq, dq)[0] - arm_model(q - h * dq, dq)[0]) / (2 * h)
    C = arm_model(q, dq)[1]
    np.testing.assert_allclose(dM, C + C.T, rtol=0, atol=1e-8)


def simulate_arm(
    d: np.ndarray, k0: int, steps: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The arm under PD tracking with gravity compensation, τ held over each 1 ms sample, and an
    external torque d from sample k0 on (M q̈ + C q̇ + G + d = τ), integrated to 1e-11.
    Returns per sample k: q_k, q̇_k, the τ held over [t_(k−1), t_k], and q̈ just before t_k."""
    q0 = np.array([0.4, -0.8, 0.0])
    x = np.concatenate([q0, np.zeros(3)])
    q_s, dq_s, tau_s, ddq_s = (np.zeros((steps, 3)) for _ in range(4))
    tau = arm_model(q0, np.zeros(3))[2]

    def accel(q: np.ndarray, dq: np.ndarray, tau: np.ndarray, on: bool) -> np.ndarray:
        M, C, G = arm_model(q, dq)
        return np.linalg.solve(M, tau - C @ dq - G - (d if on else 0.0))

    for k in range(steps):
        on = k >= k0  # d acts over [t_(k−1), t_k] from sample k0 on
        if k > 0:
            sol = solve_ivp(
                lambda _, y: np.concatenate([y[3:], accel(y[:3], y[3:], tau, on)]),
                (0.0, DT), x, method="DOP853", rtol=1e-11, atol=1e-13,
            )
            x = sol.y[:, -1]
        q_s[k], dq_s[k], tau_s[k] = x[:3], x[3:], tau
        ddq_s[k] = accel(x[:3], x[3:], tau, on)
        t = k * DT
        q_d = q0 + 0.3 * np.sin(2 * np.pi * 1.5 * t) * np.array([1.0, -1.0, 0.5])
        tau = arm_model(x[:3], x[3:])[2] + 40.0 * (q_d - x[:3]) - 4.0 * x[3:]
    return q_s, dq_s, tau_s, ddq_s


def test_a_step_of_external_torque_on_a_two_link_arm_is_a_first_order_lag() -> None:
    """With the exact model, r(t_k) = d (1 − e^(−K_O (t_k − t_0))), to the trapezoidal rule's
    O(T²) error on ∫β, and ζ̂ then equals the true ζ = τ − Ī q̈ (zero steady-state error)."""
    d = np.array([0.5, -0.3, 0.05])
    gain = np.array([40.0, 60.0, 80.0])
    inertia = np.array([0.08, 0.02, I3])
    k0, steps = 100, 600
    q, dq, tau, ddq = simulate_arm(d, k0, steps)
    assert np.abs(dq[:, :2]).max() > 1.0  # the arm moves: C and the varying M matter
    obs = de.MomentumObserver(joints=3, inertia=inertia, gain=gain, dt=DT)
    worst_r, worst_zeta = 0.0, 0.0
    for k in range(steps):
        M, C, G = arm_model(q[k], dq[k])
        zeta_hat = obs.step(dq[k], tau[k], M, C, G)
        lag = 1 - np.exp(-gain * DT * (k - k0 + 1)) if k >= k0 else np.zeros(3)
        worst_r = max(worst_r, float(np.abs(obs.residual - lag * d).max()))
        if k >= steps - 100:  # e^(−40 · 0.4) ≈ 1e-7
            zeta = tau[k] - inertia * ddq[k]
            worst_zeta = max(worst_zeta, float(np.abs(zeta_hat - zeta).max()))
    assert worst_r < 1e-4 * np.abs(d).max()
    assert worst_zeta < 1e-4 * np.abs(d).max()


# ---- run, pickling, errors ---------------------------------------------------------------------


@pytest.mark.parametrize("n", [1, 3, 6])
def test_run_equals_step_and_pickle_continues_the_run(n: int) -> None:
    dtheta, tau, M, C, G = random_models(n, 300, seed=9)
    a = de.MomentumObserver(joints=n, inertia=2e-3, gain=70.0)
    b = de.MomentumObserver(joints=n, inertia=2e-3, gain=70.0)
    stepped = np.array([a.step(*(x[k] for x in (dtheta, tau, M, C, G))) for k in range(150)])
    np.testing.assert_array_equal(b.run(dtheta[:150], tau[:150], M[:150], C[:150], G[:150]), stepped)
    rest = (dtheta[150:], tau[150:], M[150:], C[150:], G[150:])
    copies = [pickle.loads(pickle.dumps(b)), copy.deepcopy(b), copy.copy(b)]
    expected = b.run(*rest)
    for other in copies:
        assert type(other) is type(b) and repr(other) == repr(b)
        np.testing.assert_array_equal(other.run(*rest), expected)
    rebuilt = eval(repr(a), {"MomentumObserver": de.MomentumObserver})
    assert type(rebuilt) is type(a) and repr(rebuilt) == repr(a)


def test_bad_inputs_name_the_argument_and_leave_the_state() -> None:
    n = 6
    dtheta, tau, M, C, G = random_models(n, 20)
    obs = de.MomentumObserver(joints=n, inertia=2e-3)
    obs.run(dtheta[:10], tau[:10], M[:10], C[:10], G[:10])
    before = pickle.dumps(obs)

    def refused(field: str, match: str, *args: object) -> None:
        with pytest.raises(de.Error, match=match) as info:
            obs.step(*args)
        assert info.value.field == field
        assert pickle.dumps(obs) == before

    k = 10
    refused("M", r"M must have shape \(6, 6\), got \(6, 5\)", dtheta[k], tau[k], M[k][:, :5], C[k], G[k])
    refused("dtheta", r"shape \(6,\)", dtheta[k][:3], tau[k], M[k], C[k], G[k])
    bad = C[k].copy()
    bad[2, 3] = np.nan
    refused("C", "C must be finite", dtheta[k], tau[k], M[k], bad, G[k])
    upper = np.triu(M[k])
    refused("M", "M must be symmetric", dtheta[k], tau[k], upper, C[k], G[k])
    refused("M", "positive definite", dtheta[k], tau[k], -M[k], C[k], G[k])
    # M positive definite, but a torque too large for double: not M's fault.
    with pytest.raises(de.Error, match="not finite") as info:
        obs.step(dtheta[k], np.full(n, 1e308), M[k] * 1e-10, C[k], G[k])
    assert info.value.field is None and pickle.dumps(obs) == before
    # run stops at the bad sample, the observer as after the one before it.
    Ms = M[10:].copy()
    Ms[4] = np.triu(Ms[4])
    expected = pickle.loads(before)
    expected.run(dtheta[10:14], tau[10:14], M[10:14], C[10:14], G[10:14])
    with pytest.raises(de.Error, match="sample 4") as info:
        obs.run(dtheta[10:], tau[10:], Ms, C[10:], G[10:])
    assert info.value.status == de.Status.INVALID_INPUT
    assert pickle.dumps(obs) == pickle.dumps(expected)
    with pytest.raises(ValueError, match=r"M must have shape \(10, 6, 6\)"):
        obs.run(dtheta[10:], tau[10:], M[10:, :, :5], C[10:], G[10:])
    with pytest.raises(de.Error, match="gain") as info:
        de.MomentumObserver(joints=n, gain=[100.0] * 5 + [-1.0])
    assert info.value.field == "gain[5]"
    with pytest.raises(de.Error, match="inertia") as info:
        de.MomentumObserver(joints=n, inertia=[1e-3] * 5 + [0.0])
    assert info.value.field == "inertia[5]"
