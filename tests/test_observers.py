"""The momentum observer, the ESO and the model-aided AKF in Python: the C++ core against the
NumPy reference (deltaest.reference.observers) on a closed-loop run with noisy measurements,
step by step and through run(); facts that need no reference (the ESO's closed-form poles, the
momentum residual following the friction); the configuration classes; pickling and copying
with the whole state; bad input raising deltaest.Error that names the argument, the value or
the sample, with the state left as it was. (The closed-form step responses, zero steady-state
error, float and the real-time guarantees are in tests/cpp/test_observers.cpp and
test_realtime.cpp.)"""

from __future__ import annotations

import copy
import math
import pickle

import numpy as np
import pytest

import deltaest as de
from deltaest import reference as ref
from deltaest.reference import observers as ref_obs

ATOL = 1e-12  # C++ vs reference, relative to the largest |ζ̂| of the run (observed: 2e-15)


@pytest.fixture(scope="module")
def run() -> dict[str, np.ndarray]:
    """1 s of the paper run (AKF compensating): the simulator's noisy measurements, the torque
    held over the interval before each sample, and the true state."""
    res = de.simulate({"duration": 1.0, "compensate": "akf", "substeps": 10})
    return {
        "theta": res.theta_m,
        "dtheta": res.dtheta_m,
        "z": np.hstack([res.theta_m, res.dtheta_m]),
        "theta_true": res.theta,
        "dtheta_true": res.dtheta,
        "tau_prev": np.vstack([np.zeros(3), res.tau[:-1]]),
        "zeta": res.zeta,
    }


def _close(a: np.ndarray, b: np.ndarray) -> None:
    scale = max(1.0, float(np.max(np.abs(b))))
    np.testing.assert_allclose(a, b, rtol=0, atol=ATOL * scale)


def _make(kind: str):  # (C++ observer, reference observer, its step arguments from the run)
    if kind == "momentum":
        return (
            de.MomentumObserver(de.DeltaRobot(), gain=[20.0, 50.0, 80.0]),
            ref_obs.MomentumObserver(gain=[20.0, 50.0, 80.0]),
            ("theta", "dtheta", "tau_prev"),
        )
    if kind == "eso":
        return (
            de.Eso(bandwidth=[50.0, 100.0, 200.0]),
            ref_obs.Eso(bandwidth=[50.0, 100.0, 200.0]),
            ("theta", "tau_prev"),
        )
    friction = kind == "akf_model_friction"
    return (
        de.ModelAidedAkf(de.AkfConfig(), robot=de.DeltaRobot(), friction=de.Friction() if friction else None),
        ref_obs.ModelAidedAkf(friction=ref.FrictionParams() if friction else None),
        ("z", "tau_prev"),
    )


KINDS = ["momentum", "eso", "akf_model", "akf_model_friction"]


@pytest.mark.parametrize("kind", KINDS)
def test_matches_reference_step_by_step(run: dict[str, np.ndarray], kind: str) -> None:
    cpp, py, keys = _make(kind)
    rows = list(zip(*(run[k] for k in keys)))
    out_c = np.array([cpp.step(*r) for r in rows])
    out_p = np.array([py.step(*r) for r in rows])
    assert np.max(np.abs(out_p)) > 1.0  # the run exercises the observer
    _close(out_c, out_p)
    if kind == "momentum":
        _close(cpp.residual, py.r)
    elif kind == "eso":
        _close(cpp.x.reshape(3, 3).T, py.x)
    else:
        _close(cpp.model_part, py.model_part)


@pytest.mark.parametrize("kind", KINDS)
def test_run_is_bit_identical_to_steps(run: dict[str, np.ndarray], kind: str) -> None:
    stepped, _, keys = _make(kind)
    batched = copy.deepcopy(stepped)
    out_s = np.array([stepped.step(*r) for r in zip(*(run[k] for k in keys))])
    out_b = batched.run(*(run[k] for k in keys))
    np.testing.assert_array_equal(out_b, out_s)
    np.testing.assert_array_equal(batched.estimate, stepped.estimate)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("how", ["pickle", "copy", "deepcopy"])
def test_copies_carry_the_whole_state(run: dict[str, np.ndarray], kind: str, how: str) -> None:
    obs, _, keys = _make(kind)
    args = [run[k] for k in keys]
    obs.run(*(a[:300] for a in args))
    twin = {"pickle": lambda o: pickle.loads(pickle.dumps(o)), "copy": copy.copy,
            "deepcopy": copy.deepcopy}[how](obs)
    assert type(twin) is type(obs)
    assert repr(twin) == repr(obs)
    np.testing.assert_array_equal(twin.run(*(a[300:] for a in args)), obs.run(*(a[300:] for a in args)))


def test_a_fresh_copy_starts_the_observer_again(run: dict[str, np.ndarray]) -> None:
    """The 'started' flag travels with the state: a pickled observer that has not stepped
    initialises on its first sample exactly as the original does."""
    for obs, args in ((de.Eso(), (run["theta"][:5], run["tau_prev"][:5])),
                      (de.MomentumObserver(), (run["theta"][:5], run["dtheta"][:5], run["tau_prev"][:5]))):
        twin = pickle.loads(pickle.dumps(obs))
        np.testing.assert_array_equal(twin.run(*args), obs.run(*args))


def test_momentum_residual_is_the_friction_with_exact_measurements(run: dict[str, np.ndarray]) -> None:
    """The plant's only unmodelled torque is friction: with the true θ, θ̇ the residual follows
    τ_F through first-order lags, and ζ̂ follows the true ζ (loosely: τ_F changes fast at
    velocity reversals)."""
    obs = de.MomentumObserver(de.DeltaRobot(), gain=200.0)
    est = obs.run(run["theta_true"], run["dtheta_true"], run["tau_prev"])
    err = est[200:] - run["zeta"][200:]
    assert np.sqrt(np.mean(err**2)) < 0.05 * np.sqrt(np.mean(run["zeta"][200:] ** 2))


def test_eso_poles_closed_form() -> None:
    for w in (10.0, 100.0, 800.0):
        eso = de.Eso(bandwidth=w, inertia=5e-3, dt=1e-3)
        beta = math.exp(-w * 1e-3)
        for j in range(3):
            e = (np.eye(3) - np.outer(eso.gain(j), [1.0, 0.0, 0.0])) @ eso.transition
            np.testing.assert_allclose(np.poly(e), np.poly([beta] * 3), rtol=0, atol=1e-12)


def test_plant_facts_and_properties() -> None:
    robot = de.DeltaRobot()
    for obs in (de.MomentumObserver(robot, dt=2e-3), de.Eso(robot=robot, dt=2e-3),
                de.ModelAidedAkf(robot=robot, dt=2e-3)):
        assert obs.inertia == robot.nominal_inertia
        assert obs.dt == 2e-3
        if hasattr(obs, "robot"):
            assert obs.robot.params == robot.params
    assert de.Eso(inertia=0.01).inertia == 0.01
    assert de.Eso().inertia == robot.nominal_inertia
    np.testing.assert_array_equal(de.MomentumObserver(gain=[1.0, 2.0, 3.0]).gain, [1.0, 2.0, 3.0])
    assert de.MomentumObserver().config == de.MomentumObserverConfig()
    assert de.Eso(bandwidth=[1.0, 2.0, 3.0]).config == de.EsoConfig(bandwidth=[1.0, 2.0, 3.0])
    np.testing.assert_allclose(de.MomentumObserver(gain=100.0).poles, math.exp(-0.1), rtol=1e-15)
    f = de.ModelAidedAkf(friction=de.Friction())
    assert f.has_friction and f.friction is not None and de.ModelAidedAkf().friction is None


def test_configs_compare_repr_and_validate() -> None:
    for cls, key in ((de.MomentumObserverConfig, "gain"), (de.EsoConfig, "bandwidth")):
        c = cls(**{key: [1.0, 2.0, 3.0]})
        assert c == eval(repr(c), {cls.__name__: cls})  # noqa: S307 (our own repr)
        assert c != cls()
        assert pickle.loads(pickle.dumps(c)) == c
        with pytest.raises(de.Error, match=rf"{key}\[1\]") as err:
            cls(**{key: [1.0, -2.0, 3.0]})
        assert err.value.field == f"{key}[1]" and "-2" in str(err.value)
        before = cls()
        with pytest.raises(de.Error):
            setattr(before, key, 0.0)
        assert before == cls()
        with pytest.raises(de.Error, match="unknown keyword"):
            cls(wrong=1.0)


def test_bad_arguments_name_the_argument_and_value() -> None:
    with pytest.raises(de.Error, match=r"gain\[1\] must be finite and positive") as e:
        de.MomentumObserver(de.DeltaRobot(), gain=[1.0, -2.0, 3.0])
    assert e.value.field == "gain[1]"
    with pytest.raises(de.Error, match="bandwidth") as e:
        de.Eso(bandwidth=0.0)
    assert e.value.field == "bandwidth[0]"
    for make in (lambda: de.Eso(dt=-1.0), lambda: de.MomentumObserver(dt=0.0),
                 lambda: de.ModelAidedAkf(dt=float("nan"))):
        with pytest.raises(de.Error) as e:
            make()
        assert e.value.field == "dt"
    with pytest.raises(de.Error) as e:
        de.Eso(inertia=-1.0)
    assert e.value.field == "inertia" and "-1" in str(e.value)
    with pytest.raises(de.Error) as e:
        de.Eso(robot=de.DeltaRobot(), inertia=1.0)
    assert e.value.field == "inertia"
    for make in (lambda: de.MomentumObserver("robot"), lambda: de.ModelAidedAkf(robot=3)):
        with pytest.raises(de.Error, match="robot must be a DeltaRobot") as e:
            make()
        assert e.value.field == "robot"
    with pytest.raises(de.Error, match="friction must be a Friction") as e:
        de.ModelAidedAkf(friction="coulomb")
    assert e.value.field == "friction"
    with pytest.raises(de.Error) as e:
        de.ModelAidedAkf(de.AkfConfig(n_r=2.0), dt=1e-3).config.n_r = 1.0
    assert e.value.field == "n_r"
    with pytest.raises(de.Error) as e:
        de.Eso().gain(3)
    assert e.value.field == "joint"


def test_bad_samples_leave_the_state() -> None:
    eso = de.Eso()
    eso.step([0.1, 0.2, 0.3], [0, 0, 0])
    eso.step([0.11, 0.2, 0.3], [0.1, 0, 0])
    x = eso.x
    with pytest.raises(de.Error, match="theta") as e:
        eso.step([0.1, np.nan, 0.3], [0, 0, 0])
    assert e.value.status == de.Status.NON_FINITE_INPUT
    with pytest.raises(de.Error, match="tau"):
        eso.step([0.1, 0.2, 0.3], [0, 0])
    np.testing.assert_array_equal(eso.x, x)

    obs = de.MomentumObserver()
    th = ref.ik(ref.DeltaParams(), [0.0, 0.0, -0.4])
    obs.step(th, [0.0, 0.0, 0.0], [0.1, 0.1, 0.1])
    state = pickle.dumps(obs)
    with pytest.raises(de.Error) as e:
        obs.step([3.14, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])  # cannot be assembled
    assert e.value.field == "theta" and e.value.status != de.Status.OK
    assert pickle.dumps(obs) == state


@pytest.mark.parametrize("kind", ["momentum", "eso", "akf_model"])
def test_run_names_the_bad_sample_and_stops_after_the_last_good_one(
    run: dict[str, np.ndarray], kind: str
) -> None:
    obs, _, keys = _make(kind)
    args = [run[k][:50].copy() for k in keys]
    args[0][30, 1] = np.nan
    good = copy.deepcopy(obs)
    good.run(*(a[:30] for a in args))
    with pytest.raises(de.Error, match="sample 30") as e:
        obs.run(*args)
    assert e.value.field == "sample 30" and e.value.status == de.Status.NON_FINITE_INPUT
    assert pickle.dumps(obs) == pickle.dumps(good)
    with pytest.raises(ValueError, match="shape"):
        obs.run(*(a[:, :2] for a in args))
