"""Figures of an estimation over a log (``deltaest estimate``): the estimates, the error against a
ground truth, and the AKF's innovations with their consistency. Built on
``matplotlib.figure.Figure`` (no pyplot state); each function returns one figure.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

from .consistency import LAGS, autocorrelation, chi2_bounds
from .plotting import (
    DPI,  # noqa: F401  (log_figures.DPI: the resolution to save at)
    error_panel,
    estimator_style,
    fit_ylim,
    has_transient,
    legend_beside,
    window_mask,
)

if TYPE_CHECKING:
    from .estimation import EstimationResult

#: At most this many points per curve (a long log is decimated for drawing only).
MAX_POINTS = 20_000
#: The error figure: the RMS of ζ − ζ̂ over windows of this length (s).
ERROR_WINDOW = 0.02
#: A start transient, if any, is looked for over the first this many seconds (at most a
#: quarter of the log).
TRANSIENT_END = 0.5


def _every(n: int) -> int:
    return max(1, n // MAX_POINTS)


def _transient_end(t: np.ndarray) -> float:
    return min(TRANSIENT_END, 0.25 * float(t[-1] - t[0])) if t.size else 0.0


def estimates(res: EstimationResult) -> Figure:
    """ζ̂ per joint (rows) for every estimator, with the true ζ where the log has it; when the
    log starts with a transient the y-limits fit the samples after it (the peak is clipped and
    its size given in the panel's title)."""
    fig = Figure(figsize=(11, 7), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    s = slice(None, None, _every(res.t.size))
    t = res.t - res.t[0]
    names = list(res.estimates)
    end = _transient_end(t)
    for j, ax in enumerate(axes):
        curves = [z[:, j] for z in res.estimates.values()]
        if res.zeta is not None:
            curves.insert(0, res.zeta[:, j])
            ax.plot(t[s], res.zeta[s, j], color="k", lw=1.2, label="true ζ")
        for name, z in res.estimates.items():
            ax.plot(t[s], z[s, j], lw=0.8, **estimator_style(name, names))
        ax.set_ylabel(f"ζ̂{j + 1} [N m]")
        ax.grid(alpha=0.3)
        if has_transient(t, curves, end):
            fit_ylim(ax, curves, window_mask(t, end))
            top = max(float(np.nanmax(c)) for c in curves)
            bottom = min(float(np.nanmin(c)) for c in curves)
            ax.set_title(
                f"joint {j + 1}: scaled to t ≥ {end:g} s; the start goes from "
                f"{bottom:.3g} to {top:.3g} N m", loc="left", fontsize=9,
            )
        else:
            fit_ylim(ax, curves)
    axes[-1].set_xlim(0.0, float(t[-1]))
    legend_beside(axes[0])
    axes[-1].set_xlabel("time since the first sample [s]")
    fig.suptitle(
        f"Disturbance estimates: {Path(res.log.source).name}"
        + ("   (their error ζ − ζ̂ on a log scale: error.png)" if res.zeta is not None else "")
    )
    return fig


def errors(res: EstimationResult) -> Figure:
    """ζ − ζ̂ per joint for every estimator (needs a ground truth), as its RMS over
    :data:`ERROR_WINDOW` on a log axis, with each estimator's MSE in the legend."""
    assert res.zeta is not None
    fig = Figure(figsize=(11, 7), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    t = res.t - res.t[0]
    for j, ax in enumerate(axes):
        error_panel(ax, t, res.zeta[:, j], {n: z[:, j] for n, z in res.estimates.items()},
                    ERROR_WINDOW)
        ax.set_ylabel(f"RMS of ζ{j + 1} − ζ̂{j + 1} [N m]")
        legend_beside(ax, title="MSE, whole log [(N m)²]", title_fontsize=8)
    axes[-1].set_xlabel("time since the first sample [s]")
    fig.suptitle(
        f"Estimation error against the ground truth: RMS over {1e3 * ERROR_WINDOW:g} ms windows "
        f"(log scale), {Path(res.log.source).name}"
    )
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
    legend_beside(axes[0])
    for j in range(3, 6):
        axes[1].plot(t[s], e[s, j], lw=0.6, label=f"θ̇{j - 2} [rad/s]")
    axes[1].set_ylabel("innovation e (θ̇)")
    legend_beside(axes[1])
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
    legend_beside(axes[2])
    rho = autocorrelation(e[np.all(np.isfinite(e), axis=1)], LAGS)
    lags = np.arange(1, rho.shape[0] + 1)
    bound = 1.96 / np.sqrt(int(ok.sum()))
    names = ["θ1", "θ2", "θ3", "θ̇1", "θ̇2", "θ̇3"]
    for j in range(6):
        axes[3].plot(lags, rho[:, j], marker=".", lw=0.6, label=names[j])
    axes[3].axhspan(-bound, bound, color="tab:green", alpha=0.15, label="±1.96/√K")
    axes[3].set_xlabel("lag [samples]")
    axes[3].set_ylabel("autocorrelation")
    legend_beside(axes[3])
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle("AKF consistency: innovations, NIS, whiteness")
    return fig
