"""Figures of an estimation over a log (``deltaest estimate``): the estimates, the error against a
ground truth, and the AKF's innovations with their consistency. Built on
``matplotlib.figure.Figure`` (no pyplot state); each function returns one figure.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure

from .consistency import LAGS, autocorrelation, chi2_bounds

if TYPE_CHECKING:
    from .estimation import EstimationResult

DPI = 150
STYLE: dict[str, dict[str, Any]] = {
    "akf": {"color": "tab:blue", "label": "AKF"},
    "lfdm": {"color": "tab:green", "label": "LFDM"},
    "amb": {"color": "tab:red", "label": "AMB"},
}
#: At most this many points per curve (a long log is decimated for drawing only).
MAX_POINTS = 20_000


def _every(n: int) -> int:
    return max(1, n // MAX_POINTS)


def estimates(res: EstimationResult) -> Figure:
    """ζ̂ per joint (rows) for every estimator, with the true ζ where the log has it."""
    fig = Figure(figsize=(10, 7), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    s = slice(None, None, _every(res.t.size))
    t = res.t - res.t[0]
    for j, ax in enumerate(axes):
        if res.zeta is not None:
            ax.plot(t[s], res.zeta[s, j], color="k", lw=1.2, label="true ζ")
        for name, z in res.estimates.items():
            ax.plot(t[s], z[s, j], lw=0.8, **STYLE[name])
        ax.set_ylabel(f"ζ̂{j + 1} [N m]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8, ncol=4)
    axes[-1].set_xlabel("time since the first sample [s]")
    fig.suptitle(f"Disturbance estimates: {Path(res.log.source).name}")
    return fig


def errors(res: EstimationResult) -> Figure:
    """ζ − ζ̂ per joint for every estimator (needs a ground truth)."""
    assert res.zeta is not None
    fig = Figure(figsize=(10, 7), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    s = slice(None, None, _every(res.t.size))
    t = res.t - res.t[0]
    for j, ax in enumerate(axes):
        for name, z in res.estimates.items():
            ax.plot(t[s], (res.zeta - z)[s, j], lw=0.8, **STYLE[name])
        ax.set_ylabel(f"ζ{j + 1} − ζ̂{j + 1} [N m]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8, ncol=3)
    axes[-1].set_xlabel("time since the first sample [s]")
    fig.suptitle("Estimation error against the ground truth")
    return fig


def consistency(res: EstimationResult, after: float = 0.0) -> Figure:
    """The AKF's innovations, its NIS against the χ²(6) bounds (and the NEES against χ²(3) with a
    ground truth), and the innovations' autocorrelation against ±1.96/√K."""
    keep = res.t >= res.t[0] + after
    t = (res.t - res.t[0])[keep]
    e = res.akf["innovation"][keep]
    nis = res.akf["nis"][keep]
    nees = res.akf.get("nees")
    s = slice(None, None, _every(t.size))
    fig = Figure(figsize=(11, 9), layout="constrained")
    axes = fig.subplots(4, 1)
    for j in range(3):
        axes[0].plot(t[s], e[s, j], lw=0.6, label=f"θ{j + 1} [rad]")
    axes[0].set_ylabel("innovation e (θ)")
    axes[0].legend(fontsize=8, ncol=3, loc="upper right")
    for j in range(3, 6):
        axes[1].plot(t[s], e[s, j], lw=0.6, label=f"θ̇{j - 2} [rad/s]")
    axes[1].set_ylabel("innovation e (θ̇)")
    axes[1].legend(fontsize=8, ncol=3, loc="upper right")
    ok = np.isfinite(nis)
    window = max(1, min(500, int(ok.sum()) // 20))
    smooth = np.convolve(np.where(ok, nis, 0), np.ones(window) / window, mode="same")
    axes[2].semilogy(t[s], np.maximum(nis[s], 1e-12), ".", ms=1, color="0.6", label="NIS")
    axes[2].semilogy(t[s], smooth[s], color="tab:blue", label=f"NIS, {window}-sample mean")
    lo, hi = chi2_bounds(6, 1)
    axes[2].axhspan(lo, hi, color="tab:green", alpha=0.12, label="95 % χ²(6)")
    axes[2].axhline(6, color="tab:green", lw=0.8)
    if nees is not None:
        ne = nees[keep]
        axes[2].semilogy(t[s], np.maximum(ne[s], 1e-12), ".", ms=1, color="tab:red", alpha=0.4,
                         label="NEES (ζ, χ²(3))")
    axes[2].set_ylabel("NIS / NEES")
    axes[2].set_xlabel("time since the first sample [s]")
    axes[2].legend(fontsize=8, ncol=4, loc="upper right")
    rho = autocorrelation(e[np.all(np.isfinite(e), axis=1)], LAGS)
    lags = np.arange(1, rho.shape[0] + 1)
    bound = 1.96 / np.sqrt(int(ok.sum()))
    names = ["θ1", "θ2", "θ3", "θ̇1", "θ̇2", "θ̇3"]
    for j in range(6):
        axes[3].plot(lags, rho[:, j], marker=".", lw=0.6, label=names[j])
    axes[3].axhspan(-bound, bound, color="tab:green", alpha=0.15, label="±1.96/√K")
    axes[3].set_xlabel("lag [samples]")
    axes[3].set_ylabel("autocorrelation")
    axes[3].legend(fontsize=8, ncol=7, loc="upper right")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle("AKF consistency: innovations, NIS, whiteness")
    return fig
