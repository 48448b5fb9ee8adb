"""``deltaest simulate``: one scenario, from a file, the options and ``--set``, written out."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from .. import __version__
from ..consistency import summary_lines
from ..estimation import simulation_consistency
from ..paper.metrics import DEFINITIONS, Windows, run_metrics
from ..paper.report import format_table, heading, mse_table
from ..scenario import COMPENSATIONS, SECTIONS, TOP_LEVEL, TRAJECTORIES, TRAJECTORY_KEYS, Scenario
from ..simulation import SimulationResult, check_memory, display_name, failure_lines, simulate
from . import utils
from .utils import CliError

HELP = "run one scenario"
DESCRIPTION = (
    "Run one closed-loop experiment and write figures, the arrays and results.json. Options "
    "apply on top of --scenario (a scenario file or a run's results.json), and --set on top "
    "of both."
)
#: tracking.png draws the PD-alone run of the same scenario behind a compensated run when that
#: costs at most this many plant substeps (samples × substeps: 20 s of the paper's run).
BASELINE_BUDGET = 2_000_000
#: The numbers of one run that results.json reports.
REPORTED = (
    "mse",
    "mse_transient",
    "mse_after_transient",
    "tracking_rms",
    "tracking_rms_steady",
    "lambda_start",
    "initial_abs_error",
    "max_abs_error",
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--scenario",
        type=Path,
        metavar="FILE",
        help="scenario file (.toml or .json), or the results.json of an earlier run",
    )
    parser.add_argument("--compensate", choices=COMPENSATIONS, help="estimate fed back (eq. 35)")
    parser.add_argument(
        "--trajectory",
        choices=TRAJECTORIES,
        help="desired trajectory kind; keys of the scenario's trajectory that this kind does "
        "not take are dropped",
    )
    parser.add_argument("--duration", type=utils.positive_float, metavar="S", help="run length, s")
    parser.add_argument("--seed", type=utils.seed, metavar="N", help="noise seed")
    parser.add_argument(
        "--velocity-noise-var",
        type=utils.nonnegative_float,
        metavar="VAR",
        help="variance of the pseudo-velocity noise, rad^2/s^2",
    )
    parser.add_argument(
        "--accel-noise-var",
        type=utils.nonnegative_float,
        metavar="VAR",
        help="variance of the accelerometer noise, m^2/s^4",
    )
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="[SECTION.]KEY=VALUE",
        help="override one value (JSON or comma-separated numbers), repeatable; a key of a "
        "section or a top-level key, e.g. --set akf.n_r=1e4 --set robot.mp=0.3 "
        "--set lfdm.sigma=2,5,5 --set substeps=50",
    )
    utils.add_output_arguments(parser, "deltaest-simulate")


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
        if (section, key) == ("trajectory", "kind") and str(value) in TRAJECTORY_KEYS:
            switch_trajectory_kind(config, value, f"--set {path}={text}")
        else:
            current[key] = value
    else:
        raise CliError(f"--set expects [SECTION.]KEY=VALUE with at most one dot, got {path!r}")


def switch_trajectory_kind(config: dict[str, Any], kind: str, option: str) -> None:
    """Make the trajectory ``kind`` and drop the keys of the old kind that it does not take,
    naming them on stderr (``option``: the option that asked for it)."""
    trajectory = dict(config.get("trajectory", {}))
    dropped = sorted(set(trajectory) - TRAJECTORY_KEYS[kind])
    config["trajectory"] = {k: v for k, v in trajectory.items() if k not in dropped}
    config["trajectory"]["kind"] = kind
    if dropped:
        print(
            f"{utils.PROG}: note: {option} drops "
            + ", ".join(f"trajectory.{k}" for k in dropped)
            + f" (not keys of the {kind!r} trajectory)",
            file=sys.stderr,
        )


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """The scenario of ``simulate``: file, then the explicit options, then ``--set``."""
    config: dict[str, Any] = {}
    if args.scenario is not None:
        config = Scenario.from_file(args.scenario).to_dict()
    for key in ("compensate", "duration", "seed"):
        if getattr(args, key) is not None:
            config[key] = getattr(args, key)
    if args.trajectory is not None:
        switch_trajectory_kind(config, args.trajectory, f"--trajectory {args.trajectory}")
    for key in ("velocity_noise_var", "accel_noise_var"):
        if getattr(args, key) is not None:
            config.setdefault("sensors", {})[key] = getattr(args, key)
    for assignment in args.overrides:
        apply_override(config, assignment)
    return Scenario(config)


def simulate_results(result: SimulationResult, seconds: float) -> dict[str, Any]:
    """results.json of ``deltaest simulate``."""
    if result.record_every > 1:
        duration = result.samples * result.dt
    else:
        duration = float(result.t[-1] + (result.t[1] - result.t[0])) if result.t.size > 1 else 0.0
    windows = Windows.for_duration(duration)
    metrics = run_metrics(result, windows)
    after = min(0.5, duration / 4)
    return {
        "deltaest_version": __version__,
        "scenario": result.scenario.resolved().to_dict(),
        "definitions": {**DEFINITIONS, **windows.__dict__},
        **{key: metrics[key] for key in REPORTED},
        "akf_consistency": (
            simulation_consistency(result, after=after)
            if result.all_fresh("akf") and result.record_every == 1
            else {
                "after": after,
                "skipped": "the AKF missed samples (faults): no replay"
                if result.record_every == 1
                else f"recorded every {result.record_every} samples: no replay",
            }
        ),
        "faults": result.fault_report(),
        "runtime_s": seconds,
    }


def summary(results: dict[str, Any]) -> str:
    """The printed summary of ``deltaest simulate``."""
    sc = results["scenario"]
    rows = [
        ["whole run", *(f"{1e3 * v:.3f}" for v in results["tracking_rms"])],
        [
            f"t ≥ {results['definitions']['steady_after']:g} s",
            *(f"{1e3 * v:.3f}" for v in results["tracking_rms_steady"]),
        ],
    ]
    window = results["definitions"]["lambda_start_window"]
    consistency = results["akf_consistency"]
    faults = results.get("faults", {})
    health = faults.get("health", {})
    touched = any(h.get("held", 0) or h.get("failed", 0) for h in health.values())
    return "\n".join(
        [
            *failure_lines(faults.get("failures", {})),
            (
                f"deltaest {results['deltaest_version']}: compensate={sc['compensate']}, "
                f"trajectory={sc['trajectory']['kind']}, {sc['duration']:g} s, seed {sc['seed']}"
            ),
            heading("MSE of the estimated disturbance, eq. (38), (N·m)^2"),
            mse_table(results["mse"]),
            heading("Tracking RMS, mrad"),
            format_table(["window", "joint 1", "joint 2", "joint 3"], rows),
            f"lambda start (min over t < {window:g} s): "
            + ", ".join(f"{v:.3f}" for v in results["lambda_start"]),
            *(
                [
                    heading("Faults"),
                    "injected: "
                    + ", ".join(f"{k} {v}" for k, v in faults["injected"].items()),
                    format_table(
                        ["estimator", "fresh", "held", "failed"],
                        [[display_name(name), *map(str, h.values())] for name, h in health.items()],
                    ),
                ]
                if touched or any(faults.get("injected", {}).values())
                else []
            ),
            heading(f"AKF consistency, t ≥ {consistency['after']:g} s"),
            *(
                [consistency["skipped"]]
                if "skipped" in consistency
                else summary_lines(consistency)
            ),
        ]
    )


def baseline_scenario(scenario: Scenario) -> Scenario | None:
    """The same scenario with PD alone (``compensate = "none"``), drawn behind the run in
    tracking.png; None when the run compensates nothing or the baseline is not cheap (more than
    :data:`BASELINE_BUDGET` plant substeps)."""
    config = scenario.config
    if config.compensate == "none" or plant_substeps(scenario) > BASELINE_BUDGET:
        return None
    return Scenario({**scenario.to_dict(), "compensate": "none"})


def plant_substeps(scenario: Scenario) -> float:
    """The plant integrator's steps of a run: samples × substeps (what a run costs)."""
    config = scenario.config
    return config.duration / config.dt * config.substeps


def simulate_figures(
    result: SimulationResult, window: float, baseline: SimulationResult | None = None
) -> dict[str, Any]:
    """The figures of ``deltaest simulate`` by file name: tracking.png (with the PD-alone
    ``baseline`` behind the run when given), estimates.png and, when an estimate is fed back,
    lambda.png; every title names the scenario."""
    from ..paper import figures
    from ..plotting import label

    comp = result.scenario.get("compensate", "none")
    run_label = "PD alone" if comp == "none" else f"PD + {label(comp)}"
    title = "Tracking error"
    if comp != "none" and baseline is None:
        title += (
            f" (PD alone not drawn: the run takes {plant_substeps(result.scenario):.3g} plant "
            f"substeps, over {BASELINE_BUDGET:.3g})"
        )
    drawn = {
        "tracking.png": figures.tracking(result, title, reference=baseline, label=run_label),
        "estimates.png": figures.estimates(result, "Estimated disturbance"),
    }
    if comp != "none":
        drawn["lambda.png"] = figures.lambda_trace(
            result, "Tuning gain lambda, eq. (35), scaling the fed-back estimate", window
        )
    return drawn


def write_figures(
    out: Path, result: SimulationResult, window: float, baseline: SimulationResult | None = None
) -> list[Path]:
    """Write :func:`simulate_figures` into ``out``."""
    drawn = simulate_figures(result, window, baseline)
    return [utils.write_figure(out / name, fig) for name, fig in drawn.items()]


def run(args: argparse.Namespace) -> int:
    scenario = scenario_from_args(args)
    check_memory(scenario)  # every value checked, and the run's size, before anything is written
    out = utils.prepare_out(args.out, args.force)
    base = None if args.no_figures else baseline_scenario(scenario)
    total = 1 if base is None else 2
    started = time.perf_counter()
    result = simulate(scenario)
    seconds = time.perf_counter() - started
    utils.progress(1, total, f"simulate: compensate={scenario.get('compensate', 'none')}", seconds)
    baseline = None
    if base is not None:
        started = time.perf_counter()
        baseline = simulate(base)
        utils.progress(
            2, 2, "simulate: compensate=none, PD alone for tracking.png", time.perf_counter() - started
        )
    results = simulate_results(result, seconds)
    files = [utils.write_npz(out / utils.SIMULATE_NPZ, result)]
    if not args.no_figures:
        window = results["definitions"]["lambda_start_window"]
        files += write_figures(out, result, window, baseline)
    results["files"] = [p.name for p in files]
    utils.write_json(out / utils.RESULTS, results)
    print(summary(results))
    print(f"\nwrote {len(files) + 1} files to {out}")
    return 0
