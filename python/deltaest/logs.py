"""Recorded logs: the one schema of docs/logs.md, its readers and writers, and the timing checks.

A log holds, per sample k, the time t_k [s], the measured joint angles θ_k [rad] and the torque
τ_k [N·m] held over the interval [t_(k−1), t_k] before the sample; optionally the measured joint
velocities θ̇_k [rad/s] (absent: the backward difference of θ, the paper's pseudo-measurement),
the platform acceleration a_k in the base frame [m/s²] and, for a log that comes from a
simulation, the true disturbance ζ_k [N·m].

    log = load_log("run.csv")                       # CSV, NPZ, Parquet or a ROS 2 bag (.mcap)
    log = load_log("robot.csv", columns={"theta1": "joint_a_pos"}, angle_unit="deg")
    save_log(log, "copy.parquet")

Every problem with a file is a :class:`LogError` whose one-line message names the file, the row
and the column.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import Error

#: Column groups of the schema: name → the columns, in order. ``t``, ``theta`` and ``tau`` are
#: required; each optional group is present with all its columns or not at all.
GROUPS: dict[str, tuple[str, ...]] = {
    "t": ("t",),
    "theta": ("theta1", "theta2", "theta3"),
    "tau": ("tau1", "tau2", "tau3"),
    "dtheta": ("dtheta1", "dtheta2", "dtheta3"),
    "accel": ("ax", "ay", "az"),
    "zeta": ("zeta1", "zeta2", "zeta3"),
}
REQUIRED = ("t", "theta", "tau")
OPTIONAL = ("dtheta", "accel", "zeta")
COLUMNS: tuple[str, ...] = tuple(c for cols in GROUPS.values() for c in cols)
UNITS = {"t": "s", "theta": "rad", "tau": "N m", "dtheta": "rad/s", "accel": "m/s^2", "zeta": "N m"}
FORMATS = {".csv": "csv", ".npz": "npz", ".parquet": "parquet", ".pq": "parquet", ".mcap": "mcap"}
#: Default tolerance on the jitter of the sample times, as a fraction of the sample time T.
JITTER = 0.1
#: Where a reader puts the sample time a file records.
DT_KEY = "<dt>"
#: Standard gravity of the default robot (Table 2), subtracted when the accelerometer includes it.
GRAVITY = 9.8


class LogError(Error):
    """A log that cannot be used: a :class:`deltaest.Error` (so a ``ValueError``) that says where.

    ``path``, ``row`` (0-based data row, or None), ``column`` (schema or file column name, or
    None) and ``line`` (the file's line, or None) say where; the message says all of it in one
    line. ``field`` is the column, or ``"log"`` for the log as a whole."""

    def __init__(
        self, message: str, *, path: str = "", row: int | None = None, column: str | None = None,
        line: int | None = None,
    ) -> None:
        where = [path] if path else []
        if row is not None:
            where.append(f"row {row}" + (f" (line {line})" if line is not None else ""))
        if column is not None:
            where.append(f"column {column}")
        super().__init__(", ".join(where) + (": " if where else "") + message, column or "log")
        self.reason = message
        self.path, self.row, self.column, self.line = path, row, column, line

    def __reduce__(self) -> tuple[Any, ...]:
        return (_log_error, (self.reason, self.path, self.row, self.column, self.line))


def _log_error(
    reason: str, path: str, row: int | None, column: str | None, line: int | None
) -> LogError:
    return LogError(reason, path=path, row=row, column=column, line=line)


@dataclass(frozen=True, eq=False)
class Log:
    """One log on the sample grid t_0 + index·dt (rows missing from the grid are dropped samples).

    t (n,) [s]; theta, tau (n, 3); dtheta, accel, zeta (n, 3) or None; dt the sample time T [s];
    index (n,) the grid sample of each row (index[0] = 0, strictly increasing); source the file.
    """

    t: np.ndarray
    theta: np.ndarray
    tau: np.ndarray
    dtheta: np.ndarray | None
    accel: np.ndarray | None
    zeta: np.ndarray | None
    dt: float
    index: np.ndarray
    source: str = "<arrays>"
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Rows in the log (samples present)."""
        return int(self.t.size)

    @property
    def samples(self) -> int:
        """Samples of the grid the log spans, dropped ones included."""
        return int(self.index[-1]) + 1

    @property
    def dropped(self) -> int:
        """Samples missing from the grid (gaps of whole samples)."""
        return self.samples - self.n

    def velocity(self) -> np.ndarray:
        """θ̇_m: the logged velocities, or the backward difference (θ_k − θ_prev)/(Δk·T) of the
        angles (0 at the first row, the robot taken at rest), as the simulator forms it."""
        if self.dtheta is not None:
            return self.dtheta
        v = np.zeros_like(self.theta)
        steps = np.diff(self.index).astype(np.float64)[:, None]
        v[1:] = (self.theta[1:] - self.theta[:-1]) / (steps * self.dt)
        return v

    def columns(self) -> dict[str, np.ndarray]:
        """The schema's columns present in this log, name → (n,) float64."""
        out: dict[str, np.ndarray] = {"t": self.t}
        for group in ("theta", "tau", *OPTIONAL):
            values = getattr(self, group)
            if values is not None:
                for j, name in enumerate(GROUPS[group]):
                    out[name] = values[:, j]
        return out

    def __repr__(self) -> str:
        extra = [g for g in OPTIONAL if getattr(self, g) is not None]
        return (
            f"Log({self.source!r}, n={self.n}, dt={self.dt:g}, dropped={self.dropped},"
            f" optional={extra})"
        )


# ---------------------------------------------------------------------------------------------
# Building a log from columns: the checks
# ---------------------------------------------------------------------------------------------


def _nominal_dt(t: np.ndarray) -> float:
    """The median interval, rounded to 6 significant digits (so that t_k = k·T from a
    simulation gives T exactly, and a logger's 0.99987 ms stays 0.99987 ms)."""
    return _median_interval(np.diff(t))


def _median_interval(d: np.ndarray) -> float:
    """The median of the positive intervals ``d``, rounded to 6 significant digits."""
    d = d[d > 0]
    if d.size == 0:
        return math.nan
    return float(f"{float(np.median(d)):.6g}")


def make_log(
    t: Any,
    theta: Any,
    tau: Any,
    dtheta: Any = None,
    accel: Any = None,
    zeta: Any = None,
    *,
    dt: float | None = None,
    jitter: float = JITTER,
    source: str = "<arrays>",
    lines: Sequence[int] | None = None,
    names: Mapping[str, str] | None = None,
    meta: Mapping[str, Any] | None = None,
) -> Log:
    """A :class:`Log` from arrays in the schema's units, after every check of docs/logs.md.

    ``dt``: the sample time T [s]; None infers it (the median interval, 6 significant digits).
    ``jitter``: the largest accepted deviation of an interval from a whole number of samples,
    as a fraction of T. ``lines``: file line of each row, ``names``: the file's name of each
    schema column, both for messages. Raises :class:`LogError`
    naming the row and column of a non-finite value, a wrong shape, a time that does not
    increase, repeats, or deviates from the grid by more than the tolerance.
    """
    def line_of(row: int) -> int | None:
        return None if lines is None else int(lines[row])

    def col(name: str) -> str:
        shown = (names or {}).get(name, name)
        return name if shown == name else f"{shown} ({name})"

    t = np.asarray(t, dtype=np.float64)
    if t.ndim != 1 or t.size < 2:
        raise LogError(f"needs at least two samples, got {t.size}", path=source, column="t")
    n = t.size
    groups: dict[str, np.ndarray | None] = {}
    for name, values in (("theta", theta), ("tau", tau), ("dtheta", dtheta), ("accel", accel),
                         ("zeta", zeta)):
        if values is None:
            if name in REQUIRED:
                raise LogError("is missing", path=source, column=name)
            groups[name] = None
            continue
        a = np.asarray(values, dtype=np.float64)
        if a.shape != (n, 3):
            raise LogError(f"must have shape ({n}, 3), got {a.shape}", path=source, column=name)
        groups[name] = a
    _check_finite((("t", t[:, None]), *groups.items()), source, col, line_of)
    if not (math.isfinite(jitter) and 0 <= jitter < 0.5):
        raise LogError(f"jitter must be in [0, 0.5), got {jitter!r}", path=source)
    d = _check_increasing(t, 1, source, col, line_of)
    if dt is None:
        dt = _nominal_dt(t)
    dt = _check_dt(dt, source)
    steps = _grid_steps(d, 1, dt, jitter, source, col, line_of)
    index = np.concatenate([[0], np.cumsum(steps)])
    return Log(t=t, dt=dt, index=index, source=source, meta=dict(meta or {}), **groups)


def _check_finite(
    groups: Iterable[tuple[str, np.ndarray | None]], source: str, col: Callable[[str], str],
    line_of: Callable[[int], int | None], first_row: int = 0,
) -> None:
    """The first non-finite value of the first group that has one (groups in schema order; the
    arrays' rows are the log's rows from ``first_row`` on)."""
    for name, a in groups:
        if a is None:
            continue
        bad = ~np.isfinite(a)
        if bad.any():
            row, c = (int(i) for i in np.argwhere(bad)[0])
            raise LogError(
                f"must be finite, got {float(a[row, c])}", path=source, row=first_row + row,
                column=col(GROUPS[name][c]), line=line_of(first_row + row),
            )


def _check_increasing(
    t: np.ndarray, first_row: int, source: str, col: Callable[[str], str],
    line_of: Callable[[int], int | None],
) -> np.ndarray:
    """The intervals d = diff(t), after checking that each is positive. ``t[0]`` is the time of
    the row before row ``first_row`` (= ``t[1]``)."""
    d = np.diff(t)
    nonpos = np.flatnonzero(d <= 0)
    if nonpos.size:
        i = int(nonpos[0]) + 1
        row = first_row + i - 1
        what = "repeats the time of the row before" if d[i - 1] == 0 else "goes back in time"
        raise LogError(
            f"t = {float(t[i])} s {what} (t = {float(t[i - 1])} s)", path=source, row=row,
            column=col("t"), line=line_of(row),
        )
    return d


def _check_dt(dt: Any, source: str) -> float:
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise LogError(f"dt must be a finite positive number, got {dt!r}", path=source)
    return float(dt)


def _grid_steps(
    d: np.ndarray, first_row: int, dt: float, jitter: float, source: str,
    col: Callable[[str], str], line_of: Callable[[int], int | None],
) -> np.ndarray:
    """The whole number of samples of T in each interval ``d`` (of rows ``first_row``, ...), after
    checking that each is one within the jitter tolerance."""
    steps = np.rint(d / dt)
    off = np.abs(d - steps * dt) > jitter * dt
    off |= steps < 1
    if off.any():
        i = int(np.flatnonzero(off)[0])
        row = first_row + i
        raise LogError(
            f"interval {d[i]:.6g} s from the row before is not a whole number of samples"
            f" of T = {dt:g} s within the jitter tolerance {jitter:g}·T",
            path=source, row=row, column=col("t"), line=line_of(row),
        )
    return steps.astype(np.int64)


# ---------------------------------------------------------------------------------------------
# Readers: each returns {file column: (n,) float64} plus the file line of each row (or None)
# ---------------------------------------------------------------------------------------------


def _file_dt(value: Any, path: Path) -> float:
    """The sample time a file records (``# dt = …`` in CSV, ``dt`` in NPZ/Parquet metadata)."""
    try:
        dt = float(value)
    except (TypeError, ValueError):
        dt = math.nan
    if not (math.isfinite(dt) and dt > 0):
        raise LogError(f"the recorded sample time dt must be a positive number, got {value!r}",
                       path=str(path))
    return dt


#: Lines of a CSV log parsed at a time: the file is read line by line, so that reading holds the
#: parsed numbers and one chunk of text, never the whole text.
CSV_CHUNK = 65_536


def _csv_chunks(
    path: Path, wanted: Sequence[str], rows: int | None = None
) -> Iterator[tuple[dict[str, np.ndarray], np.ndarray]]:
    """The CSV's ``wanted`` columns, ``rows`` data rows at a time (default :data:`CSV_CHUNK`):
    ({file column: (m,) float64}, the file line of each row). The first item also holds the
    recorded sample time under :data:`DT_KEY`, if the file records one; a file without data rows
    gives one empty item."""
    rows = rows or CSV_CHUNK
    recorded: dict[str, np.ndarray] = {}
    header: list[str] | None = None
    use: list[int] = []
    batch: list[tuple[int, str]] = []  # (line number, text) of the rows not yet parsed
    parsed = 0  # rows parsed so far
    commas = 0  # the header's field separators, which every row must have too
    ragged = False  # a row in the batch has another number of separators

    def parse() -> tuple[dict[str, np.ndarray], np.ndarray]:
        nonlocal parsed, recorded, ragged
        assert header is not None
        if ragged:  # np.loadtxt reads the columns it uses and never counts a row's fields
            _locate_csv_error(path, header, batch, use, first_row=parsed)
            ragged = False
        data: np.ndarray | None = None
        try:
            data = np.loadtxt(
                [r for _, r in batch], delimiter=",", usecols=use,
                dtype=np.float64, ndmin=2, comments=None,
            )
        except ValueError:
            data = None
        if data is None or data.shape != (len(batch), len(wanted)):
            _locate_csv_error(path, header, batch, use, first_row=parsed)
            raise LogError("cannot be parsed as comma-separated numbers", path=str(path))
        lines = np.array([ln for ln, _ in batch], dtype=np.int64)
        parsed += len(batch)
        batch.clear()
        out, recorded = {**recorded, **{c: data[:, i] for i, c in enumerate(wanted)}}, {}
        return out, lines

    try:
        with path.open(encoding="utf-8-sig") as f:  # -sig: a byte-order mark, as Excel writes
            for number, ln in enumerate(f, start=1):
                ln = ln.removesuffix("\n")
                if not ln.strip() or ln.lstrip().startswith("#"):
                    if header is None and ln.strip():  # the comments before the header
                        key, sep, value = ln.lstrip("# \t").partition("=")
                        if sep and key.strip() == "dt":
                            recorded[DT_KEY] = np.array(_file_dt(value.strip(), path))
                    continue
                if header is None:
                    header = [h.strip() for h in next(csv.reader([ln]))]
                    dupes = sorted({h for h in header if header.count(h) > 1})
                    if dupes:
                        raise LogError(f"header names {dupes} more than once", path=str(path),
                                       row=None)
                    _require_columns(header, wanted, str(path))
                    use = [header.index(c) for c in wanted]
                    commas = ln.count(",")
                    continue
                ragged = ragged or ln.count(",") != commas
                batch.append((number, ln))
                if len(batch) == rows:
                    yield parse()
            if header is None:
                raise LogError("is empty (no header row)", path=str(path))
            if batch or parsed == 0:
                yield parse()
    except (OSError, UnicodeDecodeError) as exc:
        raise LogError(f"cannot read: {exc}", path=str(path)) from exc


def _joined(
    chunks: Iterable[tuple[dict[str, np.ndarray], np.ndarray | None]],
) -> tuple[dict[str, np.ndarray], np.ndarray | None]:
    """The chunks of a reader as one whole-file item."""
    parts = list(chunks)
    out = {k: v for k, v in parts[0][0].items() if k == DT_KEY}
    for c in (k for k in parts[0][0] if k != DT_KEY):
        out[c] = parts[0][0][c] if len(parts) == 1 else np.concatenate([p[c] for p, _ in parts])
    lines = [ln for _, ln in parts if ln is not None]
    return out, (None if not lines else lines[0] if len(lines) == 1 else np.concatenate(lines))


def _read_csv(path: Path, wanted: Sequence[str]) -> tuple[dict[str, np.ndarray], np.ndarray]:
    data, lines = _joined(_csv_chunks(path, wanted))
    assert lines is not None
    return data, lines


def _locate_csv_error(
    path: Path, header: list[str], rows: list[tuple[int, str]], use: list[int],
    first_row: int = 0,
) -> None:
    """Raises the LogError for the first row with another number of fields than the header, or
    with a cell that np.loadtxt refuses (``rows`` are the data rows from row ``first_row`` on).
    A cell is read as np.loadtxt reads it: no quotes, no digit separators (``1_0``)."""
    for row, (line, text) in enumerate(rows, start=first_row):
        cells = next(csv.reader([text]))
        if len(cells) != len(header):
            raise LogError(
                f"has {len(cells)} fields, the header {len(header)}", path=str(path), row=row,
                line=line,
            )
        raw = text.split(",")
        for i in use:
            cell = raw[i] if len(raw) == len(header) else cells[i]
            try:
                if "_" in cell or '"' in cell or "'" in cell:
                    raise ValueError(cell)
                float(cell)
            except ValueError:
                raise LogError(
                    f"not a number: {cell.strip()!r}", path=str(path), row=row,
                    column=header[i], line=line,
                ) from None


def _read_npz(path: Path, wanted: Sequence[str]) -> tuple[dict[str, np.ndarray], None]:
    try:
        with np.load(path, allow_pickle=False) as f:
            arrays = {k: f[k] for k in f.files}
    except (OSError, ValueError) as exc:
        raise LogError(f"not a readable NPZ file: {exc}", path=str(path)) from exc
    _require_columns(list(arrays), wanted, str(path))
    out = {}
    if "dt" in arrays and "dt" not in wanted:
        out[DT_KEY] = np.array(_file_dt(arrays["dt"], path))
    for c in wanted:
        a = arrays[c]
        if a.ndim != 1 or not np.issubdtype(a.dtype, np.number):
            raise LogError(
                f"must be a 1-D numeric array, got {a.dtype} of shape {a.shape}", path=str(path),
                column=c,
            )
        out[c] = a.astype(np.float64)
    _same_length({k: v for k, v in out.items() if k != DT_KEY}, str(path))
    return out, None


def _parquet_chunks(
    path: Path, wanted: Sequence[str], rows: int | None = None
) -> Iterator[tuple[dict[str, np.ndarray], None]]:
    """The Parquet file's ``wanted`` columns, at most ``rows`` rows at a time (pyarrow's
    ``iter_batches``; default :data:`CSV_CHUNK`), as :func:`_csv_chunks` gives them (no lines)."""
    try:
        import pyarrow.parquet as pq
    except ImportError as exc:
        raise LogError(
            "reading Parquet needs pyarrow: pip install 'deltaest[parquet]'", path=str(path)
        ) from exc
    try:
        # pre_buffer=False and one thread: memory holds the row group being read, not the file
        f = pq.ParquetFile(path, pre_buffer=False)
    except (OSError, ValueError) as exc:  # pyarrow's errors derive from these
        raise LogError(f"not a readable Parquet file: {exc}", path=str(path)) from exc
    with f:
        schema = f.schema_arrow
        _require_columns(schema.names, wanted, str(path))
        out: dict[str, np.ndarray] = {}
        recorded = (schema.metadata or {}).get(b"dt")
        if recorded is not None:
            out[DT_KEY] = np.array(_file_dt(recorded.decode(errors="replace"), path))
        start = 0
        for batch in f.iter_batches(batch_size=rows or CSV_CHUNK, columns=list(wanted),
                                    use_threads=False):
            for c in wanted:
                col = batch.column(c)
                if col.null_count:
                    row = int(np.flatnonzero(col.is_null().to_numpy(zero_copy_only=False))[0])
                    raise LogError("is empty (null)", path=str(path), row=start + row, column=c)
                try:
                    out[c] = col.to_numpy(zero_copy_only=False).astype(np.float64)
                except (TypeError, ValueError) as exc:
                    raise LogError(f"must be numeric, got {col.type}", path=str(path),
                                   column=c) from exc
            start += batch.num_rows
            yield out, None
            out = {}
        if start == 0:
            yield {**out, **{c: np.zeros(0) for c in wanted}}, None


def _read_parquet(path: Path, wanted: Sequence[str]) -> tuple[dict[str, np.ndarray], None]:
    data, _ = _joined(_parquet_chunks(path, wanted))
    return data, None


def _require_columns(available: Sequence[str], wanted: Sequence[str], path: str) -> None:
    for c in wanted:
        if c not in available:
            raise LogError(
                f"is missing; the file has {sorted(available)}", path=path, column=c
            )


def _same_length(arrays: Mapping[str, np.ndarray], path: str) -> None:
    sizes = {c: a.size for c, a in arrays.items()}
    first = next(iter(sizes))
    for c, s in sizes.items():
        if s != sizes[first]:
            raise LogError(
                f"has {s} rows, column {first} has {sizes[first]}", path=path, column=c
            )


# ---------------------------------------------------------------------------------------------
# ROS 2 bags (MCAP): sensor_msgs/JointState and sensor_msgs/Imu
# ---------------------------------------------------------------------------------------------


def _stamp_ns(msg: Any) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def _joint_names(
    names: Sequence[str], path: Path, row: int | None = None, column: str | None = None
) -> list[str]:
    """The three joint names a bag is read by, or LogError: three distinct strings."""
    out = [names] if isinstance(names, str) else list(names)
    if len(out) != 3 or not all(isinstance(n, str) for n in out):
        raise LogError(f"joints must name three joints, got {out!r}", path=str(path), row=row,
                       column=column)
    repeated = sorted({n for n in out if out.count(n) > 1})
    if repeated:
        what = "JointState names" if row is not None else "joints names"
        raise LogError(f"{what} {repeated} more than once: {out!r}", path=str(path), row=row,
                       column=column)
    return out


def _read_mcap(
    path: Path,
    *,
    joint_topic: str,
    imu_topic: str | None,
    joints: Sequence[str] | None,
) -> tuple[dict[str, np.ndarray], None, dict[str, Any]]:
    """The bag's JointState and Imu messages as schema columns (``ax..az`` on the JointState
    stamps, linearly interpolated from the Imu stamps). t starts at 0; meta["t0_ns"] keeps the
    first stamp."""
    try:
        from mcap.exceptions import McapError
        from mcap_ros2.reader import read_ros2_messages
    except ImportError as exc:
        raise LogError(
            "reading ROS 2 bags needs mcap-ros2-support: pip install 'deltaest[ros2]'",
            path=str(path),
        ) from exc
    topics = [joint_topic] + ([imu_topic] if imu_topic else [])
    js_t: list[int] = []
    pos: list[list[float]] = []
    vel: list[list[float]] = []
    eff: list[list[float]] = []
    imu_t: list[int] = []
    acc: list[tuple[float, float, float]] = []
    names = _joint_names(joints, path) if joints is not None else None
    try:
        for m in read_ros2_messages(str(path), topics=topics):
            msg = m.ros_msg
            if m.channel.topic == joint_topic:
                row = len(js_t)
                if names is None:
                    if len(msg.name) < 3:
                        raise LogError(
                            f"JointState names {list(msg.name)}: fewer than three joints",
                            path=str(path), row=row, column=joint_topic,
                        )
                    names = _joint_names(msg.name[:3], path, row=row, column=joint_topic)
                idx = []
                in_msg = list(msg.name)
                for nm in names:
                    if nm not in in_msg:
                        raise LogError(
                            f"JointState has no joint {nm!r} (it has {in_msg})",
                            path=str(path), row=row, column=joint_topic,
                        )
                    if in_msg.count(nm) > 1:
                        raise LogError(
                            f"JointState names joint {nm!r} more than once: {in_msg}",
                            path=str(path), row=row, column=joint_topic,
                        )
                    idx.append(in_msg.index(nm))
                for what, values, out, needed in (
                    ("position", msg.position, pos, True),
                    ("effort", msg.effort, eff, True),
                    ("velocity", msg.velocity, vel, False),
                ):
                    if len(values) == 0 and not needed:
                        continue
                    if len(values) != len(msg.name):
                        raise LogError(
                            f"JointState.{what} has {len(values)} entries for"
                            f" {len(msg.name)} names", path=str(path), row=row,
                            column=f"{joint_topic}.{what}",
                        )
                    out.append([float(values[i]) for i in idx])
                js_t.append(_stamp_ns(msg))
            else:
                a = msg.linear_acceleration
                imu_t.append(_stamp_ns(msg))
                acc.append((float(a.x), float(a.y), float(a.z)))
    except McapError as exc:
        raise LogError(f"not a readable MCAP file: {exc}", path=str(path)) from exc
    if not js_t:
        raise LogError(f"has no messages on topic {joint_topic!r}", path=str(path))
    if vel and len(vel) != len(js_t):
        raise LogError(
            "JointState.velocity is given in some messages and empty in others", path=str(path),
            column=f"{joint_topic}.velocity",
        )
    t0 = js_t[0]
    t = (np.array(js_t, dtype=np.int64) - t0) * 1e-9
    cols: dict[str, np.ndarray] = {"t": t}
    for group, values in (("theta", pos), ("tau", eff), ("dtheta", vel)):
        if values:
            arr = np.array(values, dtype=np.float64)
            for j, c in enumerate(GROUPS[group]):
                cols[c] = arr[:, j]
    if acc:
        ti = (np.array(imu_t, dtype=np.int64) - t0) * 1e-9
        order = np.argsort(ti, kind="stable")
        ti, av = ti[order], np.array(acc, dtype=np.float64)[order]
        span = float(np.median(np.diff(t))) if t.size > 1 else 0.0
        if ti[0] > t[0] + span or ti[-1] < t[-1] - span:
            raise LogError(
                f"the Imu messages cover t = {ti[0]:.6g}..{ti[-1]:.6g} s of the JointState span"
                f" 0..{t[-1]:.6g} s", path=str(path), column=imu_topic,
            )
        for j, c in enumerate(GROUPS["accel"]):
            cols[c] = np.interp(t, ti, av[:, j])
    return cols, None, {"t0_ns": t0, "joints": names}


# ---------------------------------------------------------------------------------------------
# load_log / save_log
# ---------------------------------------------------------------------------------------------


def _format(path: Path, fmt: str | None) -> str:
    if fmt is not None:
        if fmt not in set(FORMATS.values()):
            raise LogError(f"format must be one of {sorted(set(FORMATS.values()))}, got {fmt!r}")
        return fmt
    try:
        return FORMATS[path.suffix.lower()]
    except KeyError:
        raise LogError(
            f"unknown log format {path.suffix!r}; use one of {sorted(FORMATS)} or format=...",
            path=str(path),
        ) from None


def parse_mapping(items: Iterable[str]) -> dict[str, str]:
    """``["theta1=joint_a_pos", ...]`` (the command line's ``--map``) as a column mapping."""
    out: dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise LogError(f"--map expects SCHEMA=FILE_COLUMN, got {item!r}")
        out[key.strip()] = value.strip()
    return out


def load_log(
    path: str | Path,
    *,
    columns: Mapping[str, str] | None = None,
    format: str | None = None,
    torque: str = "held",
    angle_unit: str = "rad",
    counts_per_rev: float | None = None,
    accel_includes_gravity: bool = False,
    gravity: float = GRAVITY,
    dt: float | None = None,
    jitter: float = JITTER,
    joint_topic: str = "/joint_states",
    imu_topic: str | None = "/imu",
    joints: Sequence[str] | None = None,
) -> Log:
    """Read a log (docs/logs.md) into the schema's units, with the checks of :func:`make_log`.

    ``columns`` maps schema names to the file's names (``{"theta1": "joint_a_pos"}``).
    ``torque``: ``"held"`` — the torque of a row was held over the interval before it (the
    schema); ``"at_sample"`` — it was applied from that row on, so it is shifted one row later
    and the first row, whose preceding torque is unknown, is dropped.
    ``angle_unit``: ``"rad"`` or ``"deg"`` for θ and θ̇; ``counts_per_rev``: θ and θ̇ are
    encoder counts (and counts/s) of that many counts per revolution.
    ``accel_includes_gravity``: the accelerometer reads specific force (at rest +g upwards, as
    most do and as sensor_msgs/Imu specifies); ``gravity`` [m/s²] is then taken off a_z (the
    base frame has z up, docs/conventions.md). Its axes must be those of the base frame.
    ``dt``, ``jitter``: see :func:`make_log`. ROS 2 bags: ``joint_topic`` (JointState: position,
    velocity, effort), ``imu_topic`` (Imu: linear_acceleration; None to ignore), ``joints`` the
    three joint names in order (default: the first three of the first message).
    """
    path = _path_of(path)
    fmt, file_name, present, scale, meta = _plan(path, columns, format, torque, angle_unit,
                                                  counts_per_rev, joints)
    if fmt == "mcap":
        cols, lines, extra = _read_mcap(
            path, joint_topic=joint_topic, imu_topic=imu_topic, joints=joints
        )
        meta.update(extra)
        file_name = {c: c for c in cols}
    else:
        reader: Callable[..., tuple[dict[str, np.ndarray], Any]] = {
            "csv": _read_csv, "npz": _read_npz, "parquet": _read_parquet,
        }[fmt]
        raw, lines = reader(path, [file_name[c] for c in present])
        cols = {c: raw[file_name[c]] for c in present}
        if dt is None and DT_KEY in raw:
            dt = float(raw[DT_KEY])
            meta["dt_recorded"] = dt
    _same_length(cols, str(path))
    t = cols["t"]
    theta, tau, dtheta, accel, zeta = _schema_groups(cols, scale, accel_includes_gravity, gravity)
    if torque == "at_sample":
        if t.size < 3:
            raise LogError("needs at least three rows with torque='at_sample'", path=str(path))
        t, theta, tau = t[1:], theta[1:], tau[:-1]
        dtheta, accel, zeta = (None if a is None else a[1:] for a in (dtheta, accel, zeta))
        lines = None if lines is None else lines[1:]
    meta.update(torque=torque, angle_unit=angle_unit, counts_per_rev=counts_per_rev,
                accel_includes_gravity=accel_includes_gravity)
    return make_log(
        t, theta, tau, dtheta, accel, zeta, dt=dt, jitter=jitter, source=str(path),
        lines=lines, names=file_name, meta=meta,
    )


def _plan(
    path: Path, columns: Mapping[str, str] | None, format: str | None, torque: str,
    angle_unit: str, counts_per_rev: float | None, joints: Sequence[str] | None = None,
) -> tuple[str, dict[str, str], list[str], float, dict[str, Any]]:
    """The checks of load_log's options, then (format, the file's name of each schema column,
    the schema columns present, the angle scale, meta). A ROS 2 bag's columns are found only by
    reading it: ``present`` is empty for it."""
    fmt = _format(path, format)
    if not path.is_file():
        raise LogError("no such file", path=str(path))
    if torque not in ("held", "at_sample"):
        raise LogError(f"torque must be 'held' or 'at_sample', got {torque!r}", path=str(path))
    scale = _angle_scale(angle_unit, counts_per_rev, str(path))
    mapping = dict(columns or {})
    for key in mapping:
        if key not in COLUMNS:
            raise LogError(
                f"column mapping names {key!r}, not a schema column ({', '.join(COLUMNS)})",
                path=str(path),
            )
    meta: dict[str, Any] = {"format": fmt}
    if fmt != "mcap" and joints is not None:
        raise LogError(f"joints (names in a ROS 2 bag) does not apply to a {fmt} log, got"
                       f" {joints!r}; a column mapping names a file's columns", path=str(path))
    if fmt == "mcap":
        if mapping:
            raise LogError("a column mapping does not apply to ROS 2 bags; use the topic"
                           " and joint options", path=str(path))
        return fmt, {}, [], scale, meta
    file_name = {c: mapping.get(c, c) for c in COLUMNS}
    available = _column_names(path, fmt)
    for c, name in file_name.items():
        twins = [d for d, other in file_name.items() if other == name and d != c]
        if twins and name in available:
            raise LogError(
                f"the file's column {name!r} would be read as {c} and as {twins[0]}: the column"
                " mapping names it for one of them", path=str(path),
            )
    present = [
        c for c in COLUMNS
        if _group_of(c) in REQUIRED or _group_present(_group_of(c), file_name, available,
                                                      str(path))
    ]
    return fmt, file_name, present, scale, meta


def _schema_groups(
    cols: Mapping[str, np.ndarray], scale: float, accel_includes_gravity: bool, gravity: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None, np.ndarray | None]:
    """(theta, tau, dtheta, accel, zeta) in the schema's units from the schema columns."""
    def group(name: str) -> np.ndarray | None:
        names = GROUPS[name]
        if names[0] not in cols:
            return None
        return np.column_stack([cols[c] for c in names])

    theta, tau, dtheta, accel, zeta = (group(g) for g in ("theta", "tau", "dtheta", "accel", "zeta"))
    assert theta is not None and tau is not None
    theta = theta * scale
    if dtheta is not None:
        dtheta = dtheta * scale
    if accel is not None and accel_includes_gravity:
        accel = accel - np.array([0.0, 0.0, gravity])
    return theta, tau, dtheta, accel, zeta


def _group_of(column: str) -> str:
    return next(g for g, cols in GROUPS.items() if column in cols)


def _group_present(
    group: str, file_name: Mapping[str, str], available: Sequence[str], path: str
) -> bool:
    names = [file_name[c] for c in GROUPS[group]]
    found = [n in available for n in names]
    if any(found) and not all(found):
        missing = [c for c, f in zip(GROUPS[group], found, strict=True) if not f]
        raise LogError(
            f"is missing while {[n for n, f in zip(names, found, strict=True) if f]} is given;"
            f" the columns of {group} come together", path=path, column=missing[0],
        )
    return all(found)


def _column_names(path: Path, fmt: str) -> list[str]:
    """The column names of a CSV, NPZ or Parquet file, without reading the data."""
    try:
        if fmt == "csv":
            with path.open(newline="") as f:
                for ln in f:
                    if ln.strip() and not ln.lstrip().startswith("#"):
                        return [h.strip() for h in next(csv.reader([ln]))]
            return []
        if fmt == "npz":
            with np.load(path, allow_pickle=False) as f:
                return list(f.files)
        import pyarrow.parquet as pq

        return list(pq.read_schema(path).names)
    except ImportError as exc:
        raise LogError(
            "reading Parquet needs pyarrow: pip install 'deltaest[parquet]'", path=str(path)
        ) from exc
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        raise LogError(f"cannot read {fmt.upper()}: {exc}", path=str(path)) from exc


def _path_of(path: Any, name: str = "log") -> Path:
    """``path`` (a str or os.PathLike) as a Path, or deltaest.Error naming ``name``."""
    if not isinstance(path, (str, os.PathLike)):
        raise Error(f"{name} must be the path of a log file, got {path!r}", name)
    return Path(path)


def _angle_scale(unit: str, counts_per_rev: float | None, path: str) -> float:
    if counts_per_rev is not None and unit != "rad":
        raise LogError(
            f"give angle_unit={unit!r} or counts_per_rev={counts_per_rev!r}, not both (encoder"
            " counts are their own unit)", path=path,
        )
    if counts_per_rev is not None:
        if not (isinstance(counts_per_rev, (int, float)) and counts_per_rev > 0
                and math.isfinite(counts_per_rev)):
            raise LogError(f"counts_per_rev must be positive, got {counts_per_rev!r}", path=path)
        return 2 * math.pi / counts_per_rev
    if unit == "rad":
        return 1.0
    if unit == "deg":
        return math.pi / 180
    raise LogError(f"angle_unit must be 'rad' or 'deg', got {unit!r}", path=path)


def save_log(log: Log, path: str | Path, *, format: str | None = None) -> Path:
    """Write ``log`` in the schema: CSV (17 significant digits, so that it reads back bit for
    bit), NPZ or Parquet, chosen by the suffix unless ``format`` is given. The sample time T is
    recorded too (a ``# dt = …`` line, an NPZ array ``dt``, Parquet metadata), so that the log
    reads back with exactly the same T."""
    path = _path_of(path, "path")
    if not isinstance(log, Log):
        raise Error(f"log must be a Log, got {type(log).__name__}", "log")
    fmt = _format(path, format)
    if not path.parent.is_dir():
        raise LogError(f"cannot write: the folder {str(path.parent)!r} does not exist",
                       path=str(path))
    cols = log.columns()
    if fmt == "csv":
        data = np.column_stack(list(cols.values()))
        header = f"# deltaest log (docs/logs.md)\n# dt = {log.dt!r}\n" + ",".join(cols)
        np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.17g")
    elif fmt == "npz":
        np.savez_compressed(path, dt=np.array(log.dt), **cols)
    elif fmt == "parquet":
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError as exc:
            raise LogError("writing Parquet needs pyarrow: pip install 'deltaest[parquet]'",
                           path=str(path)) from exc
        pq.write_table(pa.table(cols).replace_schema_metadata({"dt": repr(log.dt)}), path,
                       row_group_size=PARQUET_ROW_GROUP)
    else:
        raise LogError("writing ROS 2 bags is not supported; write CSV, NPZ or Parquet",
                       path=str(path))
    return path


# ---------------------------------------------------------------------------------------------
# Logs read in chunks (bounded memory)
# ---------------------------------------------------------------------------------------------

#: Rows per row group of a Parquet log written by :func:`save_log`: a log read in chunks holds
#: one row group's columns at a time.
PARQUET_ROW_GROUP = 65_536
#: Rows per chunk of a log read in chunks (:func:`iter_log`).
STREAM_CHUNK = 20_000


@dataclass(frozen=True, eq=False)
class LogChunk:
    """Rows ``first_row`` … ``first_row + n − 1`` of a log read in chunks (:func:`iter_log`), in
    the schema's units, checked as :func:`make_log` checks a whole log (across chunk boundaries
    too). ``index`` (n,) the grid sample of each row in the whole log; ``velocity`` (n, 3) θ̇_m
    as :meth:`Log.velocity` gives it; ``before`` (index, θ, θ̇_m) of the row before the chunk, or
    None for the first chunk."""

    t: np.ndarray
    theta: np.ndarray
    tau: np.ndarray
    dtheta: np.ndarray | None
    accel: np.ndarray | None
    zeta: np.ndarray | None
    velocity: np.ndarray
    index: np.ndarray
    first_row: int
    dt: float
    before: tuple[int, np.ndarray, np.ndarray] | None = None

    @property
    def n(self) -> int:
        """Rows in the chunk."""
        return int(self.t.size)


class LogStream:
    """A log read in chunks of at most ``chunk`` rows: iterating gives :class:`LogChunk` s, and
    every check of :func:`make_log`, with the same messages (file, row, line, column, value).
    The time checks reach across chunk boundaries; a problem is raised when the chunk holding it
    is read. Made by :func:`iter_log` (a file) or :meth:`of` (a :class:`Log` in memory).

    Known before the first chunk: ``source``, ``groups`` (the optional groups present),
    ``meta``. Counted as the chunks go by (final after the last): ``rows``, ``samples``,
    ``dropped``, ``dt``, ``t_first``, ``t_last``. Each iteration reads the file again."""

    def __init__(self, source: str, groups: Sequence[str], chunks: Callable[[], Iterator[Any]],
                 meta: Mapping[str, Any] | None = None) -> None:
        self.source = source
        self.groups = tuple(groups)
        self.meta = dict(meta or {})
        self._chunks = chunks
        self.rows = self.samples = 0
        self.dt = math.nan
        self.t_first = self.t_last = math.nan

    @property
    def dropped(self) -> int:
        """Samples missing from the grid so far."""
        return self.samples - self.rows

    def columns(self) -> list[str]:
        """The schema's columns of the log."""
        return [c for g in ("t", "theta", "tau", *self.groups) for c in GROUPS[g]]

    def __iter__(self) -> Iterator[LogChunk]:
        self.rows = self.samples = 0
        for part in self._chunks():
            self.rows += part.n
            self.samples = int(part.index[-1]) + 1
            self.dt = part.dt
            if part.first_row == 0:
                self.t_first = float(part.t[0])
            self.t_last = float(part.t[-1])
            yield part

    @classmethod
    def of(cls, log: Log, chunk: int = STREAM_CHUNK) -> LogStream:
        """``log``, in memory, in chunks of ``chunk`` rows (its checks were made when it was
        built)."""
        chunk = _chunk_rows(chunk)
        velocity = log.velocity()

        def chunks() -> Iterator[LogChunk]:
            for r in range(0, log.n, chunk):
                s = slice(r, min(log.n, r + chunk))
                yield LogChunk(
                    t=log.t[s], theta=log.theta[s], tau=log.tau[s],
                    dtheta=None if log.dtheta is None else log.dtheta[s],
                    accel=None if log.accel is None else log.accel[s],
                    zeta=None if log.zeta is None else log.zeta[s], velocity=velocity[s],
                    index=log.index[s], first_row=r, dt=log.dt,
                    before=None if r == 0 else (int(log.index[r - 1]), log.theta[r - 1],
                                                velocity[r - 1]),
                )

        groups = [g for g in OPTIONAL if getattr(log, g) is not None]
        return cls(log.source, groups, chunks, {**log.meta, "chunk": chunk})


def _chunk_rows(chunk: Any) -> int:
    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise LogError(f"chunk must be a positive whole number of rows, got {chunk!r}")
    return int(chunk)


def iter_log(
    path: str | Path,
    *,
    chunk: int = STREAM_CHUNK,
    columns: Mapping[str, str] | None = None,
    format: str | None = None,
    torque: str = "held",
    angle_unit: str = "rad",
    counts_per_rev: float | None = None,
    accel_includes_gravity: bool = False,
    gravity: float = GRAVITY,
    dt: float | None = None,
    jitter: float = JITTER,
    joint_topic: str = "/joint_states",
    imu_topic: str | None = "/imu",
    joints: Sequence[str] | None = None,
) -> LogStream:
    """The log of :func:`load_log` (same options), read ``chunk`` rows at a time: CSV (parsed
    line by line) and Parquet (pyarrow's ``iter_batches``) hold one chunk at a time; NPZ and ROS
    2 bags are read whole, then given in chunks. Without ``dt`` and without a sample time
    recorded in the file, the time column is read once first for the median interval (8 bytes a
    row)."""
    options = {k: v for k, v in locals().items() if k not in ("path", "chunk")}  # load_log's
    chunk = _chunk_rows(chunk)
    path = _path_of(path)
    fmt, file_name, present, scale, meta = _plan(path, columns, format, torque, angle_unit,
                                                  counts_per_rev, joints)
    if fmt in ("npz", "mcap"):
        return LogStream.of(load_log(path, **options), chunk)
    if not (math.isfinite(jitter) and 0 <= jitter < 0.5):
        raise LogError(f"jitter must be in [0, 0.5), got {jitter!r}", path=str(path))
    reader = {"csv": _csv_chunks, "parquet": _parquet_chunks}[fmt]
    source = str(path)

    def col(name: str) -> str:
        shown = file_name.get(name, name)
        return name if shown == name else f"{shown} ({name})"

    def median_interval() -> float:
        """The whole file's median interval, as :func:`make_log` infers T (one pass over t)."""
        parts: list[np.ndarray] = []
        last, first = None, True
        for raw, _ in reader(path, [file_name["t"]], chunk):
            t = raw[file_name["t"]]
            if first and torque == "at_sample":  # the first row is dropped
                t = t[1:]
            first = False
            d = np.diff(t if last is None else np.concatenate([[last], t]))
            parts.append(d[d > 0])
            last = t[-1] if t.size else last
        return _median_interval(np.concatenate(parts) if parts else np.zeros(0))

    def chunks() -> Iterator[LogChunk]:
        sample_time = dt
        row = raw_rows = 0
        held: np.ndarray | None = None  # torque="at_sample": the last torque of the chunk before
        before: tuple[float, int, np.ndarray, np.ndarray] | None = None  # t, index, θ, θ̇_m
        for raw, lines in reader(path, [file_name[c] for c in present], chunk):
            if raw_rows == 0:
                if sample_time is None and DT_KEY in raw:
                    sample_time = float(raw[DT_KEY])
                    meta["dt_recorded"] = sample_time
                if sample_time is None:
                    sample_time = median_interval()
            cols = {c: raw[file_name[c]] for c in present}
            _same_length(cols, source)
            t = cols["t"]
            raw_rows += t.size
            theta, tau, dtheta, accel, zeta = _schema_groups(cols, scale,
                                                             accel_includes_gravity, gravity)
            if torque == "at_sample" and t.size:
                shifted = tau[:-1] if held is None else np.vstack([held, tau[:-1]])
                held = tau[-1].copy()
                if raw_rows == t.size:  # the file's first row: its preceding torque is unknown
                    t, theta, tau = t[1:], theta[1:], shifted
                    dtheta, accel, zeta = (None if a is None else a[1:]
                                           for a in (dtheta, accel, zeta))
                    lines = None if lines is None else lines[1:]
                else:
                    tau = shifted
            if t.size == 0:
                continue

            def line_of(r: int, first: int = row, lines: Any = lines) -> int | None:
                return None if lines is None else int(lines[r - first])

            _check_finite((("t", t[:, None]), ("theta", theta), ("tau", tau),
                           ("dtheta", dtheta), ("accel", accel), ("zeta", zeta)),
                          source, col, line_of, row)
            if before is None:
                d = _check_increasing(t, row + 1, source, col, line_of)
            else:
                d = _check_increasing(np.concatenate([[before[0]], t]), row, source, col, line_of)
            steps = np.zeros(0, dtype=np.int64)
            if d.size:
                sample_time = _check_dt(sample_time, source)
                steps = _grid_steps(d, row if before is not None else row + 1, sample_time,
                                    jitter, source, col, line_of)
            if before is None:
                index = np.concatenate([[0], np.cumsum(steps)])
                back = np.zeros_like(theta)
                back[1:] = (theta[1:] - theta[:-1]) / (steps.astype(np.float64)[:, None]
                                                        * sample_time)
            else:
                index = before[1] + np.cumsum(steps)
                back = (np.diff(np.vstack([before[2], theta]), axis=0)
                        / (steps.astype(np.float64)[:, None] * sample_time))
            velocity = dtheta if dtheta is not None else back
            yield LogChunk(
                t=t, theta=theta, tau=tau, dtheta=dtheta, accel=accel, zeta=zeta,
                velocity=velocity, index=index, first_row=row,
                dt=math.nan if sample_time is None else float(sample_time),
                before=None if before is None else (before[1], before[2], before[3]),
            )
            before = (float(t[-1]), int(index[-1]), theta[-1].copy(), velocity[-1].copy())
            row += t.size
        if torque == "at_sample" and raw_rows < 3:
            raise LogError("needs at least three rows with torque='at_sample'", path=source)
        if row < 2:
            raise LogError(f"needs at least two samples, got {row}", path=source, column="t")

    meta.update(torque=torque, angle_unit=angle_unit, counts_per_rev=counts_per_rev,
                accel_includes_gravity=accel_includes_gravity, chunk=chunk)
    groups = [g for g in OPTIONAL if GROUPS[g][0] in present]
    return LogStream(source, groups, chunks, meta)
