"""The robustness study of docs/results.md ("Robustness"): every estimator against the payload, a
model error, the sensor noise and the plant.

Runs the sweeps examples/sweeps/robustness.toml (252 runs on the analytic plant) and, with
``--mujoco``, examples/sweeps/robustness_mujoco.toml (14 runs on the multibody plant) into
OUT/analytic and OUT/mujoco (resumable: a rerun skips the runs already done), then writes

- OUT/tables.md: for each factor, the runs with the other factors at their nominal value
  (Table 2 payload, exact model, Table 4 noise): the estimation MSE of eq. (38) of every
  estimator, all of which observe the run without compensation, and the steady tracking RMS
  (t ≥ steady_after of deltaest.paper.metrics) with each one compensating, both as the mean over
  the joints; then, over the whole factorial, each one's range and how often each ranking occurs;
- OUT/robustness.png: the same slices as a figure.

    python scripts/robustness_study.py --out robustness [--workers 2] [--mujoco]
"""

from __future__ import annotations

import argparse
import collections
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

import deltaest.sweeps as sw
from deltaest.plotting import estimator_style
from deltaest.simulation import ESTIMATORS, OBSERVERS

ROOT = Path(__file__).resolve().parent.parent
SPECS = {
    "analytic": ROOT / "examples" / "sweeps" / "robustness.toml",
    "mujoco": ROOT / "examples" / "sweeps" / "robustness_mujoco.toml",
}
NAMES = (*ESTIMATORS, *OBSERVERS)
#: The factors of the analytic sweep: a title, the swept keys, their nominal value, and how a
#: value is printed.
FACTORS: dict[str, tuple[tuple[str, ...], tuple[float, ...]]] = {
    "payload mp [kg]": (("robot.mp",), (0.196,)),
    "model la [m], mp [kg]": (("model.la", "model.mp"), (0.18, 0.196)),
    "noise variances": (
        ("sensors.velocity_noise_var", "sensors.accel_noise_var"),
        (1e-3, 1e-3),
    ),
}


def mean_over_joints(row: Mapping[str, Any], metric: str) -> float:
    """The mean of ``metric``_1.._3 in ``row``, NaN when the run has none (failed, or the
    estimator did not run)."""
    values = [row.get(f"{metric}_{j}") for j in (1, 2, 3)]
    if any(v is None or v == "" for v in values):
        return math.nan
    return float(np.mean([float(v) for v in values]))  # type: ignore[arg-type]


def _close(a: Any, b: float) -> bool:
    return math.isclose(float(a), b, rel_tol=1e-9)


def slices(rows: Sequence[Mapping[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    """For each factor: one entry per value, the others at nominal, with the MSE of every
    estimator (the run without compensation) and the steady RMS of each compensation."""
    out: dict[str, list[dict[str, Any]]] = {}
    for title, (keys, _) in FACTORS.items():
        others = [(k, v) for t, (ks, vs) in FACTORS.items() if t != title for k, v in zip(ks, vs)]
        chosen = [r for r in rows if all(_close(r[k], v) for k, v in others)]
        values = sorted({tuple(float(r[k]) for k in keys) for r in chosen})
        entries = []
        for value in values:
            at = {
                r["compensate"]: r
                for r in chosen
                if all(_close(r[k], v) for k, v in zip(keys, value, strict=True))
            }
            entries.append(_entry(value, at))
        out[title] = entries
    return out


def _entry(value: Any, at: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    none = at.get("none", {})
    return {
        "value": value,
        "mse": {n: mean_over_joints(none, f"mse_{n}") for n in NAMES},
        "rms": {c: mean_over_joints(r, "tracking_rms_steady") for c, r in at.items()},
    }


def by_point(rows: Sequence[Mapping[str, Any]], keys: Sequence[str]) -> dict[tuple, dict]:
    """The rows grouped by the values of ``keys`` (the factors), by compensation."""
    groups: dict[tuple, dict] = collections.defaultdict(dict)
    for r in rows:
        groups[tuple(str(r[k]) for k in keys)][r["compensate"]] = r
    return groups


def _ranking(values: Mapping[str, float]) -> str:
    finite = {n: v for n, v in values.items() if math.isfinite(v)}
    return " < ".join(_label(n) for n in sorted(finite, key=finite.__getitem__))


def _label(name: str) -> str:
    return "PD" if name == "none" else str(estimator_style(name)["label"])


def _fmt(v: float) -> str:
    return "–" if not math.isfinite(v) else f"{v:.2e}"


def _value(value: tuple[Any, ...]) -> str:
    return ", ".join(v if isinstance(v, str) else f"{v:g}" for v in value)


def table(title: str, entries: Sequence[Mapping[str, Any]]) -> str:
    comps = ["none", *NAMES]
    head = [title, *(f"MSE {_label(n)}" for n in NAMES), *(f"RMS {_label(c)}" for c in comps)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for e in entries:
        cells = [_value(e["value"])]
        cells += [_fmt(e["mse"][n]) for n in NAMES]
        cells += [_fmt(e["rms"].get(c, math.nan)) for c in comps]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def factorial_summary(rows: Sequence[Mapping[str, Any]]) -> str:
    """Ranges over the whole factorial and how often each ranking occurs."""
    keys = [k for ks, _ in FACTORS.values() for k in ks]
    groups = by_point(rows, keys)
    mse_rank: collections.Counter[str] = collections.Counter()
    rms_rank: collections.Counter[str] = collections.Counter()
    mse_all: dict[str, list[float]] = collections.defaultdict(list)
    rms_all: dict[str, list[float]] = collections.defaultdict(list)
    for point in groups.values():
        none = point.get("none", {})
        mse = {n: mean_over_joints(none, f"mse_{n}") for n in NAMES}
        rms = {c: mean_over_joints(r, "tracking_rms_steady") for c, r in point.items()}
        mse_rank[_ranking(mse)] += 1
        rms_rank[_ranking(rms)] += 1
        for n, v in mse.items():
            mse_all[n].append(v)
        for c, v in rms.items():
            rms_all[c].append(v)
    failed = [r for r in rows if r.get("error")]
    lines = [f"{len(groups)} combinations, {len(rows)} runs, {len(failed)} with an error"]
    for r in failed:
        lines.append(f"  error: compensate={r['compensate']}: {r['error']}")
    lines.append("")
    lines.append("| estimator | MSE min | MSE max | steady RMS min [rad] | steady RMS max [rad] |")
    lines.append("|---|---|---|---|---|")
    for n in ("none", *NAMES):
        m = [v for v in mse_all.get(n, []) if math.isfinite(v)]
        s = [v for v in rms_all.get(n, []) if math.isfinite(v)]
        lines.append(
            f"| {_label(n)} | {_fmt(min(m)) if m else '–'} | {_fmt(max(m)) if m else '–'} | "
            f"{_fmt(min(s)) if s else '–'} | {_fmt(max(s)) if s else '–'} |"
        )
    lines.append("")
    lines.append("Estimation ranking (mean MSE), combinations:")
    lines += [f"- {rank}: {count}" for rank, count in mse_rank.most_common()]
    lines.append("")
    lines.append("Compensation ranking (mean steady RMS), combinations:")
    lines += [f"- {rank}: {count}" for rank, count in rms_rank.most_common()]
    return "\n".join(lines)


def mujoco_table(analytic: Sequence[Mapping[str, Any]], mujoco: Sequence[Mapping[str, Any]]) -> str:
    """The nominal point on the three plants."""
    nominal = [
        r
        for r in analytic
        if all(_close(r[k], v) for ks, vs in FACTORS.values() for k, v in zip(ks, vs))
    ]
    plants = {"analytic": {r["compensate"]: r for r in nominal}}
    for forearm in ("lumped", "uniform"):
        plants[f"MuJoCo, {forearm}"] = {
            r["compensate"]: r for r in mujoco if r["plant.forearm"] == forearm
        }
    return table("plant", [_entry((plant,), at) for plant, at in plants.items()])


def figure(sl: Mapping[str, Sequence[Mapping[str, Any]]], path: Path) -> Path:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4.2 * len(sl), 6.4), layout="constrained")
    axes = fig.subplots(2, len(sl), squeeze=False)
    for col, (title, entries) in enumerate(sl.items()):
        x = np.arange(len(entries))
        labels = [_value(e["value"]) for e in entries]
        for n in NAMES:
            style = estimator_style(n)
            axes[0, col].plot(x, [e["mse"][n] for e in entries], "o-", **style)
        for c in ("none", *NAMES):
            style = {"color": "0.6", "label": "PD alone"} if c == "none" else estimator_style(c)
            axes[1, col].plot(x, [e["rms"].get(c, math.nan) * 1e3 for e in entries], "o-", **style)
        for row, ylabel in enumerate(("MSE, mean over joints [(N·m)²]", "steady RMS [mrad]")):
            ax = axes[row, col]
            ax.set_yscale("log")
            ax.set_xticks(x, labels, fontsize=8)
            ax.grid(True, alpha=0.3)
            if col == 0:
                ax.set_ylabel(ylabel)
        axes[1, col].set_xlabel(title)
    axes[0, 0].set_title("estimation (the run without compensation)", loc="left", fontsize=9)
    axes[1, 0].set_title("compensation", loc="left", fontsize=9)
    handles, names = axes[1, 0].get_legend_handles_labels()
    fig.legend(handles, names, loc="outside right center", fontsize=8)
    fig.suptitle("Robustness: each factor varied, the others nominal (10 s paper run)")
    fig.savefig(path, dpi=120)
    return path


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="output directory")
    parser.add_argument("--workers", type=int, default=None, help="LocalCluster workers")
    parser.add_argument("--scheduler", default=None, help="an existing Dask scheduler")
    parser.add_argument("--mujoco", action="store_true", help="also the multibody plant")
    args = parser.parse_args(argv)
    runs = {}
    for name in ("analytic", "mujoco") if args.mujoco else ("analytic",):
        runs[name] = sw.sweep(
            SPECS[name], args.out / name, workers=args.workers, scheduler=args.scheduler,
            progress=True,
        ).rows
    sl = slices(runs["analytic"])
    parts = [f"### {title}\n\n{table(title, entries)}" for title, entries in sl.items()]
    parts.append("### The whole factorial\n\n" + factorial_summary(runs["analytic"]))
    if "mujoco" in runs:
        parts.append("### The plant\n\n" + mujoco_table(runs["analytic"], runs["mujoco"]))
    text = "\n\n".join(parts) + "\n"
    (args.out / "tables.md").write_text(text)
    print(text)
    print(f"figure: {figure(sl, args.out / 'robustness.png')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
