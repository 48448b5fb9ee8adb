"""Bad arguments to the Python layer (metrics, logs, sweeps, identification, consistency) raise
deltaest.Error naming the argument or key and the value, as the C++ core's do; never a bare
ValueError, TypeError or NaN."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import deltaest as de


@pytest.fixture(scope="module")
def run() -> de.SimulationResult:
    return de.simulate({"duration": 0.2})


@pytest.fixture(scope="module")
def log(run: de.SimulationResult) -> de.Log:
    return run.to_log()


@pytest.mark.parametrize(
    ("window", "field", "message"),
    [((0.1, 0.05), "end", r"end = 0.05 s must be after start = 0.1 s"),
     ((0.1, 0.1), "end", r"end = 0.1 s must be after start = 0.1 s"),
     (("a",), "start", r"start must be a time in s, got 'a'"),
     ((0.0, float("nan")), "end", r"end must be a time in s, got nan"),
     ((True,), "start", r"start must be a time in s, got True"),
     ((5.0,), "start", r"the window 5 s ≤ t < inf s holds no sample: the run records t = 0 …")],
)
def test_an_empty_or_bad_mse_window_is_named(run, window, field, message) -> None:
    with pytest.raises(de.Error, match=message) as info:
        run.mse(*window)
    assert info.value.field == field


def test_an_mse_window_equals_the_mean_over_its_samples(run) -> None:
    """The check changes no result: the window's MSE is the mean over its samples."""
    keep = (run.t >= 0.05) & (run.t < 0.15)
    for name, mse in run.mse(0.05, 0.15).items():
        err = run.zeta - getattr(run, f"zeta_hat_{name}")
        np.testing.assert_array_equal(mse, np.mean(err[keep] ** 2, axis=0))


@pytest.mark.parametrize(
    ("spec", "field", "message"),
    [({"grid": {"akf.nr": [1e4]}}, "grid.akf.nr", r"\[grid\] 'akf.nr' is not a scenario key"),
     ({"grid": {"akf.n_r": 1e4}}, "grid.akf.n_r", r"must be a non-empty list, got 10000.0"),
     ({"grid": [1]}, "grid", r"\[grid\] must be a table"),
     ({"random": {"runs": 0, "robot.mp": {"uniform": [0.1, 0.2]}}}, "random.runs",
      r"runs must be a whole number >= 1, got 0"),
     ({"random": {"runs": 2, "robot.mp": {"beta": [1, 2]}}}, "random.robot.mp",
      r"distribution must be one of"),
     ({"random": {"runs": 2, "robot.mp": {"uniform": [0.3, 0.1]}}}, "random.robot.mp",
      r"uniform needs low <= high"),
     ({"tables": {}}, "tables", r"unknown sweep table\(s\) \['tables'\]")],
)
def test_sweep_spec_errors_are_deltaest_errors(tmp_path, spec, field, message) -> None:
    spec = {"scenario": {"duration": 0.05}, **spec}
    with pytest.raises(de.Error, match=message) as info:
        de.sweep(spec, tmp_path / "out", serial=True)
    assert info.value.field == field
    assert not (tmp_path / "out").exists()  # refused before anything is written
    path = tmp_path / "spec.toml"
    path.write_bytes(b"[scenario]\nduration = 0.05\n# \xff\n")
    with pytest.raises(de.Error, match=r"spec.toml: not UTF-8 text") as info:
        de.sweep(path, tmp_path / "out", serial=True)
    assert info.value.field == "spec"


def test_a_scenario_file_that_is_not_utf8_is_named(tmp_path) -> None:
    path = tmp_path / "s.toml"
    path.write_bytes(b"duration = 0.1\n# caf\xe9\n")
    with pytest.raises(de.Error, match=r"s\.toml: not UTF-8 text \(invalid") as info:
        de.Scenario.from_file(path)
    assert info.value.field == "path"


def test_estimation_arguments_are_named(log) -> None:
    with pytest.raises(de.Error, match=r"robot must be a DeltaRobot, DeltaParams or mapping, got"
                                       r" 'delta'") as info:
        de.estimate(log, robot="delta")
    assert info.value.field == "robot"
    for bad in (None, 3):
        with pytest.raises(de.Error, match=rf"log must be the path of a log file, got {bad}"):
            de.estimate(bad)
        with pytest.raises(de.Error, match=rf"log must be the path of a log file, got {bad}"):
            de.estimate_stream(bad)
    result = de.estimate(log, estimators=("akf", "lfdm"))
    for after, message in ((1e6, r"after = 1000000.0 s leaves 0 samples"),
                           ("x", r"after must be a finite number of seconds ≥ 0, got 'x'"),
                           (-1.0, r"after must be a finite number of seconds ≥ 0, got -1.0")):
        with pytest.raises(de.Error, match=message) as info:
            result.consistency(after=after)
        assert info.value.field == "after"
    assert result.consistency(after=0.1)["nis"]["samples"] == np.count_nonzero(log.t >= 0.1)
    with pytest.raises(de.Error, match="consistency needs the AKF") as info:
        de.estimate(log, estimators=("lfdm",)).consistency()
    assert info.value.field == "estimators"
    with pytest.raises(de.Error, match=r"after must be a finite number of seconds ≥ 0, got nan"):
        de.estimate_stream(log, after=float("nan"))


def test_identification_options_are_named(log) -> None:
    with pytest.raises(de.Error, match=r"estimator must be 'amb' or 'akf', got 'lfdm'") as info:
        de.identify_friction(log, estimator="lfdm")
    assert info.value.field == "estimator"
    with pytest.raises(de.Error, match=r"window must be odd and at least \d+, got 4") as info:
        de.identify_friction(log, window=4)
    assert info.value.field == "window"


def test_saving_a_log_into_a_missing_folder_is_named(tmp_path: Path, log) -> None:
    with pytest.raises(de.LogError, match=r"cannot write: the folder '.*nodir' does not exist"):
        de.save_log(log, tmp_path / "nodir" / "x.csv")
    with pytest.raises(de.Error, match=r"log must be a Log, got dict") as info:
        de.save_log({"t": [0.0]}, tmp_path / "x.csv")
    assert info.value.field == "log"
    assert not list(tmp_path.iterdir())
