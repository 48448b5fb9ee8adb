"""Figures of an estimation over a log (``deltaest estimate``): the estimates, the error against a
ground truth, and the AKF's innovations with their consistency. Built on
``matplotlib.figure.Figure`` (no pyplot state); each function returns one figure.

They are drawn from a :class:`~deltaest.envelopes.FigureData`, gathered chunk by chunk in
bounded memory: a curve of at most 2·:data:`~deltaest.envelopes.MAX_BINS` samples is drawn
sample by sample, a longer one as the min–max band
and the mean of each bin of 2^k samples (the figure's title says which), so that the figures of
an hour's log cost what those of a few seconds cost, and no spike is lost between drawn points.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from .consistency import chi2_bounds
from .envelopes import AkfData, Envelope, FigureData
from .plotting import (
    DPI,  # noqa: F401  (log_figures.DPI: the resolution to save at)
    JOINT_COLORS,
    estimator_style,
    fit_ylim,
    has_transient,
    legend_beside,
    window_mask,
)

#: The error figure: the RMS of ζ − ζ̂ over windows of at least this length (s).
ERROR_WINDOW = 0.02
#: A start transient, if any, is looked for over the first this many seconds (at most a
#: quarter of the log).
TRANSIENT_END = 0.5


def _curve(ax: Any, env: Envelope, j: int, **style: Any) -> None:
    """Channel ``j`` of ``env``: the samples themselves, or each bin's min–max band and mean."""
    if env.width == 1:
        ax.plot(env.t, env.lo[:, j], **style)
        return
    ax.fill_between(env.t, env.lo[:, j], env.hi[:, j], step="post", color=style.get("color"),
                    alpha=0.25, lw=0)
    ax.plot(env.t, env.mean()[:, j], drawstyle="steps-post", **style)


def _drawn(env: Envelope) -> str:
    """How a figure's curves are drawn, for its title."""
    if env.width == 1:
        return "every sample"
    return f"min–max band and mean of each {env.width} samples"


def _transient_end(t: np.ndarray) -> float:
    return min(TRANSIENT_END, 0.25 * float(t[-1] - t[0])) if t.size else 0.0


def estimates(data: FigureData, name: str) -> Figure:
    """ζ̂ per joint (rows) for every estimator, with the true ζ where the log has it; when the
    log starts with a transient the y-limits fit the samples after it (the peak is clipped and
    its size given in the panel's title)."""
    fig = Figure(figsize=(11, 7), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    names = list(data.estimates)
    first = next(iter(data.estimates.values()))
    t = first.t
    end = _transient_end(t)
    envs = ([data.zeta] if data.zeta is not None else []) + list(data.estimates.values())
    for j, ax in enumerate(axes):
        curves = [c for env in envs for c in (env.lo[:, j], env.hi[:, j])]
        if data.zeta is not None:
            _curve(ax, data.zeta, j, color="k", lw=1.2, label="true ζ")
        for est, env in data.estimates.items():
            _curve(ax, env, j, lw=0.8, **estimator_style(est, names))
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
    axes[-1].set_xlim(0.0, data.t_end)
    legend_beside(axes[0])
    axes[-1].set_xlabel("time since the first sample [s]")
    fig.suptitle(
        f"Disturbance estimates ({_drawn(first)}): {name}"
        + ("   (their error ζ − ζ̂ on a log scale: error.png)" if data.zeta is not None else "")
    )
    return fig


def errors(data: FigureData, name: str, mse: Mapping[str, np.ndarray]) -> Figure:
    """ζ − ζ̂ per joint for every estimator (needs a ground truth), as its RMS over consecutive
    windows of at least :data:`ERROR_WINDOW` (whole bins of the envelope) on a log axis, with
    each estimator's MSE over every sample (eq. 38) in the legend."""
    assert data.zeta is not None
    fig = Figure(figsize=(11, 7), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    names = list(data.errors)
    first = next(iter(data.errors.values()))
    dt = data.dt if math.isfinite(data.dt) else 1.0
    group = max(1, math.ceil(ERROR_WINDOW / (first.width * dt) - 1e-9))
    starts = np.arange(0, first.t.size, group)
    for j, ax in enumerate(axes):
        for est, env in data.errors.items():
            style = estimator_style(est, names)
            total = np.add.reduceat(env.sum[:, j], starts) if starts.size else np.zeros(0)
            count = np.add.reduceat(env.count[:, j], starts) if starts.size else np.zeros(0)
            with np.errstate(invalid="ignore", divide="ignore"):
                rms = np.sqrt(total / count)
            ax.semilogy(env.t[starts], rms, lw=0.9, drawstyle="steps-post", color=style["color"],
                        label=f"{style['label']}: MSE {float(mse[est][j]):.2e}")
        ax.set_xlim(0.0, data.t_end)
        ax.grid(alpha=0.3)
        ax.set_ylabel(f"RMS of ζ{j + 1} − ζ̂{j + 1} [N m]")
        legend_beside(ax, title="MSE, whole log [(N m)²]", title_fontsize=8)
    axes[-1].set_xlabel("time since the first sample [s]")
    fig.suptitle(
        "Estimation error against the ground truth: RMS over windows of "
        f"{group * first.width} samples ({1e3 * group * first.width * dt:.3g} ms; log scale), "
        f"{name}"
    )
    return fig


def consistency(data: AkfData, rho: np.ndarray, samples: int) -> Figure:
    """The AKF's innovations, its NIS against the χ²(6) bounds (and the NEES against χ²(3) with a
    ground truth), and the innovations' autocorrelation ``rho`` (lags, 6) over ``samples``
    samples against ±1.96/√K."""
    fig = Figure(figsize=(11, 9), layout="constrained")
    axes = fig.subplots(4, 1)
    e = data.innovation
    for j in range(3):
        _curve(axes[0], e, j, lw=0.6, color=JOINT_COLORS[j], label=f"θ{j + 1} [rad]")
    axes[0].set_ylabel("innovation e (θ)")
    legend_beside(axes[0])
    for j in range(3, 6):
        _curve(axes[1], e, j, lw=0.6, color=JOINT_COLORS[j - 3], label=f"θ̇{j - 2} [rad/s]")
    axes[1].set_ylabel("innovation e (θ̇)")
    legend_beside(axes[1])
    nis = data.nis
    if nis.width == 1:
        axes[2].semilogy(nis.t, np.maximum(nis.lo[:, 0], 1e-12), ".", ms=1, color="0.6",
                         label="NIS")
    else:
        axes[2].fill_between(nis.t, np.maximum(nis.lo[:, 0], 1e-12), nis.hi[:, 0], step="post",
                             color="0.6", alpha=0.4, lw=0, label=f"NIS, min–max of {nis.width}")
        axes[2].semilogy(nis.t, nis.mean()[:, 0], drawstyle="steps-post", color="tab:blue",
                         label=f"NIS, mean of {nis.width}")
    axes[2].set_yscale("log")
    lo, hi = chi2_bounds(6, 1)
    axes[2].axhspan(lo, hi, color="tab:green", alpha=0.12, label="95 % χ²(6)")
    axes[2].axhline(6, color="tab:green", lw=0.8)
    if data.nees is not None and data.nees.t.size:
        ne = data.nees
        if ne.width == 1:
            axes[2].semilogy(ne.t, np.maximum(ne.lo[:, 0], 1e-12), ".", ms=1, color="tab:red",
                             alpha=0.4, label="NEES (ζ, χ²(3))")
        else:
            axes[2].semilogy(ne.t, ne.mean()[:, 0], drawstyle="steps-post", color="tab:red",
                             label=f"NEES (ζ, χ²(3)), mean of {ne.width}")
    axes[2].set_ylabel("NIS / NEES")
    axes[2].set_xlabel("time since the first sample [s]")
    legend_beside(axes[2])
    lags = np.arange(1, rho.shape[0] + 1)
    bound = 1.96 / np.sqrt(samples)
    names = ["θ1", "θ2", "θ3", "θ̇1", "θ̇2", "θ̇3"]
    for j in range(6):
        axes[3].plot(lags, rho[:, j], marker=".", lw=0.6, label=names[j])
    axes[3].axhspan(-bound, bound, color="tab:green", alpha=0.15, label="±1.96/√K")
    axes[3].set_xlabel("lag [samples]")
    axes[3].set_ylabel("autocorrelation")
    legend_beside(axes[3])
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(f"AKF consistency: innovations, NIS, whiteness ({_drawn(e)})")
    return fig


def figures(
    data: FigureData, name: str, mse: Mapping[str, np.ndarray] | None,
    autocorrelation: tuple[np.ndarray, int] | None, after: float = 0.0,
) -> dict[str, Figure]:
    """File name → figure: estimates.png, error.png (with a ground truth and its ``mse``),
    consistency.png (with the AKF: its (ρ, K) and data over t ≥ t_0 + ``after``)."""
    out = {"estimates.png": estimates(data, name)}
    if data.zeta is not None and mse is not None:
        out["error.png"] = errors(data, name, mse)
    if data.akf and autocorrelation is not None:
        out["consistency.png"] = consistency(data.akf[float(after)], *autocorrelation)
    return out
