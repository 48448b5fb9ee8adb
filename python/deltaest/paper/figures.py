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

from ..simulation import SimulationResult
from .data import PAPER

DPI = 150
ESTIMATOR_STYLE: dict[str, dict[str, Any]] = {
    "akf": {"color": "tab:blue", "label": "AKF"},
    "lfdm": {"color": "tab:green", "label": "LFDM"},
    "amb": {"color": "tab:red", "label": "AMB"},
}
JOINT_COLORS = ("tab:blue", "tab:orange", "tab:green")
#: Steady-state view of the tracking plots starts here (s), when the run is long enough.
STEADY_VIEW = 1.0


def _steady_view(t: np.ndarray) -> float:
    return STEADY_VIEW if t[-1] > 2.0 * STEADY_VIEW else 0.5 * float(t[-1])


def _fit_ylim(ax: Axes, t: np.ndarray, curves: Sequence[np.ndarray], start: float) -> None:
    """y-limits that fit the curves over t ≥ start, with a small margin."""
    mask = t >= start
    lo = min(float(np.min(c[mask])) for c in curves)
    hi = max(float(np.max(c[mask])) for c in curves)
    pad = 0.08 * (hi - lo) if hi > lo else 1e-6
    ax.set_ylim(lo - pad, hi + pad)


def tracking(
    result: SimulationResult,
    title: str,
    reference: SimulationResult | None = None,
    reference_label: str = "PD alone",
    label: str = "this run",
) -> Figure:
    """Tracking error θ_d − θ per joint (rows) over the whole run and after the start transient.

    The last row shows the platform position error |p_d − p|. ``reference`` (e.g. the PD-alone
    run) is drawn in grey for comparison.
    """
    t = result.t
    start = _steady_view(t)
    fig = Figure(figsize=(11, 9), layout="constrained")
    axes = fig.subplots(4, 2, sharex="col")
    err = result.tracking_error()
    ref_err = None if reference is None else reference.tracking_error()
    for j in range(3):
        for col, x0 in enumerate((0.0, start)):
            ax = axes[j, col]
            curves = [err[:, j]]
            if ref_err is not None:
                ax.plot(t, ref_err[:, j], color="0.6", lw=1.0, label=reference_label)
                curves.append(ref_err[:, j])
            ax.plot(t, err[:, j], color=JOINT_COLORS[j], lw=1.0, label=label)
            ax.axhline(0.0, color="k", lw=0.5)
            ax.set_xlim(x0, t[-1])
            _fit_ylim(ax, t, curves, x0)
            ax.set_ylabel(f"$e_{j + 1}$ [rad]")
            ax.grid(alpha=0.3)
    pos = 1e3 * np.linalg.norm(result.p_d - result.p, axis=1)
    for col, x0 in enumerate((0.0, start)):
        ax = axes[3, col]
        curves = [pos]
        if reference is not None:
            ref_pos = 1e3 * np.linalg.norm(reference.p_d - reference.p, axis=1)
            ax.plot(t, ref_pos, color="0.6", lw=1.0, label=reference_label)
            curves.append(ref_pos)
        ax.plot(t, pos, color="k", lw=1.0, label=label)
        ax.set_xlim(x0, t[-1])
        _fit_ylim(ax, t, curves, x0)
        ax.set_ylabel(r"$|p_d - p|$ [mm]")
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3)
    axes[0, 0].set_title("whole run")
    axes[0, 1].set_title(f"after the start transient (t ≥ {start:g} s)")
    axes[0, 1].legend(loc="upper right", fontsize=8)
    fig.suptitle(title + r"   ($e = \theta_d - \theta$)")
    return fig


def estimates(
    result: SimulationResult, title: str, zoom: tuple[float, float] = (0.0, 0.5)
) -> Figure:
    """ζ and the three estimates per joint: panels a–f, whole run left and zoom right."""
    t = result.t
    zoom = (zoom[0], min(zoom[1], float(t[-1])))
    fig = Figure(figsize=(12, 9), layout="constrained")
    axes = fig.subplots(3, 2)
    letters = "abcdef"
    for j in range(3):
        for col in range(2):
            ax = axes[j, col]
            ax.plot(t, result.zeta[:, j], color="k", lw=2.0, label=r"true $\zeta$")
            for name, style in ESTIMATOR_STYLE.items():
                ax.plot(t, getattr(result, f"zeta_hat_{name}")[:, j], lw=0.9, **style)
            ax.set_ylabel(rf"$\zeta_{j + 1}$ [N·m]")
            ax.set_xlabel("t [s]")
            ax.grid(alpha=0.3)
            kind = "zoomed" if col else "whole run"
            ax.set_title(
                f"{letters[2 * j + col]}) " + rf"$\hat\zeta_{j + 1}$, {kind}",
                loc="left",
                fontsize=10,
            )
            if col:
                ax.set_xlim(*zoom)
                mask = (t >= zoom[0]) & (t <= zoom[1])
                lo, hi = result.zeta[mask, j].min(), result.zeta[mask, j].max()
                pad = 0.6 * (hi - lo) + 0.05
                ax.set_ylim(lo - pad, hi + pad)
            else:
                ax.set_xlim(0.0, t[-1])
    axes[0, 1].legend(loc="upper right", fontsize=8, ncol=2)
    fig.suptitle(title)
    return fig


def lambda_trace(
    result: SimulationResult,
    title: str,
    window: float = 0.5,
    paper_values: Sequence[float | None] = (None, None, None),
    paper_any_joint: float | None = None,
) -> Figure:
    """λ of eq. (35) per joint: the whole run and the first second, start values marked.

    ``paper_values`` (per joint) and ``paper_any_joint`` (quoted without a joint) are drawn as
    dashed lines.
    """
    t = result.t
    fig = Figure(figsize=(11, 4.2), layout="constrained")
    axes = fig.subplots(1, 2)
    end = min(1.0, float(t[-1]))
    first = t < window
    for ax, x1 in zip(axes, (float(t[-1]), end), strict=True):
        for j in range(3):
            ax.plot(t, result.lam[:, j], color=JOINT_COLORS[j], lw=1.0, label=f"joint {j + 1}")
            start = result.lam[first, j].min()
            ax.plot(
                [t[first][result.lam[first, j].argmin()]], [start], "o", color=JOINT_COLORS[j], ms=5
            )
            if paper_values[j] is not None:
                ax.axhline(
                    paper_values[j],
                    color=JOINT_COLORS[j],
                    ls="--",
                    lw=0.8,
                    label=f"paper, joint {j + 1}: {paper_values[j]:g}",
                )
        if paper_any_joint is not None:
            ax.axhline(
                paper_any_joint,
                color="0.4",
                ls="--",
                lw=0.8,
                label=f"paper, joint not stated: {paper_any_joint:g}",
            )
        ax.set_xlim(0.0, x1)
        ax.set_ylim(0.0, 1.05)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(r"$\lambda$ [–]")
        ax.grid(alpha=0.3)
    axes[0].set_title("whole run")
    axes[1].set_title(f"first {end:g} s (dots: start value, min over t < {window:g} s)")
    axes[1].legend(loc="lower right", fontsize=8)
    fig.suptitle(title)
    return fig


def _mean_mse(points: Sequence[Mapping[str, Any]], name: str, key: str = "mse") -> list[float]:
    return [float(np.mean(p[key][name])) if key in p else np.nan for p in points]


def _shade_paper(ax: Axes, names: Sequence[str], paper_mse: Mapping[str, Sequence[float]]) -> None:
    for name in names:
        ax.axhspan(
            min(paper_mse[name]),
            max(paper_mse[name]),
            color=ESTIMATOR_STYLE[name]["color"],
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
        style = ESTIMATOR_STYLE[name]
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
    width = 0.27
    for k, (name, style) in enumerate(ESTIMATOR_STYLE.items()):
        xs = x + (k - 1) * width
        ax.bar(xs, _mean_mse(rows, name), width, color=style["color"], label=style["label"])
        ax.plot(xs, _mean_mse(rows, name, "mse_after_transient"), "_", color="k", ms=9, mew=2)
    _shade_paper(ax, list(ESTIMATOR_STYLE), paper_mse)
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
            f"Figure {number}: estimated disturbance, three joints, three methods (estimation "
            "run, no compensation)",
        )
    if plot == "lambda":
        return lambda_trace(
            run,
            f"Figure {number}: the tuning gain lambda (eq. 35) with compensation using "
            f"{name.upper()}",
            window,
            PAPER.lambda_start[name],
            PAPER.lambda_start_any_joint.get(name),
        )
    if name == "pd":
        title = f"Figure {number}: tracking error without disturbance compensation (PD alone)"
        return tracking(run, title, label="PD alone")
    title = f"Figure {number}: tracking error with disturbance compensation using {name.upper()}"
    return tracking(run, title, reference=pd, label=f"PD + {name.upper()} compensation")


def paper_figures(
    runs: Mapping[str, SimulationResult], window: float
) -> Iterator[tuple[int, Figure]]:
    """Figures 4–11 of the paper from the four main runs, as (number, figure), one at a time.

    ``window``: the λ start window, marked in Figures 7, 9 and 11.
    """
    for number, (name, plot) in FIGURES.items():
        yield number, _paper_figure(number, name, plot, runs, window)
