"""Bad input of every kind raises deltaest.Error whose message names the argument or key and its
value and whose ``field`` is that argument or dotted key; a refused call leaves the estimator's
state as it was (its pickle unchanged)."""

from __future__ import annotations

import ast
import pickle
import re
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import deltaest as de
from deltaest import _core

N = 5
THETA0 = [0.2, 0.25, 0.3]


def _z(joints: int = 3) -> np.ndarray:
    theta = np.resize(THETA0, joints)
    return np.tile(np.concatenate([theta, np.zeros(joints)]), (N, 1))


def _vec(width: int, value: float = 0.0) -> np.ndarray:
    return np.full((N, width), value)


def _mass(width: int) -> np.ndarray:
    return np.tile(np.eye(width) * 0.01, (N, 1, 1))


# Each estimator's run(): how to build it and its good (N, ...) arguments by name, in order.
RUNS: dict[str, tuple[Callable[[], Any], dict[str, np.ndarray]]] = {
    "Akf": (de.Akf, {"z": _z(), "u": _vec(3)}),
    "AkfDecoupled": (de.AkfDecoupled, {"z": _z(), "u": _vec(3)}),
    "Akf6": (lambda: de.Akf(joints=6), {"z": _z(6), "u": _vec(6)}),
    "Lfdm": (de.Lfdm, {"dtheta": _vec(3), "tau": _vec(3)}),
    "Lfdm1": (lambda: de.Lfdm(joints=1), {"dtheta": _vec(1), "tau": _vec(1)}),
    "Amb": (
        lambda: de.Amb(de.DeltaRobot()),
        {"theta": _vec(3, 0.25), "dtheta": _vec(3), "accel": _vec(3), "tau": _vec(3)},
    ),
    "MomentumObserver": (
        de.MomentumObserver,
        {"theta": _vec(3, 0.25), "dtheta": _vec(3), "tau": _vec(3)},
    ),
    "MomentumObserver3": (
        lambda: de.MomentumObserver(joints=3),
        {"dtheta": _vec(3), "tau": _vec(3), "M": _mass(3), "C": _mass(3) * 0, "G": _vec(3)},
    ),
    "Eso": (de.Eso, {"theta": _vec(3, 0.25), "tau": _vec(3)}),
    "Eso6": (lambda: de.Eso(joints=6), {"theta": _vec(6, 0.25), "tau": _vec(6)}),
    "ModelAidedAkf": (de.ModelAidedAkf, {"z": _z(), "u": _vec(3)}),
}
RUN_ARGS = [(name, arg) for name, (_, args) in RUNS.items() for arg in args]


def _refused(call: Callable[[], Any], field: str | None) -> de.Error:
    with pytest.raises(de.Error) as info:
        call()
    assert info.value.field == field, (str(info.value), info.value.field)
    if field is not None:
        assert field.split(".")[-1] in str(info.value)
    return info.value


# ---- 1. run(): shapes and types --------------------------------------------------------------


@pytest.mark.parametrize(("name", "arg"), RUN_ARGS)
def test_run_refuses_a_wrong_shape_naming_the_argument(name: str, arg: str) -> None:
    make, args = RUNS[name]
    est = make()
    est.run(**args)  # a state that is not the initial one
    before = pickle.dumps(est)
    bad = {**args, arg: args[arg][:-1] if arg != next(iter(args)) else args[arg][:, :-1]}
    err = _refused(lambda: est.run(**bad), arg)
    assert re.search(rf"{arg} must have shape \(", str(err)), str(err)
    assert "got (" in str(err)
    assert pickle.dumps(est) == before


def _with_a_bool(a: np.ndarray) -> list[Any]:
    """`a` as nested lists with its last entry True (NumPy would make it 1.0)."""
    out = a.tolist()
    inner = out
    while isinstance(inner[-1], list):
        inner = inner[-1]
    inner[-1] = True
    return out


@pytest.mark.parametrize(("name", "arg"), RUN_ARGS)
def test_run_refuses_what_is_not_numbers_naming_the_argument(name: str, arg: str) -> None:
    make, args = RUNS[name]
    est = make()
    before = pickle.dumps(est)
    a = args[arg]
    for value in ("abc", a > 0, a.astype(complex), _with_a_bool(a), a.astype(str)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # NumPy's ComplexWarning must not be the refusal
            err = _refused(lambda: est.run(**{**args, arg: value}), arg)  # noqa: B023
        assert str(err).startswith(f"{arg} must be an array of real numbers, got "), str(err)
    assert pickle.dumps(est) == before


def test_run_shape_error_quotes_both_shapes() -> None:
    err = _refused(lambda: de.Akf().run(np.zeros((5, 6)), np.zeros((4, 3))), "u")
    assert str(err) == "u must have shape (5, 3), got (4, 3)"


def test_truth_of_the_wrong_shape_is_refused() -> None:
    _refused(lambda: de.Akf().run(_z(), _vec(3), truth=np.zeros((N, 8))), "truth")


@pytest.mark.parametrize(
    ("dropped", "message"),
    [
        (np.zeros(N - 1, dtype=bool), r"got shape \(4,\)"),
        (np.array([0, 0.5, 0, 2, 0]), r"got dtype float64 with dropped\[1\] = 0\.5"),
        (np.array([0, 0, 0, 2, 0]), r"got dtype int64 with dropped\[3\] = 2"),
        (np.array([0.0, 1.0, 0.0, 0.0, 0.0]), r"got dtype float64$"),
        (["no"] * N, r"with dropped\[0\] = 'no'"),
        ("abc", r"dropped must be n = 5 booleans"),
    ],
)
def test_dropped_must_be_booleans_or_0_and_1(dropped: Any, message: str) -> None:
    akf = de.Akf()
    akf.run(_z(), _vec(3, 0.1))
    before = pickle.dumps(akf)
    err = _refused(lambda: akf.run(_z(), _vec(3, 0.1), dropped), "dropped")
    assert re.search(message, str(err)), str(err)
    assert pickle.dumps(akf) == before


def test_dropped_as_integers_0_and_1_is_the_boolean_array() -> None:
    flags = np.array([False, True, False, True, True])
    expect = de.Akf().run(_z(), _vec(3, 0.1), flags)
    forms = (flags.astype(int), flags.astype(np.uint8), flags.tolist(), flags.astype(int).tolist())
    for form in forms:
        assert np.array_equal(de.Akf().run(_z(), _vec(3, 0.1), form), expect)


# ---- 2. step(): bools and complex numbers are not numbers -------------------------------------

STEPS: list[tuple[str, Callable[[], Any], str, tuple[Any, ...]]] = [
    ("Akf", de.Akf, "step", (_z()[0], [0.1] * 3)),
    ("Akf1", lambda: de.Akf(joints=1), "step", ([0.2, 0.0], [0.1])),
    ("AkfDecoupled", de.AkfDecoupled, "step", (_z()[0], [0.1] * 3)),
    ("Akf.predict", de.Akf, "predict", ([0.1] * 3,)),
    ("Lfdm", de.Lfdm, "step", ([0.0] * 3, [0.1] * 3)),
    ("Amb", lambda: de.Amb(de.DeltaRobot()), "step", (THETA0, [0.0] * 3, [0.0] * 3, [0.1] * 3)),
    ("MomentumObserver", de.MomentumObserver, "step", (THETA0, [0.0] * 3, [0.1] * 3)),
    (
        "MomentumObserver1",
        lambda: de.MomentumObserver(joints=1),
        "step",
        ([0.0], [0.1], [[0.01]], [[0.0]], [0.0]),
    ),
    ("Eso", de.Eso, "step", (THETA0, [0.1] * 3)),
    ("Eso.predict", de.Eso, "predict", ([0.1] * 3,)),
    ("ModelAidedAkf", de.ModelAidedAkf, "step", (_z()[0], [0.1] * 3)),
]


def _bad_forms(value: Any) -> list[Any]:
    a = np.asarray(value, dtype=float)
    mixed = a.tolist()
    flat = mixed if a.ndim == 1 else mixed[0]
    flat[0] = True
    objects = np.array(a, dtype=object)
    objects.flat[0] = np.True_
    return [a != 0, (a != 0).tolist(), mixed, tuple(mixed), a.astype(complex), objects,
            a.astype(complex).tolist(), a.astype(np.complex64)]


@pytest.mark.parametrize(("name", "make", "method", "args"), STEPS, ids=[s[0] for s in STEPS])
def test_bools_and_complex_numbers_are_refused_naming_the_argument(
    name: str, make: Callable[[], Any], method: str, args: tuple[Any, ...]
) -> None:
    est = make()
    getattr(est, method)(*args)  # a state that is not the initial one
    before = pickle.dumps(est)
    names = re.findall(r"(\w+): ", getattr(type(est), method).__doc__.splitlines()[0])[1:]
    assert len(names) == len(args), names
    for i, arg in enumerate(names):
        for bad in _bad_forms(args[i]):
            call = list(args)
            call[i] = bad
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                err = _refused(lambda: getattr(est, method)(*call), arg)  # noqa: B023
            assert str(err).startswith(f"{arg} must be an array of real numbers, got "), str(err)
    assert pickle.dumps(est) == before


def test_the_refusal_says_which_entry_and_what_it_is() -> None:
    err = _refused(lambda: de.Akf().step([0.1, True, 0, 0, 0, 0], [0.1] * 3), "z")
    assert str(err) == "z must be an array of real numbers, got True (a bool) at z[1]"
    err = _refused(lambda: de.Akf().step(np.zeros(6), np.zeros(3, complex)), "u")
    assert str(err) == (
        "u must be an array of real numbers, got an array of dtype complex128 and shape (3,)"
    )
    err = _refused(lambda: de.Lfdm().step(["0"] * 3, [0.0] * 3), "dtheta")
    assert "'0' (a string) at dtheta[0]" in str(err)


def test_numbers_of_other_types_are_still_numbers() -> None:
    z, u = np.array(_z()[0]), np.array([0.1, -0.2, 0.3])
    for zf, uf in [
        (z.astype(np.float32), u.astype(np.float32)),
        (z.astype(">f8"), u.astype(">f8")),
        (tuple(z), list(u)),
        (z.astype(object), u.astype(object)),
        ((z * 100).astype(np.int32), [1, -2, np.int64(3)]),
    ]:
        expect = de.Akf().step(np.asarray(zf, dtype=float), np.asarray(uf, dtype=float))
        assert np.array_equal(de.Akf().step(zf, uf), expect)


# ---- 3. constructors --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("call", "field", "message"),
    [
        (lambda: de.Akf(de.AkfConfig(joints=6)), "config",
         (r"^config must be an AkfConfig\(joints=3\), got AkfConfig\(joints=6, .*Akf\(config, "
          r"joints=6\) builds the filter of 6 joints")),
        (lambda: de.AkfDecoupled(de.AkfConfig(joints=6)), "config",
         r"AkfDecoupled\(config, joints=6\)"),
        (lambda: de.Akf(de.AkfConfig(), joints=6), "config", r"AkfConfig\(joints=6\), got"),
        (lambda: de.Akf(foo=1), "foo",
         r"^Akf got an unknown keyword 'foo'; accepted: config, robot, inertia, dt, joints$"),
        (lambda: de.Akf(n_r=1e4), "n_r", r"a key of AkfConfig: Akf\(AkfConfig\(n_r=10000\.0\)\)"),
        (lambda: de.Akf("x"), "config", r"^config must be an AkfConfig\(joints=3\), got 'x'$"),
        (lambda: de.Akf(de.AkfConfig(), None), None,
         (r"^Akf takes at most 1 positional argument \(config\) and robot, inertia, dt, joints "
          r"by keyword, got 2 positional")),
        (lambda: de.Amb(de.DeltaParams()), "robot",
         r"^robot must be a DeltaRobot, got DeltaParams\(.*\); DeltaRobot\(params\) builds one"),
        (lambda: de.Amb(), "robot", r"^Amb needs the argument robot \(a DeltaRobot"),
        (lambda: de.Amb(None), "robot", r"^robot must be a DeltaRobot, got None$"),
        (lambda: de.Akf(robot=de.DeltaParams()), "robot", r"DeltaRobot\(params\) builds one"),
        (lambda: de.DeltaRobot(la=0.2), "la",
         (r"^DeltaRobot got an unknown keyword 'la' \(a key of DeltaParams: "
          r"DeltaRobot\(DeltaParams\(la=0\.2\)\)\); accepted: params$")),
        (lambda: de.DeltaRobot(de.FrictionParams()), "params",
         r"^params must be a DeltaParams, got FrictionParams\("),
        (lambda: de.Friction(gamma1=1), "gamma1", r"Friction\(FrictionParams\(gamma1=1\)\)"),
        (lambda: de.ModelAidedAkf(joints=6), "joints",
         r"unknown keyword 'joints' \(the model-aided AKF .* three joints only\)"),
        (lambda: de.ModelAidedAkf(de.AkfConfig(joints=6)), "config",
         r"this filter is for the Delta's three joints"),
        (lambda: de.Lfdm(10.0, 2e-3), None, r"^Lfdm takes at most 1 positional argument \(sigma\)"),
        (lambda: de.Eso(100.0, bandwidth=50.0), "bandwidth",
         r"^Eso got bandwidth twice, by position and by keyword: 100\.0 and 50\.0$"),
        (lambda: de.MomentumObserver(joints=6, foo=1), "foo",
         r"unknown keyword 'foo'; accepted: robot, gain, inertia, dt, joints$"),
        (lambda: de.PdController("x"), "config", r"^config must be a PdConfig, got 'x'$"),
        (lambda: de.AkfConfig(1), None, r"^AkfConfig takes keyword arguments only \(joints, r0, "),
        (lambda: de.DeltaParams(0.1), None, r"^DeltaParams takes keyword arguments only \(f, r, "),
        (lambda: _core.ExternalPlant(1), None, r"^ExternalPlant takes no arguments, got 1"),
    ],
)
def test_constructor_mistakes_name_the_argument(call, field, message) -> None:
    err = _refused(call, field)
    assert re.search(message, str(err)), str(err)


def _stub_init_params() -> dict[str, list[str]]:
    stub = Path(_core.__file__).with_name("_core.pyi")
    if not stub.exists():
        stub = Path(__file__).resolve().parents[1] / "python" / "deltaest" / "_core.pyi"
    out = {}
    for node in ast.parse(stub.read_text()).body:
        if isinstance(node, ast.ClassDef):
            for item in node.body:
                if isinstance(item, ast.FunctionDef) and item.name == "__init__":
                    a = item.args
                    out[node.name] = [x.arg for x in [*a.args[1:], *a.kwonlyargs]]
    return out


@pytest.mark.parametrize(
    "name",
    ["Akf", "Akf1", "Akf6", "AkfDecoupled", "AkfDecoupled6", "Lfdm", "Lfdm6", "Eso", "Eso1",
     "MomentumObserver", "MomentumObserver3", "MomentumObserver6", "ModelAidedAkf", "Amb",
     "DeltaRobot", "Friction", "PdController"],
)
def test_the_accepted_keywords_are_the_stubs_parameters(name: str) -> None:
    """The diagnosis lists the keywords the constructor takes: those of the stub's __init__."""
    with pytest.raises(de.Error, match="accepted: ") as info:
        getattr(_core, name)(no_such_keyword=1)
    accepted = str(info.value).rsplit("accepted: ", 1)[1].split(", ")
    assert accepted == _stub_init_params()[name]


# ---- 4. substeps ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "build",
    [
        lambda: de.SimulationConfig(substeps=0),
        lambda: de.Scenario({"substeps": 0, "plant": {"integrator": "rk4"}}),
        lambda: de.Scenario({"substeps": -3}),
        lambda: de.PlantConfig(substeps=0),
    ],
)
def test_substeps_below_one_is_refused_when_the_configuration_is_built(build) -> None:
    err = _refused(build, "substeps")
    assert str(err).startswith("substeps must be at least 1, got ")


def test_substeps_assigned_below_one_leaves_the_config_as_it_was() -> None:
    cfg = de.SimulationConfig(substeps=7)
    with pytest.raises(de.Error) as info:
        cfg.substeps = 0
    assert info.value.field == "substeps"
    assert cfg.substeps == 7


# ---- 5. fields of the plant and of the drive ---------------------------------------------------


@pytest.mark.parametrize(
    ("build", "field", "value"),
    [
        (lambda: de.Scenario({"drive": {"payload_change": -10}}), "drive.payload_change", "-10"),
        (lambda: de.Scenario({"plant": {"tolerance": 0}}), "plant.tolerance", "0"),
        (lambda: de.Scenario({"plant": {"max_steps": 0}}), "plant.max_steps", "0"),
        (lambda: de.PlantConfig(tolerance=0), "tolerance", "0"),
        (lambda: de.PlantConfig(tolerance=2.0), "tolerance", "2"),
        (lambda: de.PlantConfig(max_steps=0), "max_steps", "0"),
        (lambda: de.PlantConfig(kind="mujoco", mujoco_substeps=0), "mujoco_substeps", "0"),
    ],
)
def test_plant_and_drive_errors_name_the_key_and_quote_the_value(build, field, value) -> None:
    err = _refused(build, field)
    assert str(err).startswith(f"{field} must be ")
    assert str(err).endswith(f", got {value}")


# ---- 6. keys of the other kind of plant --------------------------------------------------------

OTHER_KIND = [
    ("analytic", {"forearm": "uniform"}),
    ("analytic", {"mujoco_substeps": 3}),
    ("analytic", {"jdot": False}),
    ("analytic", {"constraint_timeconst": 0.5}),
    ("mujoco", {"integrator": "rk4"}),
    ("mujoco", {"tolerance": 1e-6}),
    ("mujoco", {"max_steps": 10}),
]


@pytest.mark.parametrize(("kind", "plant"), OTHER_KIND)
def test_a_key_of_the_other_plant_is_refused_not_ignored(kind: str, plant: dict[str, Any]) -> None:
    (key, value), = plant.items()
    err = _refused(lambda: de.Scenario({"plant": {"kind": kind, **plant}}), f"plant.{key}")
    assert str(err).startswith(f"plant.{key} = {value!r} does not apply to the {kind!r} plant")


def test_the_analytic_run_refuses_the_multibody_keys() -> None:
    plant = {"forearm": "uniform", "mujoco_substeps": 3, "jdot": False, "constraint_timeconst": 0.5}
    _refused(lambda: de.simulate({"duration": 0.2, "plant": plant}), "plant.forearm")


@pytest.mark.parametrize("kind", ["analytic", "mujoco"])
def test_keys_of_the_other_plant_at_their_defaults_are_accepted(kind: str) -> None:
    """A resolved scenario writes every key out: at the default, the other kind's keys pass."""
    resolved = de.Scenario({"plant": {"kind": kind}}).resolved()
    assert set(resolved["plant"]) == set(de.scenario.SECTIONS["plant"])
    assert de.Scenario(resolved.to_dict()) == resolved
    other = "mujoco" if kind == "analytic" else "analytic"
    assert set(_core.PlantConfig.keys_of(kind)) & set(_core.PlantConfig.keys_of(other)) == {"kind"}
