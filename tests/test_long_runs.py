"""Long runs in bounded memory (docs/simulation.md, "Long runs"): a run recorded every m-th
sample (``record_every``) is the same run, its record the full record's every m-th row, and its
metrics those of every sample."""

from __future__ import annotations

import math

import numpy as np
import pytest

import deltaest as de
from deltaest.simulation import CHANNELS

# A short run whose last block is partial (2005 samples, blocks of 10 or 7), with a baseline
# observer, faults (held and failed samples) and the adaptive gain at work.
SCENARIO = {
    "duration": 2.005,
    "substeps": 10,
    "compensate": "akf",
    "controller": {"observers": ["momentum"]},
    "faults": {"dropout_prob": 0.05, "nan_prob": 0.01},
}


@pytest.fixture(scope="module")
def full() -> de.SimulationResult:
    return de.simulate(SCENARIO)


@pytest.mark.parametrize("every", [7, 10])
def test_a_decimated_run_is_the_full_run_recorded_every_m_samples(full, every) -> None:
    run = de.simulate({**SCENARIO, "record_every": every})
    assert run.samples == full.samples == 2005 and run.record_every == every
    assert run.t.size == math.ceil(2005 / every)
    np.testing.assert_array_equal(run.t, full.t[::every])
    for name in (*CHANNELS, "zeta_hat_momentum"):
        np.testing.assert_array_equal(getattr(run, name), getattr(full, name)[::every], name)
    for name in run.estimators:
        np.testing.assert_array_equal(run.health[name], full.health[name][::every], name)
    assert run.health_counts() == full.health_counts()
    assert sum(full.health_counts()["akf"].values()) == 2005
    assert full.health_counts()["akf"]["held"] > 0  # the faults reached the estimators
    assert run.failures == full.failures and run.fault_counts == full.fault_counts
    assert run.plant_evaluations == full.plant_evaluations
    assert run.all_fresh("akf") == full.all_fresh("akf") is False


@pytest.mark.parametrize("every", [7, 10])
def test_the_metrics_of_a_decimated_run_take_every_sample(full, every) -> None:
    run = de.simulate({**SCENARIO, "record_every": every})
    step = every * 1e-3
    start = 70 * step  # on the record's grid for both m
    for window in ((0.0, math.inf), (0.0, start), (start, math.inf)):
        ours, theirs = run.mse(*window), full.mse(*window)
        assert ours.keys() == theirs.keys() == {"akf", "lfdm", "amb", "momentum"}
        for name in ours:
            np.testing.assert_allclose(ours[name], theirs[name], rtol=1e-12, atol=0)
    np.testing.assert_allclose(run.tracking_rms(), full.tracking_rms(), rtol=1e-12, atol=0)
    np.testing.assert_allclose(
        run.tracking_rms(after=start), full.tracking_rms(after=start), rtol=1e-12, atol=0
    )
    # λ's minimum is exact; over t < start it is not the minimum of the recorded rows alone.
    np.testing.assert_array_equal(run.lambda_min(start), full.lambda_min(start))
    np.testing.assert_array_equal(run.lambda_min(), full.lam.min(axis=0))
    np.testing.assert_array_equal(
        de.paper.metrics.lambda_start(run, start), full.lam[full.t < start].min(axis=0)
    )


def test_the_full_record_metrics_are_the_arrays_own() -> None:
    """With every sample recorded the metrics are NumPy's over the arrays, window by window."""
    run = de.simulate({"duration": 0.6, "substeps": 10, "compensate": "lfdm"})
    keep = run.t >= 0.25
    for name, mse in run.mse(0.25).items():
        e = run.zeta - getattr(run, f"zeta_hat_{name}")
        np.testing.assert_array_equal(mse, np.mean(e[keep] ** 2, axis=0))
    np.testing.assert_array_equal(run.lambda_min(0.25), run.lam[run.t < 0.25].min(axis=0))


def test_a_window_between_recorded_samples_is_refused(full) -> None:
    run = de.simulate({**SCENARIO, "record_every": 10})
    with pytest.raises(de.Error, match=r"after = 1.005 s falls between recorded samples") as info:
        run.tracking_rms(after=1.005)
    assert info.value.field == "after" and "record_every = 10" in str(info.value)
    with pytest.raises(de.Error, match="before = 0.003 s falls between") as info:
        run.lambda_min(before=0.003)
    assert info.value.field == "before"
    # 2.0025 s: in the last, partial block (samples 2000 … 2004, 2.000 … 2.004 s).
    with pytest.raises(de.Error, match="end = 2.0025 s falls between"):
        run.mse(0.0, 2.0025)
    assert run.mse(0.0, 2.0041).keys() == run.mse().keys()  # past the last sample: every one


def test_a_decimated_run_has_no_log() -> None:
    run = de.simulate({"duration": 0.05, "substeps": 2, "record_every": 5})
    with pytest.raises(de.Error, match="record_every = 5") as info:
        run.to_log()
    assert info.value.field == "record_every"


@pytest.mark.parametrize(
    ("bad", "message"),
    [
        (0, "record_every must be at least 1, got 0"),
        (-1, "record_every must be at least 1, got -1"),
        (1.5, "record_every must be an integer, got 1.5"),
        (True, "record_every must be an integer, got True"),
        ("10", "record_every must be an integer, got '10'"),
    ],
)
def test_a_bad_record_every_is_refused_naming_key_and_value(bad, message) -> None:
    with pytest.raises(de.Error) as info:
        de.Scenario({"record_every": bad})
    assert str(info.value) == message and info.value.field == "record_every"


def test_record_every_is_a_top_level_key_written_out_by_resolved() -> None:
    s = de.Scenario({"record_every": 100})
    assert s.config.record_every == 100 and s.resolved()["record_every"] == 100
    assert de.Scenario().resolved()["record_every"] == 1


def test_the_memory_estimate_counts_the_recorded_samples_only() -> None:
    from deltaest.simulation import BYTES_PER_BLOCK, BYTES_PER_SAMPLE, check_memory

    with pytest.raises(de.Error) as info:
        check_memory(de.Scenario({"duration": 1e9}))  # 1e12 samples, every one recorded
    assert "1e+12 samples" in str(info.value) and info.value.field == "duration"
    check_memory(de.Scenario({"duration": 1e9, "record_every": 10**7}))  # 1e5 rows: it fits
    # One hour at 1 kHz recorded every 100th sample: 36,000 rows of 614 bytes.
    assert 36_000 * (BYTES_PER_SAMPLE + BYTES_PER_BLOCK) == 36_000 * 614
