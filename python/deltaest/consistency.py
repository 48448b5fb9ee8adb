"""Filter consistency of the AKF (docs/logs.md, "Filter consistency").

* NIS, the normalised innovation squared e_kᵀ S_k⁻¹ e_k with S_k = H P⁻_k Hᵀ + R(k−1), χ²(6)
  per sample for a consistent filter: its time average against the two-sided χ² bounds, and the
  fraction of samples outside the per-sample bounds.
* Whiteness: the normalised autocorrelation of each innovation channel at lags 1..L against
  ±1.96/√K (K samples); a consistent filter's innovations are white.
* NEES, (x − x̂)ᵀ P⁻¹ (x − x̂) over the state entries whose truth is known (simulation), χ²(dof).

An R adapted from the innovations (eqs. 13–15) pulls the NIS towards its expected value by
construction, so a NIS near 6 says little about the adaptive filter; the NEES, which compares
with the truth, is the independent check.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .errors import Error

#: Two-sided probability of the bounds.
CONFIDENCE = 0.95
#: Lags of the whiteness test.
LAGS = 50
#: The innovation channels.
NAMES = ("theta1", "theta2", "theta3", "dtheta1", "dtheta2", "dtheta3")


def chi2_bounds(dof: int, samples: int = 1, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Bounds of the average of ``samples`` independent χ²(dof) values: χ²(dof·samples)/samples
    quantiles at (1 ∓ confidence)/2."""
    # χ²(k)'s quantile function, 2 P⁻¹(k/2, p) (P the regularised lower incomplete gamma
    # function), as scipy.stats.chi2.ppf computes it; scipy.special, not scipy.stats, which
    # costs ~0.7 s and ~65 MB to import
    from scipy.special import gammaincinv

    k = dof * samples
    lo, hi = (2 * gammaincinv(k / 2, p) for p in ((1 - confidence) / 2, (1 + confidence) / 2))
    return float(lo) / samples, float(hi) / samples


def autocorrelation(x: np.ndarray, lags: int = LAGS) -> np.ndarray:
    """ρ(l) = Σ x̃_k x̃_(k+l) / Σ x̃_k², l = 1..lags, x̃ = x − mean(x), per column of x (K, m);
    returns (lags, m)."""
    x = np.asarray(x, dtype=np.float64)
    x = x - x.mean(axis=0)
    denom = np.sum(x * x, axis=0)
    lags = min(lags, x.shape[0] - 1)
    rho = np.empty((lags, x.shape[1]))
    for lag in range(1, lags + 1):
        rho[lag - 1] = np.sum(x[:-lag] * x[lag:], axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return rho / denom


def _nis_report(nis: np.ndarray, dof: int) -> dict[str, Any]:
    per_lo, per_hi = chi2_bounds(dof, 1)
    return _mean_report(float(np.mean(nis)), int(nis.size),
                        float(np.mean((nis < per_lo) | (nis > per_hi))), dof)


def _mean_report(mean: float, k: int, fraction_outside: float, dof: int) -> dict[str, Any]:
    """The report of ``k`` values of χ²(dof): their mean and the fraction outside the
    per-sample bounds."""
    lo, hi = chi2_bounds(dof, k)
    per_lo, per_hi = chi2_bounds(dof, 1)
    return {
        "dof": dof,
        "samples": k,
        "mean": mean,
        "expected": float(dof),
        "mean_bounds": [lo, hi],
        "mean_within_bounds": bool(lo <= mean <= hi),
        "sample_bounds": [per_lo, per_hi],
        "fraction_outside": fraction_outside,
        "expected_fraction_outside": 1 - CONFIDENCE,
    }


def consistency(
    innovation: np.ndarray,
    nis: np.ndarray,
    nees: np.ndarray | None = None,
    nees_dof: int | None = None,
    *,
    lags: int = LAGS,
    names: Sequence[str] = NAMES,
) -> dict[str, Any]:
    """The report of the module docstring from per-sample innovations (K, 6), NIS (K,) and
    optionally NEES (K,) of ``nees_dof`` degrees of freedom. Samples with a NaN (dropped) are
    left out. Returns a JSON-ready dict."""
    ok = np.isfinite(nis) & np.all(np.isfinite(innovation), axis=1)
    e = innovation[ok]
    if e.shape[0] < 3:
        raise Error("consistency needs at least three samples with an innovation")
    out = _report(_nis_report(nis[ok], innovation.shape[1]), autocorrelation(e, lags),
                  e.shape[0], names)
    if nees is not None and nees_dof:
        good = np.isfinite(nees)
        out["nees"] = _nis_report(nees[good], nees_dof)
    return out



def _report(nis: dict[str, Any], rho: np.ndarray, k: int, names: Sequence[str]) -> dict[str, Any]:
    bound = 1.96 / np.sqrt(k)
    return {
        "nis": nis,
        "whiteness": {
            "lags": int(rho.shape[0]),
            "bound": float(bound),
            "fraction_outside": {
                n: float(np.mean(np.abs(rho[:, j]) > bound)) for j, n in enumerate(names)
            },
            "lag1": {n: float(rho[0, j]) for j, n in enumerate(names)},
            "expected_fraction_outside": 1 - CONFIDENCE,
        },
    }


#: Samples per block of :class:`OnlineConsistency`'s sums.
BLOCK = 65_536


class _Blocks:
    """Rows given in chunks of any size, handed on in blocks of exactly :data:`BLOCK` rows (the
    last one shorter): sums formed per block do not depend on the chunking."""

    def __init__(self, use: Any) -> None:
        self._use = use
        self._pending: list[np.ndarray] = []
        self._count = 0

    def add(self, rows: np.ndarray) -> None:
        if rows.shape[0] == 0:
            return
        self._pending.append(rows)
        self._count += rows.shape[0]
        if self._count >= BLOCK:
            data = np.concatenate(self._pending)
            full = (data.shape[0] // BLOCK) * BLOCK
            for start in range(0, full, BLOCK):
                self._use(data[start:start + BLOCK])
            self._pending = [data[full:]] if full < data.shape[0] else []
            self._count = data.shape[0] - full

    def finish(self) -> None:
        if self._count:
            self._use(np.concatenate(self._pending))
        self._pending, self._count = [], 0


class _ChiSquare:
    """Count, sum and the count outside the per-sample bounds of χ²(dof) values, in blocks."""

    def __init__(self, dof: int) -> None:
        self.dof = dof
        self.lo, self.hi = chi2_bounds(dof, 1)
        self.k = self.outside = 0
        self.total = 0.0
        self.blocks = _Blocks(self._block)

    def _block(self, v: np.ndarray) -> None:
        self.k += v.size
        self.total += float(np.sum(v))
        self.outside += int(np.count_nonzero((v < self.lo) | (v > self.hi)))

    def report(self) -> dict[str, Any] | None:
        """The report of :func:`_mean_report`, or None without a value."""
        self.blocks.finish()
        if self.k == 0:
            return None
        return _mean_report(self.total / self.k, self.k, self.outside / self.k, self.dof)


class OnlineConsistency:
    """The report of :func:`consistency` from innovations, NIS and NEES given chunk by chunk, in
    order, in bounded memory (a block of samples and the last ``lags`` of them).

    The autocorrelation is formed from running sums: with y = e − c (c the mean of the first
    block, which keeps the sums small), Σ y_k y_(k+l) over the lags, Σ y, Σ y², and the first and
    last ``lags`` samples, ρ(l) = [Σ y_k y_(k+l) − m (2T − first_l − last_l) + (K − l) m²] /
    (Σ y² − K m²), m = T/K, T = Σ y, first_l and last_l the sums of the first and last l
    samples. The sums run over fixed blocks of :data:`BLOCK` samples, so the report does not
    depend on the chunking, bit for bit; it equals the whole-array :func:`consistency` to
    rounding (about 1e-12 in ρ; tested)."""

    def __init__(self, nees_dof: int | None = None, *, lags: int = LAGS,
                 names: Sequence[str] = NAMES) -> None:
        self.lags, self.names = lags, tuple(names)
        m = len(self.names)
        self._nis = _ChiSquare(m)
        self._nees = None if not nees_dof else _ChiSquare(nees_dof)
        self._e = _Blocks(self._block)
        self._k = 0
        self._shift: np.ndarray | None = None
        self._sum = np.zeros(m)
        self._squares = np.zeros(m)
        self._lagged = np.zeros((lags, m))
        self._head = np.zeros((0, m))
        self._tail = np.zeros((0, m))

    def add(self, innovation: np.ndarray, nis: np.ndarray, nees: np.ndarray | None = None) -> None:
        """The next samples (K, m), (K,), (K,); those with a NaN (dropped) are left out, as
        :func:`consistency` leaves them out."""
        ok = np.isfinite(nis) & np.all(np.isfinite(innovation), axis=1)
        self._e.add(innovation[ok])
        self._nis.blocks.add(nis[ok])
        if self._nees is not None and nees is not None:
            self._nees.blocks.add(nees[np.isfinite(nees)])

    def _block(self, e: np.ndarray) -> None:
        if self._shift is None:
            self._shift = e.mean(axis=0)
        y = e - self._shift
        b, p = y.shape[0], self._tail.shape[0]
        ext = np.concatenate([self._tail, y])
        for lag in range(1, self.lags + 1):
            start = max(0, lag - p)  # the first sample of the block with a partner lag before
            if start < b:
                self._lagged[lag - 1] += np.sum(ext[p - lag + start:p - lag + b] * y[start:],
                                                axis=0)
        self._sum += np.sum(y, axis=0)
        self._squares += np.sum(y * y, axis=0)
        self._k += b
        if self._head.shape[0] < self.lags:
            self._head = np.concatenate([self._head, y[:self.lags - self._head.shape[0]]])
        self._tail = ext[-self.lags:]

    def autocorrelation(self) -> np.ndarray:
        """ρ(l), l = 1..min(lags, K − 1), per channel: (lags, m)."""
        self._e.finish()
        k = self._k
        lags = min(self.lags, k - 1)
        m = self._sum / k
        rho = np.empty((lags, self._sum.size))
        for lag in range(1, lags + 1):
            first = np.sum(self._head[:lag], axis=0)
            last = np.sum(self._tail[self._tail.shape[0] - lag:], axis=0)
            rho[lag - 1] = (self._lagged[lag - 1] - m * (2 * self._sum - first - last)
                            + (k - lag) * m * m)
        with np.errstate(invalid="ignore", divide="ignore"):
            return rho / (self._squares - k * m * m)

    def report(self) -> dict[str, Any]:
        """The JSON-ready report of :func:`consistency`."""
        self._e.finish()
        if self._k < 3:
            raise Error("consistency needs at least three samples with an innovation")
        nis = self._nis.report()
        assert nis is not None
        out = _report(nis, self.autocorrelation(), self._k, self.names)
        if self._nees is not None:
            nees = self._nees.report()
            if nees is not None:
                out["nees"] = nees
        return out


def summary_lines(report: dict[str, Any]) -> list[str]:
    """A few lines for a terminal."""
    nis = report["nis"]
    lo, hi = nis["mean_bounds"]
    lines = [
        (
            f"NIS mean {nis['mean']:.3g} (expected {nis['expected']:g}, 95 % bounds"
            f" {lo:.3g}..{hi:.3g}); {100 * nis['fraction_outside']:.1f} % of samples outside"
            f" {nis['sample_bounds'][0]:.3g}..{nis['sample_bounds'][1]:.3g} (expected 5 %)"
        )
    ]
    w = report["whiteness"]
    worst = max(w["fraction_outside"].items(), key=lambda kv: kv[1])
    lines.append(
        f"innovation whiteness: autocorrelation outside ±{w['bound']:.2g} at up to"
        f" {100 * worst[1]:.0f} % of {w['lags']} lags ({worst[0]}; expected 5 %)"
    )
    if "nees" in report:
        ne = report["nees"]
        lo, hi = ne["mean_bounds"]
        lines.append(
            f"NEES mean {ne['mean']:.3g} over {ne['dof']} known states (expected"
            f" {ne['expected']:g}, 95 % bounds {lo:.3g}..{hi:.3g})"
        )
    return lines
