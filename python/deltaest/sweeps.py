"""Parameter sweeps: many closed-loop runs of one scenario with some keys varied, on Dask.

A sweep specification (a TOML file or the same dict) has up to three tables::

    [scenario]            # the base scenario, as in a scenario file (or: scenario = "file.toml")
    duration = 4.0
    compensate = "akf"

    [grid]                # dotted scenario keys with the values to try (all combinations)
    "akf.n_r" = [1e3, 1e4, 1e5]
    compensate = ["akf", "amb"]
    # keys joined by commas vary together: each value is a list with one entry per key
    "sensors.velocity_noise_var,sensors.accel_noise_var" = [[1e-5, 1e-5], [1e-1, 1e-1]]

    [random]              # `runs` draws; each dotted key with its distribution
    runs = 20
    seed = 1
    "robot.mp" = { uniform = [0.1, 0.4] }
    "model.la" = { normal = [0.18, 0.002] }     # mean, standard deviation
    "akf.n_q" = { loguniform = [1e3, 1e5] }

The points are the grid's combinations times the random draws (either may be absent). Unless
``seed`` is itself swept or given in [scenario], run i takes the noise seed derived from the root
seed ([random].seed, else 1) and i, so the whole sweep is reproducible.

Each run yields one row: the swept keys (columns named by their dotted key), ``seed``, the
metrics (the MSE of eq. 38 per estimator and joint: the paper's three always, the baselines
momentum, eso and akf_model where the run ran them, ``[controller] observers`` or
``compensate``, and empty otherwise; the RMS tracking error per joint over the
whole run and over its steady part, t ≥ steady_after of deltaest.paper.metrics, the plant's
model evaluations per sample), ``key`` (a hash of the resolved scenario, which makes a rerun
skip the runs already done), ``error`` (empty, or why the run failed: the sweep goes on; or
which estimator failed during the run, when and why: its MSE columns are then empty) and
``seconds``. Runs go to a Dask cluster: a ``LocalCluster`` of worker processes by default, or
an existing scheduler (``scheduler=`` or the ``DASK_SCHEDULER_ADDRESS`` environment variable).
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import json
import math
import os
import sys
import time
import tomllib
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import Error
from .paper.metrics import Windows
from .scenario import SECTIONS, TOP_LEVEL, Scenario
from .simulation import ESTIMATORS, OBSERVERS, failure_lines, simulate

DISTRIBUTIONS = ("uniform", "normal", "loguniform")
JOURNAL = "runs.jsonl"  # one JSON object per finished run: the resumable record
DEFAULT_ROOT_SEED = 1


def metric_columns() -> list[str]:
    """The metric columns of a results row, in order."""
    cols = [f"mse_{name}_{j}" for name in (*ESTIMATORS, *OBSERVERS) for j in (1, 2, 3)]
    cols += [f"tracking_rms_{j}" for j in (1, 2, 3)]
    cols += [f"tracking_rms_steady_{j}" for j in (1, 2, 3)]
    cols += ["plant_evaluations_per_sample"]
    return cols


# --------------------------------------------------------------------------------------------
# The specification
# --------------------------------------------------------------------------------------------


def _check_key(dotted: str, where: str) -> tuple[str, ...]:
    parts = tuple(dotted.split("."))
    if len(parts) == 1 and parts[0] in TOP_LEVEL:
        return parts
    if len(parts) == 2 and parts[0] in SECTIONS and parts[1] in SECTIONS[parts[0]]:
        return parts
    raise Error(
        f"[{where}] {dotted!r} is not a scenario key: give a top-level key "
        f"({', '.join(sorted(TOP_LEVEL))}) or SECTION.KEY with a section of "
        f"{', '.join(sorted(SECTIONS))}",
        f"{where}.{dotted}",
    )


def set_key(config: dict[str, Any], dotted: str, value: Any) -> None:
    """Set the scenario value at ``dotted`` ("key" or "section.key") in ``config``."""
    parts = dotted.split(".")
    if len(parts) == 1:
        config[parts[0]] = value
    else:
        config.setdefault(parts[0], {})[parts[1]] = value


@dataclass(frozen=True)
class Distribution:
    """A random sweep value: uniform on [a, b], normal with mean a and deviation b, or
    log-uniform on [a, b] (a, b > 0)."""

    kind: str
    a: float
    b: float

    def draw(self, rng: np.random.Generator) -> float:
        if self.kind == "uniform":
            return float(rng.uniform(self.a, self.b))
        if self.kind == "normal":
            return float(rng.normal(self.a, self.b))
        return float(math.exp(rng.uniform(math.log(self.a), math.log(self.b))))


def _distribution(dotted: str, spec: Any) -> Distribution:
    where, key = f"[random] {dotted!r}", f"random.{dotted}"
    if not (isinstance(spec, Mapping) and len(spec) == 1):
        raise Error(
            f"{where} must be one distribution, e.g. {{ uniform = [0.1, 0.4] }}; got {spec!r}", key
        )
    ((kind, args),) = spec.items()
    if kind not in DISTRIBUTIONS:
        raise Error(f"{where}: distribution must be one of {DISTRIBUTIONS}, got {kind!r}", key)
    if not (
        isinstance(args, Sequence)
        and len(args) == 2
        and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in args)
        and all(math.isfinite(x) for x in args)
    ):
        raise Error(f"{where}: {kind} takes two finite numbers, got {args!r}", key)
    a, b = float(args[0]), float(args[1])
    if kind == "uniform" and not a <= b:
        raise Error(f"{where}: uniform needs low <= high, got {args!r}", key)
    if kind == "normal" and not b >= 0.0:
        raise Error(f"{where}: normal needs a standard deviation >= 0, got {b!r}", key)
    if kind == "loguniform" and not 0.0 < a <= b:
        raise Error(f"{where}: loguniform needs 0 < low <= high, got {args!r}", key)
    return Distribution(kind, a, b)


@dataclass
class SweepSpec:
    """A parsed sweep specification (see the module docstring)."""

    scenario: dict[str, Any] = field(default_factory=dict)
    grid: dict[str, list[Any]] = field(default_factory=dict)
    random: dict[str, Distribution] = field(default_factory=dict)
    runs: int = 0  # random draws (0: no [random] table)
    seed: int = DEFAULT_ROOT_SEED

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], base_dir: Path | None = None) -> SweepSpec:
        unknown = set(data) - {"scenario", "grid", "random"}
        if unknown:
            raise Error(
                f"unknown sweep table(s) {sorted(unknown)}; a sweep has [scenario], [grid], "
                "[random]", min(unknown),
            )
        scenario = data.get("scenario", {})
        if isinstance(scenario, (str, Path)):  # a scenario file, relative to the spec
            path = Path(scenario)
            if base_dir is not None and not path.is_absolute():
                path = base_dir / path
            scenario = Scenario.from_file(path).to_dict()
        if not isinstance(scenario, Mapping):
            # A bad spec is a bad value, reported as deltaest.Error like every other input.
            raise Error("[scenario] must be a table or the path of a scenario file", "scenario")
        scenario = Scenario(scenario).to_dict()  # validates the keys

        grid_in = data.get("grid", {})
        if not isinstance(grid_in, Mapping):
            raise Error("[grid] must be a table of dotted keys with lists of values", "grid")
        grid: dict[str, list[Any]] = {}
        for dotted, values in grid_in.items():
            keys = dotted.split(",")
            for key in keys:
                _check_key(key, "grid")
            if not isinstance(values, list) or not values:
                raise Error(f"[grid] {dotted!r} must be a non-empty list, got {values!r}",
                            f"grid.{dotted}")
            if len(keys) > 1 and not all(
                isinstance(v, list) and len(v) == len(keys) for v in values
            ):
                raise Error(
                    f"[grid] {dotted!r} sets {len(keys)} keys together: each value must be a "
                    f"list of {len(keys)}, got {values!r}", f"grid.{dotted}",
                )
            grid[dotted] = list(values)

        random_in = dict(data.get("random", {}))
        runs, seed = 0, DEFAULT_ROOT_SEED
        dists: dict[str, Distribution] = {}
        if random_in:
            runs = random_in.pop("runs", None)
            if not (isinstance(runs, int) and not isinstance(runs, bool) and runs >= 1):
                raise Error(f"[random] runs must be a whole number >= 1, got {runs!r}",
                            "random.runs")
            seed = random_in.pop("seed", DEFAULT_ROOT_SEED)
            if not (isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0):
                raise Error(f"[random] seed must be a whole number >= 0, got {seed!r}",
                            "random.seed")
            for dotted, spec in random_in.items():
                _check_key(dotted, "random")
                if dotted in {k for g in grid for k in g.split(",")}:
                    raise Error(f"{dotted!r} is in both [grid] and [random]", f"random.{dotted}")
                dists[dotted] = _distribution(dotted, spec)
        return cls(scenario, grid, dists, runs, seed)

    @classmethod
    def from_file(cls, path: str | Path) -> SweepSpec:
        path = Path(path)
        try:
            data = tomllib.loads(path.read_text())
        except OSError as exc:
            raise Error(f"cannot read sweep file {path}: {exc.strerror}", "spec") from exc
        except UnicodeDecodeError as exc:
            raise Error(f"{path}: not UTF-8 text: {exc.reason} at byte {exc.start}",
                        "spec") from exc
        except tomllib.TOMLDecodeError as exc:
            raise Error(f"{path}: not valid TOML: {exc}", "spec") from exc
        try:
            return cls.from_dict(data, base_dir=path.parent)
        except ValueError as exc:
            raise Error(f"{path}: {exc}", getattr(exc, "field", None)) from exc

    @property
    def swept(self) -> list[str]:
        """The varied keys, grid first, in the order given (keys set together one by one)."""
        return [key for dotted in self.grid for key in dotted.split(",")] + [*self.random]

    def points(self) -> list[dict[str, Any]]:
        """The value of every swept key (and ``seed``) for each run, in run order."""
        combos = list(itertools.product(*self.grid.values())) if self.grid else [()]
        rng = np.random.default_rng(np.random.SeedSequence(self.seed))
        draws = [{k: d.draw(rng) for k, d in self.random.items()} for _ in range(self.runs)] or [{}]
        seed_given = "seed" in self.scenario or "seed" in self.swept
        out = []
        for i, (combo, draw) in enumerate(itertools.product(combos, draws)):
            point: dict[str, Any] = {}
            for dotted, value in zip(self.grid, combo, strict=True):
                keys = dotted.split(",")
                point.update(zip(keys, value if len(keys) > 1 else [value], strict=True))
            point.update(draw)
            if not seed_given:
                point["seed"] = derived_seed(self.seed, i)
            out.append(point)
        return out

    def scenario_of(self, point: Mapping[str, Any]) -> dict[str, Any]:
        """The base scenario with the point's values set."""
        config = json.loads(json.dumps(self.scenario))  # a deep copy of plain data
        for dotted, value in point.items():
            set_key(config, dotted, value)
        return config


def derived_seed(root: int, index: int) -> int:
    """The noise seed of run ``index``: a 63-bit word of NumPy's SeedSequence([root, index])."""
    word = np.random.SeedSequence([root, index]).generate_state(1, np.uint64)[0]
    return int(word >> np.uint64(1))


def scenario_key(config: Mapping[str, Any]) -> str:
    """A hash of the resolved scenario (every value, defaults included): equal keys, equal runs."""
    try:
        resolved = Scenario(config).resolved().to_dict()
    except ValueError:
        resolved = dict(config)  # a scenario the core refuses: keyed by what was asked
    text = json.dumps(resolved, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# --------------------------------------------------------------------------------------------
# One run (executed on the workers)
# --------------------------------------------------------------------------------------------


def run_point(config: Mapping[str, Any]) -> dict[str, Any]:
    """Simulate one scenario and return its metrics, or ``error`` with the reason."""
    start = time.perf_counter()
    dt = float(config.get("dt", 1e-3))
    try:
        result = simulate(dict(config))
    except (ValueError, RuntimeError) as exc:
        return {"error": f"{type(exc).__name__}: {exc}", "seconds": time.perf_counter() - start}
    row: dict[str, Any] = {}
    failures = result.fault_report()["failures"]
    for name, mse in result.mse().items():
        if name in failures:  # failed during the run: no MSE, and the error says why
            continue
        for j in range(3):
            row[f"mse_{name}_{j + 1}"] = float(mse[j])
    rms = result.tracking_rms()
    windows = Windows.for_duration(float(result.samples) * dt)
    steady = result.tracking_rms(after=windows.steady_after)
    for j in range(3):
        row[f"tracking_rms_{j + 1}"] = float(rms[j])
        row[f"tracking_rms_steady_{j + 1}"] = float(steady[j])
    row["plant_evaluations_per_sample"] = result.plant_evaluations / max(result.samples - 1, 1)
    row["error"] = "; ".join(failure_lines(failures))
    row["seconds"] = time.perf_counter() - start
    return row


# --------------------------------------------------------------------------------------------
# The sweep
# --------------------------------------------------------------------------------------------


@dataclass
class SweepResult:
    """The rows of a sweep, one per run in run order, and where they were written."""

    columns: list[str]
    rows: list[dict[str, Any]]
    out: Path | None = None
    skipped: int = 0  # runs taken from an earlier, interrupted sweep
    files: list[Path] = field(default_factory=list)

    @property
    def failed(self) -> list[dict[str, Any]]:
        return [r for r in self.rows if r.get("error")]


def _read_journal(path: Path) -> dict[str, dict[str, Any]]:
    done: dict[str, dict[str, Any]] = {}
    if not path.exists():
        return done
    for line in path.read_text().splitlines():
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            continue  # a line cut short when the sweep was killed
        if isinstance(row, dict) and "key" in row and not row.get("error"):
            done[row["key"]] = row
    return done


class _Progress:
    """tqdm when it is installed, else one line per run on stderr."""

    def __init__(self, total: int, initial: int, enabled: bool) -> None:
        self.bar = None
        self.enabled = enabled
        self.done, self.total = initial, total
        if enabled:
            try:
                from tqdm import tqdm

                self.bar = tqdm(total=total, initial=initial, unit="run", file=sys.stderr)
            except ImportError:
                pass

    def update(self, row: Mapping[str, Any]) -> None:
        self.done += 1
        if self.bar is not None:
            self.bar.update(1)
        elif self.enabled:
            state = "failed" if row.get("error") else "ok"
            print(f"[{self.done}/{self.total}] {state}", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _client(workers: int | None, scheduler: str | None) -> tuple[Any, Any]:
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as exc:
        raise RuntimeError(
            "sweeps run on Dask distributed, which is not installed: pip install 'deltaest[dask]'"
        ) from exc
    address = scheduler or os.environ.get("DASK_SCHEDULER_ADDRESS")
    if address:
        return Client(address), None
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(
        n_workers=n,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=":0",  # any free port: never collide with another cluster's 8787
    )
    return Client(cluster), cluster


def _execute(
    todo: list[tuple[int, dict[str, Any]]],
    serial: bool,
    workers: int | None,
    scheduler: str | None,
) -> Iterator[tuple[int, dict[str, Any]]]:
    if serial:
        for i, config in todo:
            yield i, run_point(config)
        return
    if not todo:
        return
    client, cluster = _client(workers, scheduler)
    try:
        from dask.distributed import as_completed

        futures = {client.submit(run_point, config, pure=False): i for i, config in todo}
        for future in as_completed(futures):
            i = futures[future]
            try:
                row = future.result()
            # Whatever the cluster raises (a killed worker, a task that could not be sent) is
            # that run's failure: recorded, and the sweep goes on.
            except Exception as exc:  # noqa: BLE001
                row = {"error": f"{type(exc).__name__}: {exc}", "seconds": float("nan")}
            yield i, row
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def sweep(
    spec: SweepSpec | Mapping[str, Any] | str | Path,
    out: str | Path | None = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    serial: bool = False,
    progress: bool = False,
    figure: bool = True,
) -> SweepResult:
    """Run every point of ``spec`` and collect one row per run.

    ``spec`` is a :class:`SweepSpec`, its dict or a TOML file. With ``out``, rows are journaled
    to ``out/runs.jsonl`` as they finish (a rerun skips the runs already done without error) and
    ``out/results.csv`` (``results.parquet`` with pyarrow) and ``out/summary.png`` are written.
    ``workers`` sizes the LocalCluster (default: the CPU count); ``scheduler`` (or
    DASK_SCHEDULER_ADDRESS) uses an existing cluster instead; ``serial`` runs in this process.
    """
    if not isinstance(spec, SweepSpec):
        spec = (
            SweepSpec.from_file(spec)
            if isinstance(spec, (str, Path))
            else SweepSpec.from_dict(spec)
        )
    points = spec.points()
    configs = [spec.scenario_of(p) for p in points]
    keys = [scenario_key(c) for c in configs]
    columns = [*spec.swept, *(["seed"] if "seed" not in spec.swept else [])]
    columns += ["key", *metric_columns(), "error", "seconds"]

    out_dir = Path(out) if out is not None else None
    journal = None
    done: dict[str, dict[str, Any]] = {}
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        done = _read_journal(out_dir / JOURNAL)
        journal = (out_dir / JOURNAL).open("a")

    rows: list[dict[str, Any] | None] = [None] * len(points)
    todo: list[tuple[int, dict[str, Any]]] = []
    for i, key in enumerate(keys):
        if key in done:
            rows[i] = done[key]
        else:
            todo.append((i, configs[i]))
    skipped = len(points) - len(todo)
    bar = _Progress(len(points), skipped, progress)
    try:
        for i, metrics in _execute(todo, serial, workers, scheduler):
            row = {**_plain(points[i]), "key": keys[i], **metrics}
            rows[i] = row
            if journal is not None:
                journal.write(json.dumps(row, allow_nan=True) + "\n")
                journal.flush()
            bar.update(row)
    finally:
        bar.close()
        if journal is not None:
            journal.close()

    full = [
        {**_plain(p), **(r or {}), "key": k} for p, r, k in zip(points, rows, keys, strict=True)
    ]
    result = SweepResult(columns, full, out_dir, skipped)
    if out_dir is not None:
        result.files = write_results(result, out_dir, spec.swept, figure=figure)
    return result


def _plain(point: Mapping[str, Any]) -> dict[str, Any]:
    return {k: (json.dumps(v) if isinstance(v, (list, dict)) else v) for k, v in point.items()}


def write_results(
    result: SweepResult, out: Path, swept: Sequence[str], *, figure: bool = True
) -> list[Path]:
    """results.csv (and results.parquet when pyarrow is there) and summary.png in ``out``."""
    files = [out / "results.csv"]
    with files[0].open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=result.columns, extrasaction="ignore")
        writer.writeheader()
        for row in result.rows:
            writer.writerow({c: row.get(c, "") for c in result.columns})
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        pass
    else:
        table = pa.table(
            {c: [_parquet_value(r.get(c)) for r in result.rows] for c in result.columns}
        )
        pq.write_table(table, out / "results.parquet")
        files.append(out / "results.parquet")
    if figure and result.rows:
        files.append(summary_figure(result, swept, out / "summary.png"))
    return files


def _parquet_value(value: Any) -> Any:
    return None if value is None or value == "" else value


def summary_figure(result: SweepResult, swept: Sequence[str], path: Path) -> Path:
    """Mean MSE over the joints of each estimator against each swept key (log scale)."""
    from matplotlib.figure import Figure

    from .plotting import estimator_style

    keys = [k for k in swept if _numeric([r.get(k) for r in result.rows])] or ["run"]
    fig = Figure(figsize=(4.5 * len(keys), 3.6), layout="constrained")
    ok = [r for r in result.rows if not r.get("error") and "mse_akf_1" in r]
    for ax, key in zip(fig.subplots(1, len(keys), squeeze=False)[0], keys, strict=True):
        x = [r.get(key) for r in ok] if key != "run" else list(range(len(ok)))
        for name in (*ESTIMATORS, *OBSERVERS):
            have = [(xi, r) for xi, r in zip(x, ok, strict=True) if f"mse_{name}_1" in r]
            if not have:  # a baseline no run ran
                continue
            y = [np.mean([r[f"mse_{name}_{j}"] for j in (1, 2, 3)]) for _, r in have]
            ax.scatter([xi for xi, _ in have], y, s=14, **estimator_style(name))
        ax.set_yscale("log")
        if key != "run" and x and min(x) > 0 and max(x) >= 100 * min(x):
            ax.set_xscale("log")
        ax.set_xlabel(key)
        ax.set_ylabel("MSE, mean over joints [(N·m)²]")
        ax.grid(True, alpha=0.3)
    fig.axes[0].legend()
    n_failed = len(result.rows) - len(ok)
    fig.suptitle(f"{len(ok)} runs" + (f", {n_failed} failed" if n_failed else ""))
    fig.savefig(path, dpi=120)
    return path


def _numeric(values: Sequence[Any]) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


def load_results(path: str | Path) -> list[dict[str, Any]]:
    """The rows of a results.csv, numbers as floats."""
    rows = []
    with Path(path).open(newline="") as fh:
        for row in csv.DictReader(fh):
            rows.append({k: _number(v) for k, v in row.items()})
    return rows


def _number(text: str) -> Any:
    try:
        return float(text)
    except ValueError:
        return text


__all__ = [
    "Distribution",
    "SweepResult",
    "SweepSpec",
    "derived_seed",
    "load_results",
    "metric_columns",
    "run_point",
    "scenario_key",
    "set_key",
    "sweep",
    "write_results",
]
