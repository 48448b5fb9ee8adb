"""Figures of one run or of the paper's set (matplotlib's Agg renderer: no screen needed).

Every function returns a ``matplotlib.figure.Figure`` (built directly, not with pyplot: no
global state and no GUI backend); save it with ``fig.savefig(path, dpi=DPI)``. Titles name the
paper figure a plot corresponds to; axes carry units (rad, N·m, s).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..plotting import (
    BACKGROUND,
    DPI,  # noqa: F401  (figures.DPI: the resolution to save at)
    JOINT_COLORS,
    JOINT_LINES,
    JOINT_MARKERS,
    error_panel,
    estimator_style,
    fit_ylim,
    has_transient,
    legend_beside,
    scenario_line,
    window_mask,
)
from ..plotting import label as estimator_label
from ..simulation import SimulationResult
from .data import PAPER
from .metrics import Windows

#: Estimation error panels: the RMS of ζ − ζ̂ over windows of this length (s).
ERROR_WINDOW = 0.02
#: The zoom panels of the estimates figure: the first this many seconds (Figure 5 b, d, f).
ZOOM = (0.0, 0.5)


def duration_of(result: SimulationResult) -> float:
    """The run's length (s): the last sample's time plus one sample."""
    t = result.t
    return float(t[-1] + (t[1] - t[0])) if t.size > 1 else float(t[-1]) if t.size else 0.0


def windows_of(result: SimulationResult) -> Windows:
    """The metric windows (docs/results.md, Definitions) for the run's length."""
    return Windows.for_duration(duration_of(result))


def estimates_of(result: SimulationResult) -> dict[str, np.ndarray]:
    """Every estimate the result holds (``zeta_hat_<name>``), by name, in the result's order:
    the figures draw whatever estimators a run has."""
    prefix = "zeta_hat_"
    return {
        k[len(prefix) :]: v
        for k, v in vars(result).items()
        if k.startswith(prefix) and v is not None  # None: a baseline the loop did not run
    }


def scenario_title(result: SimulationResult) -> str:
    """The run's scenario in one line: trajectory, duration, seed, compensation."""
    return scenario_line(result.scenario.resolved().to_dict())


def _rms(x: np.ndarray, mask: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x[mask]))))


def tracking(
    result: SimulationResult,
    title: str,
    reference: SimulationResult | None = None,
    reference_label: str = "PD alone",
    label: str = "this run",
) -> Figure:
    """Tracking error θ_d − θ per joint (rows, mrad) and the platform position error |p_d − p|
    (last row, mm), over the whole run and, when the run has a start transient, after it
    (t ≥ the steady window of the tables).

    The y-limits fit ``result``; ``reference`` (e.g. the PD-alone run) is drawn in light grey
    behind it and clipped by those limits. The legends, beside the rows, give the RMS over the
    whole run and over the steady window (the numbers of the tracking tables).
    """
    t = result.t
    steady = windows_of(result).steady_after
    err = 1e3 * result.tracking_error()
    pos = 1e3 * np.linalg.norm(result.p_d - result.p, axis=1)
    rows = [err[:, j] for j in range(3)] + [pos]
    ref_rows: list[np.ndarray | None] = [None] * 4
    if reference is not None:
        ref_err = 1e3 * reference.tracking_error()
        ref_pos = 1e3 * np.linalg.norm(reference.p_d - reference.p, axis=1)
        ref_rows = [ref_err[:, j] for j in range(3)] + [ref_pos]
    split = has_transient(t, rows, steady)
    starts = (0.0, steady) if split else (0.0,)
    fig = Figure(figsize=(15 if split else 11, 9), layout="constrained")
    axes = np.atleast_2d(fig.subplots(4, len(starts), sharex="col", squeeze=False))
    whole, late = window_mask(t), window_mask(t, steady)
    rms_head = f"RMS: whole run / t ≥ {steady:g} s"
    for r, (curve, ref) in enumerate(zip(rows, ref_rows, strict=True)):
        color = JOINT_COLORS[r] if r < 3 else "k"
        what = f"joint {r + 1}" if r < 3 else "platform"
        unit = "mrad" if r < 3 else "mm"
        handles = []
        for col, x0 in enumerate(starts):
            ax = axes[r, col]
            mask = window_mask(t, x0)
            if ref is not None:
                (ref_line,) = ax.plot(t, ref, color=BACKGROUND, lw=1.0, zorder=1)
            (line,) = ax.plot(t, curve, color=color, lw=1.0, zorder=3)
            if r < 3:
                ax.axhline(0.0, color="k", lw=0.5, zorder=2)
            ax.set_xlim(x0, t[-1])
            lo, hi = fit_ylim(ax, [curve], mask)
            ax.set_ylabel(rf"$e_{r + 1}$ [mrad]" if r < 3 else r"$|p_d - p|$ [mm]")
            ax.grid(alpha=0.3)
            clipped = ref is not None and bool(np.any((ref[mask] < lo) | (ref[mask] > hi)))
            if col == len(starts) - 1:
                line.set_label(
                    f"{label}, {what}\n{_rms(curve, whole):.2f} / {_rms(curve, late):.2f} {unit}"
                )
                handles.append(line)
                if ref is not None:
                    ref_line.set_label(
                        f"{reference_label}{' (clipped)' if clipped else ''}\n"
                        f"{_rms(ref, whole):.2f} / {_rms(ref, late):.2f} {unit}"
                    )
                    handles.append(ref_line)
        legend_beside(axes[r, -1], handles, title=rms_head, title_fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    axes[0, 0].set_title("whole run")
    if split:
        axes[0, 1].set_title(f"after the start transient (t ≥ {steady:g} s)")
    fig.suptitle(f"{title}   ($e = \\theta_d - \\theta$)\n{scenario_title(result)}")
    return fig


def _clipped(curves: Sequence[np.ndarray], lo: float, hi: float) -> str:
    """How far the curves go beyond (lo, hi), e.g. "start peak to 6.04 N·m clipped", or ""."""
    top = max(float(np.nanmax(c)) for c in curves)
    bottom = min(float(np.nanmin(c)) for c in curves)
    parts = ([f"{top:.3g}"] if top > hi else []) + ([f"{bottom:.3g}"] if bottom < lo else [])
    return f"start peak to {' and '.join(parts)} N·m clipped" if parts else ""


def estimates(
    result: SimulationResult, title: str, zoom: tuple[float, float] = ZOOM
) -> Figure:
    """ζ and every estimate per joint (rows): the whole run (a, c, e), a zoom on its start
    (b, d, f) and the estimation error (g, h, i), as the RMS of ζ − ζ̂ over
    :data:`ERROR_WINDOW` on a log axis, so that estimators far apart in MSE stay apart.

    When the run has a start transient, the whole-run panels are scaled to the samples after it
    (t ≥ the tables' transient end) and say how far the start peak goes; the zoom panels' limits
    fit every curve in the zoom window. The legends beside the rows give each estimator's MSE
    over the whole run (eq. 38, the number of Table 5).
    """
    t = result.t
    est = estimates_of(result)
    names = list(est)
    zoom = (zoom[0], min(zoom[1], float(t[-1])))
    transient_end = windows_of(result).transient_end
    split = has_transient(t, [result.zeta[:, j] for j in range(3)], transient_end)
    fig = Figure(figsize=(17, 9.5), layout="constrained")
    axes = fig.subplots(3, 3)
    letters = "abcdef"
    for j in range(3):
        curves = [result.zeta[:, j], *(z[:, j] for z in est.values())]
        handles = []
        for col in range(2):
            ax = axes[j, col]
            (truth,) = ax.plot(t, result.zeta[:, j], color="k", lw=2.0, label=r"true $\zeta$")
            for name, z in est.items():
                ax.plot(t, z[:, j], lw=0.9, **estimator_style(name, names))
            ax.set_ylabel(rf"$\zeta_{j + 1}$ [N·m]")
            ax.set_xlabel("t [s]")
            ax.grid(alpha=0.3)
            if col:
                ax.set_xlim(*zoom)
                fit_ylim(ax, curves, window_mask(t, *zoom))
                kind = f"first {zoom[1] - zoom[0]:g} s"
            else:
                ax.set_xlim(0.0, t[-1])
                if split:
                    lo, hi = fit_ylim(ax, curves, window_mask(t, transient_end))
                    kind = f"whole run, scaled to t ≥ {transient_end:g} s"
                    note = _clipped(curves, lo, hi)
                    if note:
                        kind += f"\n({note}: see {letters[2 * j + 1]})"
                else:
                    fit_ylim(ax, curves)
                    kind = "whole run"
            ax.set_title(
                f"{letters[2 * j + col]}) " + rf"$\zeta_{j + 1}$ and $\hat\zeta_{j + 1}$, {kind}",
                loc="left",
                fontsize=10,
            )
        handles.append(truth)
        ax = axes[j, 2]
        handles += error_panel(
            ax, t, result.zeta[:, j], {n: z[:, j] for n, z in est.items()}, ERROR_WINDOW
        )
        ax.set_ylabel(rf"RMS of $\zeta_{j + 1} - \hat\zeta_{j + 1}$ [N·m]")
        ax.set_xlabel("t [s]")
        ax.set_title(
            f"{'ghi'[j]}) error " + rf"$\zeta_{j + 1} - \hat\zeta_{j + 1}$, "
            f"RMS over {1e3 * ERROR_WINDOW:g} ms windows (log)",
            loc="left",
            fontsize=10,
        )
        legend_beside(ax, handles, title="MSE, whole run [(N·m)²]", title_fontsize=8)
    fig.suptitle(f"{title}\n{scenario_title(result)}")
    return fig


def _start_values(lam: np.ndarray, first: np.ndarray) -> list[str]:
    """Per joint, the start value (min over the first window) and which joints share it."""
    start = lam[first].min(axis=0)
    text = []
    for j in range(3):
        same = [k + 1 for k in range(j) if f"{start[k]:.3f}" == f"{start[j]:.3f}"]
        text.append(f"{start[j]:.3f}" + (f", same as joint {same[0]}" if same else ""))
    return text


def lambda_trace(
    result: SimulationResult,
    title: str,
    window: float = 0.5,
    paper_values: Sequence[float | None] = (None, None, None),
    paper_any_joint: float | None = None,
) -> Figure:
    """λ of eq. (35) per joint: the start window (t < ``window``, all joints on one axes, told
    apart by line style and marker, start values marked and named in the legend, with the joints
    that share one) and the rest of the run, one row per joint with y-limits that fit it.

    ``paper_values`` (per joint) and ``paper_any_joint`` (quoted without a joint) are drawn as
    dashed lines in the start panel. A run with no start transient gets the joint rows over the
    whole run only.
    """
    t = result.t
    lam = result.lam
    first = t < window
    split = has_transient(t, [1.0 - lam[:, j] for j in range(3)], window)
    rows = [[f"j{j}"] for j in range(3)]
    fig = Figure(figsize=(14 if split else 10, 5.6), layout="constrained")
    axes = fig.subplot_mosaic([["start", *r] for r in rows] if split else rows)
    starts = _start_values(lam, first)
    handles = []
    x0 = window if split else 0.0
    late = window_mask(t, x0)
    for j in range(3):
        ax = axes[f"j{j}"]
        ax.plot(t, lam[:, j], color=JOINT_COLORS[j], lw=1.0)
        ax.set_xlim(x0, t[-1])
        fit_ylim(ax, [lam[:, k] for k in range(3)], late)  # the same limits on every row
        ax.set_ylabel(rf"$\lambda_{j + 1}$ [–]")
        ax.grid(alpha=0.3)
        if j < 2:
            ax.tick_params(labelbottom=False)
    axes["j2"].set_xlabel("t [s]")
    axes["j0"].set_title(
        f"the rest of the run, t ≥ {window:g} s" if split
        else f"whole run (start value: the min over t < {window:g} s)"
    )
    for j in range(3):
        handles.append(
            Line2D([], [], color=JOINT_COLORS[j], marker=JOINT_MARKERS[j],
                   label=f"joint {j + 1}, start {starts[j]}", **JOINT_LINES[j])
        )
    if split:
        ax = axes["start"]
        marks: list[np.ndarray] = [lam[first, j] for j in range(3)]
        for j in range(3):
            ax.plot(t, lam[:, j], color=JOINT_COLORS[j], **JOINT_LINES[j])
            k = int(np.argmin(np.where(first, lam[:, j], np.inf)))
            ax.plot(
                [t[k]], [lam[k, j]], JOINT_MARKERS[j], color=JOINT_COLORS[j],
                ms=11 - 3 * j, mfc="none", mew=1.6, clip_on=False, zorder=5,
            )
            if paper_values[j] is not None:
                handles.append(
                    ax.axhline(
                        paper_values[j], color=JOINT_COLORS[j], ls="--", lw=0.8,
                        label=f"paper, joint {j + 1}: {paper_values[j]:g}",
                    )
                )
                marks.append(np.array([paper_values[j]]))
        if paper_any_joint is not None:
            handles.append(
                ax.axhline(
                    paper_any_joint, color="0.4", ls="--", lw=0.8,
                    label=f"paper, joint not stated: {paper_any_joint:g}",
                )
            )
            marks.append(np.array([paper_any_joint]))
        ax.set_xlim(0.0, window)
        fit_ylim(ax, marks)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(r"$\lambda$ [–]")
        ax.grid(alpha=0.3)
        ax.set_title(f"start, t < {window:g} s (marks: the start value, the min there)")
    legend_beside(axes["j0"], handles)
    fig.suptitle(f"{title}\n{scenario_title(result)}")
    return fig


def _mean_mse(points: Sequence[Mapping[str, Any]], name: str, key: str = "mse") -> list[float]:
    return [
        float(np.mean(p[key][name])) if name in p.get(key, {}) else np.nan for p in points
    ]


def _shade_paper(ax: Axes, names: Sequence[str], paper_mse: Mapping[str, Sequence[float]]) -> None:
    for name in names:
        ax.axhspan(
            min(paper_mse[name]),
            max(paper_mse[name]),
            color=estimator_style(name)["color"],
            alpha=0.12,
            lw=0,
        )


def _sweep_panel(
    ax: Axes,
    table: Mapping[str, Any],
    names: Sequence[str],
    paper_mse: Mapping[str, Sequence[float]],
    xlabel: str,
    title: str,
) -> None:
    """MSE (mean over joints) against a numeric swept value, log-log: whole run (solid) and
    after the start transient (dashed); the paper's Table 5 range shaded."""
    points = table["points"]
    x = [float(p["value"]) for p in points]
    for name in names:
        style = estimator_style(name)
        ax.plot(
            x,
            _mean_mse(points, name),
            "o-",
            color=style["color"],
            label=f"{style['label']}, whole run",
        )
        ax.plot(
            x,
            _mean_mse(points, name, "mse_after_transient"),
            "s--",
            mfc="none",
            color=style["color"],
            label=f"{style['label']}, after transient",
        )
    _shade_paper(ax, names, paper_mse)
    for xv, p in zip(x, points, strict=True):
        if "error" in p:
            ax.axvline(xv, color="0.5", ls=":", lw=1.0)
            ax.annotate(
                "filter fails",
                (xv, 0.5),
                xycoords=("data", "axes fraction"),
                fontsize=8,
                rotation=90,
                ha="right",
                va="center",
                color="0.4",
            )
    ax.axvline(float(table["paper_value"]), color="k", ls="--", lw=0.8)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.minorticks_off()  # decades are enough, and minor log ticks cost most of the drawing
    ax.set_xlabel(xlabel)
    ax.set_ylabel(r"MSE, mean over joints [(N·m)$^2$]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(title, fontsize=10)


def _category_panel(
    ax: Axes, tables: Sequence[Mapping[str, Any]], paper_mse: Mapping[str, Sequence[float]]
) -> None:
    """Bars of the whole-run MSE (mean over joints) for the non-numeric variants; black ticks
    mark the MSE after the start transient."""
    names = {
        "no Coulomb (gamma4 = 0)": "no Coulomb\nfriction",
        "no friction (gamma4 = gamma6 = 0)": "no friction",
        "trajectory": "start on\ntrajectory",
        "fixed Q, R": "AKF with\nfixed Q, R",
    }
    labels: list[str] = []
    rows: list[Mapping[str, Any]] = []
    for table in tables:
        for p in table["points"]:
            if p["value"] == table["paper_value"]:
                if labels:
                    continue  # the base run appears once
                labels.append("paper\nsettings")
            else:
                labels.append(names.get(str(p["value"]), str(p["value"])))
            rows.append(p)
    x = np.arange(len(rows))
    estimators = list(dict.fromkeys(n for p in rows for n in p.get("mse", {})))
    width = 0.8 / max(1, len(estimators))
    for k, name in enumerate(estimators):
        style = estimator_style(name, estimators)
        xs = x + (k - 0.5 * (len(estimators) - 1)) * width
        ax.bar(xs, _mean_mse(rows, name), width, color=style["color"], label=style["label"])
        ax.plot(xs, _mean_mse(rows, name, "mse_after_transient"), "_", color="k", ms=9, mew=2)
    _shade_paper(ax, [n for n in estimators if n in paper_mse], paper_mse)
    ax.plot([], [], "_", color="k", ms=9, mew=2, label="after transient")
    ax.set_yscale("log")
    ax.minorticks_off()
    ax.set_xticks(x, labels, fontsize=8)
    ax.set_ylabel(r"MSE, mean over joints [(N·m)$^2$]")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=7, ncol=2)
    ax.set_title("g) friction, start pose, AKF adaptation off", fontsize=10)


#: Panels a–f of the evidence figure: sweep, estimators drawn, x label ({plant}: the base
#: value), title.
EVIDENCE_PANELS: tuple[tuple[str, tuple[str, ...], str, str], ...] = (
    (
        "accel_noise",
        ("amb",),
        r"accelerometer noise variance [m$^2$/s$^4$]",
        "a) AMB vs accelerometer noise",
    ),
    (
        "velocity_noise",
        ("akf", "lfdm", "amb"),
        r"velocity noise variance [rad$^2$/s$^2$]",
        "b) all three vs velocity noise",
    ),
    (
        "akf_window",
        ("akf",),
        r"AKF windows $N_R = N_Q$ [samples]",
        r"c) AKF vs adaptation windows $N_R = N_Q$",
    ),
    (
        "lfdm_sigma",
        ("lfdm",),
        r"LFDM filter constant $\sigma$ [rad/s]",
        r"d) LFDM vs filter constant $\sigma$",
    ),
    (
        "model_la",
        ("amb", "akf"),
        "error of the model's upper-arm length $L_a$ [%] (plant: {plant:g} m)",
        "e) AMB and AKF vs a model error in $L_a$",
    ),
    (
        "trajectory_period",
        ("akf", "lfdm"),
        "trajectory period [s]",
        "f) AKF and LFDM vs trajectory speed",
    ),
)


def evidence(ev: Mapping[str, Any], paper_mse: Mapping[str, Sequence[float]] = PAPER.mse) -> Figure:
    """The sensitivity sweeps: one panel per suspected cause (not a paper figure)."""
    fig = Figure(figsize=(20, 9), layout="constrained")
    axes = fig.subplots(2, 4)
    for ax, (name, names, xlabel, title) in zip(axes.flat, EVIDENCE_PANELS, strict=False):
        xlabel = xlabel.format(plant=ev[name]["paper_value"])
        _sweep_panel(ax, ev[name], names, paper_mse, xlabel, title)
    la = [float(p["value"]) for p in ev["model_la"]["points"]]
    la_plant = float(ev["model_la"]["paper_value"])
    axes.flat[4].set_xticks(la, [f"{100 * (v / la_plant - 1):+.0f}" for v in la])
    periods = [float(p["value"]) for p in ev["trajectory_period"]["points"]]
    axes.flat[5].set_xticks(periods, [f"{v:g}" for v in periods])
    for ax in axes.flat[4:6]:
        ax.minorticks_off()
    _category_panel(axes.flat[6], [ev["friction"], ev["start"], ev["akf_adaptation"]], paper_mse)
    axes.flat[7].set_axis_off()
    fig.suptitle(
        "Evidence (not a paper figure): estimation runs varying one cause at a time; "
        "dashed vertical line: the paper's setting; shaded: the paper's Table 5 range "
        "over the joints"
    )
    return fig


#: Panels of the comparison figure: the record's key, its scale, the y label, the title.
COMPARISON_PANELS: tuple[tuple[str, float, str, str], ...] = (
    ("mse", 1.0, r"MSE, mean over joints [(N·m)$^2$]", "a) estimation MSE (eq. 38)"),
    ("tracking_rms_steady", 1e3, "tracking RMS, mean over joints [mrad]",
     "b) compensation: steady tracking RMS, t ≥ {steady:g} s"),
    ("max_abs_error_after_transient", 1e3, "max |e| over the joints [mrad]",
     "c) compensation: worst tracking error, t ≥ {transient:g} s"),
)


def _comparison_value(row: Mapping[str, Any], key: str) -> float:
    values = row.get(key)
    if values is None:
        return np.nan
    return float(np.max(values) if key.startswith("max") else np.mean(values))


def comparison(cmp: Mapping[str, Any]) -> Figure:
    """The comparison beyond the paper: per trajectory, bars per estimator of the MSE, the
    steady tracking RMS and the worst tracking error after the start (log axes; PD alone as a
    grey bar, the true ζ compensating as a dashed line), and the C++ cost per step. Not a paper
    figure."""
    fig = Figure(figsize=(20, 5.2), layout="constrained")
    axes = fig.subplots(1, 4, width_ratios=(1, 1, 1, 0.75))
    kinds = [k for k in cmp["trajectories"] if "error" not in cmp["runs"].get(k, {"error": 1})]
    names = list(cmp["estimators"])
    x = np.arange(len(kinds))
    d = cmp["definitions"]
    for ax, (key, scale, ylabel, title) in zip(axes, COMPARISON_PANELS, strict=False):
        bars = names if key == "mse" else ["pd", *names]
        width = 0.84 / len(bars)
        for k, name in enumerate(bars):
            style = ({"color": BACKGROUND, "label": "PD alone"} if name == "pd"
                     else estimator_style(name, names))
            values = [scale * _comparison_value(cmp["runs"][kind].get(name, {}), key)
                      for kind in kinds]
            ax.bar(x + (k - 0.5 * (len(bars) - 1)) * width, values, width, color=style["color"],
                   label=style["label"])
        if key != "mse":  # the true ζ compensating: what an exact estimate gives
            true = [scale * _comparison_value(cmp["runs"][kind].get("true", {}), key)
                    for kind in kinds]
            ax.hlines(true, x - 0.45, x + 0.45, colors="k", linestyles="--", lw=1.2,
                      label="true ζ compensating")
        ax.set_yscale("log")
        ax.set_xticks(x, kinds)
        ax.set_xlabel("trajectory")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3, axis="y")
        ax.set_title(title.format(steady=d["steady_after"], transient=d["transient_end"]),
                     fontsize=10)
    legend_beside(axes[2])
    ax = axes[3]
    cost = cmp.get("cost", {}).get("ns_per_step", {})
    shown = [n for n in names if n in cost]
    ax.barh(np.arange(len(shown)), [cost[n] for n in shown],
            color=[estimator_style(n, names)["color"] for n in shown])
    ax.set_yticks(np.arange(len(shown)), [estimator_label(n) for n in shown], fontsize=8)
    ax.invert_yaxis()
    ax.set_xlabel("C++ step [ns], median, this machine")
    ax.grid(alpha=0.3, axis="x")
    ax.set_title("d) cost per step (measured in this run)", fontsize=10)
    fig.suptitle(
        "Beyond the paper (ours, not a paper figure): every estimator on three trajectories, "
        f"{cmp['plant']}"
    )
    return fig


#: Figures 4–11 of the paper: number → (the main run it shows, the plot).
FIGURES: dict[int, tuple[str, str]] = {
    4: ("pd", "tracking"),
    5: ("pd", "estimates"),
    6: ("akf", "tracking"),
    7: ("akf", "lambda"),
    8: ("lfdm", "tracking"),
    9: ("lfdm", "lambda"),
    10: ("amb", "tracking"),
    11: ("amb", "lambda"),
}


def _paper_figure(
    number: int, name: str, plot: str, runs: Mapping[str, SimulationResult], window: float
) -> Figure:
    """Figure ``number`` of the paper from the run ``name`` (pd, akf, lfdm or amb)."""
    run, pd = runs[name], runs["pd"]
    if plot == "estimates":
        return estimates(
            run,
            f"Figure {number}: estimated disturbance, three joints, {len(estimates_of(run))} "
            "estimators (estimation run, no compensation)",
        )
    if plot == "lambda":
        return lambda_trace(
            run,
            f"Figure {number}: the tuning gain lambda (eq. 35) with compensation using "
            f"{estimator_label(name)}",
            window,
            PAPER.lambda_start[name],
            PAPER.lambda_start_any_joint.get(name),
        )
    if name == "pd":
        title = f"Figure {number}: tracking error without disturbance compensation (PD alone)"
        return tracking(run, title, label="PD alone")
    title = (
        f"Figure {number}: tracking error with disturbance compensation using "
        f"{estimator_label(name)}"
    )
    return tracking(run, title, reference=pd, label=f"PD + {estimator_label(name)}")


def paper_figures(
    runs: Mapping[str, SimulationResult], window: float
) -> Iterator[tuple[int, Figure]]:
    """Figures 4–11 of the paper from the four main runs, as (number, figure), one at a time.

    ``window``: the λ start window, marked in Figures 7, 9 and 11.
    """
    for number, (name, plot) in FIGURES.items():
        yield number, _paper_figure(number, name, plot, runs, window)
