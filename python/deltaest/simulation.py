"""Closed-loop simulation: ``simulate(scenario)`` runs the experiment in the C++ core."""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from . import _core
from .errors import Error
from .logs import Log, make_log, save_log
from .scenario import Scenario

ESTIMATORS = ("akf", "lfdm", "amb")
#: The baselines of docs/estimators.md, recorded when the loop runs them (``[controller]
#: observers`` or ``compensate``), in the order of the C++ Estimator enum after the paper's three.
OBSERVERS = ("momentum", "eso", "akf_model")
#: The health of an estimate (ControlLoop's fault policy, docs/realtime.md "Faults"), by its
#: value in :attr:`SimulationResult.health`.
HEALTH = ("fresh", "held", "failed")
#: How tables and messages name each estimator.
LABELS = {
    "akf": "AKF",
    "lfdm": "LFDM",
    "amb": "AMB",
    "momentum": "momentum",
    "eso": "ESO",
    "akf_model": "AKF+model",
    "akf_decoupled": "AKF decoupled",
}


def display_name(name: str) -> str:
    """The name of estimator ``name`` in tables and messages ("AKF", "ESO", "AKF+model")."""
    return LABELS.get(name, name.upper())


#: The paper's three first: the columns of the C++ health record (then the baselines').
_COLUMNS = ESTIMATORS + OBSERVERS
FAULT_COUNTS = ("dropped", "nan_channels", "accel_dropped", "stuck", "saturated")
CHANNELS = (
    "theta",
    "theta_d",
    "dtheta",
    "tau",
    "zeta",
    "zeta_hat_akf",
    "zeta_hat_lfdm",
    "zeta_hat_amb",
    "lam",
    "p",
    "p_d",
    "theta_m",
    "dtheta_m",
    "accel_m",
)


class SimulationResult:
    """The record of one run: ``t`` (r,) and (r, 3) float64 arrays, one row per recorded sample:
    every sample (r = n, the default) or, with the scenario key ``record_every = m``, samples
    0, m, 2m, … (r = ceil(n/m)); :attr:`samples` is n. The metrics (:meth:`mse`,
    :meth:`tracking_rms`, :meth:`lambda_min`, :meth:`health_counts`) take every sample either
    way (docs/simulation.md, "Long runs").

    theta, dtheta: true joint state; theta_d: desired angles; tau: torque applied from t_k;
    zeta: true disturbance τ − Īθ̈ (eq. 2); zeta_hat_akf / _lfdm / _amb: the three estimates,
    which all observe the same run; zeta_hat_momentum / _eso / _akf_model: the baselines'
    estimates where the loop ran them (None otherwise), :attr:`estimators` names every estimator
    the run has; lam: λ of eq. (35); p, p_d: actual and desired platform
    position; theta_m, dtheta_m, accel_m: the measured signals the estimators see (encoder
    angles, the velocity pseudo-measurement, the accelerometer reading). plant_evaluations,
    plant_steps, plant_rejected: the plant integrator's model evaluations, accepted and
    rejected steps over the run (docs/simulation.md).

    health: per estimator name, an (n,) int8 array of each sample's health (0 fresh, 1 held,
    2 failed; :data:`HEALTH`); failures: per estimator that failed, ``{"sample", "t", "status",
    "reason"}`` (the first failed sample, its time, the :class:`deltaest.Status` and why);
    fault_counts: what the fault injector did (dropped samples, NaN channels, accelerometer
    dropouts, stuck-encoder samples, saturated samples; docs/simulation.md, "Faults").
    """

    t: np.ndarray
    samples: int
    record_every: int
    dt: float
    theta: np.ndarray
    theta_d: np.ndarray
    dtheta: np.ndarray
    tau: np.ndarray
    zeta: np.ndarray
    zeta_hat_akf: np.ndarray
    zeta_hat_lfdm: np.ndarray
    zeta_hat_amb: np.ndarray
    zeta_hat_momentum: np.ndarray | None
    zeta_hat_eso: np.ndarray | None
    zeta_hat_akf_model: np.ndarray | None
    estimators: tuple[str, ...]
    lam: np.ndarray
    p: np.ndarray
    p_d: np.ndarray
    theta_m: np.ndarray
    dtheta_m: np.ndarray
    accel_m: np.ndarray
    plant_evaluations: int
    plant_steps: int
    plant_rejected: int
    health: dict[str, np.ndarray]
    failures: dict[str, dict[str, Any]]
    fault_counts: dict[str, int]

    def __init__(self, arrays: Mapping[str, Any], scenario: Scenario) -> None:
        self.scenario = scenario
        self.t = np.asarray(arrays["t"], dtype=np.float64)
        self.samples = int(arrays.get("samples", self.t.size))
        self.record_every = int(arrays.get("record_every", 1))
        self.dt = float(scenario.config.dt)
        #: With record_every > 1: per recorded row, the sums over the samples it stands for
        #: (C++ SimulationResult's block statistics).
        self._blocks = {
            name: np.asarray(arrays[name], dtype=np.float64)
            for name in ("block_sq_error", "block_sq_tracking", "block_lam_min")
            if name in arrays
        }
        for name in CHANNELS:
            setattr(self, name, np.asarray(arrays[name], dtype=np.float64))
        for name in ("plant_evaluations", "plant_steps", "plant_rejected"):
            setattr(self, name, int(arrays.get(name, 0)))
        ran = tuple(name for name in OBSERVERS if f"zeta_hat_{name}" in arrays)
        self.estimators = ESTIMATORS + ran
        for name in OBSERVERS:
            key = f"zeta_hat_{name}"
            setattr(self, key, np.asarray(arrays[key], dtype=np.float64) if name in ran else None)
        health = np.asarray(arrays.get("health", np.zeros((self.t.size, 3))), dtype=np.int8)
        self.health = {
            name: health[:, _COLUMNS.index(name)].copy() for name in self.estimators
        }
        counts = arrays.get("health_counts")
        self._health_counts = (
            {
                name: {h: int(counts[_COLUMNS.index(name)][i]) for i, h in enumerate(HEALTH)}
                for name in self.estimators
            }
            if counts is not None
            else {
                name: {
                    h: int(np.count_nonzero(self.health[name] == i)) for i, h in enumerate(HEALTH)
                }
                for name in self.estimators
            }
        )
        self.failures = {
            name: {
                "sample": int(f["sample"]),
                "t": float(int(f["sample"]) * self.dt),
                "status": _core.Status(int(f["status"])),
                "reason": str(f["reason"]),
            }
            for name, f in dict(arrays.get("failures", {})).items()
        }
        counts = dict(arrays.get("fault_counts", {}))
        self.fault_counts = {name: int(counts.get(name, 0)) for name in FAULT_COUNTS}

    def health_counts(self) -> dict[str, dict[str, int]]:
        """Per estimator, how many samples (of every sample of the run) were fresh, held and
        failed."""
        return {name: dict(counts) for name, counts in self._health_counts.items()}

    def all_fresh(self, name: str) -> bool:
        """True when estimator ``name`` took every sample's measurements (no fault touched it)."""
        return self._health_counts[name]["fresh"] == self.samples

    def fault_report(self) -> dict[str, Any]:
        """The record of the faults for results.json: the injector's counts, each estimator's
        health counts, and the failures (status as its name)."""
        return {
            "injected": dict(self.fault_counts),
            "health": self.health_counts(),
            "failures": {
                name: {**f, "status": f["status"].name} for name, f in self.failures.items()
            },
        }

    def _block_rows(self, start: float, end: float, name: str) -> tuple[slice, int]:
        """The record's rows whose blocks hold the samples with start ≤ t < end, and how many
        samples that is. Raises :class:`Error` (field ``name``) when a bound falls inside a block:
        a decimated run's windows start and end on recorded samples."""
        m, n = self.record_every, self.samples
        rows = []
        for bound in (start, end):
            i = int(np.searchsorted(self.t, bound, side="left"))  # recorded rows with t < bound
            if i > 0 and float(min(i * m, n) - 1) * self.dt >= bound:
                raise Error(
                    f"{name} = {bound:g} s falls between recorded samples: with record_every = "
                    f"{m} the metrics' windows start on a recorded sample (every "
                    f"{m * self.dt:g} s)",
                    name,
                )
            rows.append(i)
        first, last = rows
        return slice(first, last), max(min(last * m, n) - first * m, 0)

    def mse(self, start: float = 0.0, end: float = math.inf) -> dict[str, np.ndarray]:
        """MSE(j) = (1/n) Σ (ζ(j) − ζ̂(j))² per joint for each estimator of the run (eq. 38;
        the baselines where the loop ran them), over every sample with start ≤ t < end. Raises
        :class:`Error` for a window that is not one (end ≤ start, not numbers) or holds no
        sample."""
        for name, bound in (("start", start), ("end", end)):
            if isinstance(bound, bool) or not isinstance(bound, numbers.Real) or math.isnan(bound):
                raise Error(f"{name} must be a time in s, got {bound!r}", name)
        if not end > start:
            raise Error(f"end = {end:g} s must be after start = {start:g} s", "end")
        if not np.any((self.t >= start) & (self.t < end)):
            raise Error(
                f"the window {start:g} s ≤ t < {end:g} s holds no sample: the run records t ="
                f" {self.t[0]:g} … {self.t[-1]:g} s", "start",
            )
        if self.record_every > 1:
            rows, count = self._block_rows(start, end, "start" if start > 0 else "end")
            sums = self._blocks["block_sq_error"][rows].sum(axis=0)
            return {
                name: sums[3 * i : 3 * i + 3] / count
                for i, name in enumerate(_COLUMNS)
                if name in self.estimators
            }
        if start <= 0.0 and end == math.inf:
            return {
                name: np.mean((self.zeta - getattr(self, f"zeta_hat_{name}")) ** 2, axis=0)
                for name in self.estimators
            }
        mask = (self.t >= start) & (self.t < end)
        return {
            name: np.mean((self.zeta - getattr(self, f"zeta_hat_{name}"))[mask] ** 2, axis=0)
            for name in self.estimators
        }

    def tracking_error(self) -> np.ndarray:
        """e = θ_d − θ (r, 3) [rad], at the recorded samples."""
        return self.theta_d - self.theta

    def tracking_rms(self, after: float = 0.0) -> np.ndarray:
        """RMS of θ_d − θ per joint over every sample with t ≥ ``after`` [rad]. Raises
        :class:`Error` when no sample is that late."""
        keep = self.t >= after
        if not keep.any():
            raise Error(
                f"after = {after:g} s leaves no sample: the run ends at t = {self.t[-1]:g} s",
                "after",
            )
        if self.record_every > 1:
            rows, count = self._block_rows(after, math.inf, "after")
            return np.sqrt(self._blocks["block_sq_tracking"][rows].sum(axis=0) / count)
        e = self.tracking_error()[keep]
        return np.sqrt(np.mean(e**2, axis=0))

    def lambda_min(self, before: float = math.inf) -> np.ndarray:
        """The minimum of λ (eq. 35) per joint over every sample with t < ``before``. Raises
        :class:`Error` when no sample is that early."""
        keep = self.t < before
        if not keep.any():
            raise Error(
                f"before = {before:g} s leaves no sample: the run starts at t = 0", "before"
            )
        if self.record_every > 1:
            rows, _ = self._block_rows(0.0, before, "before")
            return self._blocks["block_lam_min"][rows].min(axis=0)
        return self.lam[keep].min(axis=0)

    def arrays(self) -> dict[str, np.ndarray]:
        return {
            "t": self.t,
            **{name: getattr(self, name) for name in CHANNELS},
            **{f"zeta_hat_{name}": getattr(self, f"zeta_hat_{name}") for name in self.estimators
               if name in OBSERVERS},
            **{f"health_{name}": self.health[name] for name in self.estimators},
        }

    def save_npz(self, path: str | Path) -> None:
        np.savez_compressed(path, **self.arrays())

    def to_log(self) -> Log:
        """The run as a log of docs/logs.md: θ_m, θ̇_m, a_m, the torque held over the interval
        before each sample (zero before the first) and the true ζ as ground truth. Raises
        :class:`Error` for a run recorded with ``record_every`` > 1 (a log holds every sample)."""
        if self.record_every > 1:
            raise Error(
                f"a log holds every sample; this run was recorded with record_every = "
                f"{self.record_every}: run it with record_every = 1 to write its log",
                "record_every",
            )
        tau_held = np.vstack([np.zeros((1, 3)), self.tau[:-1]])
        return make_log(
            self.t, self.theta_m, tau_held, self.dtheta_m, self.accel_m, self.zeta, dt=self.dt,
            source="<simulation>",
        )

    def save_log(self, path: str | Path) -> Path:
        """Write :meth:`to_log` as CSV, NPZ or Parquet (by the suffix); ``de.estimate`` of the
        file reproduces this run's estimates bit for bit (with its robot model and tuning)."""
        return save_log(self.to_log(), path)

    def __repr__(self) -> str:
        return (
            f"SimulationResult(n={self.samples}, duration={self.samples * self.dt:.3g} s,"
            + (f" record_every={self.record_every}," if self.record_every > 1 else "")
            + f" compensate={self.scenario.get('compensate', 'none')!r})"
        )


def failure_lines(failures: Mapping[str, Mapping[str, Any]], label: str = "") -> list[str]:
    """One line per estimator that failed (the ``failures`` of :meth:`SimulationResult.
    fault_report`): which, at which sample and time, and why; ``label`` names the run."""
    where = f" in {label}" if label else ""
    return [
        f"{display_name(name)} failed{where} at sample {f['sample']} (t = {f['t']:g} s): "
        f"{f['status']} ({f['reason']}); the run went on without it"
        for name, f in failures.items()
    ]


#: Memory one recorded sample takes: t and the channels of 3 float64 each, the three baselines'
#: estimates and the health of each estimator (the record passes to NumPy without a copy).
BYTES_PER_SAMPLE = (1 + 3 * (len(CHANNELS) + len(OBSERVERS))) * 8 + len(_COLUMNS)
#: What each recorded sample adds with record_every > 1: the block statistics (the squared
#: errors of every estimator, the squared tracking error, λ's minimum).
BYTES_PER_BLOCK = 3 * (len(_COLUMNS) + 2) * 8


def _available_memory() -> float:
    """Bytes the system could give this process now (MemAvailable), else its physical memory."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024
    except OSError:
        pass
    return float(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))


def _bytes(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB", "PB"):
        if n < 1000 or unit == "PB":
            return f"{n:.3g} {unit}"
        n /= 1000
    raise AssertionError  # unreachable


def check_memory(scenario: Scenario) -> None:
    """Raise :class:`Error` (field ``duration``) when the run cannot fit in memory, saying how
    much it would need: one line, before any memory is taken."""
    config = scenario.config
    samples = config.duration / config.dt
    every = config.record_every
    need = math.ceil(samples / every) * (BYTES_PER_SAMPLE + (BYTES_PER_BLOCK if every > 1 else 0))
    available = _available_memory()
    if need > available:
        recorded = f" recorded every {every} samples" if every > 1 else ""
        raise Error(
            f"duration = {config.duration:g} s at dt = {config.dt:g} s is {samples:.3g} "
            f"samples; the run{recorded} would need {_bytes(need)} of memory, "
            f"{_bytes(available)} available (record_every = m records every m-th sample)",
            "duration",
        )


def simulate(scenario: Scenario | Mapping[str, Any] | str | Path | None = None) -> SimulationResult:
    """Run one closed-loop experiment in C++ (the loop never crosses into Python, except to
    step the MuJoCo plant of ``[plant] kind = "mujoco"``).

    ``scenario`` is a :class:`Scenario`, a dict of the same form, or the path of a TOML/JSON
    scenario file (or of a run's results.json); ``None`` runs the paper's default experiment
    (PD alone, 10 s). Raises :class:`Error` for an invalid scenario, a run that would not fit in
    memory, or a trajectory that leaves the workspace (naming the first time and pose that fail).
    """
    if scenario is None:
        scenario = Scenario()
    elif isinstance(scenario, (str, Path)):
        scenario = Scenario.from_file(scenario)
    elif isinstance(scenario, Mapping) and not isinstance(scenario, Scenario):
        scenario = Scenario(scenario)
    elif not isinstance(scenario, Scenario):
        raise Error(
            "scenario must be a Scenario, a dict or the path of a TOML/JSON file, got "
            f"{scenario!r}",
            "scenario",
        )
    check_memory(scenario)
    config = scenario.config
    if config.plant.kind == "mujoco":  # the multibody plant (docs/simulation.md)
        from .mujoco_plant import MujocoPlant

        plant = MujocoPlant(config.robot, config.friction, config.dt, config.plant)
        return SimulationResult(_core._simulate_external(config, plant), scenario)
    return SimulationResult(_core._simulate(config), scenario)
