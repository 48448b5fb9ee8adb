"""The AKF and the decoupled AKF on N joints from Python (the library compiles N = 1, 3, 6):
run-time dispatch on ``joints=``, the C++ filters against the NumPy reference for N = 1 and 6,
a constant disturbance recovered on N independent inertia plants (a fact needing no reference),
pickling and copying, and errors that name the argument and value."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

import deltaest as de
from deltaest.reference import estimators as est

DT = 1e-3


def plants(
    n: int, steps: int, seed: int = 3
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """n independent joints I_j theta'' = tau_j - zeta_j advanced as the AKF's model (eq. 8),
    with constant zeta_j and tau_j = zeta_j + a_j sin(2 pi f_j t): (inertia, zeta, z, u)."""
    rng = np.random.default_rng(seed)
    inertia = 4e-3 * 2.0 ** -np.arange(n)
    zeta = rng.uniform(-1.0, 1.0, n)
    f = 0.5 + 0.37 * np.arange(n)
    t = DT * np.arange(steps)
    u = zeta + 0.02 * 2.0 ** -np.arange(n) * np.sin(2 * np.pi * np.outer(t, f))
    theta, dtheta = np.zeros(n), np.zeros(n)
    z = np.empty((steps, 2 * n))
    for k in range(steps):
        theta = theta + DT * dtheta
        dtheta = dtheta + DT / inertia * (u[k] - zeta)
        z[k] = np.concatenate([theta, dtheta])
    return inertia, zeta, z, u


@pytest.mark.parametrize("n", [1, 3, 6])
def test_joints_dispatches_to_the_compiled_filter(n: int) -> None:
    akf = de.Akf(joints=n, inertia=1e-3 if n == 3 else [1e-3] * n, dt=DT)
    assert akf.joints == n
    assert akf.x.shape == (3 * n,) and akf.P.shape == (3 * n, 3 * n)
    assert akf.R.shape == (2 * n, 2 * n) and akf.estimate.shape == (n,)
    np.testing.assert_array_equal(akf.inertias, np.full(n, 1e-3))
    config = de.AkfConfig(joints=n)
    assert config.joints == n and config.r0.shape == (2 * n,) and config.q0.shape == (3 * n,)
    # Table 4 in every entry.
    assert np.all(config.r0 == 0.1) and np.all(config.q0 == 1e-3) and np.all(config.p0 == 100)
    assert config.n_r == 1e6 and config.n_q == 1e6 and config.adaptive
    assert de.AkfDecoupled(joints=n, inertia=1e-3).joints == n
    if n == 3:
        assert type(akf) is de.Akf and type(config) is de.AkfConfig
        assert isinstance(akf.inertia, float)
    else:
        np.testing.assert_array_equal(akf.inertia, np.full(n, 1e-3))


@pytest.mark.parametrize("n", [1, 6])
@pytest.mark.parametrize("adaptive", [False, True])
@pytest.mark.parametrize(
    ("cls", "ref_cls"), [(de.Akf, est.Akf), (de.AkfDecoupled, est.AkfDecoupled)]
)
def test_cpp_equals_the_reference(n: int, adaptive: bool, cls: type, ref_cls: type) -> None:
    """The AKF and the decoupled AKF on n joints, each joint with its own inertia, against the
    reference's (the decoupled one runs a filter per joint, each with its own A_j)."""
    inertia, _, z, u = plants(n, 1500)
    q0 = np.linspace(1e-4, 1e-2, 3 * n)
    cfg = de.AkfConfig(joints=n, adaptive=adaptive, n_r=1e3, n_q=1e3, q0=q0)
    akf = cls(cfg, joints=n, inertia=inertia, dt=DT)
    ref = ref_cls(
        dt=DT, inertia=inertia, joints=n, adaptive=adaptive, n_r=1e3, n_q=1e3, q0=cfg.q0
    )
    worst = 0.0
    for k in range(len(u)):
        got, want = akf.step(z[k], u[k]), ref.step(z[k], u[k])
        worst = max(worst, float(np.max(np.abs(got - want))))
    np.testing.assert_allclose(akf.x, ref.x, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(akf.P, ref.P, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(np.diag(akf.Q), np.diag(ref.Q), rtol=1e-8, atol=1e-15)
    np.testing.assert_allclose(np.diag(akf.R), np.diag(ref.R), rtol=1e-8, atol=1e-15)
    assert worst < 1e-8
    assert akf.guarded_samples == ref.guarded_samples


def test_the_reference_decoupled_joints_are_independent() -> None:
    """In the reference's decoupled AKF on six joints, joint j run alone (one joint, its own
    inertia and Q(0) entries) gives joint j's estimate."""
    n, j = 6, 4
    inertia, _, z, u = plants(n, 1500)
    q0 = np.linspace(1e-4, 1e-2, 3 * n)
    six = est.AkfDecoupled(dt=DT, inertia=inertia, joints=n, n_r=1e3, n_q=1e3, q0=q0)
    one = est.AkfDecoupled(
        dt=DT, inertia=inertia[j], joints=1, n_r=1e3, n_q=1e3, q0=q0[[j, n + j, 2 * n + j]]
    )
    for k in range(len(u)):
        six.step(z[k], u[k])
        one.step(z[k, [j, n + j]], u[k, [j]])
    np.testing.assert_allclose(one.zeta_hat, six.zeta_hat[[j]], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(one.P, six.P[np.ix_([j, n + j, 2 * n + j], [j, n + j, 2 * n + j])],
                               rtol=1e-12, atol=1e-18)


@pytest.mark.parametrize("n", [1, 6])
@pytest.mark.parametrize("cls", [de.Akf, de.AkfDecoupled])
def test_a_constant_disturbance_is_recovered_with_zero_steady_state_error(
    n: int, cls: type
) -> None:
    inertia, zeta, z, u = plants(n, 4000)
    f = cls(joints=n, inertia=inertia, dt=DT)
    out = f.run(z, u)
    assert out.shape == (4000, n)
    np.testing.assert_allclose(out[-1000:], np.broadcast_to(zeta, (1000, n)), rtol=0, atol=1e-12)
    # A 50 % error in one joint's inertia leaves an error there: the check can fail.
    wrong = inertia.copy()
    wrong[0] *= 1.5
    bad = cls(joints=n, inertia=wrong, dt=DT).run(z, u)
    assert np.max(np.abs(bad[-1000:, 0] - zeta[0])) > 5e-3


@pytest.mark.parametrize("n", [1, 6])
def test_run_equals_step(n: int) -> None:
    inertia, _, z, u = plants(n, 300)
    a = de.Akf(joints=n, inertia=inertia)
    b = copy.copy(a)
    batch = a.run(z, u)
    steps = np.array([b.step(z[k], u[k]) for k in range(len(u))])
    np.testing.assert_array_equal(batch, steps)


@pytest.mark.parametrize("n", [1, 6])
@pytest.mark.parametrize("cls", [de.Akf, de.AkfDecoupled])
def test_pickle_and_copy_keep_the_whole_state(n: int, cls: type) -> None:
    inertia, _, z, u = plants(n, 200)
    f = cls(de.AkfConfig(joints=n, n_r=1e3), joints=n, inertia=inertia, dt=2e-3)
    for k in range(100):
        f.step(z[k], u[k])
    for g in (pickle.loads(pickle.dumps(f)), copy.copy(f), copy.deepcopy(f)):
        assert type(g) is type(f) and g.joints == n
        np.testing.assert_array_equal(g.inertias, inertia)
        assert g.dt == 2e-3 and g.config == f.config
        for name in ("x", "P", "Q", "R", "e_bar", "omega_bar"):
            np.testing.assert_array_equal(getattr(g, name), getattr(f, name))
        np.testing.assert_array_equal(g.step(z[100], u[100]), copy.copy(f).step(z[100], u[100]))
    cfg = de.AkfConfig(joints=n, r0=np.arange(1, 2 * n + 1))
    names = {"Akf": de.Akf, "AkfDecoupled": de.AkfDecoupled, "AkfConfig": de.AkfConfig}
    for c in (pickle.loads(pickle.dumps(cfg)), copy.copy(cfg), eval(repr(cfg), names)):
        assert c == cfg and c.joints == n
    assert eval(repr(f), names).joints == n


def test_the_three_joint_filter_keeps_its_api() -> None:
    robot = de.DeltaRobot()
    akf = de.Akf(de.AkfConfig(), robot=robot, dt=DT)
    assert type(akf) is de.Akf and akf.inertia == robot.nominal_inertia and akf.joints == 3
    assert repr(de.AkfConfig()).startswith("AkfConfig(r0=")
    np.testing.assert_array_equal(akf.inertias, np.full(3, robot.nominal_inertia))
    # The Delta's three joints share one I, as they always did (per joint in C++ only).
    with pytest.raises(de.Error, match=r"inertia must be a number, got \[0\.001"):
        de.Akf(inertia=[1e-3, 2e-3, 3e-3])
    again = pickle.loads(pickle.dumps(akf))
    assert again.inertia == robot.nominal_inertia and type(again) is de.Akf


@pytest.mark.parametrize("cls", [de.Akf, de.AkfDecoupled, de.AkfConfig])
@pytest.mark.parametrize("joints", [0, 2, 4, 7, 2.5, "6", True, np.True_, 2**70, -(2**70)])
def test_an_unsupported_joint_count_is_named(cls: type, joints: object) -> None:
    with pytest.raises(de.Error, match=r"joints must be one of 1, 3, 6.*got " + repr(joints)) as e:
        cls(joints=joints)
    assert e.value.field == "joints"


@pytest.mark.parametrize("joints", [6, 2**70, True, np.True_, 6.0])
def test_a_joint_class_built_directly_names_a_wrong_count(joints: object) -> None:
    """_core.Akf1 is for one joint: any other joints= is refused as deltaest.Error, a count
    beyond 64 bits and NumPy's bool included."""
    with pytest.raises(de.Error, match=r"is for joints=1, got joints=") as e:
        de._core.Akf1(joints=joints)
    assert e.value.field == "joints"
    assert de._core.Akf1(joints=np.int64(1)).joints == 1


@pytest.mark.parametrize("scalar", [np.float32, np.float16, np.int64, np.uint8, float])
def test_numpy_scalars_are_numbers_for_every_joint(scalar: type) -> None:
    """A NumPy scalar of any numeric type is one number for every joint, like a Python float
    (np.float32 is not a subclass of float, np.int64 not of int); NumPy's bool is not a number."""
    value = scalar(3)
    akf = de.Akf(joints=6, inertia=value * 1e-3 if scalar is float else value)
    np.testing.assert_array_equal(akf.inertias, np.full(6, float(akf.inertias[0])))
    obs = de.MomentumObserver(joints=6, gain=value, inertia=1e-3)
    np.testing.assert_array_equal(obs.gain, np.full(6, 3.0))
    lfdm = de.Lfdm(joints=6, sigma=value, inertia=1e-3)
    np.testing.assert_array_equal(lfdm.sigma, np.full(6, 3.0))
    with pytest.raises(de.Error, match=r"inertia must be a number or 6 numbers, got np.True_"):
        de.Akf(joints=6, inertia=np.True_)
    with pytest.raises(de.Error, match=r"inertia must be a number, got np.True_"):
        de.Akf(inertia=np.True_)


def test_wrong_sizes_name_the_argument_and_the_state_is_unchanged() -> None:
    akf = de.Akf(joints=6, inertia=1e-3)
    with pytest.raises(de.Error, match=r"inertia must have shape \(6,\), got \(3,\)") as e:
        de.Akf(joints=6, inertia=[1e-3] * 3)
    assert e.value.field == "inertia"
    with pytest.raises(de.Error, match=r"inertia\[4\]") as e:
        de.Akf(joints=6, inertia=[1e-3, 1e-3, 1e-3, 1e-3, -1.0, 1e-3])
    with pytest.raises(de.Error, match=r"r0 must have shape \(12,\), got \(6,\)") as e:
        de.AkfConfig(joints=6, r0=[0.1] * 6)
    assert e.value.field == "r0"
    with pytest.raises(de.Error, match=r"config must be an AkfConfig\(joints=6\)") as e:
        de.Akf(de.AkfConfig(), joints=6)
    assert e.value.field == "config"
    with pytest.raises(de.Error, match="robot") as e:
        de.Akf(joints=6, robot=de.DeltaRobot())
    x = akf.x
    with pytest.raises(de.Error, match=r"z must have shape \(12,\), got \(6,\)"):
        akf.step(np.zeros(6), np.zeros(6))
    with pytest.raises(de.Error, match=r"u must have shape \(6,\), got \(3,\)"):
        akf.step(np.zeros(12), np.zeros(3))
    with pytest.raises(de.Error, match="z must be finite"):
        akf.step(np.full(12, np.nan), np.zeros(6))
    np.testing.assert_array_equal(akf.x, x)


def exact_plants(
    n: int, steps: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """As :func:`plants`, advanced exactly (theta also gains T^2 theta''/2): (inertia, zeta,
    theta, dtheta, u), theta and dtheta at the end of each sample."""
    inertia, zeta, _, u = plants(n, steps)
    theta, dtheta = np.zeros(n), np.zeros(n)
    th, w = np.empty((steps, n)), np.empty((steps, n))
    for k in range(steps):
        acc = (u[k] - zeta) / inertia
        theta = theta + DT * dtheta + 0.5 * DT**2 * acc
        dtheta = dtheta + DT * acc
        th[k], w[k] = theta, dtheta
    return inertia, zeta, th, w, u


@pytest.mark.parametrize("n", [1, 6])
def test_lfdm_and_eso_on_n_joints_equal_the_reference(n: int) -> None:
    from deltaest.reference import observers as obs

    inertia, zeta, theta, dtheta, u = exact_plants(n, 2000)
    sigma = 2.0 + 3.0 * np.arange(n)
    lfdm = de.Lfdm(sigma, joints=n, inertia=inertia)
    ref_lfdm = est.Lfdm(sigma, inertia=inertia, joints=n)
    eso = de.Eso(150.0, joints=n, inertia=inertia)
    ref_eso = obs.Eso(150.0, inertia=inertia, joints=n)
    for k in range(len(u)):
        np.testing.assert_allclose(
            lfdm.step(dtheta[k], u[k]), ref_lfdm.step(dtheta[k], u[k]), rtol=1e-9, atol=1e-12
        )
        np.testing.assert_allclose(
            eso.step(theta[k], u[k]), ref_eso.step(theta[k], u[k]), rtol=1e-7, atol=1e-9
        )
    # Facts: the LFDM gives Z[zeta] = zeta (1 - exp(-sigma t)); the ESO on its own (exact)
    # model recovers the constant zeta with zero steady-state error.
    t_end = DT * len(u)
    np.testing.assert_allclose(lfdm.estimate, zeta * -np.expm1(-sigma * t_end), atol=1e-11)
    np.testing.assert_allclose(eso.estimate, zeta, rtol=1e-9)
    eso_run = de.Eso(150.0, joints=n, inertia=inertia).run(theta, u)
    np.testing.assert_allclose(eso_run[-1], zeta, rtol=1e-9)
    lfdm_run = de.Lfdm(sigma, joints=n, inertia=inertia).run(dtheta, u)
    np.testing.assert_array_equal(lfdm_run[-1], lfdm.estimate)


@pytest.mark.parametrize("n", [1, 6])
@pytest.mark.parametrize("cls", [de.Lfdm, de.Eso])
def test_lfdm_and_eso_pickle_copy_and_errors(n: int, cls: type) -> None:
    inertia, _, theta, dtheta, u = exact_plants(n, 50)
    f = cls(joints=n, inertia=inertia, dt=DT)
    assert f.joints == n and f.estimate.shape == (n,)
    for k in range(50):
        f.step(dtheta[k] if cls is de.Lfdm else theta[k], u[k])
    for g in (pickle.loads(pickle.dumps(f)), copy.copy(f), copy.deepcopy(f)):
        assert type(g) is type(f)
        np.testing.assert_array_equal(g.inertias, inertia)
        np.testing.assert_array_equal(g.estimate, f.estimate)
        assert g.config == f.config
    assert eval(repr(f), {"Lfdm": de.Lfdm, "Eso": de.Eso}).joints == n
    config_cls = de.LfdmConfig if cls is de.Lfdm else de.EsoConfig
    assert config_cls(joints=n).joints == n
    with pytest.raises(de.Error, match=r"joints must be one of 1, 3, 6.*got 5") as e:
        cls(joints=5)
    assert e.value.field == "joints"
    with pytest.raises(de.Error, match=rf"inertia must have shape \({n},\), got \({n + 1},\)"):
        cls(joints=n, inertia=[1e-3] * (n + 1))
    before = f.estimate
    with pytest.raises(de.Error, match=rf"tau must have shape \({n},\)"):
        f.step(np.zeros(n), np.zeros(n + 2))
    np.testing.assert_array_equal(f.estimate, before)
