"""Property tests of the Python API (hypothesis): every array argument of every per-sample call,
given in any form a user may hold it in (lists, tuples, ints, float32, big-endian, object arrays,
non-contiguous, negative-stride and read-only views), gives exactly the result of the same values
as a float64 array; any other form (wrong length, 0-d, 2-d, None, strings, mixed lists, complex)
and any non-finite value raises ValueError naming the argument. A call that raises leaves the
estimator's state as it was: its observable state is equal, and it then behaves bit for bit like
a twin that never saw the bad call."""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import deltaest as de

ROBOT = de.DeltaRobot()
THETA0 = ROBOT.ik([0.03, -0.02, -0.42])  # a pose well inside the workspace

PROFILE = settings(
    max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)


# ---- argument values and forms -------------------------------------------------------------


@dataclass(frozen=True)
class Arg:
    """One array argument: its name, length and the range of typical values."""

    name: str
    size: int
    centre: tuple[float, ...]
    half_width: float


def typical(arg: Arg) -> st.SearchStrategy[np.ndarray]:
    """Values a caller would pass: centre ± half_width, per entry."""
    centre = np.resize(np.asarray(arg.centre, dtype=float), arg.size)
    return st.lists(
        st.floats(-1.0, 1.0, allow_nan=False), min_size=arg.size, max_size=arg.size
    ).map(lambda s: centre + arg.half_width * np.asarray(s))


def extreme(arg: Arg) -> st.SearchStrategy[np.ndarray]:
    """Finite but unusual values: huge, subnormal, negative zero, any float64."""
    special = st.sampled_from([0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1e300, -1e300,
                               1.7976931348623157e308, -1.7976931348623157e308])
    return st.lists(
        st.one_of(special, st.floats(allow_nan=False, allow_infinity=False)),
        min_size=arg.size,
        max_size=arg.size,
    ).map(np.asarray)


def non_finite(arg: Arg) -> st.SearchStrategy[np.ndarray]:
    """Typical values with at least one NaN or ±inf."""
    return st.tuples(
        typical(arg),
        st.integers(0, arg.size - 1),
        st.sampled_from([np.nan, -np.nan, np.inf, -np.inf]),
    ).map(lambda t: np.where(np.arange(arg.size) == t[1], t[2], t[0]))


def valid_forms(values: np.ndarray) -> list[Callable[[], tuple[Any, np.ndarray]]]:
    """Ways to hold `values`, each with the float64 values the call must then see."""
    v = np.array(values, dtype=float)

    def as_ints(dtype: Any) -> tuple[Any, np.ndarray]:
        ints = np.round(np.clip(v, -1e9, 1e9)).astype(dtype)
        return ints, ints.astype(float)

    def strided() -> tuple[Any, np.ndarray]:
        base = np.zeros(2 * v.size)
        base[::2] = v
        return base[::2], v

    def readonly() -> tuple[Any, np.ndarray]:
        a = v.copy()
        a.flags.writeable = False
        return a, v

    def float32() -> tuple[Any, np.ndarray]:
        with np.errstate(over="ignore"):
            f = v.astype(np.float32)
        if not np.all(np.isfinite(f)):  # beyond float32's range: a caller would not do this
            return v.copy(), v
        return f, f.astype(float)

    return [
        lambda: (v.copy(), v),
        lambda: (list(v), v),
        lambda: (tuple(v), v),
        lambda: ([float(x) for x in v], v),
        lambda: as_ints(np.int64),
        lambda: as_ints(np.int32),
        lambda: ([int(x) for x in as_ints(np.int64)[0]], as_ints(np.int64)[1]),
        float32,
        strided,
        lambda: (v[::-1].copy()[::-1], v),
        readonly,
        lambda: (v.astype(">f8"), v),
        lambda: (v.astype(object), v),
        lambda: (np.asfortranarray(v.reshape(1, -1))[0], v),
    ]


def invalid_forms(values: np.ndarray) -> list[Callable[[], Any]]:
    """Ways to pass something that is not a (size,) array of numbers."""
    v = np.array(values, dtype=float)
    return [
        lambda: v[:-1],
        lambda: np.append(v, 1.0),
        list,
        lambda: np.float64(v[0]),
        lambda: np.array(v[0]),
        lambda: float(v[0]),
        lambda: 1,
        lambda: v.reshape(-1, 1),
        lambda: v.reshape(1, -1),
        lambda: np.stack([v, v]),
        lambda: [list(v)],
        lambda: None,
        lambda: "abc",
        lambda: [*list(v[:-1]), "x"],
        lambda: [*list(v[:-1]), None],
        lambda: {"a": 1.0},
        lambda: v.astype(complex) + 1j,
        lambda: v.astype(complex),
        lambda: v > 0,
        lambda: [bool(x) for x in v],
        lambda: [True, *list(v[1:])],
        lambda: np.array([True, *list(v[1:])], dtype=object),
        lambda: [str(x) for x in v],
    ]


@st.composite
def argument(draw: st.DrawFn, arg: Arg, corrupt: bool) -> tuple[Any, np.ndarray | None]:
    """(what is passed, the float64 values it stands for or None when it must be refused)."""
    if corrupt:
        kind = draw(st.sampled_from(["form", "non-finite"]))
        if kind == "form":
            values = draw(typical(arg))
            return draw(st.sampled_from(invalid_forms(values)))(), None
        values = draw(non_finite(arg))
        obj, _ = draw(st.sampled_from(valid_forms(values)[:4]))()
        return obj, None
    values = draw(st.one_of(typical(arg), typical(arg), extreme(arg)))
    return draw(st.sampled_from(valid_forms(values)))()


def names(message: str, arg: str) -> bool:
    """True when `message` names the argument `arg` as a word."""
    return re.search(rf"(?<![\w.]){re.escape(arg)}(?![\w(])", message) is not None


# ---- the calls -------------------------------------------------------------------------------


@dataclass(frozen=True)
class Call:
    """A per-sample method: how to build a fresh object, the method and its array arguments."""

    name: str
    make: Callable[[], Any]
    method: str
    args: tuple[Arg, ...]
    state: Callable[[Any], tuple[np.ndarray, ...]]


P = Arg("p", 3, (0.03, -0.02, -0.42), 0.05)
THETA = Arg("theta", 3, tuple(THETA0), 0.15)
DTHETA = Arg("dtheta", 3, (0.0,), 3.0)
TAU = Arg("tau", 3, (0.0,), 2.0)
ACCEL = Arg("accel", 3, (0.0,), 5.0)
Z = Arg("z", 6, (*THETA0, 0.0, 0.0, 0.0), 0.15)
U = Arg("u", 3, (0.0,), 2.0)
E = Arg("e", 3, (0.0,), 0.3)


def no_state(_: Any) -> tuple[np.ndarray, ...]:
    return ()


def akf_state(f: Any) -> tuple[np.ndarray, ...]:
    return (f.x, f.P, f.Q, f.R, f.estimate)


def estimate(f: Any) -> tuple[np.ndarray, ...]:
    return (f.estimate,)


CALLS = [
    Call("DeltaRobot.ik", de.DeltaRobot, "ik", (P,), no_state),
    Call("DeltaRobot.fk", de.DeltaRobot, "fk", (THETA,), no_state),
    Call("DeltaRobot.jacobian", de.DeltaRobot, "jacobian", (THETA,), no_state),
    Call("DeltaRobot.jacobian_dot", de.DeltaRobot, "jacobian_dot", (THETA, DTHETA), no_state),
    Call("DeltaRobot.mass_matrix", de.DeltaRobot, "mass_matrix", (THETA,), no_state),
    Call("DeltaRobot.coriolis", de.DeltaRobot, "coriolis", (THETA, DTHETA), no_state),
    Call("DeltaRobot.gravity", de.DeltaRobot, "gravity", (THETA,), no_state),
    Call(
        "DeltaRobot.forward_dynamics",
        de.DeltaRobot,
        "forward_dynamics",
        (THETA, DTHETA, TAU),
        no_state,
    ),
    Call("Friction.torque", de.Friction, "torque", (DTHETA,), no_state),
    Call("Akf.step", de.Akf, "step", (Z, U), akf_state),
    Call("Akf.predict", de.Akf, "predict", (U,), akf_state),
    Call("AkfDecoupled.step", de.AkfDecoupled, "step", (Z, U), akf_state),
    Call("AkfDecoupled.predict", de.AkfDecoupled, "predict", (U,), akf_state),
    Call("Lfdm.step", de.Lfdm, "step", (DTHETA, TAU), estimate),
    Call("Amb.step", lambda: de.Amb(robot=de.DeltaRobot()), "step", (THETA, DTHETA, ACCEL, TAU),
         estimate),
    Call("PdController.step", de.PdController, "step", (E,), no_state),
]


def typical_call(call: Call, k: int) -> list[np.ndarray]:
    """The k-th of a fixed sequence of ordinary arguments, to give an object some history."""
    rng = np.random.default_rng(k)
    out = []
    for a in call.args:
        centre = np.resize(np.asarray(a.centre, dtype=float), a.size)
        out.append(centre + a.half_width * rng.uniform(-1, 1, a.size))
    return out


def invoke(obj: Any, call: Call, args: list[Any]) -> tuple[str, Any]:
    """("ok", result) or ("error", the ValueError); any other exception fails the test."""
    try:
        return "ok", getattr(obj, call.method)(*args)
    except ValueError as err:
        return "error", err


def same_arrays(a: tuple[np.ndarray, ...], b: tuple[np.ndarray, ...]) -> bool:
    return len(a) == len(b) and all(
        x.shape == y.shape and x.dtype == y.dtype and x.tobytes() == y.tobytes()
        for x, y in zip(a, b)
    )


@st.composite
def case(draw: st.DrawFn, call: Call) -> tuple[int, int | None, list[Any], list[Any] | None]:
    """(history length, index of the corrupted argument or None, arguments, their float64
    values or None when the call must be refused)."""
    history = draw(st.integers(0, 3))
    bad = draw(st.one_of(st.none(), st.integers(0, len(call.args) - 1)))
    passed, values = [], []
    for i, a in enumerate(call.args):
        obj, v = draw(argument(a, corrupt=(i == bad)))
        passed.append(obj)
        values.append(v)
    return history, bad, passed, None if bad is not None else values


@pytest.mark.parametrize("call", CALLS, ids=[c.name for c in CALLS])
@PROFILE
@given(data=st.data())
def test_any_form_works_like_float64_or_raises_naming_the_argument(call: Call, data) -> None:
    history, bad, passed, values = data.draw(case(call))
    subject, twin = call.make(), call.make()
    for k in range(history):
        for obj in (subject, twin):
            invoke(obj, call, typical_call(call, k))

    outcome, result = invoke(subject, call, passed)
    if values is None:
        # A refused argument: ValueError naming it.
        assert outcome == "error", f"{call.name} accepted {call.args[bad].name}={passed[bad]!r}"
        assert names(str(result), call.args[bad].name), str(result)
    else:
        # Any valid form behaves exactly as its float64 values, success or failure alike.
        expected_outcome, expected = invoke(twin, call, values)
        assert outcome == expected_outcome, (result, expected)
        if outcome == "ok":
            assert isinstance(result, np.ndarray) and result.dtype == np.float64
            assert np.all(np.isfinite(result))
            assert same_arrays((result,), (expected,))
        else:
            assert type(result) is type(expected)
    # subject and twin have now seen equivalent calls, or the twin none where the subject's
    # was refused: the same observable state, and the same future, bit for bit.
    assert same_arrays(call.state(subject), call.state(twin))
    for k in range(history, history + 3):
        args = typical_call(call, k)
        a, b = invoke(subject, call, args), invoke(twin, call, args)
        assert a[0] == b[0]
        if a[0] == "ok":
            assert same_arrays((a[1],), (b[1],))
        assert same_arrays(call.state(subject), call.state(twin))
