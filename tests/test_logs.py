"""The log schema of docs/logs.md: readers and writers (CSV, NPZ, Parquet, ROS 2 MCAP written by
the official mcap-ros2 writer), column mapping, unit and alignment options, and the timing and
content checks that name the file, row and column."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from deltaest.logs import COLUMNS, LogError, load_log, make_log, parse_mapping, save_log

RNG = np.random.default_rng(12)


def _arrays(n: int = 40, dt: float = 1e-3) -> dict[str, np.ndarray]:
    return {
        "t": 0.25 + np.arange(n) * dt,
        "theta": RNG.normal(size=(n, 3)),
        "tau": RNG.normal(size=(n, 3)),
        "dtheta": RNG.normal(size=(n, 3)),
        "accel": RNG.normal(size=(n, 3)),
        "zeta": RNG.normal(size=(n, 3)),
    }


def _csv(path: Path, header: list[str], rows: list[list[object]]) -> Path:
    path.write_text(",".join(header) + "\n" + "".join(",".join(map(str, r)) + "\n" for r in rows))
    return path


BASIC = ["t", "theta1", "theta2", "theta3", "tau1", "tau2", "tau3"]


@pytest.mark.parametrize("suffix", [".csv", ".npz", ".parquet"])
def test_round_trip_is_bit_exact(tmp_path, suffix) -> None:
    a = _arrays()
    log = make_log(a["t"], a["theta"], a["tau"], a["dtheta"], a["accel"], a["zeta"], dt=1e-3)
    back = load_log(save_log(log, tmp_path / f"log{suffix}"))
    for name in ("t", "theta", "tau", "dtheta", "accel", "zeta"):
        assert np.array_equal(getattr(back, name), a[name]), name
    assert back.dt == 1e-3 and back.dropped == 0 and np.array_equal(back.index, np.arange(40))


def test_recorded_dt_is_read_back_exactly(tmp_path) -> None:
    """A sample time that 6-significant-digit inference would round is kept through the file."""
    dt = 0.0012345678901
    a = _arrays(dt=dt)
    log = make_log(a["t"], a["theta"], a["tau"], dt=dt)
    for suffix in (".csv", ".npz", ".parquet"):
        assert load_log(save_log(log, tmp_path / f"l{suffix}")).dt == dt
    t = a["t"]
    inferred = make_log(t, a["theta"], a["tau"])
    assert inferred.dt == pytest.approx(dt, rel=1e-5) and inferred.dt != dt


def test_optional_groups_are_absent_or_complete(tmp_path) -> None:
    rows = [[i * 1e-3, 0, 0, 0, 1, 2, 3] for i in range(5)]
    log = load_log(_csv(tmp_path / "a.csv", BASIC, rows))
    assert log.dtheta is None and log.accel is None and log.zeta is None
    with pytest.raises(LogError, match=r"b\.csv, column dtheta2: is missing while"):
        load_log(_csv(tmp_path / "b.csv", [*BASIC, "dtheta1"], [r + [0] for r in rows]))


def test_backward_difference_when_no_velocity_is_logged() -> None:
    t = np.array([0, 1, 2, 4, 5]) * 1e-3  # one dropped sample between rows 2 and 3
    theta = np.outer(np.array([0.0, 1.0, 3.0, 7.0, 8.0]), [1.0, -2.0, 0.5]) * 1e-3
    log = make_log(t, theta, np.zeros((5, 3)))
    expected = np.outer([0.0, 1.0, 2.0, 2.0, 1.0], [1.0, -2.0, 0.5])
    np.testing.assert_allclose(log.velocity(), expected, rtol=1e-12)


def test_column_mapping_and_degrees(tmp_path) -> None:
    header = ["time", "joint_a_pos", "theta2", "theta3", "tau1", "tau2", "tau3"]
    rows = [[i * 1e-3, 90.0, 45.0, -180.0, 1, 2, 3] for i in range(4)]
    log = load_log(
        _csv(tmp_path / "m.csv", header, rows),
        columns=parse_mapping(["t=time", "theta1=joint_a_pos"]), angle_unit="deg",
    )
    np.testing.assert_allclose(log.theta[0], [math.pi / 2, math.pi / 4, -math.pi])
    with pytest.raises(LogError, match=r"m\.csv, row 2 \(line 4\), column joint_a_pos \(theta1\)"):
        rows[2][1] = "nan"
        load_log(_csv(tmp_path / "m.csv", header, rows),
                 columns={"t": "time", "theta1": "joint_a_pos"})
    with pytest.raises(LogError, match="not a schema column"):
        load_log(tmp_path / "m.csv", columns={"theta9": "x"})
    with pytest.raises(LogError, match="expects SCHEMA=FILE_COLUMN"):
        parse_mapping(["theta1"])


def test_encoder_counts_and_gravity(tmp_path) -> None:
    header = [*BASIC, "dtheta1", "dtheta2", "dtheta3", "ax", "ay", "az"]
    rows = [[i * 1e-3, 1024, -2048, 0, 0, 0, 0, 4096, 0, 0, 0.1, 0.2, 9.8] for i in range(4)]
    log = load_log(_csv(tmp_path / "c.csv", header, rows), counts_per_rev=4096,
                   accel_includes_gravity=True)
    np.testing.assert_allclose(log.theta[0], [math.pi / 2, -math.pi, 0])
    np.testing.assert_allclose(log.dtheta[0], [2 * math.pi, 0, 0])
    np.testing.assert_allclose(log.accel[0], [0.1, 0.2, 0.0], atol=1e-15)  # at rest: p̈ = 0


def test_torque_at_sample_is_shifted_one_row(tmp_path) -> None:
    rows = [[i * 1e-3, i, 0, 0, 10 * i, 0, 0] for i in range(5)]
    log = load_log(_csv(tmp_path / "s.csv", BASIC, rows), torque="at_sample")
    assert log.n == 4 and log.t[0] == 1e-3
    np.testing.assert_array_equal(log.theta[:, 0], [1, 2, 3, 4])
    np.testing.assert_array_equal(log.tau[:, 0], [0, 10, 20, 30])  # the torque held before


def test_gaps_of_whole_samples_are_dropped_samples() -> None:
    t = np.array([0, 1, 2, 5, 6, 8]) * 1e-3 + np.array([0, 5e-5, -4e-5, 0, 3e-5, 0])
    log = make_log(t, np.zeros((6, 3)), np.zeros((6, 3)), dt=1e-3)
    assert np.array_equal(log.index, [0, 1, 2, 5, 6, 8]) and log.dropped == 3


@pytest.mark.parametrize(
    ("times", "row", "what"),
    [
        ([0, 1, 2, 2, 3], 3, "repeats the time"),
        ([0, 1, 2, 1.5, 3], 3, "goes back in time"),
        ([0, 1, 2, 3.5, 4], 3, "not a whole number of samples"),
        ([0, 1, 2, 3.12, 4], 3, "not a whole number of samples"),
    ],
)
def test_timing_errors_name_the_row(tmp_path, times, row, what) -> None:
    rows = [[t * 1e-3, 0, 0, 0, 0, 0, 0] for t in times]
    with pytest.raises(LogError, match=rf"t\.csv, row {row} \(line {row + 2}\), column t: .*{what}"):
        load_log(_csv(tmp_path / "t.csv", BASIC, rows), dt=1e-3)
    # within a wider tolerance, 3.12 is a sample of the grid
    if times[3] == 3.12:
        assert load_log(tmp_path / "t.csv", dt=1e-3, jitter=0.2).dropped == 0


@pytest.mark.parametrize(
    ("cell", "message"),
    [("abc", r"row 1 \(line 3\), column theta2: not a number: 'abc'"),
     ("inf", r"row 1 \(line 3\), column theta2: must be finite, got inf"),
     ("", r"row 1 \(line 3\), column theta2: not a number: ''")],
)
def test_bad_cells_name_row_and_column(tmp_path, cell, message) -> None:
    rows = [[i * 1e-3, 0, 0, 0, 0, 0, 0] for i in range(3)]
    rows[1][2] = cell
    with pytest.raises(LogError, match=message):
        load_log(_csv(tmp_path / "x.csv", BASIC, rows))


def test_structural_errors(tmp_path) -> None:
    with pytest.raises(LogError, match=r"column tau3: is missing; the file has"):
        load_log(_csv(tmp_path / "a.csv", BASIC[:-1], [[0, 0, 0, 0, 0, 0]] * 3))
    with pytest.raises(LogError, match=r"row 1 \(line 3\): has 6 fields, the header 7"):
        load_log(_csv(tmp_path / "b.csv", BASIC, [[0] * 7, [1e-3] + [0] * 5, [2e-3] + [0] * 6]))
    with pytest.raises(LogError, match="unknown log format '.txt'"):
        (tmp_path / "c.txt").write_text("")
        load_log(tmp_path / "c.txt")
    with pytest.raises(LogError, match="no such file"):
        load_log(tmp_path / "missing.csv")
    with pytest.raises(LogError, match="column t: needs at least two samples"):
        load_log(_csv(tmp_path / "d.csv", BASIC, [[0] * 7]))
    np.savez(tmp_path / "e.npz", **{c: np.zeros(4) for c in COLUMNS[:6]}, tau3=np.zeros(3))
    with pytest.raises(LogError, match=r"e\.npz, column tau3: has 3 rows, column t has 4"):
        load_log(tmp_path / "e.npz")


@pytest.mark.parametrize("reader", ["load_log", "iter_log"])
def test_a_row_with_more_fields_than_the_header_is_refused(tmp_path, reader) -> None:
    """np.loadtxt reads only the columns it uses: a row with an extra field would be read with
    its values shifted into the wrong columns, in one pass and in chunks alike."""
    import deltaest as de

    rows: list[list[object]] = [[i * 1e-3, 0.1, 0.2, 0.3, 1, 2, 3] for i in range(6)]
    rows[3] = [3e-3, 0.1, 0.1, 0.2, 0.3, 1, 2, 3]  # one value too many: 0.1 repeated
    path = _csv(tmp_path / "extra.csv", BASIC, rows)
    with pytest.raises(LogError, match=r"row 3 \(line 5\): has 8 fields, the header 7"):
        if reader == "load_log":
            load_log(path)
        else:
            for _ in de.iter_log(path, chunk=2):
                pass
    # A row that leaves out an unused trailing column is refused too (the header has 8).
    path = _csv(tmp_path / "short.csv", [*BASIC, "note"],
                [[i * 1e-3, 0, 0, 0, 0, 0, 0, 5] for i in range(3)] + [[3e-3] + [0] * 6])
    with pytest.raises(LogError, match=r"row 3 \(line 5\): has 7 fields, the header 8"):
        load_log(path)


@pytest.mark.parametrize("cell", ['"0.1"', "1_0", "'2'"])
def test_cells_np_loadtxt_refuses_name_their_row(tmp_path, cell) -> None:
    """Quoted numbers and digit separators, which Python's float() would take but the parser
    refuses, are named with their row and column instead of a message without a place."""
    rows: list[list[object]] = [[i * 1e-3, 0, 0, 0, 0, 0, 0] for i in range(3)]
    rows[2][5] = cell
    with pytest.raises(LogError, match=r"row 2 \(line 4\), column tau2: not a number: "):
        load_log(_csv(tmp_path / "q.csv", BASIC, rows))


def test_a_byte_order_mark_is_not_part_of_the_first_column(tmp_path) -> None:
    """Spreadsheets write "CSV UTF-8" with a byte-order mark before the header."""
    rows = [[i * 1e-3, 0.1, 0.2, 0.3, 1, 2, 3] for i in range(4)]
    plain = load_log(_csv(tmp_path / "plain.csv", BASIC, rows))
    path = tmp_path / "bom.csv"
    path.write_bytes(b"\xef\xbb\xbf" + (tmp_path / "plain.csv").read_bytes())
    log = load_log(path)
    np.testing.assert_array_equal(log.theta, plain.theta)
    np.testing.assert_array_equal(log.t, plain.t)


def test_log_options_that_contradict_or_do_not_apply_are_refused(tmp_path) -> None:
    rows = [[i * 1e-3, 0.1, 0.2, 0.3, 1, 2, 3] for i in range(4)]
    path = _csv(tmp_path / "run.csv", BASIC, rows)
    with pytest.raises(LogError, match=r"the file's column 'tau1' would be read as theta1 and as"
                                       r" tau1"):
        load_log(path, columns={"theta1": "tau1"})
    with pytest.raises(LogError, match=r"give angle_unit='deg' or counts_per_rev=4096, not both"):
        load_log(path, counts_per_rev=4096, angle_unit="deg")
    with pytest.raises(LogError, match=r"joints \(names in a ROS 2 bag\) does not apply to a csv"):
        load_log(path, joints=["a", "b", "c"])
    assert load_log(path, counts_per_rev=4096).theta[0, 0] == pytest.approx(0.1 * 2 * np.pi / 4096)


def test_parquet_nulls_name_the_row(tmp_path) -> None:
    pa = pytest.importorskip("pyarrow")
    pq = pytest.importorskip("pyarrow.parquet")
    cols = {c: [0.0, 1e-3, 2e-3] if c == "t" else [0.0, 0.0, 0.0] for c in BASIC}
    cols["tau2"] = [0.0, None, 0.0]
    pq.write_table(pa.table(cols), tmp_path / "n.parquet")
    with pytest.raises(LogError, match=r"n\.parquet, row 1, column tau2: is empty"):
        load_log(tmp_path / "n.parquet")


# ---- ROS 2 bags, written by the official mcap-ros2-support writer ----------------------------

TIME = "int32 sec\nuint32 nanosec\n"
HEADER = "builtin_interfaces/Time stamp\nstring frame_id\n"
SEP = "=" * 80 + "\n"
JOINT_STATE = (
    "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\n"
    "float64[] effort\n" + SEP + "MSG: std_msgs/Header\n" + HEADER + SEP
    + "MSG: builtin_interfaces/Time\n" + TIME
)
IMU = (
    "std_msgs/Header header\ngeometry_msgs/Quaternion orientation\n"
    "float64[9] orientation_covariance\ngeometry_msgs/Vector3 angular_velocity\n"
    "float64[9] angular_velocity_covariance\ngeometry_msgs/Vector3 linear_acceleration\n"
    "float64[9] linear_acceleration_covariance\n" + SEP + "MSG: std_msgs/Header\n" + HEADER
    + SEP + "MSG: builtin_interfaces/Time\n" + TIME + SEP
    + "MSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n" + SEP
    + "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n"
)


def _stamp(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def _write_bag(path: Path, n: int, *, imu_offset_ns: int = 250_000, topic: str = "/joint_states",
               names: tuple[str, ...] = ("elbow", "a", "b", "c"), with_velocity: bool = True) -> dict:
    writer_mod = pytest.importorskip("mcap_ros2.writer")
    t0 = 1_700_000_000_123_000_000
    theta = RNG.normal(size=(n, 3))
    tau = RNG.normal(size=(n, 3))
    vel = RNG.normal(size=(n, 3))

    def acc(s: float) -> np.ndarray:  # smooth and known
        return np.array([np.sin(s), np.cos(s), 9.8 + s])

    order = {"a": 0, "b": 1, "c": 2}  # the JointState lists an extra joint first, then a, b, c
    with path.open("wb") as f:
        w = writer_mod.Writer(f)
        js = w.register_msgdef("sensor_msgs/msg/JointState", JOINT_STATE)
        imu = w.register_msgdef("sensor_msgs/msg/Imu", IMU)
        for k in range(n):
            ns = t0 + k * 1_000_000
            def vals(arr: np.ndarray, k: int = k) -> list[float]:
                return [99.0] + [arr[k, order[nm]] for nm in names[1:]]
            w.write_message(topic, js, {
                "header": {"stamp": _stamp(ns), "frame_id": "base"}, "name": list(names),
                "position": vals(theta), "velocity": vals(vel) if with_velocity else [],
                "effort": vals(tau),
            }, log_time=ns, publish_time=ns)
            ins = ns - imu_offset_ns
            a = acc((ins - t0) * 1e-9)
            w.write_message("/imu", imu, {
                "header": {"stamp": _stamp(ins), "frame_id": "imu"},
                "orientation": {"x": 0, "y": 0, "z": 0, "w": 1},
                "orientation_covariance": [0.0] * 9,
                "angular_velocity": {"x": 0, "y": 0, "z": 0},
                "angular_velocity_covariance": [0.0] * 9,
                "linear_acceleration": {"x": a[0], "y": a[1], "z": a[2]},
                "linear_acceleration_covariance": [0.0] * 9,
            }, log_time=ins, publish_time=ins)
        w.finish()
    return {"theta": theta, "tau": tau, "vel": vel, "acc": acc, "t0": t0}


def test_ros2_bag_from_the_official_writer(tmp_path) -> None:
    pytest.importorskip("mcap_ros2.reader")
    truth = _write_bag(tmp_path / "run.mcap", 30, names=("spare", "c", "a", "b"))
    log = load_log(tmp_path / "run.mcap", joints=["a", "b", "c"], accel_includes_gravity=True)
    np.testing.assert_array_equal(log.theta, truth["theta"])
    np.testing.assert_array_equal(log.tau, truth["tau"])
    np.testing.assert_array_equal(log.dtheta, truth["vel"])
    assert log.t[0] == 0 and log.dt == 1e-3 and log.meta["t0_ns"] == truth["t0"]
    # the Imu is interpolated onto the JointState stamps (sin, cos: to second order in 1 ms)
    expected = np.array([truth["acc"](s) for s in log.t]) - [0, 0, 9.8]
    np.testing.assert_allclose(log.accel[:-1], expected[:-1], atol=2e-7)
    # the first three names when none are given
    default = load_log(tmp_path / "run.mcap")
    assert default.meta["joints"] == ["spare", "c", "a"]


def test_ros2_bag_options_and_errors(tmp_path) -> None:
    pytest.importorskip("mcap_ros2.reader")
    _write_bag(tmp_path / "r.mcap", 10, topic="/arm/joints", with_velocity=False)
    log = load_log(tmp_path / "r.mcap", joint_topic="/arm/joints", joints=["a", "b", "c"],
                   imu_topic=None)
    assert log.dtheta is None and log.accel is None and log.n == 10
    with pytest.raises(LogError, match="has no messages on topic '/joint_states'"):
        load_log(tmp_path / "r.mcap")
    with pytest.raises(LogError, match=r"row 0, column /arm/joints: JointState has no joint 'z'"):
        load_log(tmp_path / "r.mcap", joint_topic="/arm/joints", joints=["a", "b", "z"])
    with pytest.raises(LogError, match="Imu messages cover"):
        _write_bag(tmp_path / "late.mcap", 10, imu_offset_ns=-5_000_000)
        load_log(tmp_path / "late.mcap", joints=["a", "b", "c"])


def test_ros2_bag_joint_names_are_three_distinct_names(tmp_path) -> None:
    """A repeated name would read one joint twice and lose another; fewer than three names would
    fail deep inside the reader."""
    pytest.importorskip("mcap_ros2.reader")
    _write_bag(tmp_path / "dup.mcap", 5, names=("spare", "a", "a", "c"))
    with pytest.raises(LogError, match=r"row 0, column /joint_states: JointState names joint 'a'"
                                       r" more than once"):
        load_log(tmp_path / "dup.mcap", joints=["a", "c", "spare"])
    with pytest.raises(LogError, match=r"JointState names \['a'\] more than once"):
        load_log(tmp_path / "dup.mcap")  # the first three names: spare, a, a
    _write_bag(tmp_path / "ok.mcap", 5)
    for joints, message in ((["a", "b"], "joints must name three joints, got \\['a', 'b'\\]"),
                            (["a", "a", "b"], r"joints names \['a'\] more than once"),
                            ("abc", "joints must name three joints, got \\['abc'\\]")):
        with pytest.raises(LogError, match=message):
            load_log(tmp_path / "ok.mcap", joints=joints)


def test_log_error_is_a_deltaest_error_that_travels(tmp_path) -> None:
    import pickle

    import deltaest as de

    header = ["t", "theta1", "theta2", "theta3", "tau1", "tau2", "tau3"]
    rows = [[i * 1e-3, 0.1, 0.2, 0.3, 1, 2, 3] for i in range(4)]
    rows[1][2] = "x"
    with pytest.raises(de.Error) as info:
        load_log(_csv(tmp_path / "e.csv", header, rows))
    err = info.value
    assert isinstance(err, LogError) and isinstance(err, ValueError)
    assert (err.row, err.column, err.field) == (1, "theta2", "theta2")
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is LogError and str(back) == str(err)
    assert (back.path, back.row, back.column, back.line) == (err.path, err.row, err.column, err.line)


def test_a_csv_is_read_in_chunks_bit_for_bit(tmp_path, monkeypatch) -> None:
    """CSV logs are parsed CSV_CHUNK lines at a time (bounded memory): the same arrays as one
    chunk, and a bad cell in a later chunk is named by its row and line in the whole file."""
    import deltaest.logs as logs

    a = _arrays(n=50)
    path = tmp_path / "long.csv"
    save_log(make_log(a["t"], a["theta"], a["tau"], a["dtheta"], a["accel"], a["zeta"],
                      dt=1e-3), path)
    whole = load_log(path)
    monkeypatch.setattr(logs, "CSV_CHUNK", 7)  # 50 rows: 7 full chunks and one of 1
    chunked = load_log(path)
    for name in ("t", "theta", "tau", "dtheta", "accel", "zeta"):
        np.testing.assert_array_equal(getattr(chunked, name), getattr(whole, name), name)
    lines = path.read_text().splitlines()
    first = next(i for i, ln in enumerate(lines) if ln.startswith("t,"))  # the header's index
    cells = lines[first + 1 + 30].split(",")
    cells[2] = "abc"
    lines[first + 1 + 30] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(LogError, match=rf"row 30 \(line {first + 32}\), column theta2: not a "
                                       "number: 'abc'"):
        load_log(path)
