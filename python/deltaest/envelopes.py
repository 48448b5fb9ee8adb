"""Long curves in bounded memory, for the figures of an estimation (deltaest.log_figures): the
min, max, sum and count of each bin of 2^k consecutive samples, gathered chunk by chunk. Imports
no plotting library, so a pass over a long log does not load one before its figures are drawn.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

#: At most this many bins per curve: a longer log is drawn as the min/max envelope (and mean)
#: of each bin of 2^k consecutive samples, the smallest k that keeps the bins within this.
MAX_BINS = 2_000

class Envelope:
    """Samples of ``channels`` curves given in order, chunk by chunk, kept in bounded memory:
    per bin of ``width`` consecutive samples (a power of two, bins aligned on the sample count),
    the time of its first sample, the min, max, sum and count of the finite values. When the
    bins exceed 2·:data:`MAX_BINS`, neighbouring pairs merge and the width doubles; a curve of
    at most that many samples keeps every sample (width 1)."""

    def __init__(self, channels: int) -> None:
        self.width = 1
        self.samples = 0
        self.t = np.zeros(0)
        self.lo = np.zeros((0, channels))
        self.hi = np.zeros((0, channels))
        self.sum = np.zeros((0, channels))
        self.count = np.zeros((0, channels), dtype=np.int64)

    def add(self, t: np.ndarray, x: np.ndarray) -> None:
        """The next samples: times (m,) and values (m, channels)."""
        m = t.size
        if m == 0:
            return
        ids = (self.samples + np.arange(m)) // self.width
        self.samples += m
        self._merge(ids, t, x, x, np.where(np.isfinite(x), x, 0.0),
                    np.isfinite(x).astype(np.int64))
        while self.t.size > 2 * MAX_BINS:
            self.width *= 2
            kept = (self.t, self.lo, self.hi, self.sum, self.count)
            self.t = self.lo = self.hi = self.sum = self.count = np.zeros(0)
            self._merge(np.arange(kept[0].size) // 2, *kept)

    def _merge(self, ids: np.ndarray, t: np.ndarray, lo: np.ndarray, hi: np.ndarray,
               sums: np.ndarray, count: np.ndarray) -> None:
        """Reduce the rows of equal ``ids`` (consecutive, nondecreasing, the first possibly the
        id of the last bin held) into bins and append them."""
        starts = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1]])
        t_b = t[starts]
        lo_b = np.fmin.reduceat(lo, starts, axis=0)
        hi_b = np.fmax.reduceat(hi, starts, axis=0)
        sum_b = np.add.reduceat(sums, starts, axis=0)
        count_b = np.add.reduceat(count, starts, axis=0)
        if self.t.size and ids[0] == self.t.size - 1:  # the first joins the last bin held
            self.lo[-1] = np.fmin(self.lo[-1], lo_b[0])
            self.hi[-1] = np.fmax(self.hi[-1], hi_b[0])
            self.sum[-1] += sum_b[0]
            self.count[-1] += count_b[0]
            t_b, lo_b, hi_b, sum_b, count_b = t_b[1:], lo_b[1:], hi_b[1:], sum_b[1:], count_b[1:]
        self.t = np.concatenate([self.t, t_b])
        self.lo = np.vstack([self.lo, lo_b]) if self.lo.size else lo_b
        self.hi = np.vstack([self.hi, hi_b]) if self.hi.size else hi_b
        self.sum = np.vstack([self.sum, sum_b]) if self.sum.size else sum_b
        self.count = np.vstack([self.count, count_b]) if self.count.size else count_b

    def mean(self) -> np.ndarray:
        """The mean of each bin's finite values (NaN where it has none)."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return self.sum / self.count

class AkfData:
    """Envelopes of the AKF's innovations (6), NIS and NEES (or None) over t ≥ t_0 + after."""

    def __init__(self, nees: bool) -> None:
        self.innovation, self.nis = Envelope(6), Envelope(1)
        self.nees = Envelope(1) if nees else None


class FigureData:
    """What the figures of an estimation draw, gathered chunk by chunk in bounded memory: an
    :class:`Envelope` of each estimate, of the true ζ, of each squared error (ζ − ζ̂)², and
    (:class:`AkfData`) of the AKF's innovations, NIS and NEES over t ≥ t_0 + a for each a of
    ``afters``."""

    def __init__(self, estimators: Sequence[str], zeta: bool, akf: bool,
                 afters: Sequence[float] = (0.0,), dt: float = math.nan) -> None:
        self.dt = dt
        self.estimates = {name: Envelope(3) for name in estimators}
        self.zeta = Envelope(3) if zeta else None
        self.errors = {name: Envelope(3) for name in estimators} if zeta else {}
        self.akf = {float(a): AkfData(zeta) for a in afters} if akf else {}
        self.t_end = 0.0

    def add(self, part: Any, t0: float) -> None:
        """An :class:`~deltaest.streaming.EstimateChunk` (or anything with its ``t``,
        ``estimates``, ``zeta`` and ``akf``); ``t0`` the log's first time."""
        t = part.t - t0
        if t.size:
            self.t_end = float(t[-1])
        for name, z in part.estimates.items():
            self.estimates[name].add(t, z)
            if self.zeta is not None:
                self.errors[name].add(t, (part.zeta - z) ** 2)
        if self.zeta is not None:
            self.zeta.add(t, part.zeta)
        if part.akf:
            for after, env in self.akf.items():
                keep = t >= after
                env.innovation.add(t[keep], part.akf["innovation"][keep])
                env.nis.add(t[keep], part.akf["nis"][keep, None])
                if env.nees is not None and "nees" in part.akf:
                    env.nees.add(t[keep], part.akf["nees"][keep, None])
