"""The ``deltaest`` command: reproduce, simulate, errors, and the files and numbers it promises."""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import deltaest as de
from deltaest import cli, paper
from deltaest.cli import simulate as simulate_command
from deltaest.cli import utils
from deltaest.paper import comparison, data, evidence, findings, metrics, sweeps

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "scenarios"

FIGURES = (
    "fig04_tracking_error_no_compensation.png",
    "fig05_estimated_disturbance.png",
    "fig06_tracking_akf_compensation.png",
    "fig07_lambda_akf_compensation.png",
    "fig08_tracking_lfdm_compensation.png",
    "fig09_lambda_lfdm_compensation.png",
    "fig10_tracking_amb_compensation.png",
    "fig11_lambda_amb_compensation.png",
)
NPZ = {
    "pd": "run_estimation.npz",
    "akf": "run_compensation_akf.npz",
    "lfdm": "run_compensation_lfdm.npz",
    "amb": "run_compensation_amb.npz",
}
SWEEPS = (
    "accel_noise",
    "velocity_noise",
    "akf_window",
    "akf_adaptation",
    "lfdm_sigma",
    "trajectory_period",
    "friction",
    "start",
    "seed",
)


def png_size(path: Path) -> tuple[int, int]:
    """Width and height from a PNG's IHDR chunk (fails on anything that is not a PNG)."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path.name} is not a PNG"
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


def load(path: Path) -> dict[str, Any]:
    return json.loads(path.read_text())


def per_joint(value: Any) -> None:
    """A list of three finite floats."""
    assert isinstance(value, list) and len(value) == 3, value
    assert all(isinstance(v, float) and math.isfinite(v) for v in value), value


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str, str]:
    """``deltaest reproduce`` on 1 s runs, in process; (out dir, stdout, stderr).

    Module-scoped, so captured by hand rather than with the function-scoped ``capsys``.
    """
    out = tmp_path_factory.mktemp("reproduce")
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        status = cli.main(["reproduce", "--out", str(out), "--duration", "1.0", "--seed", "3"])
    assert status == 0, stderr.getvalue()
    return out, stdout.getvalue(), stderr.getvalue()


# ---------------------------------------------------------------------------------------------
# reproduce
# ---------------------------------------------------------------------------------------------


def test_reproduce_writes_every_promised_file(reproduced: tuple[Path, str, str]) -> None:
    out, _, _ = reproduced
    for name in FIGURES:
        width, height = png_size(out / name)
        assert width >= 1200 and height >= 600, (name, width, height)
    # 150 dpi: the 14 in x 5.6 in lambda figure is 2100 x 840 pixels.
    assert png_size(out / "fig07_lambda_akf_compensation.png") == (2100, 840)
    png_size(out / "evidence_sensitivity.png")
    png_size(out / "comparison_estimators.png")
    for name in NPZ.values():
        with np.load(out / name) as z:
            assert set(z.files) == {
                "t",
                *de.simulation.CHANNELS,
                *(f"health_{name}" for name in de.simulation.ESTIMATORS),
            }
            assert z["t"].shape == (1000,) and z["theta"].shape == (1000, 3)
    results = load(out / "results.json")
    assert results["files"]["npz"] == NPZ
    assert sorted(results["files"]["figures"]) == sorted(
        [*FIGURES, "evidence_sensitivity.png", "comparison_estimators.png"]
    )
    assert {p.name for p in out.iterdir()} == {
        *FIGURES,
        "evidence_sensitivity.png",
        "comparison_estimators.png",
        *NPZ.values(),
        "results.json",
    }


def test_reproduce_json_keys_and_shapes(reproduced: tuple[Path, str, str]) -> None:
    results = load(reproduced[0] / "results.json")
    assert results["deltaest_version"] == de.__version__
    for key in ("mse", "paper_mse", "mse_transient", "mse_after_transient"):
        assert set(results[key]) == {"akf", "lfdm", "amb"}
        for value in results[key].values():
            per_joint(value)
    for key in ("tracking_rms", "tracking_rms_steady"):
        assert set(results[key]) == {"pd", "akf", "lfdm", "amb"}
        for value in results[key].values():
            per_joint(value)
    assert set(results["lambda_start"]) == {"akf", "lfdm", "amb"}
    for value in results["lambda_start"].values():
        per_joint(value)
        assert all(0.3 <= v <= 1.0 for v in value)  # k_t <= lambda <= 1 (eq. 35)
    for key in (
        "mse",
        "tracking_rms",
        "lambda_start",
        "lambda_start_window",
        "transient_end",
        "steady_after",
    ):
        assert key in results["definitions"]
    assert "minimum of lambda" in results["definitions"]["lambda_start"]
    assert results["scenario"]["seed"] == 3 and results["scenario"]["duration"] == 1.0
    de.Scenario(results["scenario"])  # the stored scenario is a valid scenario
    assert [f["topic"] for f in results["findings"]] == [
        "mse_ranking",
        "amb_mse",
        "akf_mse",
        "lfdm_mse",
        "estimation_transient",
        "lambda_start",
        "compensation_ranking",
        "lfdm_steady_state_error",
    ]
    assert all(isinstance(f["agrees"], bool) and f["text"] for f in results["findings"])


def test_reproduce_evidence_structure(reproduced: tuple[Path, str, str]) -> None:
    results = load(reproduced[0] / "results.json")
    ev = results["evidence"]
    for name in SWEEPS:
        table = ev[name]
        assert table["points"] and {"parameter", "question", "paper_value"} <= set(table)
        for point in table["points"]:
            assert "mse" in point or "error" in point
            if "mse" in point:
                for value in point["mse"].values():
                    per_joint(value)
    # N_R = N_Q = 100 runs: the R safeguard acts where eq. (14) is indefinite
    # (docs/estimators.md, Numerics); it failed at the second sample without it.
    assert "mse" in ev["akf_window"]["points"][-1]
    # The evidence runs use the main runs' plant: each sweep's base point is the estimation run.
    for name in SWEEPS:
        base = [p for p in ev[name]["points"] if p["value"] == ev[name]["paper_value"]]
        assert base and all(p["mse"] == results["mse"] for p in base), name
    assert "substeps_check" not in ev
    assert ev["amb_noise_fit"]["c1"] > 0.0
    for key in ("lfdm_lag_only", "amb_torque_one_sample_late", "true_compensation"):
        assert key in ev


def test_reproduce_mse_matches_the_saved_arrays(reproduced: tuple[Path, str, str]) -> None:
    out = reproduced[0]
    results = load(out / "results.json")
    with np.load(out / NPZ["pd"]) as z:
        for name in ("akf", "lfdm", "amb"):
            mse = np.mean((z["zeta"] - z[f"zeta_hat_{name}"]) ** 2, axis=0)
            np.testing.assert_allclose(results["mse"][name], mse, rtol=1e-12)
    window = results["definitions"]["lambda_start_window"]
    for method, file_name in NPZ.items():
        with np.load(out / file_name) as z:
            rms = np.sqrt(np.mean((z["theta_d"] - z["theta"]) ** 2, axis=0))
            np.testing.assert_allclose(results["tracking_rms"][method], rms, rtol=1e-12)
            if method != "pd":
                start = z["lam"][z["t"] < window].min(axis=0)
                np.testing.assert_allclose(results["lambda_start"][method], start, rtol=1e-12)


def test_reproduce_paper_values(reproduced: tuple[Path, str, str]) -> None:
    results = load(reproduced[0] / "results.json")
    table5 = {
        "akf": [0.0003, 0.0028, 0.0011],
        "lfdm": [0.0004, 0.0042, 0.0034],
        "amb": [0.0028, 0.0042, 0.0027],
    }
    assert results["paper_mse"] == table5
    assert results["paper_mse"] == {k: list(v) for k, v in paper.PAPER.mse.items()}
    assert results["paper_lambda_start"]["akf"][:2] == [0.87, 0.38]
    assert results["paper_lambda_start_any_joint"] == {"lfdm": 0.35}


def test_findings_quote_the_papers_numbers_from_its_one_table(
    reproduced: tuple[Path, str, str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Give the paper other numbers: every finding quotes the new ones, none the old."""
    results = load(reproduced[0] / "results.json")
    other = dataclasses.replace(
        paper.PAPER,
        mse={k: tuple(2 * v for v in values) for k, values in paper.PAPER.mse.items()},
        lambda_start={"akf": (0.61, 0.52, None), "lfdm": (None,) * 3, "amb": (None,) * 3},
        lambda_start_any_joint={"lfdm": 0.44},
        noise_variance=0.007,
    )
    monkeypatch.setattr(data, "PAPER", other)
    monkeypatch.setattr(findings, "PAPER", other)
    texts = {f["topic"]: f["text"] for f in findings.findings(results)}
    assert "paper AKF 0.61 (joint 1) and 0.52 (joint 2), LFDM 0.44." in texts["lambda_start"]
    assert "the stated 0.007." in texts["amb_mse"]
    assert "vs paper 0.0006/0.0056/0.0022" in texts["akf_mse"]
    assert "vs paper 0.0008/0.0084/0.0068" in texts["lfdm_mse"]
    for text in texts.values():
        for old in ("0.87", "0.38", "0.35", "stated 0.001", "paper 0.0003/"):
            assert old not in text, (old, text)


def test_reproduce_prints_summary_and_progress(reproduced: tuple[Path, str, str]) -> None:
    _, stdout, stderr = reproduced
    assert "Table 5" in stdout and "ratio = ours/paper" in stdout
    for row in ("AKF", "LFDM", "AMB", "PD alone", "PD + AKF"):
        assert row in stdout
    assert "DIFFERS" in stdout or "AGREES" in stdout
    lines = stderr.strip().splitlines()
    total = len(paper.MAIN_RUNS) + len(sweeps.sweep_specs(sweeps.sweeps(paper.paper_scenario())))
    total += sum(map(len, comparison.comparison_specs(paper.paper_scenario())))
    assert len(lines) == total
    assert lines[-1].startswith(f"[{total}/{total}] ")
    assert any("compensation: akf ..." in line for line in lines)
    # a run that repeats another exactly is shared, and said to be
    assert any("evidence: base (the same run as an earlier one) ... 0.0 s" in line
               for line in lines)


def test_reproduce_default_duration(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The paper's 10 s set (without the sensitivity runs, the comparison and the figures,
    which the 1 s set above checks): the arrays and results.json as promised."""
    assert cli.main(["reproduce", "--out", str(tmp_path), "--no-evidence", "--no-comparison",
                     "--no-figures"]) == 0
    results = load(tmp_path / "results.json")
    assert results["scenario"]["duration"] == 10.0 and results["scenario"]["seed"] == 1
    assert "evidence" not in results and "comparison" not in results
    with np.load(tmp_path / NPZ["pd"]) as z:
        assert z["t"].shape == (10_000,)
        for name in ("akf", "lfdm", "amb"):
            mse = np.mean((z["zeta"] - z[f"zeta_hat_{name}"]) ** 2, axis=0)
            np.testing.assert_allclose(results["mse"][name], mse, rtol=1e-12)
    # lambda starts where eq. (35) puts it for the initial error (the error only decreases).
    e0 = np.asarray(results["runs"]["akf"]["initial_abs_error"])
    for name in ("akf", "lfdm", "amb"):
        np.testing.assert_allclose(results["lambda_start"][name], 1.0 - 0.7 * e0, rtol=1e-12)
    assert {p.name for p in tmp_path.iterdir()} == {*NPZ.values(), "results.json"}
    assert results["files"]["figures"] == []
    assert "Table 5" in capsys.readouterr().out


# ---------------------------------------------------------------------------------------------
# reproduce: the comparison beyond the paper
# ---------------------------------------------------------------------------------------------


def _comparison_run(overrides: dict[str, Any], kind: str = "paper") -> de.SimulationResult:
    """A run of the comparison, built here from its description (1 s, seed 3 as the fixture)."""
    base = paper.paper_scenario(1.0, 3).to_dict()
    if kind != "paper":
        base["trajectory"] = {"kind": kind}
    return de.simulate(de.Scenario(base).with_overrides(**overrides))


def test_reproduce_comparison_record(reproduced: tuple[Path, str, str]) -> None:
    results = load(reproduced[0] / "results.json")
    cmp = results["comparison"]
    assert "not in the paper" in cmp["note"]
    assert cmp["trajectories"] == ["paper", "circle", "adept"]
    assert cmp["estimators"] == [
        "akf", "akf_decoupled", "lfdm", "amb", "momentum", "eso", "akf_model"
    ]
    for kind in cmp["trajectories"]:
        rows = cmp["runs"][kind]
        assert set(rows) == {"pd", "true", *cmp["estimators"]}
        for name, row in rows.items():
            keys = ["tracking_rms", "tracking_rms_steady", "max_abs_error_after_transient"]
            if name not in ("pd", "true"):
                keys += ["mse", "mse_after_transient", "estimate_peak_error_transient"]
            for key in keys:
                per_joint(row[key])
            assert row["failures"] == {}, (kind, name)
        # compensating with any estimator tracks better than PD alone, steady
        pd = np.mean(rows["pd"]["tracking_rms_steady"])
        for name in ("akf", "amb", "momentum", "eso"):
            assert np.mean(rows[name]["tracking_rms_steady"]) < pd, (kind, name)
    assert set(cmp["model_error"]["rows"]) == {"exact", "-10%", "+10%"}
    for rows in cmp["model_error"]["rows"].values():
        assert set(rows) == {"pd", "akf", "akf_model", "akf_model_rigid"}
        for name in ("akf", "akf_model", "akf_model_rigid"):
            per_joint(rows[name]["mse"])
            per_joint(rows[name]["tracking_rms_steady"])
    cost = cmp["cost"]
    assert set(cost["ns_per_step"]) == set(cmp["estimators"])
    for name, repeats in cost["ns_per_step_repeats"].items():
        assert len(repeats) == cost["repeats"] and all(v > 0 for v in repeats)
        assert cost["ns_per_step"][name] == sorted(repeats)[len(repeats) // 2]
    assert cost["samples"] == 1000 and "perf_counter" in cost["method"]
    assert cmp["plant"] == "Dormand–Prince 5(4) at tolerance 1e-8"
    # The paper trajectory's compensation runs of the paper's three are the main runs.
    for name in ("akf", "lfdm", "amb"):
        assert cmp["runs"]["paper"][name]["tracking_rms"] == results["tracking_rms"][name]
    for key in comparison.DEFINITIONS:
        assert key in cmp["definitions"]


def test_reproduce_comparison_numbers_are_those_of_the_runs_it_describes(
    reproduced: tuple[Path, str, str]
) -> None:
    """Rebuilt here from the description: the circle's estimation run (every observer), the
    Adept cycle compensated by the momentum observer, the model-aided AKF with the model 10 %
    short and light; and the decoupled AKF replayed over the estimation run is the filter a
    loop with akf.decoupled = true runs."""
    cmp = load(reproduced[0] / "results.json")["comparison"]
    windows = metrics.Windows.for_duration(1.0)
    est = _comparison_run({"controller": {"observers": ["momentum", "eso", "akf_model"]}},
                          "circle")
    for name, mse in est.mse().items():
        np.testing.assert_allclose(cmp["runs"]["circle"][name]["mse"], mse, rtol=1e-12)
    np.testing.assert_allclose(cmp["runs"]["circle"]["pd"]["tracking_rms"],
                               est.tracking_rms(), rtol=1e-12)
    run = _comparison_run({"compensate": "momentum"}, "adept")
    row = cmp["runs"]["adept"]["momentum"]
    np.testing.assert_allclose(row["tracking_rms_steady"],
                               run.tracking_rms(after=windows.steady_after), rtol=1e-12)
    late = np.abs(run.tracking_error())[run.t >= windows.transient_end].max(axis=0)
    np.testing.assert_allclose(row["max_abs_error_after_transient"], late, rtol=1e-12)
    robot = paper.paper_scenario()["robot"]
    model = {"model": {"la": 0.9 * robot["la"], "mp": 0.9 * robot["mp"]}}
    run = _comparison_run({"compensate": "akf_model", **model})
    np.testing.assert_allclose(cmp["model_error"]["rows"]["-10%"]["akf_model"]["tracking_rms"],
                               run.tracking_rms(), rtol=1e-12)
    run = _comparison_run({"compensate": "akf_model", "akf_model_friction": False})
    np.testing.assert_allclose(
        cmp["model_error"]["rows"]["exact"]["akf_model_rigid"]["tracking_rms"],
        run.tracking_rms(), rtol=1e-12)
    # the decoupled AKF: replayed over the estimation run = run in a loop of its own
    plain = _comparison_run({"duration": 0.3})
    looped = _comparison_run({"duration": 0.3, "akf": {"decoupled": True}})
    replayed = comparison.decoupled_estimate(plain)
    np.testing.assert_array_equal(replayed, looped.zeta_hat_akf)
    assert not np.array_equal(replayed, plain.zeta_hat_akf)


def test_reproduce_prints_the_comparison(reproduced: tuple[Path, str, str]) -> None:
    stdout = reproduced[1]
    section = stdout[stdout.index("Beyond the paper (ours, not in the paper)"):]
    for kind in ("paper", "circle", "adept"):
        for label in ("PD alone", "PD + AKF", "PD + AKF decoupled", "PD + LFDM", "PD + AMB",
                      "PD + momentum", "PD + ESO", "PD + AKF+model", "PD + true ζ (ref.)"):
            assert f"{kind}: {label} " in section, (kind, label)
    assert "Where the others beat the paper's AKF" in section
    assert "The model-aided AKF against the AKF with model errors" in section
    assert "time.perf_counter" in section


def test_reproduce_comparison_figure_draws_every_number(reproduced: tuple[Path, str, str]) -> None:
    """A bar per estimator and trajectory (PD alone too in the tracking panels), heights the
    record's; the true-zeta reference drawn; a cost bar per estimator."""
    from deltaest.paper.figures import comparison as comparison_figure

    cmp = load(reproduced[0] / "results.json")["comparison"]
    fig = comparison_figure(cmp)
    mse, steady, worst, cost = fig.axes[:4]
    n, kinds = len(cmp["estimators"]), len(cmp["trajectories"])
    assert len(mse.patches) == n * kinds and len(steady.patches) == (n + 1) * kinds
    assert mse.get_yscale() == steady.get_yscale() == worst.get_yscale() == "log"
    heights = sorted(p.get_height() for p in mse.patches)
    expected = sorted(float(np.mean(cmp["runs"][k][e]["mse"])) for k in cmp["trajectories"]
                      for e in cmp["estimators"])
    np.testing.assert_allclose(heights, expected, rtol=1e-12)
    assert len(steady.collections) == 1  # the true-zeta lines
    widths = sorted(p.get_width() for p in cost.patches)
    np.testing.assert_allclose(widths, sorted(cmp["cost"]["ns_per_step"].values()), rtol=1e-12)


def test_the_comparison_leaves_the_papers_numbers_unchanged() -> None:
    """Short runs without evidence: the main results with and without the comparison."""
    with_cmp, _ = paper.reproduce(0.3, 2, 2, evidence=False, comparison=True)
    without, _ = paper.reproduce(0.3, 2, 2, evidence=False, comparison=False)
    assert "comparison" in with_cmp and "comparison" not in without
    for key in ("mse", "mse_transient", "tracking_rms", "tracking_rms_steady", "lambda_start",
                "runs", "findings"):
        assert with_cmp[key] == without[key], key


def test_beats_akf_says_who_beats_the_akf_plainly() -> None:
    rows = {
        "akf": {"mse": [2.0, 2.0, 2.0], "tracking_rms_steady": [3e-3, 3e-3, 3e-3]},
        "momentum": {"mse": [1.0, 1.0, 1.0], "tracking_rms_steady": [1e-3, 2e-3, 3e-3]},
        "eso": {"mse": [3.0, 3.0, 3.0], "tracking_rms_steady": [4e-3, 4e-3, 4e-3]},
    }
    (line,) = comparison.beats_akf({"runs": {"circle": rows}})
    assert line == (
        "circle: MSE smaller than the AKF's (2.00e+00): momentum 1.00e+00; steady tracking "
        "better than PD + AKF's (3.00 mrad): momentum 2.00"
    )
    rows["momentum"] = rows["eso"]
    assert comparison.beats_akf({"runs": {"circle": rows}})[0].count("none") == 2


def test_paper_scenario_is_the_default_scenario() -> None:
    """paper_scenario() writes out the simulator's defaults: it runs the default experiment."""
    explicit = de.simulate(paper.paper_scenario(duration=0.2))
    implicit = de.simulate({"duration": 0.2})
    for name, value in explicit.arrays().items():
        np.testing.assert_array_equal(value, implicit.arrays()[name], err_msg=name)


def test_first_order_lag_of_a_step() -> None:
    """Z[1] sampled with zero-order hold is 1 − a^(k+1), a = e^(−σT)."""
    y = evidence.first_order_lag(np.ones((50, 3)), 5.0, 1e-3)
    a = math.exp(-5e-3)
    np.testing.assert_allclose(y[:, 1], 1.0 - a ** np.arange(1, 51), rtol=1e-12)


# ---------------------------------------------------------------------------------------------
# simulate
# ---------------------------------------------------------------------------------------------


def run_cli(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    status = cli.main(argv)
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def test_simulate_with_a_scenario_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status, out, err = run_cli(
        [
            "simulate",
            "--scenario",
            str(EXAMPLES / "circle_akf.toml"),
            "--duration",
            "0.4",
            "--out",
            str(tmp_path),
        ],
        capsys,
    )
    assert status == 0, err
    assert {p.name for p in tmp_path.iterdir()} == {
        "run.npz",
        "results.json",
        "tracking.png",
        "estimates.png",
        "lambda.png",
    }
    results = load(tmp_path / "results.json")
    assert results["scenario"]["compensate"] == "akf"
    assert results["scenario"]["trajectory"]["kind"] == "circle"
    assert results["scenario"]["duration"] == 0.4
    with np.load(tmp_path / "run.npz") as z:
        assert z["t"].shape == (400,)
        for name in ("akf", "lfdm", "amb"):
            mse = np.mean((z["zeta"] - z[f"zeta_hat_{name}"]) ** 2, axis=0)
            np.testing.assert_allclose(results["mse"][name], mse, rtol=1e-12)
        rms = np.sqrt(np.mean((z["theta_d"] - z["theta"]) ** 2, axis=0))
        np.testing.assert_allclose(results["tracking_rms"], rms, rtol=1e-12)
    assert "MSE" in out and "[1/2] simulate" in err and "[2/2] simulate: compensate=none" in err


def test_simulate_set_overrides_reach_the_simulator(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = [
        "simulate",
        "--duration",
        "0.3",
        "--compensate",
        "lfdm",
        "--seed",
        "7",
        "--velocity-noise-var",
        "0.01",
        "--set",
        "akf.n_r=1e4",
        "--set",
        "robot.mp=0.3",
        "--set",
        "lfdm.sigma=2,5,5",
        "--set",
        "substeps=10",
        "--out",
        str(tmp_path),
        "--no-figures",
    ]
    status, _, err = run_cli(argv, capsys)
    assert status == 0, err
    expected = {
        "duration": 0.3,
        "compensate": "lfdm",
        "seed": 7,
        "substeps": 10,
        "sensors": {"velocity_noise_var": 0.01},
        "akf": {"n_r": 1e4},
        "robot": {"mp": 0.3},
        "lfdm": {"sigma": [2.0, 5.0, 5.0]},
    }
    results = load(tmp_path / "results.json")
    # results.json records every value, defaults included: the overrides are there ...
    stored = results["scenario"]
    assert stored == de.Scenario(expected).resolved().to_dict()
    for key in ("duration", "compensate", "seed", "substeps"):
        assert stored[key] == expected[key]
    assert stored["sensors"]["velocity_noise_var"] == 0.01
    assert stored["akf"]["n_r"] == 1e4 and stored["robot"]["mp"] == 0.3
    assert stored["lfdm"]["sigma"] == [2.0, 5.0, 5.0]
    # ... and so are the defaults, e.g. Table 2's arm length and Table 4's P(0)
    assert stored["robot"]["la"] == 0.18 and stored["akf"]["p0"] == [100.0] * 9
    assert {p.name for p in tmp_path.iterdir()} == {"run.npz", "results.json"}
    direct = de.simulate(expected)
    with np.load(tmp_path / "run.npz") as z:
        for name, value in direct.arrays().items():
            np.testing.assert_array_equal(z[name], value, err_msg=name)
    # the stored record alone reproduces the run bit for bit
    again = de.simulate(stored)
    for name, value in direct.arrays().items():
        np.testing.assert_array_equal(again.arrays()[name], value, err_msg=name)
    default = de.simulate({"duration": 0.3, "compensate": "lfdm", "seed": 7, "substeps": 10})
    assert not np.allclose(default.zeta_hat_lfdm, direct.zeta_hat_lfdm)


@pytest.mark.parametrize(
    ("text", "value"),
    [
        ("1e4", 1e4),
        ("3", 3),
        ("[1, 2, 3]", [1, 2, 3]),
        ("2,5,5", [2.0, 5.0, 5.0]),
        ("true", True),
        ("circle", "circle"),
        ('"home"', "home"),
    ],
)
def test_parse_value(text: str, value: object) -> None:
    assert simulate_command.parse_value(text) == value


# ---------------------------------------------------------------------------------------------
# Errors: one line naming the problem, status 2, no traceback
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["simulate", "--bogus"], "--bogus"),
        (["simulate", "--compensate", "kalman"], "kalman"),
        (["simulate", "--trajectory", "square"], "square"),
        (["simulate", "--duration", "-1"], "--duration"),
        (["simulate", "--set", "nosuch.key=1"], "nosuch"),
        (["simulate", "--set", "akf.nr=3"], "nr"),
        (["simulate", "--set", "akf"], "[SECTION.]KEY=VALUE"),
        (["simulate", "--set", "akf.n_r=abc", "--duration", "0.1"], "n_r"),
        (["simulate", "--set", "robot.mp=-1", "--duration", "0.1"], "mp"),
        (["simulate", "--set", "trajectory.center=[0,0,-0.1]", "--duration", "0.1"], "workspace"),
        (["simulate", "--scenario", "/nonexistent/scenario.toml"], "nonexistent"),
        (["reproduce", "--seed", "one"], "--seed"),
        (["reproduce", "--seed", "-1"], "--seed"),
        (["simulate", "--seed", "-1"], "--seed"),
        (["simulate", "--set", "seed=-1", "--duration", "0.1"], "seed must be a non-negative"),
        (["simulate", "--set", "substeps=2.5", "--duration", "0.1"], "substeps must be an int"),
        (["simulate", "--set", "akf.adaptive=yes", "--duration", "0.1"], "akf.adaptive"),
        (["simulate", "--set", "trajectory.kind=[1,2]", "--duration", "0.1"], "kind"),
        (["reproduce", "--jobs", "0"], "--jobs"),
        (["frobnicate"], "frobnicate"),
        ([], "no command"),
    ],
)
def test_bad_input_exits_2_with_one_line(
    argv: list[str], needle: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    status, out, err = run_cli(
        [*argv, "--out", str(tmp_path)] if argv and argv[0] in ("simulate", "reproduce") else argv,
        capsys,
    )
    assert status == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("deltaest: error: ") and needle in lines[0], lines[0]
    assert "Traceback" not in err and out == ""


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        ("duration = 1.0\nwrong_key = 3\n", "wrong_key"),
        ("[akf]\nn_rr = 3\n", "n_rr"),
        ('compensate = "kalman"\n', "kalman"),
        ("duration = = 1\n", "scenario.toml"),
        ('[trajectory]\nkind = "circle"\nheight = 0.1\n', "height"),
        ('[robot]\nla = "long"\n', "la"),
    ],
)
def test_bad_scenario_file_exits_2(
    content: str, needle: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "scenario.toml"
    path.write_text(content)
    status, _, err = run_cli(["simulate", "--scenario", str(path), "--out", str(tmp_path)], capsys)
    assert status == 2
    assert len(err.strip().splitlines()) == 1 and needle in err, err


@pytest.mark.parametrize(
    ("name", "content", "needle"),
    [
        ("scenario.json", "[1, 2, 3]", "table"),
        ("scenario.json", '{"duration": ', "not valid JSON"),
        ("scenario.yaml", "duration: 1", ".toml or .json"),
    ],
)
def test_bad_scenario_json_exits_2(
    name: str, content: str, needle: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / name
    path.write_text(content)
    status, out, err = run_cli(
        ["simulate", "--scenario", str(path), "--out", str(tmp_path / "o")], capsys
    )
    assert status == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and needle in err, err
    assert not (tmp_path / "o").exists()  # nothing written for a bad scenario


def test_out_that_is_a_file_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "taken").write_text("a file")
    status, _, err = run_cli([*QUICK, "--out", str(tmp_path / "taken")], capsys)
    assert status == 2 and len(err.strip().splitlines()) == 1 and "taken" in err, err
    assert (tmp_path / "taken").read_text() == "a file"


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, _ = run_cli(["--version"], capsys)
    assert status == 0 and out.strip() == f"deltaest {de.__version__}"


def test_python_dash_m(tmp_path: Path) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "deltaest", "--version"],
        capture_output=True,
        text=True,
        check=False,
        cwd=tmp_path,
    )
    assert done.returncode == 0 and done.stdout.strip() == f"deltaest {de.__version__}"
    done = subprocess.run(
        [sys.executable, "-m", "deltaest", "simulate", "--set", "x"],
        capture_output=True,
        text=True,
        check=False,
        cwd=tmp_path,
    )
    assert done.returncode == 2 and done.stderr.startswith("deltaest: error:")


@pytest.mark.parametrize("name", ["paper_default.toml", "circle_akf.toml", "adept_cycle.toml"])
def test_example_scenarios_load(name: str) -> None:
    scenario = de.Scenario.from_file(EXAMPLES / name)
    result = de.simulate(scenario.with_overrides(duration=0.2, substeps=10))
    assert np.all(np.isfinite(result.theta))


def test_paper_default_example_is_paper_scenario() -> None:
    from_file = de.Scenario.from_file(EXAMPLES / "paper_default.toml").resolved()
    assert from_file.to_dict() == paper.paper_scenario().to_dict()


# ---------------------------------------------------------------------------------------------
# Output safety: earlier runs, --force, no half-written files
# ---------------------------------------------------------------------------------------------

QUICK = ["simulate", "--duration", "0.2", "--set", "substeps=10"]


def snapshot(directory: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in directory.iterdir() if p.is_file()}


def test_out_holding_an_earlier_run_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert run_cli([*QUICK, "--no-figures", "--out", str(tmp_path)], capsys)[0] == 0
    before = snapshot(tmp_path)
    for argv in ([*QUICK, "--seed", "2"], ["reproduce", "--duration", "0.2"]):
        status, out, err = run_cli([*argv, "--out", str(tmp_path)], capsys)
        assert status == 2 and out == ""
        lines = err.strip().splitlines()
        assert len(lines) == 1 and "earlier run" in lines[0] and "--force" in lines[0], err
    assert snapshot(tmp_path) == before  # nothing touched


def test_force_removes_the_earlier_runs_files_only(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert run_cli([*QUICK, "--out", str(tmp_path)], capsys)[0] == 0
    assert (tmp_path / "tracking.png").exists()
    (tmp_path / "notes.txt").write_text("mine")
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "results.json").write_text("{}")
    (tmp_path / ".run.4242.partial.npz").write_bytes(b"half")  # left by a killed run
    status, _, err = run_cli(
        [*QUICK, "--seed", "2", "--no-figures", "--force", "--out", str(tmp_path)], capsys
    )
    assert status == 0, err
    # the earlier run's figures are gone: no stale figure beside the new results
    assert {p.name for p in tmp_path.iterdir()} == {"run.npz", "results.json", "notes.txt", "data"}
    assert (tmp_path / "notes.txt").read_text() == "mine"
    assert (tmp_path / "data" / "results.json").read_text() == "{}"
    assert load(tmp_path / "results.json")["scenario"]["seed"] == 2


def test_unrelated_files_do_not_make_an_earlier_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "notes.txt").write_text("mine")
    status, _, err = run_cli([*QUICK, "--no-figures", "--out", str(tmp_path)], capsys)
    assert status == 0, err
    assert (tmp_path / "notes.txt").read_text() == "mine"


def test_a_failed_write_leaves_no_half_written_file(tmp_path: Path) -> None:
    target = tmp_path / "results.json"

    def half(path: Path) -> None:
        path.write_text('{"mse": [1, ')
        raise OSError(28, "No space left on device")

    with pytest.raises(OSError, match="No space"):
        utils.write_atomic(target, half)
    assert list(tmp_path.iterdir()) == []
    target.write_text("old")
    with pytest.raises(OSError, match="No space"):
        utils.write_atomic(target, half)
    assert [p.name for p in tmp_path.iterdir()] == ["results.json"]
    assert target.read_text() == "old"  # the complete earlier file, not a mix


def test_a_failed_write_during_simulate_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def broken(self: de.SimulationResult, path: Path) -> None:
        Path(path).write_bytes(b"PK half")
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr(de.SimulationResult, "save_npz", broken)
    status, out, err = run_cli([*QUICK, "--out", str(tmp_path)], capsys)
    assert status == 2 and out == ""
    lines = [line for line in err.strip().splitlines() if not line.startswith("[1/1]")]
    assert len(lines) == 1 and "No space left on device" in lines[0], err
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------------------------------
# Input: a trajectory kind on top of a file of another kind
# ---------------------------------------------------------------------------------------------


def test_trajectory_option_overrides_the_files_kind(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    source = EXAMPLES / "paper_default.toml"
    argv = ["simulate", "--scenario", str(source), "--trajectory", "circle", "--duration", "0.3"]
    status, _, err = run_cli(
        [*argv, "--set", "substeps=10", "--no-figures", "--out", str(tmp_path)], capsys
    )
    assert status == 0, err
    assert "trajectory.height" in err  # the user is told which key was dropped
    stored = load(tmp_path / "results.json")["scenario"]
    assert stored["trajectory"]["kind"] == "circle" and "height" not in stored["trajectory"]
    # the file's circle-compatible keys are kept: the run is that circle
    expected = de.Scenario.from_file(source).to_dict()
    expected["trajectory"] = {
        k: v
        for k, v in expected["trajectory"].items()
        if k in ("center", "radius", "period", "start")
    }
    expected["trajectory"]["kind"] = "circle"
    direct = de.simulate({**expected, "duration": 0.3, "substeps": 10})
    with np.load(tmp_path / "run.npz") as z:
        np.testing.assert_array_equal(z["theta_d"], direct.theta_d)


def test_set_trajectory_kind_switches_like_the_option(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["simulate", "--scenario", str(EXAMPLES / "circle_akf.toml"), "--duration", "0.1"]
    argv += ["--set", "substeps=5", "--no-figures"]
    status, _, err = run_cli([*argv, "--trajectory", "adept", "--out", str(tmp_path / "a")], capsys)
    assert status == 0, err
    status, _, err = run_cli(
        [*argv, "--set", "trajectory.kind=adept", "--out", str(tmp_path / "b")], capsys
    )
    assert status == 0 and "trajectory.center" in err, err
    with np.load(tmp_path / "a" / "run.npz") as a, np.load(tmp_path / "b" / "run.npz") as b:
        np.testing.assert_array_equal(a["theta_d"], b["theta_d"])
    status, _, err = run_cli(
        [*argv, "--set", "trajectory.kind=square", "--out", str(tmp_path)], capsys
    )
    assert status == 2 and "square" in err and len(err.strip().splitlines()) == 1, err


@pytest.mark.parametrize("kind", ["paper", "circle", "adept"])
def test_every_trajectory_option_works_on_every_example(
    kind: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for name in ("paper_default.toml", "circle_akf.toml", "adept_cycle.toml"):
        out = tmp_path / name
        argv = ["simulate", "--scenario", str(EXAMPLES / name), "--trajectory", kind]
        argv += ["--duration", "0.1", "--set", "substeps=5", "--no-figures", "--out", str(out)]
        status, _, err = run_cli(argv, capsys)
        assert status == 0, (name, err)
        assert load(out / "results.json")["scenario"]["trajectory"]["kind"] == kind


# ---------------------------------------------------------------------------------------------
# A run's own record as its scenario; runs too long for memory
# ---------------------------------------------------------------------------------------------


def test_simulate_accepts_a_runs_results_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    first, again = tmp_path / "run1", tmp_path / "again"
    argv = [*QUICK, "--compensate", "amb", "--seed", "5", "--set", "akf.n_r=1e4", "--no-figures"]
    assert run_cli([*argv, "--out", str(first)], capsys)[0] == 0
    record = first / "results.json"
    status, _, err = run_cli(
        ["simulate", "--scenario", str(record), "--no-figures", "--out", str(again)], capsys
    )
    assert status == 0, err
    assert load(again / "results.json")["scenario"] == load(record)["scenario"]
    with np.load(first / "run.npz") as a, np.load(again / "run.npz") as b:
        for name in a.files:
            np.testing.assert_array_equal(a[name], b[name], err_msg=name)


@pytest.mark.parametrize("command", ["simulate", "reproduce"])
def test_a_run_too_long_for_memory_is_one_line(
    command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = [command, "--duration", "1e12", "--out", str(tmp_path / "out")]
    status, out, err = run_cli(argv, capsys)
    assert status == 2 and out == ""
    assert not (tmp_path / "out").exists()  # refused before anything is written
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("deltaest: error: ") and "memory" in lines[0], lines[0]
    assert "duration" in lines[0] and "B of memory" in lines[0], lines[0]
