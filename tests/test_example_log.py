"""The example log of examples/logs/: small, in the schema, and usable as it is."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import deltaest as de

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "logs" / "adept_cycle.csv"


def test_example_log_is_small_and_complete() -> None:
    assert EXAMPLE.stat().st_size < 1_000_000
    log = de.load_log(EXAMPLE)
    assert log.dt == 1e-3 and log.dropped == 0 and log.n >= 2000
    assert log.dtheta is None and log.accel is not None and log.zeta is not None
    # 16-bit encoders: every angle is a whole number of counts
    counts = log.theta / (2 * np.pi / 65536)
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
    res = de.estimate(log)
    mse = res.mse()
    # the AMB, with the accelerometer, is by far the closest (docs/results.md)
    assert np.all(mse["amb"] < 1e-2 * mse["akf"]) and np.all(mse["akf"] < mse["lfdm"])
