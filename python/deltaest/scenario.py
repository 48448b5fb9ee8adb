"""Scenarios: every parameter of one closed-loop experiment, loadable from TOML or JSON.

A scenario is a nested dictionary with the sections of docs/simulation.md ("Scenarios")::

    duration, dt, substeps, seed, compensate,     the fields of SimulationConfig
    akf_model_friction
    [plant]       the fields of PlantConfig that its kind reads (analytic: integrator,
                  tolerance, max_steps; mujoco: forearm, mujoco_substeps, jdot,
                  constraint_timeconst)
    [robot]       the fields of DeltaParams (Table 2)
    [model]       the same keys: the controller's model of the robot, where it differs from
                  the plant (any key not given takes the plant's value)
    [friction]    the fields of FrictionParams (Table 3)
    [controller]  the fields of PdConfig and AdaptiveGainConfig (eqs. 35, 37), fade_samples
                  and torque_limit (the fault policy of docs/realtime.md), observers (the
                  baselines run beside the paper's three)
    [akf]         the fields of AkfConfig (Table 4), and decoupled
    [lfdm]        the fields of LfdmConfig
    [momentum]    the fields of MomentumObserverConfig
    [eso]         the fields of EsoConfig
    [sensors]     the fields of SensorConfig
    [drive]       the fields of DriveConfig (actuation delay, torque noise, payload change)
    [trajectory]  the fields of TrajectoryConfig that its kind uses
    [faults]      the fields of FaultConfig: the faults injected into the run, all off by default

The keys and their defaults are those of the bound C++ configuration structs; this module only
says which struct each section belongs to. Per-joint values may be one number or three.
"""

from __future__ import annotations

import copy
import functools
import json
import tomllib
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from . import _core
from .errors import Error

#: Where each section lives in a SimulationConfig: the configurations whose fields it holds.
LAYOUT: dict[str, tuple[str, ...]] = {
    "plant": ("plant",),
    "robot": ("robot",),
    "model": ("model",),
    "friction": ("friction",),
    "controller": ("control.pd", "control.gain"),
    "akf": ("control.akf",),
    "lfdm": ("control.lfdm",),
    "momentum": ("control.momentum",),
    "eso": ("control.eso",),
    "sensors": ("sensors",),
    "drive": ("drive",),
    "trajectory": ("trajectory",),
    "faults": ("faults",),
}
#: Keys of a section that are single fields elsewhere in the SimulationConfig.
EXTRA_KEYS: dict[str, dict[str, str]] = {
    "akf": {"decoupled": "control.akf_decoupled"},
    "controller": {
        "fade_samples": "control.fade_samples",
        "torque_limit": "control.torque_limit",
        "observers": "control.observers",
    },
}
_OPTIONAL_LIKE = {"model": "robot"}  # an optional section and the section of its class


def _get(obj: Any, path: str) -> Any:
    for part in path.split("."):
        obj = getattr(obj, part)
    return obj


def _set(obj: Any, path: str, value: Any) -> None:
    head, _, last = path.rpartition(".")
    setattr(_get(obj, head) if head else obj, last, value)


@functools.cache
def _fields(path: str) -> tuple[str, ...]:
    """The scenario keys of the configuration at ``path`` of a SimulationConfig: its fields but
    those that are top-level keys (``substeps`` is SimulationConfig's, not a [plant] key)."""
    obj = _get(_core.SimulationConfig(), _OPTIONAL_LIKE.get(path, path))
    top = set(_core.SimulationConfig._fields) - set(_core.SimulationConfig._nested)
    return tuple(f for f in type(obj)._fields if f not in top)


def _section_keys(section: str) -> tuple[str, ...]:
    keys = [key for path in LAYOUT[section] for key in _fields(path)]
    return (*keys, *EXTRA_KEYS.get(section, {}))


_SIM_FIELDS = _core.SimulationConfig._fields
#: The keys each section takes, in order.
SECTIONS: dict[str, frozenset[str]] = {s: frozenset(_section_keys(s)) for s in LAYOUT}
#: The top-level keys: the fields of SimulationConfig that are not sections.
TOP_LEVEL: frozenset[str] = frozenset(
    f for f in _SIM_FIELDS if f not in _core.SimulationConfig._nested
)
COMPENSATIONS: tuple[str, ...] = _core.SimulationConfig._choices["compensate"]
TRAJECTORIES: tuple[str, ...] = _core.TrajectoryConfig._choices["kind"]
#: The trajectory keys each kind understands (docs/simulation.md, "Reference trajectories").
TRAJECTORY_KEYS: dict[str, frozenset[str]] = {
    kind: frozenset(_core.TrajectoryConfig.keys_of(kind)) for kind in TRAJECTORIES
}
PLANTS: tuple[str, ...] = _core.PlantConfig._choices["kind"]
#: The [plant] keys each kind reads (docs/simulation.md, "Plant integration", "The multibody
#: plant"); a key of another kind is refused when it is given a value of its own.
PLANT_KEYS: dict[str, frozenset[str]] = {
    kind: frozenset(_core.PlantConfig.keys_of(kind)) for kind in PLANTS
}


def _renamed(exc: Error, field: str) -> Error:
    """``exc`` about ``field`` instead of its own field (message renamed alike)."""
    message = str(exc)
    if exc.field and message.startswith(exc.field):
        message = field + message[len(exc.field) :]
    return Error(message, field, exc.status)


def _check_keys(config: Mapping[str, Any]) -> None:
    for key, value in config.items():
        if key in SECTIONS:
            if not isinstance(value, Mapping):
                raise Error(f"scenario section [{key}] must be a table, got {value!r}", key)
            unknown = sorted(set(value) - SECTIONS[key], key=str)
            if unknown:
                raise Error(
                    f"unknown key {key}.{unknown[0]} in [{key}]; accepted: "
                    + ", ".join(_section_keys(key)),
                    f"{key}.{unknown[0]}",
                )
        elif key not in TOP_LEVEL:
            raise Error(
                f"unknown scenario key {key!r}; top-level keys: "
                f"{', '.join(sorted(TOP_LEVEL))}; sections: {', '.join(SECTIONS)}",
                str(key),
            )
    trajectory = config.get("trajectory", {})
    kind = trajectory.get("kind", _core.TrajectoryConfig().kind)
    if kind not in TRAJECTORIES:
        raise Error(
            f"trajectory.kind must be one of {', '.join(TRAJECTORIES)}, got {kind!r}",
            "trajectory.kind",
        )
    foreign = sorted(set(trajectory) - TRAJECTORY_KEYS[kind])
    if foreign:
        raise Error(
            f"trajectory.{foreign[0]} does not apply to the {kind!r} trajectory; it takes "
            + ", ".join(k for k in _core.TrajectoryConfig.keys_of(kind) if k != "kind"),
            f"trajectory.{foreign[0]}",
        )


def _check_plant_kind(given: Mapping[str, Any], plant: _core.PlantConfig) -> None:
    """Refuses a [plant] key that only the other kind of plant reads, given a value other than
    its default: the analytic plant ignores the MuJoCo plant's keys and the MuJoCo plant the
    integrator's. (A resolved scenario writes every key out, at its default.)"""
    default = _core.PlantConfig()
    for key in given:
        if key not in PLANT_KEYS[plant.kind] and getattr(plant, key) != getattr(default, key):
            raise Error(
                f"plant.{key} = {given[key]!r} does not apply to the {plant.kind!r} plant, "
                f"which reads "
                + ", ".join(
                    k
                    for k in _core.PlantConfig.keys_of(plant.kind)
                    if k in SECTIONS["plant"] and k != "kind"
                )
                + f" (plant.{key} is a key of the "
                + " and ".join(repr(k) for k in PLANTS if key in PLANT_KEYS[k])
                + " plant)",
                f"plant.{key}",
            )


def to_config(config: Mapping[str, Any]) -> _core.SimulationConfig:
    """The SimulationConfig of a scenario dict. Raises :class:`Error` naming the user's key
    (``akf.n_r``, ``robot.la``, ``duration``) and the bad value."""
    _check_keys(config)
    sim = _core.SimulationConfig()
    for section, paths in LAYOUT.items():  # in this order: [model] builds on [robot]
        if section not in config:
            continue
        values = config[section]
        for path in paths:
            part = {k: v for k, v in values.items() if k in _fields(path)}
            if section in _OPTIONAL_LIKE:
                # A dict: keys left out take the plant's values. Its errors name "model.<key>".
                _set(sim, path, part)
                continue
            try:
                value = type(_get(sim, path))(**part)
            except Error as exc:
                raise exc.under(section) from None
            # Setting it checks the whole SimulationConfig, whose errors name their full path
            # (drive.payload_change, with robot.mp).
            _set(sim, path, value)
        for key, path in EXTRA_KEYS.get(section, {}).items():
            if key in values:
                try:
                    _set(sim, path, values[key])
                except Error as exc:
                    raise _renamed(exc, f"{section}.{key}") from None
    _check_plant_kind(config.get("plant", {}), sim.plant)
    # The sections first, then the top-level keys (``substeps`` is the plant's), checked together.
    nested = {name: getattr(sim, name) for name in _core.SimulationConfig._nested}
    return _core.SimulationConfig(**nested, **{k: v for k, v in config.items() if k in TOP_LEVEL})


def _plain(value: Any) -> Any:
    return value.tolist() if isinstance(value, np.ndarray) else value


def to_dict(sim: _core.SimulationConfig) -> dict[str, Any]:
    """The scenario dict of a SimulationConfig, every key written out (the trajectory's those
    of its kind); ``to_config(to_dict(c)) == c``."""
    out: dict[str, Any] = {key: getattr(sim, key) for key in _SIM_FIELDS if key in TOP_LEVEL}
    for section, paths in LAYOUT.items():
        if section in _OPTIONAL_LIKE and _get(sim, paths[0]) is None:
            continue
        values: dict[str, Any] = {}
        for path in paths:
            obj = _get(sim, path)
            values.update({key: _plain(getattr(obj, key)) for key in _fields(path)})
        for key, path in EXTRA_KEYS.get(section, {}).items():
            values[key] = _plain(_get(sim, path))
        if section == "trajectory":
            keys = _core.TrajectoryConfig.keys_of(values["kind"])
            values = {key: values[key] for key in keys}
        out[section] = values
    return out


class Scenario(Mapping[str, Any]):
    """One experiment's configuration: the dict the user gave (read-only mapping) and the
    :class:`SimulationConfig` it resolves to, validated when the scenario is built.

    >>> s = Scenario({"duration": 2.0, "trajectory": {"kind": "circle"}})
    >>> s.with_overrides(compensate="akf")["compensate"]
    'akf'
    >>> "seed" in s, s.config.seed
    (False, 1)
    """

    def __init__(self, config: Mapping[str, Any] | None = None) -> None:
        if config is not None and not isinstance(config, Mapping):
            raise Error(f"a scenario must be a dict (or a Scenario), got {config!r}", "scenario")
        self._data: dict[str, Any] = copy.deepcopy(dict(config or {}))
        self._config = to_config(self._data)

    @classmethod
    def from_file(cls, path: str | Path) -> Scenario:
        """Load a ``.toml`` or ``.json`` scenario file; a run's own ``results.json`` (which
        records its scenario under ``"scenario"``) is accepted too."""
        path = Path(path)
        suffix = path.suffix.lower()
        if suffix not in (".toml", ".json"):
            raise Error(f"scenario file must end in .toml or .json, got {path.name!r}", "path")
        try:
            text = path.read_text()
            data = tomllib.loads(text) if suffix == ".toml" else json.loads(text)
        except OSError as exc:
            raise Error(f"cannot read scenario file {path}: {exc.strerror}", "path") from exc
        except UnicodeDecodeError as exc:
            raise Error(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})",
                        "path") from exc
        except (tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
            raise Error(f"{path}: not valid {suffix[1:].upper()}: {exc}", "path") from exc
        if isinstance(data, dict) and isinstance(data.get("scenario"), dict):
            data = data["scenario"]  # the record of a run (results.json)
        if not isinstance(data, dict):
            raise Error(f"{path}: a scenario must be a table/object at the top level", "path")
        try:
            return cls(data)
        except Error as exc:
            raise Error(f"{path}: {exc}", exc.field, exc.status) from None

    @property
    def config(self) -> _core.SimulationConfig:
        """A copy of the SimulationConfig this scenario resolves to."""
        return copy.copy(self._config)

    def with_overrides(self, **changes: Any) -> Scenario:
        """A copy with top-level keys replaced and sections merged key by key."""
        merged = copy.deepcopy(self._data)
        for key, value in changes.items():
            if key in SECTIONS and isinstance(value, Mapping):
                merged[key] = {**merged.get(key, {}), **value}
            else:
                merged[key] = value
        return Scenario(merged)

    def to_dict(self) -> dict[str, Any]:
        """A copy of the dict the scenario was built from."""
        return copy.deepcopy(self._data)

    def resolved(self) -> Scenario:
        """The same experiment with every value written out, defaults included, as the C++
        core reads it: a record that does not depend on the defaults of a later version."""
        return Scenario(to_dict(self._config))

    def __getitem__(self, key: str) -> Any:
        return self._data[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __eq__(self, other: object) -> bool:
        """Equal when both describe the same experiment (defaults given or not)."""
        if not isinstance(other, Scenario):
            return NotImplemented
        return bool(self._config == other._config)

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"Scenario({self._data!r})"
