"""What every figure of deltaest shares: the estimators' colours, the joints' colours and line
styles, and the few helpers that make a plot readable (y-limits that fit the data of a window,
a running RMS for an error on a log axis, the start-transient test, legends beside the axes).

Figures are built on ``matplotlib.figure.Figure`` (no pyplot state); this module holds no
figure of its own.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes

DPI = 150
#: The estimators' colours and labels; a name not listed here (an estimator added later) gets
#: the next colour of :data:`SPARE_COLORS` and its name in capitals.
ESTIMATOR_STYLE: dict[str, dict[str, Any]] = {
    "akf": {"color": "tab:blue", "label": "AKF"},
    "lfdm": {"color": "tab:green", "label": "LFDM"},
    "amb": {"color": "tab:red", "label": "AMB"},
    "momentum": {"color": "tab:purple", "label": "momentum"},
    "eso": {"color": "tab:brown", "label": "ESO"},
    "akf_model": {"color": "tab:cyan", "label": "model-aided AKF"},
    "akf_decoupled": {"color": "navy", "label": "decoupled AKF"},
}
SPARE_COLORS = ("tab:olive", "tab:pink", "tab:gray", "gold", "navy", "teal")
JOINT_COLORS = ("tab:blue", "tab:orange", "tab:green")
#: Line styles per joint where the joints share one axes, so that joints lying on one another
#: (joints 2 and 3 of the paper's start) stay apart: solid, dashed, dotted, and wider first.
JOINT_LINES: tuple[dict[str, Any], ...] = (
    {"ls": "-", "lw": 2.4},
    {"ls": (0, (5, 2)), "lw": 1.7},
    {"ls": (0, (1, 1.5)), "lw": 1.5},
)
JOINT_MARKERS = ("o", "s", "^")
#: Colour of a comparison run drawn behind the one a figure is about (PD alone).
BACKGROUND = "0.72"
#: A run has a start transient when some curve's largest magnitude before the split exceeds
#: this multiple of its largest magnitude after it (a periodic error seen over two unequal
#: parts of a run shorter than its period can differ by about 2).
TRANSIENT_RATIO = 2.5


def estimator_style(name: str, names: Sequence[str] = ()) -> dict[str, Any]:
    """Colour and label of estimator ``name``; ``names``: the estimators of the figure, so that
    an unlisted name gets a spare colour no other estimator of the figure has."""
    if name in ESTIMATOR_STYLE:
        return dict(ESTIMATOR_STYLE[name])
    unknown = [n for n in names if n not in ESTIMATOR_STYLE]
    k = unknown.index(name) if name in unknown else 0
    return {"color": SPARE_COLORS[k % len(SPARE_COLORS)], "label": name.upper()}


def label(name: str) -> str:
    """The estimator's label (AKF, LFDM, …)."""
    return str(estimator_style(name)["label"])


def window_mask(t: np.ndarray, start: float = -np.inf, end: float = np.inf) -> np.ndarray:
    """Samples with start ≤ t ≤ end."""
    return (t >= start) & (t <= end)


def data_range(curves: Iterable[np.ndarray], mask: np.ndarray | None = None) -> tuple[float, float]:
    """(min, max) over the finite values of the curves (restricted to ``mask``)."""
    lo, hi = np.inf, -np.inf
    for c in curves:
        c = np.asarray(c if mask is None else c[mask], dtype=np.float64)
        c = c[np.isfinite(c)]
        if c.size:
            lo, hi = min(lo, float(c.min())), max(hi, float(c.max()))
    if not np.isfinite(lo):
        return 0.0, 1.0
    return lo, hi


def fit_ylim(
    ax: Axes, curves: Iterable[np.ndarray], mask: np.ndarray | None = None, pad: float = 0.08
) -> tuple[float, float]:
    """Set y-limits that fit the curves (over ``mask``) with a margin of ``pad`` of the range;
    returns them."""
    lo, hi = data_range(curves, mask)
    span = hi - lo
    margin = pad * span if span > 0 else max(1e-9, 0.05 * abs(hi))
    ax.set_ylim(lo - margin, hi + margin)
    return lo - margin, hi + margin


def has_transient(
    t: np.ndarray, curves: Iterable[np.ndarray], split: float, ratio: float = TRANSIENT_RATIO
) -> bool:
    """True when some curve's largest |value| over t < split exceeds ``ratio`` times its largest
    |value| over t ≥ split: a start transient that would set the scale of a whole-run plot."""
    early, late = t < split, t >= split
    if not early.any() or not late.any():
        return False
    for c in curves:
        c = np.abs(np.asarray(c, dtype=np.float64))
        if np.nanmax(c[early]) > ratio * np.nanmax(c[late]):
            return True
    return False


def running_rms(x: np.ndarray, samples: int) -> np.ndarray:
    """RMS of ``x`` (n,) or (n, m) over a window of ``samples`` samples centred on each sample
    (moved inside the run at its ends): the square root of the local mean of x²."""
    x = np.asarray(x, dtype=np.float64)
    sq = np.square(x).reshape(x.shape[0], -1)
    n = sq.shape[0]
    w = max(1, min(int(samples), n))
    c = np.vstack([np.zeros((1, sq.shape[1])), np.cumsum(sq, axis=0)])
    lo = np.clip(np.arange(n) - w // 2, 0, n)
    hi = np.clip(lo + w, 0, n)
    lo = np.clip(hi - w, 0, n)
    mean = (c[hi] - c[lo]) / (hi - lo)[:, None]
    return np.sqrt(np.maximum(mean, 0.0)).reshape(x.shape)


def legend_beside(ax: Axes, handles: Sequence[Any] | None = None, **kwargs: Any) -> Any:
    """A legend to the right of ``ax``, outside it (never over the data)."""
    kwargs = {"loc": "upper left", "bbox_to_anchor": (1.02, 1.0), "fontsize": 8,
              "borderaxespad": 0.0, "frameon": False, **kwargs}
    if handles is None:
        return ax.legend(**kwargs)
    return ax.legend(handles=handles, **kwargs)


def scenario_line(scenario: Mapping[str, Any]) -> str:
    """One line naming a scenario (a ``Scenario.resolved().to_dict()``): trajectory, duration,
    seed and the compensation."""
    kind = scenario.get("trajectory", {}).get("kind", "paper")
    return (
        f"{kind} trajectory, {float(scenario.get('duration', 0.0)):g} s, "
        f"seed {scenario.get('seed')}, compensate = {scenario.get('compensate', 'none')}"
    )


def error_panel(
    ax: Axes,
    t: np.ndarray,
    truth: np.ndarray,
    estimates: Mapping[str, np.ndarray],
    window: float,
) -> list[Any]:
    """The error ζ − ζ̂ of each estimate (one joint) as its RMS over ``window`` seconds on a log
    axis, labelled with the MSE over all samples (eq. 38): estimators orders of magnitude apart
    stay apart. Returns the lines, for a legend."""
    dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    samples = max(1, round(window / dt))
    names = list(estimates)
    lines = []
    for name, z in estimates.items():
        style = estimator_style(name, names)
        err = truth - z
        ok = np.isfinite(err)
        mse = float(np.mean(err**2))  # over every sample, as eq. (38) (NaN if one is NaN)
        (line,) = ax.semilogy(
            t,
            running_rms(np.where(ok, err, 0.0), samples),
            lw=0.9,
            color=style["color"],
            label=f"{style['label']}: MSE {mse:.2e}",
        )
        lines.append(line)
    ax.set_xlim(float(t[0]), float(t[-1]))
    ax.grid(alpha=0.3)
    return lines
