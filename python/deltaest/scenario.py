"""Scenarios: every parameter of one closed-loop experiment, loadable from TOML or JSON.

A scenario is a nested dictionary with the sections of docs/simulation.md::

    duration = 10.0      # s
    dt = 0.001           # sample time T, s
    substeps = 100       # RK4 steps per sample
    [plant]       integrator = "rk4" | "dormand_prince", tolerance, max_steps (adaptive only)
    seed = 1
    compensate = "none"  # none | akf | lfdm | amb | true (the true disturbance, for reference)
    [robot]       f, r, la, lb, mp, me, mb, ma, im, kg, g          (Table 2)
    [model]       the same keys: the controller's model of the robot, where it differs from
                  the plant (kinematics for θ_d and the AMB, Ī for all estimators and ζ)
    [friction]    gamma1 … gamma6                                  (Table 3)
    [controller]  kp, kd, n, e_m, k_t                              (eqs. 35, 37)
    [akf]         r0, q0, p0, x0, e_bar0, omega_bar0, n_r, n_q, adaptive, decoupled   (Table 4)
    [lfdm]        sigma
    [sensors]     velocity_noise_var, accel_noise_var, encoder_counts, accel_bias
    [trajectory]  kind = "paper" | "circle" | "adept", center, radius, height, period,
                  scale, z_low, move_time, dwell, start = "home" | "trajectory"

Missing keys take the defaults of the paper (and of docs/simulation.md for what it leaves open).
Per-joint values may be a single number or three numbers.
"""

from __future__ import annotations

import copy
import json
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from . import _core

_ROBOT_KEYS = frozenset({"f", "r", "la", "lb", "mp", "me", "mb", "ma", "im", "kg", "g"})
SECTIONS: dict[str, frozenset[str]] = {
    "plant": frozenset({"integrator", "tolerance", "max_steps"}),
    "robot": _ROBOT_KEYS,
    "model": _ROBOT_KEYS,
    "friction": frozenset({f"gamma{i}" for i in range(1, 7)}),
    "controller": frozenset({"kp", "kd", "n", "e_m", "k_t"}),
    "akf": frozenset(
        {"r0", "q0", "p0", "x0", "e_bar0", "omega_bar0", "n_r", "n_q", "adaptive", "decoupled"}
    ),
    "lfdm": frozenset({"sigma"}),
    "sensors": frozenset({"velocity_noise_var", "accel_noise_var", "encoder_counts", "accel_bias"}),
    "trajectory": frozenset(
        {
            "kind",
            "center",
            "radius",
            "height",
            "period",
            "scale",
            "z_low",
            "move_time",
            "dwell",
            "start",
        }
    ),
}
#: The trajectory keys each kind understands (docs/simulation.md, "Reference trajectories").
TRAJECTORY_KEYS: dict[str, frozenset[str]] = {
    "paper": frozenset({"kind", "center", "radius", "height", "period", "start"}),
    "circle": frozenset({"kind", "center", "radius", "period", "start"}),
    "adept": frozenset({"kind", "scale", "z_low", "move_time", "dwell", "start"}),
}
TOP_LEVEL: frozenset[str] = frozenset({"duration", "dt", "substeps", "seed", "compensate"})
COMPENSATIONS = ("none", "akf", "lfdm", "amb", "true")
TRAJECTORIES = ("paper", "circle", "adept")


class Scenario:
    """One experiment's configuration (a validated nested dict).

    >>> s = Scenario({"duration": 2.0, "trajectory": {"kind": "circle"}})
    >>> s.with_overrides(compensate="akf")["compensate"]
    'akf'
    """

    def __init__(self, config: Mapping[str, Any] | None = None) -> None:
        self._config: dict[str, Any] = copy.deepcopy(dict(config or {}))
        validate(self._config)

    @classmethod
    def from_file(cls, path: str | Path) -> Scenario:
        """Load a ``.toml`` or ``.json`` scenario file; a run's own ``results.json`` (which
        records its scenario under ``"scenario"``) is accepted too."""
        path = Path(path)
        suffix = path.suffix.lower()
        if suffix not in (".toml", ".json"):
            raise ValueError(f"scenario file must end in .toml or .json, got {path.name!r}")
        try:
            text = path.read_text()
            data = tomllib.loads(text) if suffix == ".toml" else json.loads(text)
        except OSError as exc:
            raise ValueError(f"cannot read scenario file {path}: {exc.strerror}") from exc
        except (tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
            raise ValueError(f"{path}: not valid {suffix[1:].upper()}: {exc}") from exc
        if isinstance(data, dict) and isinstance(data.get("scenario"), dict):
            data = data["scenario"]  # the record of a run (results.json)
        if not isinstance(data, dict):
            # Bad file content is a bad value, reported as ValueError like every other input.
            raise ValueError(f"{path}: a scenario must be a table/object at the top level")  # noqa: TRY004
        try:
            return cls(data)
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from exc

    def with_overrides(self, **changes: Any) -> Scenario:
        """A copy with top-level keys replaced and sections merged key by key."""
        merged = copy.deepcopy(self._config)
        for key, value in changes.items():
            if key in SECTIONS and isinstance(value, Mapping):
                merged[key] = {**merged.get(key, {}), **value}
            else:
                merged[key] = value
        return Scenario(merged)

    def to_dict(self) -> dict[str, Any]:
        return copy.deepcopy(self._config)

    def resolved(self) -> Scenario:
        """The same experiment with every value written out, defaults included, as the C++
        core reads it: a record that does not depend on the defaults of a later version.
        Raises ``ValueError`` for a value the core cannot use (e.g. a negative seed)."""
        return Scenario(_core._resolve_scenario(self.to_dict()))

    def __getitem__(self, key: str) -> Any:
        return self._config[key]

    def get(self, key: str, default: Any = None) -> Any:
        return self._config.get(key, default)

    def __repr__(self) -> str:
        return f"Scenario({self._config!r})"


def validate(config: Mapping[str, Any]) -> None:
    """Raise ``ValueError`` naming any unknown key, section or choice."""
    for key, value in config.items():
        if key in SECTIONS:
            if not isinstance(value, Mapping):
                raise ValueError(f"scenario section [{key}] must be a table, got {value!r}")
            unknown = set(value) - SECTIONS[key]
            if unknown:
                raise ValueError(
                    f"unknown key(s) {sorted(unknown)} in [{key}]; allowed: {sorted(SECTIONS[key])}"
                )
        elif key not in TOP_LEVEL:
            raise ValueError(
                f"unknown scenario key {key!r}; allowed: {sorted(TOP_LEVEL | set(SECTIONS))}"
            )
    if config.get("compensate", "none") not in COMPENSATIONS:
        raise ValueError(
            f"compensate must be one of {COMPENSATIONS}, got {config.get('compensate')!r}"
        )
    trajectory = config.get("trajectory", {})
    kind = trajectory.get("kind", "paper")
    if kind not in TRAJECTORIES:
        raise ValueError(f"trajectory kind must be one of {TRAJECTORIES}, got {kind!r}")
    foreign = set(trajectory) - TRAJECTORY_KEYS[kind]
    if foreign:
        raise ValueError(
            f"key(s) {sorted(foreign)} do not apply to the {kind!r} trajectory; "
            f"it takes {sorted(TRAJECTORY_KEYS[kind] - {'kind'})}"
        )
