"""Figures of an estimation over a log (``deltaest estimate``): the estimates, the error against a
ground truth, and the AKF's innovations with their consistency. Built on
``matplotlib.figure.Figure`` (no pyplot state); each function returns one figure.

They are drawn from a :class:`FigureData`, gathered chunk by chunk in bounded memory: a curve of
at most 2·:data:`MAX_BINS` samples is drawn sample by sample, a longer one as the min–max band
and the mean of each bin of 2^k samples (the figure's title says which), so that the figures of
an hour's log cost what those of a few seconds cost, and no spike is lost between drawn points.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from .consistency import chi2_bounds
from .plotting import (
    DPI,  # noqa: F401  (log_figures.DPI: the resolution to save at)
    JOINT_COLORS,
    estimator_style,
    fit_ylim,
    has_transient,
    legend_beside,
    window_mask,
)

#: At most this many bins per curve: a longer log is drawn as the min/max envelope (and mean)
#: of each bin of 2^k consecutive samples, the smallest k that keeps the bins within this.
MAX_BINS = 2_000
#: The error figure: the RMS of ζ − ζ̂ over windows of at least this length (s).
ERROR_WINDOW = 0.02
#: A start transient, if any, is looked for over the first this many seconds (at most a
#: quarter of the log).
TRANSIENT_END = 0.5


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
