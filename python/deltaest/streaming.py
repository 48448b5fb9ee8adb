"""Estimation over a log in bounded memory: ``estimate_stream(log, …)``, one chunk at a time.

    stream = de.estimate_stream("robot.csv", estimators=("akf", "lfdm"), after=0.5)
    for part in stream:                  # an EstimateChunk per chunk of the log
        part.t, part.estimates["akf"], part.akf["nis"]
    stream.mse(), stream.consistency(), stream.summary()

The estimators of :func:`~deltaest.estimation.estimate` run over a
:class:`~deltaest.logs.LogStream` with their state carried from chunk to chunk, and dropped
samples handled as there, so the estimates are those of ``estimate`` bit for bit. What the
whole log would be needed for is accumulated as the chunks go by: the MSE (eq. 38) as running
sums, the AKF's consistency by :class:`~deltaest.consistency.OnlineConsistency`, the figures'
data by :class:`~deltaest.envelopes.FigureData` (a bounded number of bins per curve);
``save`` writes estimates.csv chunk by chunk. Memory: one chunk of the log and its estimates,
whatever the log's length.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np

from . import _core
from .consistency import OnlineConsistency
from .envelopes import FigureData
from .errors import Error
from .estimation import (
    CHUNK,
    OBSERVERS,
    PROGRESS_MIN,
    _tuning,
    choose,
    make_akf,
    make_akf_model,
    make_eso,
    make_lfdm,
    make_momentum,
    robot_from,
    seconds_after,
)
from .logs import STREAM_CHUNK, Log, LogChunk, LogError, LogStream, iter_log
from .scenario import Scenario


@dataclass(frozen=True, eq=False)
class EstimateChunk:
    """The estimates at rows ``first_row`` … of one chunk of the log: ``t`` (m,),
    ``estimates[name]`` (m, 3) [N·m], ``zeta`` (m, 3) or None, ``akf`` the AKF's x̂, diag P,
    innovation, NIS (and NEES with a ground truth) at these rows, as
    :class:`~deltaest.estimation.EstimationResult` holds them for the whole log."""

    t: np.ndarray
    first_row: int
    estimates: dict[str, np.ndarray]
    zeta: np.ndarray | None
    akf: dict[str, np.ndarray] = field(default_factory=dict)

    def columns(self) -> dict[str, np.ndarray]:
        """The columns of estimates.csv for these rows."""
        out = {"t": self.t}
        for name, z in self.estimates.items():
            for j in range(3):
                out[f"zeta_hat_{name}_{j + 1}"] = z[:, j]
        return out


class EstimationStream:
    """One pass of the estimators over a log, chunk by chunk (made by :func:`estimate_stream`).

    Iterate it once for the :class:`EstimateChunk` s (or call :meth:`run` or :meth:`save`);
    then :meth:`mse`, :meth:`consistency`, :meth:`summary` and :meth:`figures` report on the
    whole log."""

    def __init__(self, log: LogStream, model: _core.DeltaRobot, estimators: tuple[str, ...],
                 tuning: Mapping[str, Mapping[str, Any]], friction: _core.Friction | None,
                 after: float, progress: bool) -> None:
        self.log, self.robot, self.estimators, self.after = log, model, estimators, after
        self._tuning, self._friction, self._progress = tuning, friction, progress
        self._started = self._done = False
        self._squares: dict[str, np.ndarray] = {}
        self._zeta = "zeta" in log.groups
        self._rows = 0
        nees = 3 if self._zeta else None
        self._consistency = {0.0: OnlineConsistency(nees), after: OnlineConsistency(nees)}
        self.figure_data = FigureData(estimators, self._zeta, "akf" in estimators, (0.0, after))

    # -- the pass -------------------------------------------------------------------------------

    def __iter__(self) -> Iterator[EstimateChunk]:
        if self._started:
            raise RuntimeError("an EstimationStream runs once; call estimate_stream again")
        self._started = True
        bar = None
        try:
            run = _Estimators(self.estimators, self.robot, self._tuning, self._friction,
                              self.log.source)
            for part in self.log:
                if run.dt is None:
                    run.start(part.dt)
                    self.figure_data.dt = part.dt
                out = run.chunk(part)
                self._accumulate(out)
                if bar is not None:
                    bar.update(part.n)
                elif self._progress and self.log.rows >= PROGRESS_MIN:
                    bar = _bar(Path(self.log.source).name, self.log.rows)
                yield out
        finally:
            if bar is not None:
                bar.close()
        self._done = True

    def _accumulate(self, part: EstimateChunk) -> None:
        self._rows += part.t.size
        if part.zeta is not None:
            for name, z in part.estimates.items():
                sq = (part.zeta - z) ** 2
                acc = self._squares.get(name)
                # a running sum, row after row, as np.mean(axis=0) sums a whole column
                self._squares[name] = sq.sum(axis=0) if acc is None else np.add.reduce(
                    np.vstack([acc[None], sq]), axis=0)
        if part.akf:
            t0 = self.log.t_first
            for after, acc in self._consistency.items():
                keep = part.t >= t0 + after
                nees = part.akf.get("nees")
                acc.add(part.akf["innovation"][keep], part.akf["nis"][keep],
                        None if nees is None else nees[keep])
        self.figure_data.add(part, self.log.t_first)

    def run(self, csv: str | Path | IO[str] | None = None) -> EstimationStream:
        """The whole pass (writing estimates.csv to ``csv`` when given); returns self."""
        if csv is None:
            for _ in self:
                pass
            return self
        if isinstance(csv, (str, Path)):
            with open(csv, "w") as f:
                return self.run(f)
        header = False
        for part in self:
            cols = part.columns()
            if not header:
                csv.write(",".join(cols) + "\n")
                header = True
            np.savetxt(csv, np.column_stack(list(cols.values())), delimiter=",", fmt="%.17g")
        return self

    def save(self, out: str | Path, *, figures: bool = True) -> list[Path]:
        """The pass, writing ``estimates.csv`` as it goes, then (``figures``) the figures of
        :meth:`figures`, to ``out``, as :meth:`EstimationResult.save` does."""
        from .plotting import DPI

        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        self.run(out / "estimates.csv")
        written = [out / "estimates.csv"]
        if figures:
            for name, fig in self.figures().items():
                fig.savefig(out / name, dpi=DPI)
                written.append(out / name)
        return written

    # -- reports --------------------------------------------------------------------------------

    def _finished(self) -> None:
        if not self._done:
            raise RuntimeError("the stream has not been run to its end yet (iterate it or "
                               "call run())")

    def mse(self) -> dict[str, np.ndarray]:
        """MSE(j) = (1/n) Σ (ζ(j) − ζ̂(j))² per joint for each estimator (eq. 38), as
        :meth:`EstimationResult.mse` (the same sums, bit for bit)."""
        self._finished()
        if not self._zeta:
            raise LogError(
                "has no ground truth (columns zeta1..3), so there is no MSE", path=self.log.source
            )
        return {name: acc / self._rows for name, acc in self._squares.items()}

    def consistency(self, after: float | None = None) -> dict[str, Any]:
        """The AKF's consistency report over samples with t ≥ t_0 + ``after``: ``after`` as
        given to :func:`estimate_stream` (the default) or 0."""
        self._finished()
        if "akf" not in self.estimators:
            raise Error("consistency needs the AKF among the estimators", "estimators")
        return self._consistency[self._after(after)].report()

    def _after(self, after: float | None) -> float:
        after = self.after if after is None else seconds_after(after)
        if after not in self._consistency:
            raise Error(f"after: the stream accumulated the consistency for after = 0 and "
                        f"{self.after:g} s only, got {after:g}", "after")
        return after

    def autocorrelation(self, after: float | None = None) -> tuple[np.ndarray, int]:
        """(ρ (lags, 6), K) of the consistency report over t ≥ t_0 + ``after``."""
        acc = self._consistency[self._after(after)]
        return acc.autocorrelation(), acc._k

    def summary(self, after: float | None = None) -> dict[str, Any]:
        """The record of :meth:`EstimationResult.summary` (for summary.json)."""
        self._finished()
        after = self._after(after)
        log = self.log
        out: dict[str, Any] = {
            "log": {"source": log.source, "rows": log.rows, "dt": log.dt,
                    "dropped": log.dropped, "duration": log.t_last - log.t_first,
                    "columns": sorted(log.columns())},
            "estimators": list(self.estimators),
        }
        if self._zeta:
            out["mse"] = {k: [float(x) for x in v] for k, v in self.mse().items()}
        if "akf" in self.estimators:
            out["consistency"] = {"after": after, **self.consistency(after)}
        return out

    def figures(self, after: float | None = None) -> dict[str, Any]:
        """File name → figure, as :meth:`EstimationResult.figures`, drawn from the bounded
        :class:`~deltaest.envelopes.FigureData` gathered during the pass; ``after`` as for
        :meth:`consistency`."""
        from . import log_figures

        self._finished()
        after = self._after(after)
        rho = self.autocorrelation(after) if "akf" in self.estimators else None
        return log_figures.figures(self.figure_data, Path(self.log.source).name,
                                   self.mse() if self._zeta else None, rho, after)


class _Estimators:
    """The estimators of one pass, their state carried from chunk to chunk."""

    def __init__(self, names: tuple[str, ...], model: _core.DeltaRobot,
                 tuning: Mapping[str, Mapping[str, Any]], friction: _core.Friction | None,
                 source: str) -> None:
        self.names, self.model, self.tuning, self.friction = names, model, tuning, friction
        self.source = source
        self.dt: float | None = None
        self.objects: dict[str, Any] = {}

    def start(self, dt: float) -> None:
        inertia, tuning, model = self.model.nominal_inertia, self.tuning, self.model
        makers: dict[str, Callable[[], Any]] = {
            "akf": lambda: make_akf(tuning["akf"], inertia, dt),
            "lfdm": lambda: make_lfdm(tuning["lfdm"], inertia, dt),
            "amb": lambda: _core.Amb(model),
            "momentum": lambda: make_momentum(tuning["momentum"], model, dt),
            "eso": lambda: make_eso(tuning["eso"], inertia, dt),
            "akf_model": lambda: make_akf_model(tuning["akf"], model, self.friction, dt),
        }
        self.objects = {name: makers[name]() for name in self.names}
        self.dt = dt

    def chunk(self, c: LogChunk) -> EstimateChunk:
        grid_names = [n for n in self.names if n != "amb"]
        parts: dict[str, list[np.ndarray]] = {n: [] for n in grid_names}
        akf_parts: list[dict[str, np.ndarray]] = []
        first = 0 if c.before is None else c.before[0] + 1
        end = int(c.index[-1]) + 1
        for a in range(first, end, CHUNK):
            b = min(end, a + CHUNK)
            self._piece(c, a, b, parts, akf_parts)
        estimates: dict[str, np.ndarray] = {}
        for name in self.names:
            if name == "amb":
                estimates[name] = self._call(
                    lambda: self.objects["amb"].run(c.theta, c.velocity, c.accel, c.tau),
                    lambda k: f"row {c.first_row + k}", c.first_row,
                )
            else:
                estimates[name] = _joined(parts[name], (0, 3))
        akf: dict[str, np.ndarray] = {}
        if akf_parts:
            akf = {k: np.concatenate([p[k] for p in akf_parts]) for k in akf_parts[0]}
        return EstimateChunk(t=c.t, first_row=c.first_row, estimates=estimates, zeta=c.zeta,
                             akf=akf)

    def _piece(self, c: LogChunk, a: int, b: int, parts: dict[str, list[np.ndarray]],
               akf_parts: list[dict[str, np.ndarray]]) -> None:
        """The grid samples [a, b) (rows of ``c`` and the dropped samples among them)."""
        lo, hi = np.searchsorted(c.index, [a, b])
        rows = c.index[lo:hi] - a
        grid = b - a
        gaps = rows.size < grid
        dropped = None
        if gaps:
            dropped = np.ones(grid, dtype=bool)
            dropped[rows] = False
        after = np.searchsorted(c.index, np.arange(a, b))  # the row at or after each sample
        u = c.tau[after]

        def on_grid(values: np.ndarray, before: np.ndarray | None) -> np.ndarray:
            """``values`` (of the chunk's rows) on the samples, interpolated at dropped ones
            across the row before the chunk, as the whole log's np.interp."""
            if not gaps:
                return values[lo:hi]
            xp, fp = c.index, values
            if c.before is not None:
                xp = np.concatenate([[c.before[0]], xp])
                fp = np.vstack([before, fp])
            x = np.arange(a, b)
            return np.column_stack([np.interp(x, xp, fp[:, j]) for j in range(fp.shape[1])])

        def name_of(k: int) -> str:
            s = a + k
            r = int(np.searchsorted(c.index, s))
            return (f"row {c.first_row + r}" if c.index[r] == s
                    else f"dropped sample {s} before row {c.first_row + r}")

        prev = c.before
        if "akf" in self.objects:
            z = np.zeros((grid, 6))
            z[rows, :3] = c.theta[lo:hi]
            z[rows, 3:] = c.velocity[lo:hi]
            truth = None
            if c.zeta is not None:
                truth = np.full((grid, 9), np.nan)
                truth[rows, 6:] = c.zeta[lo:hi]
            akf = self.objects["akf"]
            res = self._call(lambda: akf.run(z, u, dropped, state=True, innovations=True,
                                             truth=truth), name_of, a)
            parts["akf"].append(res.pop("zeta_hat")[rows])
            akf_parts.append({k: v[rows] for k, v in res.items()})
        v_grid = th_grid = None
        if any(n in self.objects for n in ("lfdm", *OBSERVERS)):
            v_grid = on_grid(c.velocity, None if prev is None else prev[2])
        if any(n in self.objects for n in OBSERVERS):
            th_grid = on_grid(c.theta, None if prev is None else prev[1])
        calls: dict[str, Callable[[], np.ndarray]] = {
            "lfdm": lambda: self.objects["lfdm"].run(v_grid, u),
            "momentum": lambda: self.objects["momentum"].run(th_grid, v_grid, u),
            "eso": lambda: self.objects["eso"].run(th_grid, u),
            "akf_model": lambda: self.objects["akf_model"].run(np.hstack([th_grid, v_grid]), u),
        }
        for name, call in calls.items():
            if name in self.objects:
                parts[name].append(self._call(call, name_of, a)[rows])

    def _call(self, fn: Callable[[], Any], name_of: Callable[[int], str], offset: int) -> Any:
        """fn(), a failing sample's index named as the log's row, and the sample the estimator
        is left after counted from the log's start (as estimate() names them); ``offset`` is
        the index in the log of the call's first sample."""
        try:
            return fn()
        except ValueError as exc:
            match = re.search(r"sample (\d+)", str(exc))
            if match is None:
                raise LogError(str(exc), path=self.source) from exc
            message = str(exc).replace(match.group(0), name_of(int(match.group(1))), 1)
            message = re.sub(r"left as after sample (\d+)",
                             lambda m: f"left as after sample {offset + int(m.group(1))}", message)
            if offset:
                message = message.replace("left as before the run",
                                          f"left as after sample {offset - 1}")
            raise LogError(message, path=self.source) from exc


def _joined(parts: list[np.ndarray], shape: tuple[int, int]) -> np.ndarray:
    if not parts:
        return np.zeros(shape)
    return parts[0] if len(parts) == 1 else np.concatenate(parts)


def _bar(label: str, done: int) -> Any:
    """A tqdm progress bar over the rows (their number is not known ahead), shown once a log
    has passed PROGRESS_MIN rows."""
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(unit="row", desc=label, leave=False, initial=done)


def estimate_stream(
    log: Log | LogStream | str | Path,
    robot: Any = None,
    estimators: Sequence[str] | None = None,
    config: Mapping[str, Any] | Scenario | None = None,
    *,
    friction: Any = None,
    after: float = 0.0,
    chunk: int = STREAM_CHUNK,
    progress: bool = False,
) -> EstimationStream:
    """:func:`~deltaest.estimation.estimate` in bounded memory: an :class:`EstimationStream`
    over ``log`` (a path, read with :func:`~deltaest.logs.iter_log` in chunks of ``chunk``
    rows; a :class:`~deltaest.logs.LogStream` from ``iter_log`` with reader options; or a
    :class:`~deltaest.logs.Log`, taken in chunks). ``robot``, ``estimators``, ``config`` and
    ``friction`` as for ``estimate``; ``after``: the consistency report covers t ≥ t_0 + after
    (and t ≥ t_0: :meth:`EstimationStream.consistency` takes either). Nothing is read until the
    stream is iterated or run."""
    if isinstance(log, Log):
        log = LogStream.of(log, chunk)
    elif not isinstance(log, LogStream):
        log = iter_log(log, chunk=chunk)
    model = robot_from(robot)
    names, friction_model = choose(estimators, friction, "accel" in log.groups, log.source)
    return EstimationStream(log, model, names, _tuning(config), friction_model, seconds_after(after),
                            progress)
