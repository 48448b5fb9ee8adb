"""deltaest from Python in a few lines: the paper's experiment, then the estimators by hand.

python examples/python_example.py
"""

from __future__ import annotations

import numpy as np

import deltaest as de

# 1. The closed loop runs entirely in C++: 10 s of the paper trajectory under PD control, with
#    the AKF, the LFDM and the AMB observing side by side (paper section 6.1).
run = de.simulate({"duration": 10.0, "compensate": "none"})
print("MSE of the estimated disturbance, eq. (38), per joint [(N·m)²]:")
for name, mse in run.mse().items():
    print(f"  {name:5s}", np.array2string(mse, precision=5))

# 2. Compensation with each estimate (section 6.2): tracking error after the first second.
print("RMS tracking error for t >= 1 s [mrad]:")
for compensate in ("none", "akf", "lfdm", "amb"):
    rms = de.simulate({"compensate": compensate}).tracking_rms(after=1.0)
    print(f"  {compensate:5s}", np.array2string(1e3 * rms, precision=3))

# 3. The estimators stepped by hand on the recorded run: z = [θ, θ̇ + noise], τ held over the
#    previous sample (what the controller applied).
rng = np.random.default_rng(0)
dtheta_m = run.dtheta + np.sqrt(1e-3) * rng.standard_normal(run.dtheta.shape)
tau_prev = np.vstack([np.zeros(3), run.tau[:-1]])
akf = de.Akf(de.AkfConfig())
lfdm = de.Lfdm()
zeta_akf = np.array([akf.step(np.r_[th, w], u) for th, w, u in zip(run.theta, dtheta_m, tau_prev)])
zeta_lfdm = np.array([lfdm.step(w, u) for w, u in zip(dtheta_m, tau_prev)])
print("hand-stepped estimators, MSE against the true disturbance [(N·m)²]:")
print("  akf  ", np.array2string(np.mean((zeta_akf - run.zeta) ** 2, axis=0), precision=5))
print("  lfdm ", np.array2string(np.mean((zeta_lfdm - run.zeta) ** 2, axis=0), precision=5))
