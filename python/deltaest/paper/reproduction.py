"""The paper's experiment set (section 6) and the sensitivity runs that explain where we differ.

:func:`reproduce` runs, on the "paper" trajectory of docs/simulation.md,

* the **estimation run**: PD alone, AKF, LFDM and AMB observing side by side (Figure 4,
  Table 5, Figure 5);
* three **compensation runs** with AKF, LFDM or AMB in the loop (Figures 6–11);
* the **evidence** (:mod:`.sweeps`, :mod:`.evidence`): estimation runs that each vary one
  suspected cause of a difference from the paper, a compensation run with the true disturbance
  as a reference, and quantities derived from the estimation run's arrays without new runs;
* the **comparison** (:mod:`.comparison`, not in the paper): every estimator, the baselines
  of docs/estimators.md included, on three trajectories, with its C++ cost per step.

It returns a JSON-ready dictionary with the :mod:`.findings`. Nothing here is tuned towards the
paper's values: every parameter is the paper's, and sweeps only vary one cause at a time.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from .. import __version__
from ..scenario import Scenario
from ..simulation import ESTIMATORS, SimulationResult, check_memory
from .data import PAPER, paper_ranking, paper_scenario
from .comparison import build_comparison, comparison_specs, step_costs
from .evidence import build_evidence
from .findings import findings
from .comparison import estimation_metrics, tracking_metrics
from .metrics import DEFINITIONS, METHODS, Windows, run_metrics
from .runner import ProgressFn, Runner, RunSpec
from .sweeps import Sweep, sweep_specs, sweeps

MAIN_RUNS: tuple[RunSpec, ...] = (
    RunSpec("pd", "estimation: PD alone, AKF/LFDM/AMB observing", {"compensate": "none"}),
    RunSpec("akf", "compensation: akf", {"compensate": "akf"}),
    RunSpec("lfdm", "compensation: lfdm", {"compensate": "lfdm"}),
    RunSpec("amb", "compensation: amb", {"compensate": "amb"}),
)

MainRunsFn = Callable[[Mapping[str, SimulationResult]], None]


def evidence_specs(scenario: Scenario) -> tuple[tuple[Sweep, ...], list[RunSpec]]:
    """The sweeps around ``scenario`` and the runs they need."""
    all_sweeps = sweeps(scenario)
    return all_sweeps, sweep_specs(all_sweeps)


def reproduce(
    duration: float = 10.0,
    seed: int = 1,
    jobs: int = 2,
    progress: ProgressFn | None = None,
    evidence: bool = True,
    on_main_runs: MainRunsFn | None = None,
    comparison: bool = True,
) -> tuple[dict[str, Any], dict[str, SimulationResult]]:
    """Run the paper's set (and, unless ``evidence=False``, the sensitivity runs; unless
    ``comparison=False``, the comparison of every estimator beyond the paper).

    Every run uses the default plant (docs/simulation.md, "Plant integration"); a run that
    another one repeats exactly (the evidence's base run is the estimation run) is run once.
    ``on_main_runs(main)`` is called in this thread as soon as the main
    runs are done, while the evidence runs go on (e.g. to draw figures meanwhile).

    Returns (results, main runs): ``results`` is the JSON-ready dictionary written to
    results.json (without file names); the main runs are keyed pd, akf, lfdm, amb.
    Raises ``ValueError`` if one of the main runs fails.
    """
    scenario = paper_scenario(duration, seed)
    check_memory(scenario)  # at once, not once per run
    windows = Windows.for_duration(duration)
    all_sweeps, ev_specs = evidence_specs(scenario) if evidence else ((), [])
    cmp_est, cmp_comp = comparison_specs(scenario) if comparison else ([], [])
    total = len(MAIN_RUNS) + len(ev_specs) + len(cmp_est) + len(cmp_comp)
    started = time.perf_counter()
    with Runner(scenario, jobs, total, progress) as runner:
        main_futures = runner.submit(MAIN_RUNS)
        ev_futures = runner.submit(
            ev_specs, lambda r: (run_metrics(r, windows), r.fault_report()["failures"])
        )
        cmp_est_futures = runner.submit(cmp_est, lambda r: (r, estimation_metrics(r, windows)))
        cmp_comp_futures = runner.submit(cmp_comp, lambda r: tracking_metrics(r, windows))
        main = _main_runs(runner.collect(main_futures))
        if on_main_runs is not None:
            on_main_runs(main)
        reduced = runner.collect(ev_futures)
        cmp_reduced = runner.collect(cmp_est_futures)
        cmp_tracking = runner.collect(cmp_comp_futures)
    cmp_runs = {k: v if isinstance(v, Exception) else v[0] for k, v in cmp_reduced.items()}
    cmp_metrics = {k: v[1] for k, v in cmp_reduced.items() if not isinstance(v, Exception)}
    runs = {
        k: v if isinstance(v, Exception) else {**v[0], "failures": v[1]}
        for k, v in reduced.items()
    }
    metrics = {name: run_metrics(result, windows) for name, result in main.items()}
    results = _assemble(scenario, windows, metrics)
    # An estimator that failed in any run (none does with the defaults): which, when and why.
    failed = [
        *((name, result.fault_report()["failures"]) for name, result in main.items()),
        *((name, v[1]) for name, v in reduced.items() if not isinstance(v, Exception)),
        *((name, r.fault_report()["failures"]) for name, r in cmp_runs.items()
          if not isinstance(r, Exception)),
        *((name, v["failures"]) for name, v in cmp_tracking.items()
          if not isinstance(v, Exception)),
    ]
    results["estimator_failures"] = {name: f for name, f in failed if f}
    if evidence:
        results["evidence"] = build_evidence(main["pd"], all_sweeps, runs, windows)
    if comparison:
        cost_started = time.perf_counter()  # every simulation has ended: nothing else runs
        paper_run = cmp_runs["comparison/paper/estimation"]
        results["comparison"] = build_comparison(
            cmp_runs, cmp_tracking, windows, scenario, cmp_metrics
        )
        if not isinstance(paper_run, Exception):
            results["comparison"]["cost"] = step_costs(paper_run)
        results["comparison"]["cost_runtime_s"] = time.perf_counter() - cost_started
    results["findings"] = findings(results)
    results["runtime_s"] = time.perf_counter() - started
    return results, main


def _main_runs(got: Mapping[str, Any]) -> dict[str, SimulationResult]:
    """The main runs in MAIN_RUNS order; ValueError naming each that failed (once, when all
    failed for the same reason)."""
    failed = {name: str(value) for name, value in got.items() if isinstance(value, Exception)}
    if len(failed) == len(got) and len(set(failed.values())) == 1:
        raise ValueError(f"every main run failed: {next(iter(failed.values()))}")
    if failed:
        raise ValueError("main run failed: " + "; ".join(f"{k}: {v}" for k, v in failed.items()))
    return {spec.name: got[spec.name] for spec in MAIN_RUNS}


def _assemble(scenario: Scenario, windows: Windows, metrics: Mapping[str, Any]) -> dict[str, Any]:
    est = metrics["pd"]
    return {
        "deltaest_version": __version__,
        "scenario": scenario.to_dict(),
        "trajectory_note": "the paper does not state its trajectory; this is the 'paper' "
        "trajectory of docs/simulation.md, starting at rest at home with an initial error",
        "definitions": {**DEFINITIONS, **windows.__dict__},
        "mse": est["mse"],
        "paper_mse": {k: list(v) for k, v in PAPER.mse.items()},
        "mse_transient": est["mse_transient"],
        "mse_after_transient": est["mse_after_transient"],
        "ranking": {
            "ours": [_ranking(est["mse"], j) for j in range(3)],
            "paper": [paper_ranking(j) for j in range(3)],
        },
        "tracking_rms": {m: metrics[m]["tracking_rms"] for m in METHODS},
        "tracking_rms_steady": {m: metrics[m]["tracking_rms_steady"] for m in METHODS},
        "lambda_start": {m: metrics[m]["lambda_start"] for m in ESTIMATORS},
        "paper_lambda_start": {k: list(v) for k, v in PAPER.lambda_start.items()},
        "paper_lambda_start_any_joint": dict(PAPER.lambda_start_any_joint),
        "runs": dict(metrics),
    }


def _ranking(mse: Mapping[str, Sequence[float]], joint: int) -> list[str]:
    """Estimators from the smallest to the largest MSE at ``joint`` (0-based)."""
    return sorted(ESTIMATORS, key=lambda name: mse[name][joint])
