"""Writes adept_cycle.csv: 2.4 s (one and a half cycles) of the industrial Adept cycle, PD alone, sampled at
1 kHz with realistic sensors: 16-bit joint encoders (θ̇ is then the backward difference of the
quantised angles, so the log has no dtheta columns), an accelerometer with noise (variance 0.001
(m/s²)²) and a small bias, and the true disturbance ζ as ground truth.

    python examples/logs/make_example.py        # from the repository root
"""

from __future__ import annotations

from pathlib import Path

import deltaest as de
from deltaest.logs import make_log, save_log

SCENARIO = {
    "duration": 2.4,
    "compensate": "none",
    "seed": 7,
    "trajectory": {"kind": "adept", "start": "trajectory"},
    "sensors": {"encoder_counts": 65536, "velocity_noise_var": 0.0, "accel_noise_var": 0.001,
                "accel_bias": [0.02, -0.01, 0.03]},
}


def main() -> Path:
    run = de.simulate(SCENARIO)
    full = run.to_log()
    log = make_log(full.t, full.theta, full.tau, None, full.accel, full.zeta, dt=full.dt)
    return save_log(log, Path(__file__).with_name("adept_cycle.csv"))


if __name__ == "__main__":
    print(main())
