"""The printed summary of the paper's set: Table 5, tracking, λ, the evidence, the findings."""

from __future__ import annotations

import math
import textwrap
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..simulation import ESTIMATORS, failure_lines
from ..simulation import display_name
from .comparison import COMPARED, beats_akf
from .comparison import mean as joint_mean
from .data import PAPER, plant_label
from .metrics import METHODS

WIDTH = 100
#: The sweeps in the order the summary prints them.
SWEEP_ORDER = (
    "accel_noise",
    "velocity_noise",
    "akf_window",
    "akf_adaptation",
    "lfdm_sigma",
    "model_la",
    "trajectory_period",
    "friction",
    "start",
    "seed",
)
_LABELS = {"pd": "PD alone", "akf": "PD + AKF", "lfdm": "PD + LFDM", "amb": "PD + AMB"}


def format_table(headers: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """Columns padded to their widest cell: the first left-aligned, the others right-aligned."""
    widths = [max(len(str(r[i])) for r in [headers, *rows]) for i in range(len(headers))]

    def line(cells: Sequence[str]) -> str:
        out = [str(cells[0]).ljust(widths[0])]
        out += [str(c).rjust(w) for c, w in zip(cells[1:], widths[1:], strict=True)]
        return "  ".join(out).rstrip()

    rule = "  ".join("-" * w for w in widths)
    return "\n".join([line(headers), rule, *(line(r) for r in rows)])


def number(value: float | None, fmt: str = ".2e") -> str:
    """``value`` formatted, or an em dash for a missing or NaN value."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "—"
    return format(value, fmt)


def heading(text: str) -> str:
    return f"\n{text}\n{'=' * min(len(text), WIDTH)}"


def mse_table(
    mse: Mapping[str, Sequence[float]], paper_mse: Mapping[str, Sequence[float]] | None = None
) -> str:
    """Per estimator and joint: ours, and with ``paper_mse`` the paper's value and the ratio."""
    headers = ["estimator"]
    for j in (1, 2, 3):
        headers += [f"j{j} ours", "paper", "ratio"] if paper_mse else [f"joint {j}"]
    rows = []
    for name in (n for n in mse if not paper_mse or n in paper_mse):
        row = [display_name(name)]
        for j in range(3):
            row.append(number(mse[name][j]))
            if paper_mse:
                ratio = mse[name][j] / paper_mse[name][j]
                row += [number(paper_mse[name][j], ".1e"), number(ratio, ".3g")]
        rows.append(row)
    return format_table(headers, rows)


def _mrad(values: Sequence[float]) -> list[str]:
    return [f"{1e3 * v:.2f}" for v in values]


def tracking_table(results: Mapping[str, Any]) -> str:
    """Tracking RMS per method and joint, whole run and steady state, in mrad."""
    whole, steady = results["tracking_rms"], results["tracking_rms_steady"]
    rows = [[_LABELS[m], *_mrad(whole[m]), *_mrad(steady[m])] for m in METHODS]
    ref = results.get("evidence", {}).get("true_compensation", {}).get("true", {})
    if "tracking_rms" in ref:
        rows.append(
            [
                "PD + true zeta (ref.)*",
                *_mrad(ref["tracking_rms"]),
                *_mrad(ref["tracking_rms_steady"]),
            ]
        )
    after = results["definitions"]["steady_after"]
    headers = ["method", *(f"j{j} all" for j in (1, 2, 3))]
    headers += [f"j{j} t≥{after:g}s" for j in (1, 2, 3)]
    return format_table(headers, rows)


def lambda_table(results: Mapping[str, Any]) -> str:
    """λ start values per compensation run and joint, ours next to the paper's quoted ones."""
    rows = []
    for name in ESTIMATORS:
        ours = (f"{v:.3f}" for v in results["lambda_start"][name])
        rows.append([name.upper(), *ours, *(number(v, ".2f") for v in PAPER.lambda_start[name])])
    headers = ["compensation", "j1 ours", "j2 ours", "j3 ours", "j1 paper", "j2 paper", "j3 paper"]
    return format_table(headers, rows)


def sweep_table(table: Mapping[str, Any]) -> str:
    """One sensitivity sweep: MSE (mean over joints) of each estimator per swept value."""
    rows = []
    notes = []
    for point in table["points"]:
        value = point["value"]
        label = f"{float(value):g}" if table["numeric"] else str(value)
        if value == table["paper_value"]:
            label += " (base)"
        if "error" in point:  # the run failed, or some estimator in it (the others' are kept)
            kept = point.get("kept", {}).get("mse", {})
            cells = [number(float(np.mean(kept[n]))) if n in kept else "fails¹" for n in ESTIMATORS]
            rows.append([label, *cells])
            notes.append(f"¹ {label}: {point['error']}")
            continue
        rows.append([label, *(number(float(np.mean(point["mse"][n]))) for n in ESTIMATORS)])
    return "\n".join([format_table([table["parameter"], "AKF", "LFDM", "AMB"], rows), *notes])


def _title(results: Mapping[str, Any]) -> str:
    sc = results["scenario"]
    return (
        f"deltaest {results['deltaest_version']}: the experiments of section 6, "
        f"'{sc['trajectory']['kind']}' trajectory from home, {sc['duration']:g} s, "
        f"T = {sc['dt'] * 1e3:g} ms, {plant_label(sc)}, seed {sc['seed']}"
    )


def _table5(results: Mapping[str, Any]) -> list[str]:
    rank = results["ranking"]
    ranking = format_table(
        ["ranking, best first", "joint 1", "joint 2", "joint 3"],
        [[who, *(" < ".join(rank[who][j]).upper() for j in range(3))] for who in ("ours", "paper")],
    )
    return [
        heading(
            "Table 5: MSE of the estimated disturbance, eq. (38), (N·m)^2, "
            "estimation run (PD alone)"
        ),
        mse_table(results["mse"], PAPER.mse),
        "ratio = ours/paper\n",
        ranking,
    ]


def _tracking(results: Mapping[str, Any]) -> list[str]:
    out = [
        heading("Tracking RMS of e = theta_d - theta, mrad (Figures 4, 6, 8, 10)"),
        tracking_table(results),
    ]
    if "evidence" in results:
        out.append("* evidence run, on the same plant as the others")
    return out


def _lambda(results: Mapping[str, Any]) -> list[str]:
    window = results["definitions"]["lambda_start_window"]
    out = [
        heading(f"lambda start value, min of lambda over t < {window:g} s (Figures 7, 9, 11)"),
        lambda_table(results),
    ]
    for name, value in PAPER.lambda_start_any_joint.items():
        out.append(
            f"paper, {name.upper()} (joint not stated): {value:g}; ours, smallest over the "
            f"joints: {min(results['lambda_start'][name]):.3f}"
        )
    return out


def _derived_table(results: Mapping[str, Any]) -> str:
    """What the estimation run's arrays show without new runs, per joint."""
    ev = results["evidence"]
    lag, late = ev["lfdm_lag_only"], ev["amb_torque_one_sample_late"]
    return format_table(
        ["quantity", "joint 1", "joint 2", "joint 3"],
        [
            ["LFDM MSE", *map(number, lag["lfdm_mse"])],
            ["MSE of zeta - Z[zeta] (lag only)", *map(number, lag["lag_only_mse"])],
            ["AMB MSE", *map(number, results["mse"]["amb"])],
            ["AMB MSE, torque one sample late", *map(number, late["mse"])],
            [
                f"AMB max error t<{late['window_s']:g}s, late [N·m]",
                *(number(v, ".3g") for v in late["max_abs_error_start"]),
            ],
            [
                f"velocity reversals t≥{results['definitions']['transient_end']:g}s",
                *map(str, ev["velocity_reversals"]),
            ],
        ],
    )


def _evidence(results: Mapping[str, Any]) -> list[str]:
    ev = results["evidence"]
    out = [
        heading("Evidence: estimation runs varying one cause, MSE mean over joints"),
        "base = the paper's settings: the estimation run above (every run on the same plant)",
    ]
    for name in SWEEP_ORDER:
        out += [f"\n{ev[name]['question']}", sweep_table(ev[name])]
    out += ["\nDerived from the estimation run (no new runs), per joint:", _derived_table(results)]
    return out


def comparison_table(comparison: Mapping[str, Any]) -> str:
    """Per trajectory and estimator, means over the joints: MSE, the worst estimation error of
    the start transient, tracking RMS (whole run, steady), the worst tracking error after the
    start, and the C++ cost per step."""
    d = comparison["definitions"]
    cost = comparison.get("cost", {}).get("ns_per_step", {})
    headers = [
        "trajectory / estimator", "MSE (N·m)^2", f"max|ζ-ζ̂| t<{d['transient_end']:g}s N·m",
        "RMS all mrad", f"RMS t≥{d['steady_after']:g}s mrad",
        f"max|e| t≥{d['transient_end']:g}s mrad", "ns/step",
    ]
    rows = []
    for kind, runs in comparison["runs"].items():
        if "error" in runs:
            rows.append([f"{kind}: failed: {runs['error']}", *("—",) * 6])
            continue
        for name in ("pd", *COMPARED, "true"):
            row = runs.get(name, {})
            label = {"pd": "PD alone", "true": "PD + true ζ (ref.)"}.get(
                name, f"PD + {display_name(name)}")
            if "error" in row or row.get("failures"):
                label += "¹"
            rows.append([
                f"{kind}: {label}",
                number(joint_mean(row["mse"])) if "mse" in row else "—",
                number(max(row["estimate_peak_error_transient"]), ".3g")
                if "estimate_peak_error_transient" in row else "—",
                *(number(1e3 * joint_mean(row[k]), ".2f") if k in row else "—"
                  for k in ("tracking_rms", "tracking_rms_steady")),
                number(1e3 * max(row["max_abs_error_after_transient"]), ".2f")
                if "max_abs_error_after_transient" in row else "—",
                number(cost.get(name), ".0f"),
            ])
    return format_table(headers, rows)


def model_error_table(comparison: Mapping[str, Any]) -> str:
    """The AKF and the model-aided AKF (with the plant's friction model and with the rigid-body
    terms only) with an exact model and with model errors: MSE and steady tracking RMS."""
    section = comparison["model_error"]
    names = ("akf", "akf_model", "akf_model_rigid")
    rows = []
    for label, runs in section["rows"].items():
        rows.append([
            label,
            *(number(joint_mean(runs[n]["mse"])) if "mse" in runs.get(n, {}) else "—"
              for n in names),
            *(number(1e3 * joint_mean(runs[n]["tracking_rms_steady"]), ".2f")
              if "tracking_rms_steady" in runs.get(n, {}) else "—"
              for n in ("pd", *names)),
        ])
    after = comparison["definitions"]["steady_after"]
    headers = ["model la, mp", "MSE AKF", "AKF+model", "AKF+model rigid",
               f"RMS t≥{after:g}s PD", "PD + AKF", "AKF+model", "AKF+model rigid"]
    return format_table(headers, rows)


def _comparison(results: Mapping[str, Any]) -> list[str]:
    cmp = results["comparison"]
    out = [
        heading("Beyond the paper (ours, not in the paper): every estimator on three trajectories"),
        textwrap.fill(
            "One estimation run per trajectory (PD alone, every estimator observing) and one "
            f"compensation run per estimator, {cmp['plant']}; every column is the "
            "mean over the three joints but the max|·| columns, the largest joint. ns/step: "
            "the estimator's C++ step, " + cmp.get("cost", {}).get("method", "not measured")
            + ".", WIDTH),
        comparison_table(cmp),
    ]
    cost = cmp.get("cost", {})
    if cost.get("load_average"):
        out.append(f"ns/step measured with load average {cost['load_average'][0]:.2f} on "
                   f"{cost['cpus']} CPUs.")
    notes = []
    for kind, runs in cmp["runs"].items():
        for name, row in runs.items():
            if "error" in row:
                notes.append(f"¹ {kind}, {display_name(name)}: the run failed: {row['error']}")
            elif row.get("failures"):
                notes += ["¹ " + line for line in failure_lines(
                    row["failures"], f"{kind}, PD + {display_name(name)}")]
    out += notes
    out.append("\nWhere the others beat the paper's AKF (means over the joints):")
    out += [textwrap.fill(line, WIDTH, initial_indent="  ", subsequent_indent="    ")
            for line in beats_akf(cmp)]
    out += ["\nThe model-aided AKF against the AKF with model errors (paper trajectory, means "
            "over the joints, RMS in mrad; rigid: akf_model_friction = false, the rigid-body "
            "terms only; else the plant's friction model too):", model_error_table(cmp)]
    return out


def _findings(results: Mapping[str, Any]) -> list[str]:
    out = [heading("Where we agree with the paper and where not")]
    for item in results["findings"]:
        tag = "AGREES " if item["agrees"] else "DIFFERS"
        text = f"[{tag}] {item['text']}"
        out.append(textwrap.fill(text, WIDTH, subsequent_indent=" " * 10, break_on_hyphens=False))
    return out


def _failures(results: Mapping[str, Any]) -> list[str]:
    """A heading and one line per estimator that failed in some run (with the defaults: the
    AKF of the N_R = N_Q = 100 evidence run)."""
    lines = [
        line
        for run, failures in results.get("estimator_failures", {}).items()
        for line in failure_lines(failures, f"run {run!r}")
    ]
    if not lines:
        return []
    return [heading("Estimators that failed (the runs went on without them)"), *lines]


def reproduce_summary(results: Mapping[str, Any]) -> str:
    """The printed summary of ``deltaest reproduce``."""
    out = [_title(results), *_table5(results), *_tracking(results), *_lambda(results)]
    if "evidence" in results:
        out += _evidence(results)
    if "comparison" in results:
        out += _comparison(results)
    out += _findings(results)
    out += _failures(results)
    return "\n".join(out)
