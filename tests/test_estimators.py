"""The C++ estimators (AKF full and decoupled, LFDM, AMB) against the NumPy reference, on
closed-loop data, and the facts that need no reference: known disturbances on the inertia-only
plant, a textbook Kalman filter, covariance invariants and bad input leaving the state as it was."""

from __future__ import annotations

import numpy as np
import pytest

import deltaest as de
from deltaest import reference as ref

DT = 1e-3
INERTIA = de.DeltaRobot().nominal_inertia


@pytest.fixture(scope="module")
def loop_data() -> dict[str, np.ndarray]:
    """6 s of a real closed loop (PD alone, paper trajectory) turned into the estimators' inputs:
    encoder angles, noisy backward-difference velocities, noisy accelerometer, applied torque."""
    run = de.simulate({"duration": 6.0, "substeps": 10})
    rng = np.random.default_rng(3)
    theta = run.theta
    dtheta_m = np.vstack([np.zeros(3), np.diff(theta, axis=0) / DT])
    dtheta_m += rng.normal(0.0, np.sqrt(1e-3), dtheta_m.shape)
    robot = de.DeltaRobot()
    # τ applied over the interval ending at sample k is the one computed at k − 1.
    tau_prev = np.vstack([np.zeros(3), run.tau[:-1]])
    ddtheta = (tau_prev - run.zeta) / INERTIA
    accel = np.array(
        [
            robot.jacobian(t) @ a + robot.jacobian_dot(t, w) @ w
            for t, w, a in zip(theta, run.dtheta, ddtheta)
        ]
    ) + rng.normal(0.0, np.sqrt(1e-3), theta.shape)
    return {"theta": theta, "dtheta": dtheta_m, "tau": tau_prev, "accel": accel, "zeta": run.zeta}


def assert_rel(a: np.ndarray, b: np.ndarray, rel: float) -> None:
    scale = max(float(np.max(np.abs(b))), 1e-300)
    err = float(np.max(np.abs(np.asarray(a) - np.asarray(b))))
    assert err <= rel * scale, f"max error {err:.3e} > {rel:.1e} * {scale:.3e}"


AKF_VARIANTS = [
    pytest.param(de.Akf, ref.Akf, {}, 1e-10, id="full"),
    pytest.param(de.Akf, ref.Akf, {"adaptive": False}, 1e-10, id="full-fixed"),
    pytest.param(de.Akf, ref.Akf, {"n_r": 2e4, "n_q": 5e3}, 1e-10, id="full-short-windows"),
    pytest.param(de.AkfDecoupled, ref.AkfDecoupled, {}, 1e-10, id="decoupled"),
    pytest.param(de.AkfDecoupled, ref.AkfDecoupled, {"n_r": 2e4, "n_q": 5e3}, 1e-10,
                 id="decoupled-short"),
    # N_R < P(0)/R(0): the safeguard of eq. (14) acts (docs/estimators.md, Numerics), on the
    # same samples in both. The full filter's P then has a smallest eigenvalue ~1e-14 of its
    # largest, and the rounding of P⁻ − P⁻Hᵀ S⁻¹ H P⁻ grows to a relative 6e-6 in ζ̂ over the
    # 6 s (1e-7 in P); the decoupled filter's per-joint P stays well conditioned.
    pytest.param(de.Akf, ref.Akf, {"n_r": 100, "n_q": 100}, 1e-4, id="full-guarded"),
    pytest.param(de.AkfDecoupled, ref.AkfDecoupled, {"n_r": 100, "n_q": 100}, 1e-10,
                 id="decoupled-guarded"),
]


@pytest.mark.parametrize(("cpp_cls", "ref_cls", "kw", "rel"), AKF_VARIANTS)
def test_akf_equals_reference(loop_data, cpp_cls, ref_cls, kw, rel) -> None:
    cpp = cpp_cls(de.AkfConfig(**kw), inertia=INERTIA, dt=DT)
    py = ref_cls(dt=DT, inertia=INERTIA, **kw)
    z = np.hstack([loop_data["theta"], loop_data["dtheta"]])
    ours = np.array([cpp.step(zk, uk) for zk, uk in zip(z, loop_data["tau"])])
    theirs = np.array([py.step(zk, uk) for zk, uk in zip(z, loop_data["tau"])])
    assert len(ours) >= 5000
    assert_rel(ours, theirs, rel)
    assert_rel(cpp.x, py.x, rel)
    assert_rel(cpp.P, py.P, rel)
    assert_rel(np.diag(cpp.Q), np.diag(py.Q), rel)
    assert_rel(np.diag(cpp.R), np.diag(py.R), rel)
    assert cpp.guarded_samples == py.guarded_samples
    assert (cpp.guarded_samples > 0) == (kw.get("n_r", 1e6) < 1000)


def test_akf_predict_equals_reference(loop_data) -> None:
    cpp, py = de.Akf(), ref.Akf(dt=DT, inertia=INERTIA)
    z = np.hstack([loop_data["theta"], loop_data["dtheta"]])
    for k in range(2000):
        if k % 7 == 3:  # a dropped sample
            cpp.predict(loop_data["tau"][k])
            py.predict(loop_data["tau"][k])
        else:
            cpp.step(z[k], loop_data["tau"][k])
            py.step(z[k], loop_data["tau"][k])
    assert_rel(cpp.x, py.x, 1e-10)
    assert_rel(cpp.P, py.P, 1e-10)


def test_fixed_akf_is_a_textbook_kalman_filter(loop_data) -> None:
    """Adaptation off: exactly the standard linear KF with fixed Q and R on the model of eq. 8."""
    cpp = de.Akf(de.AkfConfig(adaptive=False))
    b = DT / INERTIA
    F = np.eye(9)
    F[0:3, 3:6] = DT * np.eye(3)
    F[3:6, 6:9] = -b * np.eye(3)
    B = np.zeros((9, 3))
    B[3:6] = b * np.eye(3)
    H = np.hstack([np.eye(6), np.zeros((6, 3))])
    kf = ref.TextbookKalman(
        F, B, H, 1e-3 * np.eye(9), 0.1 * np.eye(6), np.zeros(9), 100 * np.eye(9)
    )
    z = np.hstack([loop_data["theta"], loop_data["dtheta"]])
    for zk, uk in zip(z[:3000], loop_data["tau"][:3000]):
        cpp.step(zk, uk)
        kf.predict(uk)
        kf.update(zk)
    assert_rel(cpp.x, kf.x, 1e-10)
    assert_rel(cpp.P, kf.P, 1e-10)


def test_decoupled_departure_from_full_filter_is_small(loop_data) -> None:
    """The decoupled AKF drops the cross-joint terms of the innovation outer products; with
    adaptation off nothing couples the joints and the two filters agree to rounding."""
    z = np.hstack([loop_data["theta"], loop_data["dtheta"]])
    for kw, low, high in (
        ({"adaptive": False}, 0.0, 1e-12),
        ({}, 1e-12, 1e-5),
        ({"n_r": 2e4, "n_q": 5e3}, 1e-10, 1e-2),
    ):
        full, dec = de.Akf(de.AkfConfig(**kw)), de.AkfDecoupled(de.AkfConfig(**kw))
        a = np.array([full.step(zk, uk) for zk, uk in zip(z, loop_data["tau"])])
        b = np.array([dec.step(zk, uk) for zk, uk in zip(z, loop_data["tau"])])
        rel = np.max(np.abs(a - b)) / np.max(np.abs(a))
        assert low <= rel <= high, (kw, rel)


def test_lfdm_and_amb_equal_reference(loop_data) -> None:
    robot = de.DeltaRobot()
    lfdm, lfdm_ref = (
        de.Lfdm(sigma=[5.0, 3.0, 8.0], dt=DT, inertia=INERTIA),
        ref.Lfdm(sigma=[5.0, 3.0, 8.0], dt=DT, inertia=INERTIA),
    )
    amb, amb_ref = de.Amb(robot), ref.Amb(ref.DeltaParams())
    a, b, c, d = [], [], [], []
    for th, w, acc, u in zip(
        loop_data["theta"], loop_data["dtheta"], loop_data["accel"], loop_data["tau"]
    ):
        a.append(lfdm.step(w, u))
        b.append(lfdm_ref.step(w, u))
        c.append(amb.step(th, w, acc, u))
        d.append(amb_ref.step(th, w, acc, u))
    assert len(a) >= 5000
    assert_rel(np.array(a), np.array(b), 1e-10)
    assert_rel(np.array(c), np.array(d), 1e-10)


# ---- known disturbances on the inertia-only plant I θ̈ + ζ = τ ------------------------------


def inertia_plant(zeta: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact samples of θ, θ̇ and θ̈ for ζ and τ held over each interval (ζ_k, τ_k act on
    [t_{k−1}, t_k]); θ(0) = θ̇(0) = 0."""
    acc = (tau - zeta) / INERTIA
    acc[0] = 0.0
    dtheta = np.cumsum(acc * DT, axis=0)
    theta = np.cumsum(np.vstack([np.zeros(3), dtheta[:-1]]) * DT + 0.5 * acc * DT**2, axis=0)
    return theta, dtheta, acc


def known_disturbances(n: int) -> dict[str, np.ndarray]:
    t = np.arange(n) * DT
    step = np.where(t[:, None] >= 1.0, [0.4, -0.3, 0.2], [0.1, 0.1, -0.1])
    return {
        "constant": np.tile([0.3, -0.2, 0.5], (n, 1)),
        "step": step,
        "sinusoid": 0.3 * np.sin(2 * np.pi * 0.5 * t[:, None] + [0.0, 1.0, 2.0]),
    }


@pytest.mark.parametrize("kind", ["constant", "step", "sinusoid"])
def test_known_disturbance_is_recovered(kind) -> None:
    n = 4000
    zeta = known_disturbances(n)[kind]
    t = np.arange(n) * DT
    tau = 0.2 * np.sin(2 * np.pi * 1.0 * t[:, None] + [0.0, 0.5, 1.0])  # excites the plant
    tau[0] = 0.0
    zeta[0] = 0.0
    theta, dtheta, _ = inertia_plant(zeta, tau)

    # LFDM: exact (to rounding) against Z[ζ] of the piecewise-constant ζ, noise-free.
    lfdm = de.Lfdm(sigma=5.0, dt=DT, inertia=INERTIA)
    est = np.array([lfdm.step(w, u) for w, u in zip(dtheta, tau)])
    a = np.exp(-5.0 * DT)
    zf = np.zeros(3)
    filtered = []
    for zk in zeta:
        zf = a * zf + (1 - a) * zk
        filtered.append(zf)
    np.testing.assert_allclose(est, np.array(filtered), atol=1e-11)

    # AKF on measurements with the paper's noise levels: after the transient (1.5 s after the
    # last change) the estimate is within 0.05 N·m of ζ for a constant/step; for the 0.5 Hz
    # sinusoid the random-walk model lags, bounded here by 0.08 N·m (amplitude 0.3 N·m).
    rng = np.random.default_rng(11)
    z = np.hstack([theta, np.vstack([np.zeros(3), np.diff(theta, axis=0) / DT])])
    z[:, 3:] += rng.normal(0, np.sqrt(1e-3), (n, 3))
    akf = de.Akf()
    est = np.array([akf.step(zk, uk) for zk, uk in zip(z, tau)])
    settle = t >= 2.5
    tol = 0.08 if kind == "sinusoid" else 0.05
    assert np.max(np.abs(est[settle] - zeta[settle])) < tol
    assert np.max(np.abs(est[settle] - zeta[settle])) < 0.5 * np.max(np.abs(zeta))


def test_amb_is_exact_on_noise_free_data() -> None:
    robot = de.DeltaRobot()
    amb = de.Amb(robot)
    rng = np.random.default_rng(5)
    for _ in range(200):
        theta = robot.ik([*rng.uniform(-0.1, 0.1, 2), rng.uniform(-0.48, -0.35)])
        dtheta, tau, zeta = rng.uniform(-2, 2, 3), rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
        ddtheta = (tau - zeta) / INERTIA
        accel = robot.jacobian(theta) @ ddtheta + robot.jacobian_dot(theta, dtheta) @ dtheta
        np.testing.assert_allclose(amb.step(theta, dtheta, accel, tau), zeta, atol=1e-11)


def test_akf_covariance_stays_positive_definite_on_long_noisy_run() -> None:
    """P symmetric positive definite and everything finite over many noisy steps (the 10⁶-step
    version runs in C++: tests/cpp/test_estimators.cpp)."""
    rng = np.random.default_rng(2)
    akf = de.Akf(de.AkfConfig(n_r=2e4, n_q=2e4))
    theta = np.zeros(3)
    for k in range(20_000):
        theta = 0.1 * np.sin(2 * np.pi * 0.3 * k * DT + np.arange(3))
        z = np.hstack([theta + rng.normal(0, 1e-3, 3), rng.normal(0, 0.03, 3)])
        zeta = akf.step(z, 0.1 * np.ones(3))
        assert np.all(np.isfinite(zeta))
        if k % 1000 == 999:
            P = akf.P
            np.testing.assert_array_equal(P, P.T)
            assert np.linalg.eigvalsh(P).min() > 0


# ---- bad input ---------------------------------------------------------------------------


def snapshot(est) -> list[np.ndarray]:
    names = [n for n in ("x", "P", "Q", "R", "estimate") if hasattr(est, n)]
    return [np.array(getattr(est, n), copy=True) for n in names]


@pytest.mark.parametrize(
    "make",
    [
        lambda: de.Akf(),
        lambda: de.AkfDecoupled(),
        lambda: de.Lfdm(),
        lambda: de.Amb(de.DeltaRobot()),
    ],
    ids=["akf", "akf-decoupled", "lfdm", "amb"],
)
def test_bad_input_leaves_state_unchanged(make) -> None:
    est = make()
    robot = de.DeltaRobot()
    theta = robot.ik([0.02, 0.01, -0.42])
    good = {
        "Akf": (
            (np.hstack([theta, [0.1, 0.2, 0.3]]), [0.1, 0.2, 0.3]),
            (np.full(6, np.nan), [0, 0, 0]),
            (np.zeros(5), [0, 0, 0]),
        ),
        "AkfDecoupled": (
            (np.hstack([theta, [0.1, 0.2, 0.3]]), [0.1, 0.2, 0.3]),
            (np.zeros(6), [0, np.inf, 0]),
            (np.zeros(6), [0, 0]),
        ),
        "Lfdm": (
            ([0.1, 0.2, 0.3], [0.1, 0.2, 0.3]),
            ([0, np.nan, 0], [0, 0, 0]),
            ([0, 0], [0, 0, 0]),
        ),
        "Amb": (
            (theta, [0.1, 0.2, 0.3], [0.1, 0.0, 0.2], [0.1, 0.2, 0.3]),
            (theta, [0, 0, 0], [np.nan, 0, 0], [0, 0, 0]),
            ([0.0, 0.0, 3.0], [0, 0, 0], [0, 0, 0], [0, 0, 0]),
        ),
    }[type(est).__name__]
    ok, *bad = good
    for _ in range(5):
        est.step(*ok)
    before = snapshot(est)
    for args in bad:
        with pytest.raises(ValueError):
            est.step(*args)
        for a, b in zip(before, snapshot(est)):
            np.testing.assert_array_equal(a, b)


def test_invalid_configuration_is_rejected() -> None:
    with pytest.raises(ValueError, match="n_r"):
        de.Akf(de.AkfConfig(n_r=1.0))
    with pytest.raises(ValueError, match="r0"):
        de.Akf(de.AkfConfig(r0=[0.1, 0.1, -0.1, 0.1, 0.1, 0.1]))
    with pytest.raises(ValueError):
        de.AkfConfig(q0=[1.0, 2.0])
    with pytest.raises(ValueError, match="sigma"):
        de.Lfdm(sigma=-1.0)
    with pytest.raises(ValueError, match="dt"):
        de.Lfdm(dt=0.0)
    # wrong types name the argument and the value; small values are printed readably
    with pytest.raises(ValueError, match=r"inertia must be a number, got \[0\.001, 0\.001"):
        de.Akf(inertia=[1e-3] * 3)
    with pytest.raises(ValueError, match="inertia must be a number, got 'a'"):
        de.Lfdm(inertia="a")
    with pytest.raises(ValueError, match="r0 must be an array of real numbers, got 'x' \\(a string\\)"):
        de.AkfConfig(r0="x")
    with pytest.raises(de.Error, match=r"^dt must be finite and positive, got -1e-09$"):
        de.Akf(dt=-1e-9)
    with pytest.raises(de.Error, match=r"^inertia must be finite and positive, got 0$"):
        de.AkfDecoupled(de.AkfConfig(), inertia=0.0)
    with pytest.raises(de.Error, match=r"^n_r must be finite and greater than 1, got 1$"):
        de.AkfConfig(n_r=1.0)


def test_short_window_is_guarded_on_the_paper_run() -> None:
    """N_R = N_Q < P(0)/R(0) = 1000 (docs/estimators.md, Numerics): eq. (14) alone makes R(k)
    indefinite in the first sample, and at N = 100 the filter failed at the second. With the
    safeguard both run the 10 s of the paper run, P positive semi-definite at every sample
    (smallest eigenvalue ≥ −1e-12 of the largest). At N = 1000 the guard acts on the first
    sample only; at N = 100 on the first and, the window being short, on many later ones
    (3356 of 10⁴ samples for the full filter and 404 for the decoupled one on the default plant;
    3355 and 404 on RK4 at 100 substeps: whether a sample crosses the guard's threshold moves with
    the plant's last digits, so the test asks for "many", not for the count)."""
    for n, want in ((1000, {"Akf": 1, "AkfDecoupled": 1}), (100, {"Akf": 1000, "AkfDecoupled": 100})):
        run = de.simulate({"duration": 10.0, "akf": {"n_r": n, "n_q": n}})
        assert not run.failures
        z = np.hstack([run.theta_m, run.dtheta_m])
        tau_prev = np.vstack([np.zeros(3), run.tau[:-1]])  # the torque held over each interval
        for cls in (de.Akf, de.AkfDecoupled):
            f = cls(de.AkfConfig(n_r=float(n), n_q=float(n)))
            guarded = []
            for k, (zk, uk) in enumerate(zip(z, tau_prev, strict=True)):
                before = f.guarded_samples
                zeta = f.step(zk, uk)
                if cls is de.Akf:  # the run's AKF (observing only, PD alone) took the same inputs
                    np.testing.assert_array_equal(zeta, run.zeta_hat_akf[k])
                if f.guarded_samples > before:
                    guarded.append(k)
                eig = np.linalg.eigvalsh(f.P)
                assert eig[0] >= -1e-12 * eig[-1], (n, cls.__name__, k, eig[0], eig[-1])
            assert len(z) == 10_000
            assert guarded[0] == 0, (n, cls.__name__)
            if n == 1000:  # the first sample only
                assert len(guarded) == want[cls.__name__], (n, cls.__name__, len(guarded))
            else:  # the first and many later ones
                assert len(guarded) > want[cls.__name__], (n, cls.__name__, len(guarded))


def test_guarded_sample_matches_the_closed_form() -> None:
    """One sample from x(0) = 0 with z = 0, u = 0 and N_R = 10: eq. (14) gives R(1) = α₁ r I −
    H P⁻ Hᵀ/N_R, indefinite (diagonal ≈ 0.09 − 10), so the safeguard takes R = α₁ r I, and per
    joint P = P⁻ − M S⁻¹ Mᵀ with P⁻ = [[a, pT, 0], [pT, b, pc], [0, pc, p + q]], a = p(1 + T²) + q,
    b = p(1 + c²) + q, c = −T/Ī, S = [[a + ρ, pT], [pT, b + ρ]], ρ = α₁ r, M = P⁻[:, :2]. The C++
    filters and the reference's agree with it."""
    p, q, r, n, T = 100.0, 1e-3, 0.1, 10.0, DT
    c, rho = -T / INERTIA, (n - 1) / n * r
    a, b = p * (1 + T * T) + q, p * (1 + c * c) + q
    pm = np.array([[a, p * T, 0.0], [p * T, b, p * c], [0.0, p * c, p + q]])
    det = (a + rho) * (b + rho) - (p * T) ** 2
    s_inv = np.array([[b + rho, -p * T], [-p * T, a + rho]]) / det
    p_joint = pm - pm[:, :2] @ s_inv @ pm[:, :2].T
    want = np.kron(p_joint, np.eye(3))  # state order [θ1..3, θ̇1..3, ζ1..3]
    cfg = {"p0": p, "q0": q, "r0": r, "n_r": n, "n_q": n}
    for f in (de.Akf(de.AkfConfig(**cfg), inertia=INERTIA, dt=T),
              de.AkfDecoupled(de.AkfConfig(**cfg), inertia=INERTIA, dt=T),
              ref.Akf(dt=T, inertia=INERTIA, **cfg), ref.AkfDecoupled(dt=T, inertia=INERTIA, **cfg)):
        f.step(np.zeros(6), np.zeros(3))
        assert f.guarded_samples == 1, type(f)
        np.testing.assert_allclose(f.P, want, rtol=0, atol=1e-10 * p, err_msg=str(type(f)))
        np.testing.assert_allclose(np.diag(f.R), rho, rtol=1e-12, err_msg=str(type(f)))
        np.testing.assert_array_equal(f.x, np.zeros(9))


def test_reset_restores_the_initial_state(loop_data) -> None:
    akf = de.Akf()
    x0, p0 = akf.x.copy(), akf.P.copy()
    for zk, uk in zip(np.hstack([loop_data["theta"], loop_data["dtheta"]])[:100], loop_data["tau"]):
        akf.step(zk, uk)
    assert not np.array_equal(akf.x, x0)
    akf.reset()
    np.testing.assert_array_equal(akf.x, x0)
    np.testing.assert_array_equal(akf.P, p0)
