"""PD controller (eq. 37) and adaptive compensation gain (eq. 35), written for clarity."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from .model import Array, as_per_joint, as_vector


class PdController:
    """PD(s) = k_p + k_d N s/(s + N) per joint (eq. 37), discretised step-invariant.

    d_k = a d_{k−1} + k_d N (e_k − e_{k−1}), a = e^(−N T), τ_PD,k = k_p e_k + d_k, with
    d_{−1} = 0 and e_{−1} = e_0 (no derivative kick on the first sample); docs/simulation.md.

    Args:
        kp: proportional gain, N·m/rad (scalar or 3).
        kd: derivative gain, N·m·s/rad (scalar or 3).
        n: derivative filter bandwidth N, rad/s.
        dt: sample time T, s.
    """

    def __init__(
        self, kp: ArrayLike = 25.0, kd: ArrayLike = 1.0, n: float = 100.0, dt: float = 1e-3
    ) -> None:
        self.kp = as_per_joint(kp, "kp")
        self.kd = as_per_joint(kd, "kd")
        self.n = float(n)
        self.dt = float(dt)
        if not (math.isfinite(self.n) and self.n > 0.0):
            raise ValueError(f"n must be finite and positive, got {n!r}")
        if not (math.isfinite(self.dt) and self.dt > 0.0):
            raise ValueError(f"dt must be finite and positive, got {dt!r}")
        self.a = math.exp(-self.n * self.dt)
        self.reset()

    def reset(self) -> None:
        """Back to d_{−1} = 0 and no previous error."""
        self.d = np.zeros(3)
        self.e_prev: Array | None = None

    def step(self, e: ArrayLike) -> Array:
        """Tracking error e = θ_d − θ (3), rad → τ_PD (3), N·m."""
        e = as_vector(e, 3, "e")
        e_prev = e if self.e_prev is None else self.e_prev
        self.d = self.a * self.d + self.kd * self.n * (e - e_prev)
        self.e_prev = e
        return self.kp * e + self.d


def adaptive_gain(e: ArrayLike, e_m: ArrayLike = 1.0, k_t: ArrayLike = 0.3) -> Array:
    """Compensation gain λ = clip(1 − (1 − k_t)|e|/e_m, k_t, 1) per joint (eq. 35).

    e: tracking error (3), rad; e_m: error at which λ reaches k_t (scalar or 3, > 0);
    k_t: smallest gain (scalar or 3, in (0, 1]).
    """
    e = as_vector(e, 3, "e")
    e_m = as_per_joint(e_m, "e_m", positive=True)
    k_t = as_per_joint(k_t, "k_t", positive=True)
    if not np.all(k_t <= 1.0):
        raise ValueError(f"k_t must lie in (0, 1], got {k_t}")
    return np.clip(1.0 - (1.0 - k_t) * np.abs(e) / e_m, k_t, 1.0)
