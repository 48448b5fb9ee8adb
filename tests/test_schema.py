"""The configuration classes, the one error type, and values that behave like Python values:
defaults against the NumPy reference (which keeps its own), keyword and assignment checks,
==, repr, pickling and copying, and the Scenario conversion that is built on them."""

from __future__ import annotations

import copy
import inspect
import json
import pickle
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import deltaest as de
from deltaest import reference as ref
from deltaest.reference import simulation as ref_sim
from deltaest.reference import trajectory as ref_traj
from deltaest.scenario import SECTIONS, TOP_LEVEL, TRAJECTORY_KEYS

CONFIG_CLASSES = (
    de.DeltaParams,
    de.FrictionParams,
    de.AkfConfig,
    de.LfdmConfig,
    de.PdConfig,
    de.AdaptiveGainConfig,
    de.SensorConfig,
    de.TrajectoryConfig,
    de.PlantConfig,
    de.ControlLoopConfig,
    de.SimulationConfig,
)


def _signature_defaults(fn: Any) -> dict[str, Any]:
    return {
        k: p.default
        for k, p in inspect.signature(fn).parameters.items()
        if p.default is not inspect.Parameter.empty
    }


def _same(ours: Any, theirs: Any) -> bool:
    if theirs is None:  # the reference's "zeros" default
        return bool(np.all(np.asarray(ours) == 0))
    return bool(np.all(np.asarray(ours) == np.asarray(theirs)))


# ---- defaults: the C++ headers against the reference's own -------------------------------------


def test_robot_and_friction_defaults_equal_the_reference() -> None:
    for ours, theirs in (
        (de.DeltaParams(), ref.DeltaParams()),
        (de.FrictionParams(), ref.FrictionParams()),
    ):
        assert type(ours)._fields == tuple(type(theirs).__dataclass_fields__)
        for key in type(ours)._fields:
            assert _same(getattr(ours, key), getattr(theirs, key)), key


def test_estimator_and_controller_defaults_equal_the_reference() -> None:
    akf = _signature_defaults(ref.Akf.__init__)
    for key in de.AkfConfig._fields:
        assert _same(getattr(de.AkfConfig(), key), akf[key]), key
    assert _same(de.LfdmConfig().sigma, _signature_defaults(ref.Lfdm.__init__)["sigma"])
    ctrl = ref_sim._CONTROLLER_DEFAULTS
    pd, gain = de.PdConfig(), de.AdaptiveGainConfig()
    for key in ("kp", "kd", "n"):
        assert _same(getattr(pd, key), ctrl[key]), key
    for key in ("e_m", "k_t"):
        assert _same(getattr(gain, key), ctrl[key]), key
    for key, value in ref_sim._SENSOR_DEFAULTS.items():
        assert _same(getattr(de.SensorConfig(), key), value), key


def test_plant_defaults_equal_the_reference() -> None:
    # The default plant is the adaptive one (docs/simulation.md, "Plant integration") in both.
    ours = de.PlantConfig()
    assert set(ref_sim._PLANT_DEFAULTS) == set(ours._fields) - {"substeps"}  # a top-level key
    for key, value in ref_sim._PLANT_DEFAULTS.items():
        assert _same(getattr(ours, key), value), key
    assert ours.integrator == "dormand_prince"


@pytest.mark.parametrize("kind", ["paper", "circle", "adept"])
def test_trajectory_defaults_and_keys_of_each_kind_equal_the_reference(kind: str) -> None:
    cls = ref_traj.TRAJECTORY_KINDS[kind]
    theirs = _signature_defaults(cls.__init__)
    assert TRAJECTORY_KEYS[kind] == {"kind", *theirs}
    ours = de.TrajectoryConfig(kind=kind)
    for key, value in theirs.items():
        assert _same(getattr(ours, key), value), key


# ---- keywords, values, assignment ----------------------------------------------------------


@pytest.mark.parametrize(
    ("cls", "keyword", "accepted"),
    [
        (de.DeltaParams, "LA", "la"),
        (de.AkfConfig, "nr", "n_r"),
        (de.SensorConfig, "bias", "accel_bias"),
    ],
)
def test_an_unknown_keyword_is_named_with_the_accepted_ones(cls, keyword, accepted) -> None:
    with pytest.raises(de.Error) as info:
        cls(**{keyword: 1.0})
    assert info.value.field == keyword
    assert repr(keyword) in str(info.value)
    assert all(name in str(info.value) for name in cls._fields)
    assert accepted in cls._fields


@pytest.mark.parametrize(
    ("build", "field", "shown"),
    [
        (lambda: de.DeltaParams(la=-0.2), "la", "-0.2"),
        (lambda: de.DeltaParams(lb=0.1), "lb", "0.1"),
        (lambda: de.AkfConfig(n_r=1.0), "n_r", "1"),
        (lambda: de.AkfConfig(r0=[0.1, 0.1, -0.5, 0.1, 0.1, 0.1]), "r0[2]", "-0.5"),
        (lambda: de.AkfConfig(q0=[1.0, 2.0]), "q0", "(2,)"),
        (lambda: de.AkfConfig(r0="x"), "r0", "'x'"),
        (lambda: de.AkfConfig(adaptive=1), "adaptive", "1"),
        (lambda: de.LfdmConfig(sigma=[5.0, np.nan, 5.0]), "sigma", "nan"),
        (lambda: de.PdConfig(n=-1.0), "n", "-1"),
        (lambda: de.AdaptiveGainConfig(k_t=1.5), "k_t[0]", "1.5"),
        (lambda: de.SensorConfig(encoder_counts=2.5), "encoder_counts", "2.5"),
        (lambda: de.SensorConfig(accel_noise_var=-1.0), "accel_noise_var", "-1"),
        (lambda: de.TrajectoryConfig(kind="square"), "kind", "'square'"),
        (lambda: de.SimulationConfig(seed=-1), "seed", "-1"),
        (lambda: de.SimulationConfig(robot={"la": 0}), "robot.la", "0"),
        (lambda: de.SimulationConfig(duration=1e-4), "duration", "0.0001"),
    ],
)
def test_a_bad_value_names_its_field_and_the_value(build, field: str, shown: str) -> None:
    with pytest.raises(de.Error) as info:
        build()
    assert isinstance(info.value, ValueError)
    assert info.value.field == field, str(info.value)
    assert field.split("[")[0] in str(info.value) and shown in str(info.value), str(info.value)


def test_assignment_is_validated_and_a_rejected_value_changes_nothing() -> None:
    p = de.DeltaParams()
    with pytest.raises(de.Error) as info:
        p.la = -1.0
    assert info.value.field == "la"
    with pytest.raises(de.Error):
        p.lb = 0.1  # shorter than la: the whole object is checked
    assert p == de.DeltaParams()
    c = de.AkfConfig()
    with pytest.raises(de.Error):
        c.q0 = [1.0] * 8
    assert c == de.AkfConfig()
    c.n_r = 1e4
    assert c.n_r == 1e4 and c != de.AkfConfig()


def test_vectors_read_back_as_read_only_copies() -> None:
    c = de.AkfConfig(r0=0.2)
    r0 = c.r0
    assert r0.shape == (6,) and r0.dtype == np.float64
    with pytest.raises(ValueError, match="read-only"):
        r0[0] = 5.0
    assert np.all(c.r0 == 0.2)


def test_robot_and_friction_params_cannot_change_the_built_object() -> None:
    robot = de.DeltaRobot()
    inertia, theta = robot.nominal_inertia, robot.ik([0.05, -0.02, -0.42])
    robot.params.la = 0.3
    assert robot.params == de.DeltaParams()
    assert robot.nominal_inertia == inertia
    np.testing.assert_array_equal(robot.ik([0.05, -0.02, -0.42]), theta)
    friction = de.Friction()
    tau = friction.torque([0.1, -0.2, 0.3])
    with pytest.raises(ValueError, match="read-only"):
        friction.params.gamma1[0] = 9.0
    friction.params.gamma1 = 9.0
    np.testing.assert_array_equal(friction.torque([0.1, -0.2, 0.3]), tau)


def test_nested_configurations_are_the_outer_objects_own() -> None:
    sim = de.SimulationConfig()
    sim.control.akf.n_r = 1e4
    assert sim.control.akf.n_r == 1e4
    with pytest.raises(de.Error):
        sim.control.akf.n_r = 0.5
    assert sim.control.akf.n_r == 1e4
    sim.model = {"la": 0.19}  # a dict: the other keys from the plant
    assert sim.model == de.DeltaParams(la=0.19)


# ---- ==, repr, pickle, copy ----------------------------------------------------------------


def _changed(cls: type) -> Any:
    """An instance with a non-default value in every field that has an obvious other value."""
    changes = {
        de.DeltaParams: {"la": 0.2, "mp": 0.3},
        de.FrictionParams: {"gamma1": [0.1, 0.2, 0.3], "gamma6": 0.5},
        de.AkfConfig: {"n_r": 1e4, "r0": [0.1, 0.2, 0.3, 0.4, 0.5, 0.6], "adaptive": False},
        de.LfdmConfig: {"sigma": [5.0, 4.0, 6.0]},
        de.PdConfig: {"kp": [25.0, 20.0, 30.0], "n": 80.0},
        de.AdaptiveGainConfig: {"k_t": 0.5},
        de.SensorConfig: {"encoder_counts": 4096, "accel_bias": [0.01, 0.0, -0.02]},
        de.TrajectoryConfig: {"kind": "adept", "dwell": 0.3, "start": "home"},
        de.PlantConfig: {"integrator": "rk4", "tolerance": 1e-9},
        de.ControlLoopConfig: {"akf_decoupled": True, "compensation": "lfdm"},
        de.SimulationConfig: {"seed": 7, "compensate": "true", "model": {"la": 0.19}},
    }[cls]
    return cls(**changes)


@pytest.mark.parametrize("cls", CONFIG_CLASSES, ids=lambda c: c.__name__)
def test_configs_compare_repr_pickle_and_copy(cls: type) -> None:
    default, changed = cls(), _changed(cls)
    assert default == cls() and changed != default
    assert not changed == default  # noqa: SIM201 - __eq__ itself, not __ne__
    namespace = {**vars(de), "nan": float("nan")}
    for obj in (default, changed):
        assert eval(repr(obj), namespace) == obj, repr(obj)
        assert repr(obj).startswith(f"{cls.__name__}(")
        for twin in (pickle.loads(pickle.dumps(obj)), copy.copy(obj), copy.deepcopy(obj)):
            assert twin == obj and twin is not obj
            assert repr(twin) == repr(obj)
    twin = copy.deepcopy(changed)
    field = next(f for f in cls._fields if f not in cls._nested and f not in cls._choices)
    setattr(twin, field, getattr(cls(), field) if getattr(twin, field) is not None else 1)
    assert repr(changed) == repr(_changed(cls))  # the copy is independent


def _pickled_classes() -> list[type]:
    """Every class of the C++ core with a pickled state."""
    return [
        cls
        for _, cls in sorted(vars(de._core).items())
        if isinstance(cls, type) and "__getstate__" in vars(cls)
    ]


@pytest.mark.parametrize("cls", _pickled_classes(), ids=lambda c: c.__name__)
def test_every_pickle_protocol_round_trips(cls: type) -> None:
    """Protocols 0 and 1 (and a bare __reduce__) rebuild the object as protocol 2 and up do,
    instead of copying the C++ object through its Python base, which ended the interpreter."""
    obj = cls(de.DeltaRobot(de.DeltaParams(la=0.19))) if cls is de._core.Amb else cls()
    state = pickle.dumps(obj, pickle.HIGHEST_PROTOCOL)
    for protocol in range(pickle.HIGHEST_PROTOCOL + 1):
        twin = pickle.loads(pickle.dumps(obj, protocol))
        assert type(twin) is cls and twin is not obj
        assert pickle.dumps(twin, pickle.HIGHEST_PROTOCOL) == state, protocol
    rebuild, args, reduced = obj.__reduce__()
    twin = rebuild(*args)
    twin.__setstate__(reduced)
    assert pickle.dumps(twin, pickle.HIGHEST_PROTOCOL) == state
    assert len(_pickled_classes()) >= 40  # the core's classes are found, not none of them


def test_robot_and_friction_pickle() -> None:
    robot = de.DeltaRobot(de.DeltaParams(la=0.25, ma=0.4))
    twin = pickle.loads(pickle.dumps(robot))
    assert twin.params == robot.params and twin.nominal_inertia == robot.nominal_inertia
    friction = de.Friction(de.FrictionParams(gamma6=0.1))
    assert copy.deepcopy(friction).params == friction.params


def test_error_pickles_with_field_and_status() -> None:
    with pytest.raises(de.Error) as info:
        de.DeltaRobot().ik([0, 0, 0.1])
    err = pickle.loads(pickle.dumps(info.value))
    assert str(err) == str(info.value) and err.field == "p"
    assert err.status is de.Status.UNREACHABLE


# ---- Scenario -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("config", "field", "shown"),
    [
        ({"akf": {"n_r": 1}}, "akf.n_r", "1"),
        ({"robot": {"la": -0.1}}, "robot.la", "-0.1"),
        ({"model": {"la": -0.1}}, "model.la", "-0.1"),
        ({"controller": {"kp": "high"}}, "controller.kp", "'high'"),
        ({"controller": {"k_t": 2.0}}, "controller.k_t[0]", "2"),
        ({"sensors": {"accel_noise_var": -1.0}}, "sensors.accel_noise_var", "-1"),
        ({"akf": {"decoupled": "yes"}}, "akf.decoupled", "'yes'"),
        ({"trajectory": {"kind": "circle", "dwell": 1.0}}, "trajectory.dwell", "dwell"),
        ({"lfdm": {"sigma": [1.0, 2.0]}}, "lfdm.sigma", "(2,)"),
        ({"seed": 1.5}, "seed", "1.5"),
        ({"compensate": "pid"}, "compensate", "'pid'"),
        ({"akf": {"nr": 1e4}}, "akf.nr", "n_r"),
        ({"duration": 0.0005}, "duration", "0.0005"),
    ],
)
def test_scenario_errors_name_the_users_path_and_value(config, field: str, shown: str) -> None:
    with pytest.raises(de.Error) as info:
        de.Scenario(config)
    assert info.value.field == field, str(info.value)
    assert field in str(info.value) and shown in str(info.value), str(info.value)


def test_scenario_is_a_mapping_of_what_the_user_gave() -> None:
    s = de.Scenario({"duration": 2.0, "akf": {"n_r": 1e4}})
    assert "duration" in s and "seed" not in s
    assert dict(s) == {"duration": 2.0, "akf": {"n_r": 1e4}} and len(s) == 2
    assert s.config.duration == 2.0 and s.config.control.akf.n_r == 1e4
    assert s.config.seed == de.SimulationConfig().seed
    assert s == s.resolved() and s != de.Scenario()


def test_scenario_dicts_convert_to_configs_and_back() -> None:
    s = de.Scenario({"compensate": "true", "model": {"la": 0.19}, "akf": {"decoupled": True}})
    d = s.resolved().to_dict()
    assert TOP_LEVEL <= d.keys() and set(d) - TOP_LEVEL == set(SECTIONS)
    assert d["akf"]["decoupled"] is True and d["compensate"] == "true"
    assert d["model"] == {**d["robot"], "la": 0.19}
    assert json.loads(json.dumps(d)) == d  # plain JSON values
    assert de.Scenario(d).config == s.config
    assert pickle.loads(pickle.dumps(s)) == s and copy.deepcopy(s).to_dict() == s.to_dict()


@pytest.mark.parametrize("bad", [[1, 2, 3], 42, 1.5, b"x"])
def test_simulate_refuses_what_is_no_scenario(bad) -> None:
    with pytest.raises(de.Error, match="scenario must be") as info:
        de.simulate(bad)
    assert info.value.field == "scenario"


def test_a_run_too_large_for_memory_fails_at_once_in_one_line() -> None:
    with pytest.raises(de.Error) as info:
        de.simulate({"duration": 1e12})
    message = str(info.value)
    assert info.value.field == "duration" and "\n" not in message
    # 1e15 samples of 52 float64 (t, 14 channels and 3 baselines of 3) and 6 health bytes each:
    # 4.22e17 bytes; the message says how to record fewer.
    assert "1e+15 samples" in message and "422 PB" in message, message
    assert "record_every" in message, message


def test_duration_shorter_than_one_sample_is_refused() -> None:
    with pytest.raises(de.Error) as info:
        de.simulate({"duration": 0.0015, "dt": 0.002})
    assert info.value.field == "duration" and info.value.status == de.Status.INVALID_CONFIG
    assert str(info.value) == "duration must be at least one sample time dt, got 0.0015"
    assert de.simulate({"duration": 0.002, "dt": 0.002, "substeps": 1}).t.size == 1


def test_tracking_rms_after_the_end_of_the_run_is_refused() -> None:
    run = de.simulate({"duration": 0.05, "substeps": 2})
    with pytest.raises(de.Error) as info:
        run.tracking_rms(after=100)
    assert info.value.field == "after" and "100" in str(info.value)
    e = run.theta_d - run.theta
    np.testing.assert_allclose(run.tracking_rms(after=0.04), np.sqrt(np.mean(e[40:] ** 2, axis=0)))


def test_a_runs_results_json_is_a_scenario(tmp_path: Path) -> None:
    given = de.Scenario({"duration": 0.05, "substeps": 2, "compensate": "akf"})
    record = {"deltaest_version": de.__version__, "scenario": given.resolved().to_dict(), "mse": {}}
    path = tmp_path / "results.json"
    path.write_text(json.dumps(record))
    again = de.Scenario.from_file(path)
    assert again == given
    a, b = de.simulate(given), de.simulate(path)
    for name, value in a.arrays().items():
        np.testing.assert_array_equal(b.arrays()[name], value, err_msg=name)


def test_simulation_result_pickles() -> None:
    run = de.simulate({"duration": 0.05, "substeps": 2, "compensate": "akf"})
    twin = pickle.loads(pickle.dumps(run))
    assert twin.scenario == run.scenario
    for name, value in run.arrays().items():
        np.testing.assert_array_equal(twin.arrays()[name], value, err_msg=name)


# ---- estimators: plant facts from the robot, whole state through pickle ----------------------


def test_estimators_take_the_inertia_of_the_robot_they_are_given() -> None:
    robot = de.DeltaRobot(de.DeltaParams(la=0.25, ma=0.4))
    inertia = robot.nominal_inertia
    assert inertia == pytest.approx(
        ref.nominal_inertia(ref.DeltaParams(la=0.25, ma=0.4)), rel=1e-15
    )
    assert inertia > 2.5 * de.DeltaRobot().nominal_inertia  # 0.0121 against 0.0040
    for est in (
        de.Akf(robot=robot),
        de.AkfDecoupled(de.AkfConfig(), robot=robot),
        de.Lfdm(sigma=5.0, robot=robot),
        de.Amb(robot),
    ):
        assert est.inertia == inertia, type(est).__name__
    for est in (de.Akf(robot=robot, dt=2e-3), de.Lfdm(robot=robot, dt=2e-3)):
        assert est.dt == 2e-3
    assert de.Akf(inertia=0.02).inertia == 0.02 and de.Lfdm(inertia=0.02).inertia == 0.02
    assert de.Akf().inertia == de.DeltaRobot().nominal_inertia  # no robot given: Table 2's
    with pytest.raises(de.Error) as info:
        de.Akf(robot=robot, inertia=0.01)
    assert info.value.field == "inertia"
    with pytest.raises(de.Error, match="robot must be a DeltaRobot"):
        de.Lfdm(robot=de.DeltaParams())


def test_the_akf_given_a_robot_equals_the_reference_at_that_robots_inertia(rng) -> None:
    robot = de.DeltaRobot(de.DeltaParams(la=0.25, ma=0.4))
    ours, theirs = de.Akf(robot=robot), ref.Akf(dt=1e-3, inertia=robot.nominal_inertia)
    for _ in range(300):
        z, u = rng.normal(0, 0.1, 6), rng.normal(0, 0.5, 3)
        np.testing.assert_allclose(ours.step(z, u), theirs.step(z, u), rtol=1e-10, atol=1e-12)


def _drive(est: Any, rng: np.random.Generator, n: int) -> list[np.ndarray]:
    robot = de.DeltaRobot()
    theta = robot.ik([0.02, 0.01, -0.42])
    out = []
    for _ in range(n):
        w, u = rng.normal(0, 0.2, 3), rng.normal(0, 0.3, 3)
        if isinstance(est, (de.Akf, de.AkfDecoupled)):
            out.append(est.step(np.hstack([theta + rng.normal(0, 1e-3, 3), w]), u))
        elif isinstance(est, de.Lfdm):
            out.append(est.step(w, u))
        elif isinstance(est, de.Amb):
            out.append(est.step(theta, w, rng.normal(0, 1.0, 3), u))
        else:
            out.append(est.step(rng.normal(0, 0.01, 3)))
    return out


@pytest.mark.parametrize(
    "make",
    [
        lambda: de.Akf(de.AkfConfig(n_r=2e4, n_q=5e3)),
        lambda: de.AkfDecoupled(de.AkfConfig(n_r=2e4, n_q=5e3)),
        lambda: de.Lfdm(sigma=[5.0, 3.0, 8.0], inertia=0.01),
        lambda: de.Amb(de.DeltaRobot(de.DeltaParams(la=0.19))),
        lambda: de.PdController(de.PdConfig(kp=20.0, kd=[1.0, 0.5, 2.0]), dt=2e-3),
    ],
    ids=["akf", "akf-decoupled", "lfdm", "amb", "pd"],
)
def test_pickled_estimators_continue_bit_for_bit(make) -> None:
    """Stepped, then pickled (and copied): every twin continues exactly like the original."""
    original = make()
    _drive(original, np.random.default_rng(1), 200)
    twins = [pickle.loads(pickle.dumps(original, protocol)) for protocol in (0, 1, None)]
    twins += [copy.deepcopy(original), copy.copy(original)]
    ahead = _drive(original, np.random.default_rng(2), 100)
    for twin in twins:
        assert type(twin) is type(original) and twin is not original
        assert twin.inertia == original.inertia if hasattr(original, "inertia") else True
        np.testing.assert_array_equal(np.array(_drive(twin, np.random.default_rng(2), 100)), ahead)
        for name in ("x", "P", "Q", "R", "e_bar", "omega_bar", "estimate"):
            if hasattr(original, name):
                np.testing.assert_array_equal(getattr(twin, name), getattr(original, name), name)
