"""The ``deltaest`` command: ``reproduce`` the paper's section 6, or ``simulate`` one scenario.

    deltaest reproduce [--out DIR] [--seed N] [--duration S] [--jobs N] [--no-evidence]
                       [--no-figures]
    deltaest simulate [--scenario FILE] [--compensate M] [--trajectory K] [--duration S]
                      [--seed N] [--velocity-noise-var V] [--accel-noise-var V]
                      [--set section.key=value ...] [--out DIR] [--no-figures]
    deltaest --version

Bad options or scenarios print one line naming the problem and exit with status 2.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import textwrap
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from . import __version__, experiments, paper
from .scenario import COMPENSATIONS, SECTIONS, TOP_LEVEL, TRAJECTORIES, Scenario
from .simulation import ESTIMATORS, SimulationResult, simulate

PROG = "deltaest"
WIDTH = 100


class CliError(Exception):
    """A problem with the command line or the scenario; reported in one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser that raises :class:`CliError` instead of printing usage and exiting."""

    def error(self, message: str) -> NoReturn:
        raise CliError(message)


# ---------------------------------------------------------------------------------------------
# Argument parsing
# ---------------------------------------------------------------------------------------------


def _finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def _positive_float(text: str) -> float:
    value = _finite_float(text)
    if not value > 0.0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def _nonnegative_float(text: str) -> float:
    value = _finite_float(text)
    if not value >= 0.0:
        raise argparse.ArgumentTypeError(f"expected a non-negative number, got {text!r}")
    return value


def _int_at_least(text: str, low: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < low:
        raise argparse.ArgumentTypeError(f"expected at least {low}, got {text!r}")
    return value


def _positive_int(text: str) -> int:
    return _int_at_least(text, 1)


def _seed(text: str) -> int:
    """A noise seed: the SplitMix64 state, an unsigned 64-bit integer."""
    value = _int_at_least(text, 0)
    if value >= 2**64:
        raise argparse.ArgumentTypeError(f"expected a seed below 2**64, got {text!r}")
    return value


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``deltaest`` command."""
    parser = _Parser(
        prog=PROG,
        description="Disturbance estimation and compensation for Delta "
        "robots (AKF, LFDM, AMB): reproduce the paper's experiments or run one.",
    )
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    rep = sub.add_parser(
        "reproduce",
        help="run the paper's experiment set (section 6)",
        description="Run the paper's estimation and compensation experiments "
        "on the 'paper' trajectory, the sensitivity runs that explain the "
        "differences, and write figures, arrays and results.json.",
    )
    rep.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        default=Path("deltaest-reproduce"),
        help="output directory (default: %(default)s)",
    )
    rep.add_argument("--seed", type=_seed, default=1, metavar="N", help="noise seed (default: 1)")
    rep.add_argument(
        "--duration",
        type=_positive_float,
        default=10.0,
        metavar="S",
        help="length of every run in s (default: 10, as in the paper)",
    )
    rep.add_argument(
        "--jobs",
        type=_positive_int,
        default=min(4, os.cpu_count() or 1),
        metavar="N",
        help="simulations run in parallel (default: %(default)s)",
    )
    rep.add_argument(
        "--no-evidence",
        action="store_true",
        help="skip the sensitivity runs (the explanations then lack evidence)",
    )
    rep.add_argument("--no-figures", action="store_true", help="write no PNG files")

    sim = sub.add_parser(
        "simulate",
        help="run one scenario",
        description="Run one closed-loop experiment and write figures, the "
        "arrays and results.json. Options apply on top of --scenario, and "
        "--set on top of both.",
    )
    sim.add_argument("--scenario", type=Path, metavar="FILE", help="scenario file (.toml or .json)")
    sim.add_argument("--compensate", choices=COMPENSATIONS, help="estimate fed back (eq. 35)")
    sim.add_argument("--trajectory", choices=TRAJECTORIES, help="desired trajectory kind")
    sim.add_argument("--duration", type=_positive_float, metavar="S", help="run length, s")
    sim.add_argument("--seed", type=_seed, metavar="N", help="noise seed")
    sim.add_argument(
        "--velocity-noise-var",
        type=_nonnegative_float,
        metavar="VAR",
        help="variance of the pseudo-velocity noise, rad^2/s^2",
    )
    sim.add_argument(
        "--accel-noise-var",
        type=_nonnegative_float,
        metavar="VAR",
        help="variance of the accelerometer noise, m^2/s^4",
    )
    sim.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="[SECTION.]KEY=VALUE",
        help="override one value (JSON or comma-separated numbers), repeatable; a key of a "
        "section or a top-level key, e.g. --set akf.n_r=1e4 --set robot.mp=0.3 "
        "--set lfdm.sigma=2,5,5 --set substeps=50",
    )
    sim.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        default=Path("deltaest-simulate"),
        help="output directory (default: %(default)s)",
    )
    sim.add_argument("--no-figures", action="store_true", help="write no PNG files")
    return parser


def parse_value(text: str) -> Any:
    """A --set value: JSON (numbers, lists, true/false, quoted strings), else comma-separated
    numbers, else the bare string (e.g. ``circle``)."""
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        pass
    if "," in text:
        try:
            return [float(part) for part in text.split(",")]
        except ValueError:
            pass
    return text


def apply_override(config: dict[str, Any], assignment: str) -> None:
    """Apply one ``section.key=value`` (or top-level ``key=value``) to a scenario dict."""
    path, sep, text = assignment.partition("=")
    if not sep or not path:
        raise CliError(f"--set expects [SECTION.]KEY=VALUE, got {assignment!r}")
    value = parse_value(text)
    parts = path.strip().split(".")
    if len(parts) == 1:
        if parts[0] in SECTIONS:
            raise CliError(f"--set {path}: give a key of [{parts[0]}], e.g. {parts[0]}.KEY=VALUE")
        if parts[0] not in TOP_LEVEL:
            raise CliError(
                f"--set: unknown scenario key {parts[0]!r}; top-level keys are "
                f"{sorted(TOP_LEVEL)}, sections {sorted(SECTIONS)}"
            )
        config[parts[0]] = value
    elif len(parts) == 2:
        section, key = parts
        if section not in SECTIONS:
            raise CliError(f"--set: unknown section {section!r}; sections are {sorted(SECTIONS)}")
        current = config.setdefault(section, {})
        if not isinstance(current, dict):
            raise CliError(f"scenario section [{section}] must be a table")
        current[key] = value
    else:
        raise CliError(f"--set expects [SECTION.]KEY=VALUE with at most one dot, got {path!r}")


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """The scenario of ``simulate``: file, then the explicit options, then ``--set``."""
    config: dict[str, Any] = {}
    if args.scenario is not None:
        config = Scenario.from_file(args.scenario).to_dict()
    for key in ("compensate", "duration", "seed"):
        if getattr(args, key) is not None:
            config[key] = getattr(args, key)
    if args.trajectory is not None:
        config.setdefault("trajectory", {})["kind"] = args.trajectory
    for key in ("velocity_noise_var", "accel_noise_var"):
        if getattr(args, key) is not None:
            config.setdefault("sensors", {})[key] = getattr(args, key)
    for assignment in args.overrides:
        apply_override(config, assignment)
    return Scenario(config)


# ---------------------------------------------------------------------------------------------
# Text output
# ---------------------------------------------------------------------------------------------


def format_table(headers: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """Columns padded to their widest cell: the first left-aligned, the others right-aligned."""
    widths = [max(len(str(r[i])) for r in [headers, *rows]) for i in range(len(headers))]

    def line(cells: Sequence[str]) -> str:
        out = [str(cells[0]).ljust(widths[0])]
        out += [str(c).rjust(w) for c, w in zip(cells[1:], widths[1:], strict=True)]
        return "  ".join(out).rstrip()

    rule = "  ".join("-" * w for w in widths)
    return "\n".join([line(headers), rule, *(line(r) for r in rows)])


def _e(value: float | None, fmt: str = ".2e") -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "—"
    return format(value, fmt)


def _heading(text: str) -> str:
    return f"\n{text}\n{'=' * min(len(text), WIDTH)}"


def mse_table(
    mse: Mapping[str, Sequence[float]], paper_mse: Mapping[str, Sequence[float]] | None = None
) -> str:
    """Per estimator and joint: ours, and with ``paper_mse`` the paper's value and the ratio."""
    headers = ["estimator"]
    for j in (1, 2, 3):
        headers += [f"j{j} ours", "paper", "ratio"] if paper_mse else [f"joint {j}"]
    rows = []
    for name in ESTIMATORS:
        row = [name.upper()]
        for j in range(3):
            row.append(_e(mse[name][j]))
            if paper_mse:
                row += [_e(paper_mse[name][j], ".1e"), _e(mse[name][j] / paper_mse[name][j], ".3g")]
        rows.append(row)
    return format_table(headers, rows)


def tracking_table(results: Mapping[str, Any]) -> str:
    """Tracking RMS per method and joint, whole run and steady state, in mrad."""
    labels = {"pd": "PD alone", "akf": "PD + AKF", "lfdm": "PD + LFDM", "amb": "PD + AMB"}
    rows = []
    whole, steady = results["tracking_rms"], results["tracking_rms_steady"]
    for method in experiments.METHODS:
        rows.append(
            [
                labels[method],
                *(f"{1e3 * v:.2f}" for v in whole[method]),
                *(f"{1e3 * v:.2f}" for v in steady[method]),
            ]
        )
    ref = results.get("evidence", {}).get("true_compensation", {}).get("true", {})
    if "tracking_rms" in ref:
        rows.append(
            [
                "PD + true zeta (ref.)*",
                *(f"{1e3 * v:.2f}" for v in ref["tracking_rms"]),
                *(f"{1e3 * v:.2f}" for v in ref["tracking_rms_steady"]),
            ]
        )
    after = results["definitions"]["steady_after"]
    headers = [
        "method",
        "j1 all",
        "j2 all",
        "j3 all",
        f"j1 t≥{after:g}s",
        f"j2 t≥{after:g}s",
        f"j3 t≥{after:g}s",
    ]
    return format_table(headers, rows)


def lambda_table(results: Mapping[str, Any]) -> str:
    """λ start values per compensation run and joint, ours next to the paper's quoted ones."""
    rows = []
    for name in ESTIMATORS:
        quoted = results["paper_lambda_start"][name]
        rows.append(
            [
                name.upper(),
                *(f"{v:.3f}" for v in results["lambda_start"][name]),
                *(_e(v, ".2f") for v in quoted),
            ]
        )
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
        if "error" in point:
            rows.append([label, "fails¹", "fails¹", "fails¹"])
            notes.append(f"¹ {label}: {point['error']}")
            continue
        rows.append([label, *(_e(float(np.mean(point["mse"][n]))) for n in ESTIMATORS)])
    return "\n".join([format_table([table["parameter"], "AKF", "LFDM", "AMB"], rows), *notes])


def reproduce_summary(results: Mapping[str, Any]) -> str:
    """The printed summary of ``deltaest reproduce``."""
    sc = results["scenario"]
    out = [
        (
            f"deltaest {results['deltaest_version']}: the experiments of section 6, "
            f"'{sc['trajectory']['kind']}' trajectory from home, {sc['duration']:g} s, "
            f"T = {sc['dt'] * 1e3:g} ms, substeps {sc['substeps']}, seed {sc['seed']}"
        )
    ]
    out.append(
        _heading(
            "Table 5: MSE of the estimated disturbance, eq. (38), (N·m)^2, "
            "estimation run (PD alone)"
        )
    )
    out.append(mse_table(results["mse"], results["paper_mse"]))
    out.append("ratio = ours/paper\n")
    rank = results["ranking"]
    out.append(
        format_table(
            ["ranking, best first", "joint 1", "joint 2", "joint 3"],
            [
                [who, *(" < ".join(rank[who][j]).upper() for j in range(3))]
                for who in ("ours", "paper")
            ],
        )
    )
    out.append(_heading("Tracking RMS of e = theta_d - theta, mrad (Figures 4, 6, 8, 10)"))
    out.append(tracking_table(results))
    if "evidence" in results:
        out.append(
            f"* evidence run, substeps = {results['evidence']['true_compensation']['substeps']}"
        )
    out.append(
        _heading(
            "lambda start value, min of lambda over t < "
            f"{results['definitions']['lambda_start_window']:g} s (Figures 7, 9, 11)"
        )
    )
    out.append(lambda_table(results))
    out.append(
        "paper, LFDM (joint not stated): 0.35; ours, smallest over the joints: "
        f"{min(results['lambda_start']['lfdm']):.3f}"
    )
    if "evidence" in results:
        ev = results["evidence"]
        check = ev["substeps_check"]
        out.append(_heading("Evidence: estimation runs varying one cause, MSE mean over joints"))
        out.append(
            f"base = the paper's settings; evidence runs use substeps = "
            f"{check.get('evidence_substeps')}, which changes the base MSE by at most "
            f"{100 * check.get('max_relative_mse_difference', math.nan):.2g} % "
            f"against substeps = {check.get('main_substeps')}"
        )
        for name in (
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
        ):
            out.append(f"\n{ev[name]['question']}")
            out.append(sweep_table(ev[name]))
        lag = ev["lfdm_lag_only"]
        late = ev["amb_torque_one_sample_late"]
        out.append("\nDerived from the estimation run (no new runs), per joint:")
        out.append(
            format_table(
                ["quantity", "joint 1", "joint 2", "joint 3"],
                [
                    ["LFDM MSE", *map(_e, lag["lfdm_mse"])],
                    ["MSE of zeta - Z[zeta] (lag only)", *map(_e, lag["lag_only_mse"])],
                    ["AMB MSE", *map(_e, results["mse"]["amb"])],
                    ["AMB MSE, torque one sample late", *map(_e, late["mse"])],
                    [
                        f"AMB max error t<{late['window_s']:g}s, late [N·m]",
                        *(_e(v, ".3g") for v in late["max_abs_error_start"]),
                    ],
                    [
                        f"velocity reversals t≥{results['definitions']['transient_end']:g}s",
                        *map(str, ev["velocity_reversals"]),
                    ],
                ],
            )
        )
    out.append(_heading("Where we agree with the paper and where not"))
    for item in results["findings"]:
        tag = "AGREES " if item["agrees"] else "DIFFERS"
        out.append(
            textwrap.fill(
                f"[{tag}] {item['text']}",
                WIDTH,
                subsequent_indent=" " * 10,
                break_on_hyphens=False,
            )
        )
    return "\n".join(out)


def simulate_summary(results: Mapping[str, Any]) -> str:
    """The printed summary of ``deltaest simulate``."""
    sc = results["scenario"]
    out = [
        (
            f"deltaest {results['deltaest_version']}: compensate="
            f"{sc.get('compensate', 'none')}, "
            f"trajectory={sc.get('trajectory', {}).get('kind', 'paper')}, "
            f"{sc.get('duration', 10.0):g} s, seed {sc.get('seed', 1)}"
        )
    ]
    out.append(_heading("MSE of the estimated disturbance, eq. (38), (N·m)^2"))
    out.append(mse_table(results["mse"]))
    out.append(_heading("Tracking RMS, mrad"))
    rows = [
        ["whole run", *(f"{1e3 * v:.3f}" for v in results["tracking_rms"])],
        [
            f"t ≥ {results['definitions']['steady_after']:g} s",
            *(f"{1e3 * v:.3f}" for v in results["tracking_rms_steady"]),
        ],
    ]
    out.append(format_table(["window", "joint 1", "joint 2", "joint 3"], rows))
    out.append(
        "lambda start (min over t < "
        f"{results['definitions']['lambda_start_window']:g} s): "
        + ", ".join(f"{v:.3f}" for v in results["lambda_start"])
    )
    return "\n".join(out)


def _progress(done: int, total: int, label: str, seconds: float) -> None:
    print(f"[{done}/{total}] {label} ... {seconds:.1f} s", file=sys.stderr, flush=True)


# ---------------------------------------------------------------------------------------------
# Files
# ---------------------------------------------------------------------------------------------


def _json_ready(value: Any) -> Any:
    """NumPy values to plain Python; NaN and inf to None (results.json is strict JSON)."""
    if isinstance(value, Mapping):
        return {str(k): _json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(v) for v in value]
    if isinstance(value, np.ndarray):
        return _json_ready(value.tolist())
    if isinstance(value, (np.floating, float)):
        value = float(value)
        return value if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def write_json(path: Path, data: Mapping[str, Any]) -> Path:
    path.write_text(json.dumps(_json_ready(data), indent=2, allow_nan=False) + "\n")
    return path


def _make_out(path: Path) -> Path:
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CliError(f"cannot create output directory {str(path)!r}: {exc.strerror}") from exc
    return path


NPZ_NAMES = {
    "pd": "run_estimation.npz",
    "akf": "run_compensation_akf.npz",
    "lfdm": "run_compensation_lfdm.npz",
    "amb": "run_compensation_amb.npz",
}


def main_run_files(
    out: Path, window: float, runs: Mapping[str, SimulationResult], with_figures: bool = True
) -> list[Path]:
    """The arrays of the four main runs and (``with_figures``) Figures 4–11 from them."""
    paths = []
    for name, file_name in NPZ_NAMES.items():
        runs[name].save_npz(out / file_name)
        paths.append(out / file_name)
    if with_figures:
        paths += paper_figures(out, window, runs)
    return paths


def paper_figures(out: Path, window: float, runs: Mapping[str, SimulationResult]) -> list[Path]:
    """Figures 4–11 of the paper from the four main runs."""
    from . import figures

    paths = []
    pd = runs["pd"]
    paths.append(
        figures.tracking(
            pd,
            out / "fig04_tracking_error_no_compensation.png",
            "Figure 4: tracking error without disturbance compensation (PD alone)",
            label="PD alone",
        )
    )
    paths.append(
        figures.estimates(
            pd,
            out / "fig05_estimated_disturbance.png",
            "Figure 5: estimated disturbance, three joints, three methods (estimation run, "
            "no compensation)",
        )
    )
    for fig_no, name in ((6, "akf"), (8, "lfdm"), (10, "amb")):
        paths.append(
            figures.tracking(
                runs[name],
                out / f"fig{fig_no:02d}_tracking_{name}_compensation.png",
                f"Figure {fig_no}: tracking error with disturbance compensation using "
                f"{name.upper()}",
                reference=pd,
                label=f"PD + {name.upper()} compensation",
            )
        )
        paths.append(
            figures.lambda_trace(
                runs[name],
                out / f"fig{fig_no + 1:02d}_lambda_{name}_compensation.png",
                f"Figure {fig_no + 1}: the tuning gain lambda (eq. 35) with compensation using "
                f"{name.upper()}",
                window,
                paper.PAPER_LAMBDA_START[name],
                paper.PAPER_LAMBDA_START_ANY_JOINT.get(name),
            )
        )
    return paths


def run_reproduce(args: argparse.Namespace) -> int:
    """``deltaest reproduce``: runs, figures 4–11 while the evidence runs go on, results.json."""
    out = _make_out(args.out)
    started = time.perf_counter()
    window = experiments.Windows.for_duration(args.duration).lambda_start_window
    files: list[Path] = []

    def write_main(runs: Mapping[str, SimulationResult]) -> None:
        files.extend(main_run_files(out, window, runs, not args.no_figures))

    results, _ = experiments.reproduce(
        args.duration,
        args.seed,
        args.jobs,
        _progress,
        evidence=not args.no_evidence,
        on_main_runs=write_main,
    )
    if "evidence" in results and not args.no_figures:
        from . import figures

        files.append(
            figures.evidence(results["evidence"], paper.PAPER_MSE, out / "evidence_sensitivity.png")
        )
    results["files"] = {
        "npz": dict(NPZ_NAMES),
        "figures": [p.name for p in files if p.suffix == ".png"],
    }
    results["runtime_s"] = time.perf_counter() - started
    files.append(write_json(out / "results.json", results))
    print(reproduce_summary(results))
    print(f"\nwrote {len(files)} files to {out} in {results['runtime_s']:.1f} s")
    return 0


def simulate_results(result: SimulationResult, seconds: float) -> dict[str, Any]:
    """results.json of ``deltaest simulate``."""
    duration = float(result.t[-1] + (result.t[1] - result.t[0])) if result.t.size > 1 else 0.0
    windows = experiments.Windows.for_duration(duration)
    metrics = experiments.run_metrics(result, windows)
    return {
        "deltaest_version": __version__,
        "scenario": result.scenario.resolved().to_dict(),
        "definitions": {**experiments.DEFINITIONS, **windows.__dict__},
        **{
            k: metrics[k]
            for k in (
                "mse",
                "mse_transient",
                "mse_after_transient",
                "tracking_rms",
                "tracking_rms_steady",
                "lambda_start",
                "initial_abs_error",
                "max_abs_error",
            )
        },
        "runtime_s": seconds,
    }


def run_simulate(args: argparse.Namespace) -> int:
    """``deltaest simulate``."""
    scenario = scenario_from_args(args)
    out = _make_out(args.out)
    started = time.perf_counter()
    result = simulate(scenario)
    seconds = time.perf_counter() - started
    _progress(1, 1, f"simulate: compensate={scenario.get('compensate', 'none')}", seconds)
    results = simulate_results(result, seconds)
    result.save_npz(out / "run.npz")
    names = ["run.npz"]
    if not args.no_figures:
        from . import figures

        comp = scenario.get("compensate", "none")
        names += [
            figures.tracking(
                result, out / "tracking.png", f"Tracking error (compensate = {comp})"
            ).name,
            figures.estimates(
                result, out / "estimates.png", f"Estimated disturbance (compensate = {comp})"
            ).name,
            figures.lambda_trace(
                result,
                out / "lambda.png",
                f"Tuning gain lambda, eq. (35) (compensate = {comp})",
                results["definitions"]["lambda_start_window"],
            ).name,
        ]
    results["files"] = names
    write_json(out / "results.json", results)
    print(simulate_summary(results))
    print(f"\nwrote {len(names) + 1} files to {out}")
    return 0


# ---------------------------------------------------------------------------------------------
# Entry point
# ---------------------------------------------------------------------------------------------


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``deltaest`` command; returns the exit status (0 ok, 2 bad input, 1 failure)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except CliError as exc:
        return _fail(str(exc))
    except SystemExit as exc:  # --help, --version
        return int(exc.code or 0)
    if args.command is None:
        return _fail("no command given; use 'reproduce' or 'simulate' (see --help)")
    try:
        if args.command == "reproduce":
            return run_reproduce(args)
        return run_simulate(args)
    except CliError as exc:
        return _fail(str(exc))
    except (ValueError, TypeError, OSError) as exc:
        return _fail(_one_line(exc))


def _one_line(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.filename is not None:
        return f"{exc.strerror or exc}: {exc.filename}"
    return " ".join(str(exc).split()) or type(exc).__name__


def _fail(message: str, status: int = 2) -> int:
    print(f"{PROG}: error: {message}", file=sys.stderr)
    return status
