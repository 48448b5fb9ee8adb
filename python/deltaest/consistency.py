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

from typing import Any

import numpy as np

#: Two-sided probability of the bounds.
CONFIDENCE = 0.95
#: Lags of the whiteness test.
LAGS = 50


def chi2_bounds(dof: int, samples: int = 1, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Bounds of the average of ``samples`` independent χ²(dof) values: χ²(dof·samples)/samples
    quantiles at (1 ∓ confidence)/2."""
    from scipy import stats  # here, not at import: scipy.stats costs ~0.7 s to import

    k = dof * samples
    lo, hi = stats.chi2.ppf([(1 - confidence) / 2, (1 + confidence) / 2], k)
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
    k = int(nis.size)
    lo, hi = chi2_bounds(dof, k)
    per_lo, per_hi = chi2_bounds(dof, 1)
    mean = float(np.mean(nis))
    return {
        "dof": dof,
        "samples": k,
        "mean": mean,
        "expected": float(dof),
        "mean_bounds": [lo, hi],
        "mean_within_bounds": bool(lo <= mean <= hi),
        "sample_bounds": [per_lo, per_hi],
        "fraction_outside": float(np.mean((nis < per_lo) | (nis > per_hi))),
        "expected_fraction_outside": 1 - CONFIDENCE,
    }


def consistency(
    innovation: np.ndarray,
    nis: np.ndarray,
    nees: np.ndarray | None = None,
    nees_dof: int | None = None,
    *,
    lags: int = LAGS,
    names: tuple[str, ...] = ("theta1", "theta2", "theta3", "dtheta1", "dtheta2", "dtheta3"),
) -> dict[str, Any]:
    """The report of the module docstring from per-sample innovations (K, 6), NIS (K,) and
    optionally NEES (K,) of ``nees_dof`` degrees of freedom. Samples with a NaN (dropped) are
    left out. Returns a JSON-ready dict."""
    ok = np.isfinite(nis) & np.all(np.isfinite(innovation), axis=1)
    e = innovation[ok]
    if e.shape[0] < 3:
        raise ValueError("consistency needs at least three samples with an innovation")
    rho = autocorrelation(e, lags)
    bound = 1.96 / np.sqrt(e.shape[0])
    out: dict[str, Any] = {
        "nis": _nis_report(nis[ok], innovation.shape[1]),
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
    if nees is not None and nees_dof:
        good = np.isfinite(nees)
        out["nees"] = _nis_report(nees[good], nees_dof)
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
