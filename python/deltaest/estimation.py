"""Estimation over a recorded log: ``estimate(log, robot=…, estimators=(…), config=…)``.

The estimators run side by side over the log through their batch ``run`` (the loop in C++),
with the log's sample time T and the robot's nominal inertia Ī. Dropped samples (gaps of whole
samples in the log's times) are handled per estimator: the AKF predicts across them (eqs. 9–10,
the torque of the row after the gap held over the whole gap); the LFDM, whose filters need every
interval, steps through them with the velocity interpolated linearly across the gap and the same
held torque; the AMB, which has no state, is evaluated at the rows present only. Beyond the
paper's three, the momentum observer, the ESO and the model-aided AKF (docs/estimators.md) run
on request; they too step through dropped samples, with the angles and velocities interpolated
linearly across the gap and the same held torque. Estimates are reported at the log's rows.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import _core
from .consistency import LAGS, autocorrelation, consistency
from .envelopes import FigureData
from .errors import Error
from .logs import Log, LogError, load_log
from .scenario import Scenario

#: The paper's estimators: what runs when none are named.
ESTIMATORS = ("akf", "lfdm", "amb")
#: The observers beyond the paper (docs/estimators.md), run when named.
OBSERVERS = ("momentum", "eso", "akf_model")
KNOWN = ESTIMATORS + OBSERVERS
#: Samples per batch call when a progress bar is shown.
CHUNK = 50_000
#: Logs at least this long get a progress bar (when tqdm is installed and progress is asked).
PROGRESS_MIN = 200_000


def robot_from(robot: Any) -> _core.DeltaRobot:
    """A DeltaRobot from a DeltaRobot, DeltaParams, a mapping of the scenario's [robot] keys, or
    None (the Table 2 robot)."""
    if robot is None:
        return _core.DeltaRobot()
    if isinstance(robot, _core.DeltaRobot):
        return robot
    if isinstance(robot, _core.DeltaParams):
        return _core.DeltaRobot(robot)
    if isinstance(robot, Mapping):
        Scenario({"robot": dict(robot)})  # names an unknown key
        return _core.DeltaRobot(_core.DeltaParams(**dict(robot)))
    raise Error(f"robot must be a DeltaRobot, DeltaParams or mapping, got {robot!r}", "robot")


def seconds_after(after: Any) -> float:
    """``after`` [s] of a metric window (t ≥ t_0 + after): a finite number ≥ 0, or Error."""
    if (isinstance(after, bool) or not isinstance(after, (int, float, np.floating, np.integer))
            or not np.isfinite(after) or after < 0):
        raise Error(f"after must be a finite number of seconds ≥ 0, got {after!r}", "after")
    return float(after)


#: The sections of a scenario-like ``config`` that tune the estimators.
TUNING = ("akf", "lfdm", "momentum", "eso")


def _tuning(config: Mapping[str, Any] | Scenario | None) -> dict[str, dict[str, Any]]:
    """The [akf], [lfdm], [momentum] and [eso] sections of ``config`` (validated by Scenario:
    an unknown key or a bad value raises :class:`Error` naming it, e.g. ``momentum.gain``)."""
    if config is None:
        return {name: {} for name in TUNING}
    if isinstance(config, Scenario):
        config = config.to_dict()
    Scenario(dict(config))  # unknown sections and keys, and bad values, are named here
    return {name: dict(config.get(name, {})) for name in TUNING}


def make_akf(section: Mapping[str, Any], inertia: float, dt: float) -> Any:
    """The AKF (or AkfDecoupled with ``decoupled = true``) of a scenario's [akf] section."""
    section = dict(section)
    decoupled = bool(section.pop("decoupled", False))
    cfg = _core.AkfConfig(**section)
    return (_core.AkfDecoupled if decoupled else _core.Akf)(cfg, inertia=inertia, dt=dt)


def make_lfdm(section: Mapping[str, Any], inertia: float, dt: float) -> Any:
    """The LFDM of a scenario's [lfdm] section (defaults: LfdmConfig's)."""
    return _core.Lfdm(sigma=_core.LfdmConfig(**section).sigma, dt=dt, inertia=inertia)


def make_momentum(section: Mapping[str, Any], robot: _core.DeltaRobot, dt: float) -> Any:
    """The momentum observer of a scenario's [momentum] section (defaults:
    MomentumObserverConfig's)."""
    return _core.MomentumObserver(robot, gain=_core.MomentumObserverConfig(**section).gain, dt=dt)


def make_eso(section: Mapping[str, Any], inertia: float, dt: float) -> Any:
    """The ESO of a scenario's [eso] section (defaults: EsoConfig's)."""
    return _core.Eso(_core.EsoConfig(**section).bandwidth, inertia=inertia, dt=dt)


def make_akf_model(
    section: Mapping[str, Any], robot: _core.DeltaRobot, friction: _core.Friction | None,
    dt: float,
) -> Any:
    """The model-aided AKF of a scenario's [akf] section, predicting ``robot``'s rigid-body
    terms and ``friction`` (None: none). It has no decoupled form."""
    section = dict(section)
    if section.pop("decoupled", False):
        raise Error("akf.decoupled: the model-aided AKF has no decoupled form; run "
                    "'akf_model' with decoupled = false", "akf.decoupled")
    return _core.ModelAidedAkf(_core.AkfConfig(**section), robot=robot, friction=friction, dt=dt)


def friction_from(friction: Any) -> _core.Friction | None:
    """A Friction model from a Friction, FrictionParams, FrictionFit (de.identify_friction), a
    mapping of the scenario's [friction] keys, or None (no friction model)."""
    if friction is None or isinstance(friction, _core.Friction):
        return friction
    if isinstance(friction, _core.FrictionParams):
        return _core.Friction(friction)
    if isinstance(friction, Mapping):
        Scenario({"friction": dict(friction)})  # names an unknown key or a bad value
        return _core.Friction(_core.FrictionParams(**dict(friction)))
    if callable(getattr(friction, "params", None)):  # a FrictionFit
        return _core.Friction(friction.params())
    raise Error(
        "friction must be a Friction, FrictionParams, FrictionFit, a mapping of [friction] keys "
        f"or None, got {friction!r}",
        "friction",
    )


@dataclass(eq=False)
class EstimationResult:
    """The estimates over one log. ``t`` (n,) the log's times; ``estimates[name]`` (n, 3) [N·m];
    ``zeta`` (n, 3) the log's ground truth or None; ``akf`` the AKF's per-sample x̂ (n, 9),
    diag P (n, 9), innovation (n, 6) and NIS (n,), and NEES (n,) on ζ with a ground truth."""

    log: Log
    t: np.ndarray
    estimates: dict[str, np.ndarray]
    zeta: np.ndarray | None
    akf: dict[str, np.ndarray] = field(default_factory=dict)
    robot: Any = None

    def mse(self) -> dict[str, np.ndarray]:
        """MSE(j) = (1/n) Σ (ζ(j) − ζ̂(j))² per joint for each estimator (eq. 38). Needs a log
        with ground truth (zeta1..3)."""
        if self.zeta is None:
            raise LogError(
                "has no ground truth (columns zeta1..3), so there is no MSE", path=self.log.source
            )
        return {name: np.mean((self.zeta - z) ** 2, axis=0) for name, z in self.estimates.items()}

    def consistency(self, after: float = 0.0) -> dict[str, Any]:
        """The AKF's consistency report (deltaest.consistency) over samples with t ≥ t_0 + after."""
        if "innovation" not in self.akf:
            raise Error("consistency needs the AKF among the estimators", "estimators")
        keep = self.t >= self.t[0] + seconds_after(after)
        if np.count_nonzero(keep) < 3:
            raise Error(f"after = {after!r} s leaves {np.count_nonzero(keep)} samples of the log"
                        f" ({self.t[-1] - self.t[0]:g} s long); consistency needs three", "after")
        nees = self.akf.get("nees")
        return consistency(
            self.akf["innovation"][keep], self.akf["nis"][keep],
            None if nees is None else nees[keep], 3 if nees is not None else None,
        )

    def columns(self) -> dict[str, np.ndarray]:
        """``t`` and ``zeta_hat_<estimator>_<joint>`` (joints 1..3), the columns of
        estimates.csv."""
        out = {"t": self.t}
        for name, z in self.estimates.items():
            for j in range(3):
                out[f"zeta_hat_{name}_{j + 1}"] = z[:, j]
        return out

    def summary(self, after: float = 0.0) -> dict[str, Any]:
        """A JSON-ready record: the log, the estimators, the MSE (with a ground truth) and the
        AKF's consistency report."""
        log = self.log
        out: dict[str, Any] = {
            "log": {"source": log.source, "rows": log.n, "dt": log.dt, "dropped": log.dropped,
                    "duration": float(log.t[-1] - log.t[0]),
                    "columns": sorted(log.columns())},
            "estimators": list(self.estimates),
        }
        if self.zeta is not None:
            out["mse"] = {k: [float(x) for x in v] for k, v in self.mse().items()}
        if "innovation" in self.akf:
            out["consistency"] = {"after": after, **self.consistency(after)}
        return out

    def save(self, out: str | Path, *, figures: bool = True, after: float = 0.0) -> list[Path]:
        """Write ``estimates.csv`` and (``figures``) ``estimates.png``, ``error.png`` (with a
        ground truth) and ``consistency.png`` (with the AKF) to ``out``; :meth:`summary` is the
        record for ``summary.json``."""
        from . import log_figures

        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        written = [self.write_csv(out / "estimates.csv")]
        if figures:
            for name, fig in self.figures(after).items():
                fig.savefig(out / name, dpi=log_figures.DPI)
                written.append(out / name)
        return written

    def write_csv(self, path: str | Path) -> Path:
        """estimates.csv: :meth:`columns`, 17 significant digits."""
        cols = self.columns()
        np.savetxt(path, np.column_stack(list(cols.values())), delimiter=",",
                   header=",".join(cols), comments="", fmt="%.17g")
        return Path(path)

    def figures(self, after: float = 0.0) -> dict[str, Any]:
        """File name → figure: estimates.png, error.png (with a ground truth), consistency.png
        (with the AKF), drawn from a :class:`~deltaest.envelopes.FigureData` of the whole log
        (as :meth:`EstimationStream.figures` draws them chunk by chunk)."""
        from . import log_figures

        data = FigureData(list(self.estimates), self.zeta is not None,
                                      "innovation" in self.akf, (after,), self.log.dt)
        data.add(self, float(self.t[0]))
        rho = None
        if "innovation" in self.akf:
            keep = self.t >= self.t[0] + after
            e, nis = self.akf["innovation"][keep], self.akf["nis"][keep]
            e = e[np.isfinite(nis) & np.all(np.isfinite(e), axis=1)]
            rho = (autocorrelation(e, LAGS), int(e.shape[0]))
        return log_figures.figures(data, Path(self.log.source).name,
                                   self.mse() if self.zeta is not None else None, rho, after)


def simulation_consistency(result: Any, after: float = 0.0) -> dict[str, Any]:
    """The AKF's consistency in a simulation, where the whole state is known: the run's AKF is
    replayed over its measured signals (bit for bit the filter of the run) with the true
    [θ, θ̇, ζ], so the NEES has 9 degrees of freedom."""
    scenario = result.scenario.resolved().to_dict()
    model = robot_from({**scenario["robot"], **scenario.get("model", {})})
    log = result.to_log()
    akf = make_akf(scenario["akf"], model.nominal_inertia, log.dt)
    z = np.hstack([log.theta, log.velocity()])
    truth = np.hstack([result.theta, result.dtheta, result.zeta])
    out = akf.run(z, log.tau, innovations=True, truth=truth)
    keep = result.t >= result.t[0] + after
    return {"after": after, **consistency(out["innovation"][keep], out["nis"][keep],
                                          out["nees"][keep], 9)}


def _progress(total: int, enabled: bool, label: str) -> Any:
    if not enabled or total < PROGRESS_MIN:
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, unit="sample", desc=label, leave=False)


def _chunked(
    n: int, bar: Any, fn: Callable[[slice], Any], row_of: Callable[[int], str], source: str
) -> Any:
    """fn over [0, n) in chunks (one chunk without a progress bar), results joined. A failing
    sample's index in the chunk is reported as the log's row (``row_of``)."""
    step = CHUNK if bar is not None else n
    parts = []
    for start in range(0, n, step):
        try:
            parts.append(fn(slice(start, min(n, start + step))))
        except ValueError as exc:
            match = re.search(r"sample (\d+)", str(exc))
            if match is None:
                raise LogError(str(exc), path=source) from exc
            k = start + int(match.group(1))
            message = str(exc).replace(match.group(0), row_of(k), 1)
            raise LogError(message, path=source) from exc
        if bar is not None:
            bar.update(min(n, start + step) - start)
    return _join(parts)


def _join(parts: list[Any]) -> Any:
    if isinstance(parts[0], dict):
        return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    return np.concatenate(parts)


def choose(
    estimators: Sequence[str] | None, friction: Any, has_accel: bool, source: str
) -> tuple[tuple[str, ...], _core.Friction | None]:
    """The estimators to run (None: the paper's three as far as the log allows) and the friction
    model, after the checks of :func:`estimate`."""
    if estimators is None:
        estimators = tuple(e for e in ESTIMATORS if e != "amb" or has_accel)
    if isinstance(estimators, str):
        raise Error(f"estimators must be a sequence of names, got {estimators!r}", "estimators")
    estimators = tuple(estimators)
    for name in estimators:
        if name not in KNOWN:
            raise Error(
                f"estimators: unknown estimator {name!r}; choose from {', '.join(KNOWN)}",
                "estimators",
            )
    friction_model = friction_from(friction)
    if friction_model is not None and "akf_model" not in estimators:
        raise Error("friction is used by the estimator 'akf_model' only, which is not among "
                    f"estimators {estimators!r}", "friction")
    if "amb" in estimators and not has_accel:
        raise LogError(
            "the AMB needs the platform acceleration, columns ax, ay, az", path=source,
            column="ax",
        )
    return estimators, friction_model


def estimate(
    log: Log | str | Path,
    robot: Any = None,
    estimators: Sequence[str] | None = None,
    config: Mapping[str, Any] | Scenario | None = None,
    *,
    friction: Any = None,
    progress: bool = False,
) -> EstimationResult:
    """Run the estimators side by side over ``log`` (a :class:`~deltaest.logs.Log` or a path
    for :func:`~deltaest.logs.load_log`).

    ``robot``: the robot model (DeltaRobot, DeltaParams, a mapping of [robot] keys or None for
    Table 2): Ī of every estimator, the kinematics of the AMB and the model of the momentum
    observer and the model-aided AKF. ``estimators``: any of "akf", "lfdm", "amb" (the
    paper's) and "momentum", "eso", "akf_model" (docs/estimators.md); None runs the paper's
    three as far as the log allows (the AMB needs ax..az). ``config``: a scenario-like mapping
    whose [akf], [lfdm], [momentum] and [eso] sections tune the estimators ([akf] tunes the
    model-aided AKF too); a key or value they do not take raises :class:`Error` naming it
    (``momentum.gain``). ``friction``: the friction model
    the model-aided AKF predicts (a Friction, FrictionParams, FrictionFit or a mapping of
    [friction] keys; None: rigid-body terms only). ``progress``: a tqdm progress bar on long
    logs.
    """
    if not isinstance(log, Log):
        log = load_log(log)
    model = robot_from(robot)
    estimators, friction_model = choose(estimators, friction, log.accel is not None, log.source)
    tuning = _tuning(config)
    inertia, dt = model.nominal_inertia, log.dt

    # The sample grid: rows at log.index, dropped samples between them.
    grid = log.samples
    rows = log.index
    dropped = np.ones(grid, dtype=bool)
    dropped[rows] = False
    after = np.searchsorted(rows, np.arange(grid))  # the row at or after each grid sample
    u_grid = log.tau[after]
    velocity = log.velocity()

    def on_grid(values: np.ndarray) -> np.ndarray:
        """Per-joint ``values`` at the rows, linearly interpolated at the dropped samples."""
        if not log.dropped:
            return values
        return np.column_stack(
            [np.interp(np.arange(grid), rows, values[:, j]) for j in range(values.shape[1])]
        )

    def grid_row(k: int) -> str:
        r = int(np.searchsorted(rows, k))
        return f"row {r}" if r < log.n and rows[r] == k else f"dropped sample {k} before row {r}"

    def row(k: int) -> str:
        return f"row {k}"

    bar = _progress(grid * len(estimators), progress, Path(log.source).name)
    out: dict[str, np.ndarray] = {}
    akf_out: dict[str, np.ndarray] = {}
    try:
        if "akf" in estimators:
            akf = make_akf(tuning["akf"], inertia, dt)
            z_grid = np.zeros((grid, 6))
            z_grid[rows, :3] = log.theta
            z_grid[rows, 3:] = velocity
            truth = None
            if log.zeta is not None:
                truth = np.full((grid, 9), np.nan)
                truth[rows, 6:] = log.zeta
            res = _chunked(
                grid, bar,
                lambda s: akf.run(
                    z_grid[s], u_grid[s], dropped[s] if log.dropped else None, state=True,
                    innovations=True, truth=None if truth is None else truth[s],
                ),
                grid_row, log.source,
            )
            out["akf"] = res.pop("zeta_hat")[rows]
            akf_out = {k: v[rows] for k, v in res.items()}
        if "lfdm" in estimators:
            lfdm = make_lfdm(tuning["lfdm"], inertia, dt)
            v_grid = on_grid(velocity)
            out["lfdm"] = _chunked(grid, bar, lambda s: lfdm.run(v_grid[s], u_grid[s]), grid_row,
                                   log.source)[rows]
        if "amb" in estimators:
            amb = _core.Amb(model)
            assert log.accel is not None
            accel = log.accel
            out["amb"] = _chunked(
                log.n, bar,
                lambda s: amb.run(log.theta[s], velocity[s], accel[s], log.tau[s]), row,
                log.source,
            )
        if any(name in estimators for name in OBSERVERS):
            th_grid, v_grid = on_grid(log.theta), on_grid(velocity)
        if "momentum" in estimators:
            momentum = make_momentum(tuning["momentum"], model, dt)
            out["momentum"] = _chunked(
                grid, bar, lambda s: momentum.run(th_grid[s], v_grid[s], u_grid[s]), grid_row,
                log.source,
            )[rows]
        if "eso" in estimators:
            eso = make_eso(tuning["eso"], inertia, dt)
            out["eso"] = _chunked(grid, bar, lambda s: eso.run(th_grid[s], u_grid[s]), grid_row,
                                  log.source)[rows]
        if "akf_model" in estimators:
            aided = make_akf_model(tuning["akf"], model, friction_model, dt)
            zv_grid = np.hstack([th_grid, v_grid])
            out["akf_model"] = _chunked(grid, bar, lambda s: aided.run(zv_grid[s], u_grid[s]),
                                        grid_row, log.source)[rows]
    finally:
        if bar is not None:
            bar.close()
    return EstimationResult(log=log, t=log.t, estimates=out, zeta=log.zeta, akf=akf_out,
                            robot=model)

