"""``deltaest estimate`` and ``deltaest identify``: the files they write hold the library's numbers,
a bad log is one line naming the file, row and column with exit status 2, and ``simulate``
reports the AKF's consistency."""

from __future__ import annotations

import json
import re
import tomllib

import numpy as np
import pytest

import deltaest as de
from deltaest.cli import main


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory) -> tuple[de.SimulationResult, object]:
    run = de.simulate({"duration": 1.2, "substeps": 10, "compensate": "akf",
                       "trajectory": {"kind": "adept", "start": "trajectory"}})
    path = tmp_path_factory.mktemp("logs") / "run.csv"
    run.save_log(path)
    return run, path


def test_estimate_writes_the_estimates_and_the_mse(sim_log, tmp_path, capsys) -> None:
    run, path = sim_log
    out = tmp_path / "est"
    assert main(["estimate", str(path), "--out", str(out)]) == 0
    data = np.genfromtxt(out / "estimates.csv", delimiter=",", names=True)
    assert data.dtype.names[:4] == ("t", "zeta_hat_akf_1", "zeta_hat_akf_2", "zeta_hat_akf_3")
    for name in ("akf", "lfdm", "amb"):
        got = np.column_stack([data[f"zeta_hat_{name}_{j}"] for j in (1, 2, 3)])
        assert np.array_equal(got, getattr(run, f"zeta_hat_{name}")), name
    summary = json.loads((out / "summary.json").read_text())
    for name, mse in run.mse().items():
        assert summary["mse"][name] == list(mse)
    assert summary["consistency"]["nis"]["dof"] == 6 and "nees" in summary["consistency"]
    for fig in ("estimates.png", "error.png", "consistency.png"):
        assert (out / fig).stat().st_size > 1000
    printed = capsys.readouterr().out
    assert "MSE against the log's ground truth" in printed and "NIS mean" in printed
    # an earlier run is refused without --force
    assert main(["estimate", str(path), "--out", str(out), "--no-figures"]) == 2
    assert "earlier run" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("args", "message"),
    [(["--estimators", ""], "--estimators needs comma-separated names, got ''"),
     (["--estimators", "akf,,lfdm"], "--estimators needs comma-separated names, got 'akf,,lfdm'"),
     (["--joints", "a,b,c"], "--joints applies to ROS 2 bags (.mcap) only, not to run.csv"),
     (["--imu-topic", "/arm/imu"], "--imu-topic applies to ROS 2 bags (.mcap) only"),
     (["--joint-topic", "/arm/js"], "--joint-topic applies to ROS 2 bags (.mcap) only")],
)
def test_options_that_would_be_ignored_are_refused(sim_log, tmp_path, capsys, args,
                                                    message) -> None:
    """An empty estimator list ran the defaults, and the bag options did nothing on a CSV."""
    _, path = sim_log
    out = tmp_path / "o"
    assert main(["estimate", str(path), "--out", str(out), *args]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_estimate_options(sim_log, tmp_path) -> None:
    _, path = sim_log
    text = path.read_text().replace("theta1,", "joint_a_pos,", 1)
    renamed = tmp_path / "renamed.csv"
    renamed.write_text(text)
    robot = tmp_path / "robot.toml"
    robot.write_text("[robot]\nla = 0.18\n[akf]\nn_r = 1e4\n")
    out = tmp_path / "o"
    assert main(["estimate", str(renamed), "--map", "theta1=joint_a_pos", "--estimators",
                 "akf", "--robot", str(robot), "--set", "akf.n_q=2e4", "--out", str(out),
                 "--no-figures"]) == 0
    data = np.genfromtxt(out / "estimates.csv", delimiter=",", names=True)
    assert data.dtype.names == ("t", "zeta_hat_akf_1", "zeta_hat_akf_2", "zeta_hat_akf_3")
    lib = de.estimate(de.load_log(path), robot={"la": 0.18}, estimators=("akf",),
                      config={"akf": {"n_r": 1e4, "n_q": 2e4}})
    got = np.column_stack([data[f"zeta_hat_akf_{j}"] for j in (1, 2, 3)])
    assert np.array_equal(got, lib.estimates["akf"])


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda rows: rows.__setitem__(7, rows[7].replace(",", ",x", 1)),
         r"bad\.csv, row 4 \(line 8\), column theta1: not a number: 'x"),
        (lambda rows: rows.__setitem__(9, rows[8]),
         r"bad\.csv, row 6 \(line 10\), column t: .*repeats the time"),
    ],
)
def test_a_bad_log_is_one_line_with_status_2(sim_log, tmp_path, capsys, edit, message) -> None:
    _, path = sim_log
    rows = path.read_text().splitlines()
    edit(rows)
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(rows) + "\n")
    assert main(["estimate", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("deltaest: error: ")
    assert re.search(message, err), err
    assert not (tmp_path / "o" / "estimates.csv").exists()


def test_identify_writes_a_friction_section(sim_log, tmp_path, capsys) -> None:
    _, path = sim_log
    out = tmp_path / "id"
    assert main(["identify", str(path), "--out", str(out)]) == 0
    friction = tomllib.loads((out / "friction.toml").read_text())["friction"]
    assert sorted(friction) == [f"gamma{i}" for i in range(1, 7)]
    assert all(len(v) == 3 for v in friction.values())
    de.Scenario({"friction": friction})  # usable in a scenario as it is
    report = json.loads((out / "identify.json").read_text())
    assert len(report["joints"]) == 3 and "AMB" in report["source"]["zeta"]
    assert (out / "friction.png").stat().st_size > 1000
    assert "joint 3: gamma1..6" in capsys.readouterr().out


def test_simulate_reports_the_akf_consistency(tmp_path, capsys) -> None:
    out = tmp_path / "sim"
    assert main(["simulate", "--duration", "1", "--set", "substeps=10", "--out", str(out),
                 "--no-figures"]) == 0
    results = json.loads((out / "results.json").read_text())
    cons = results["akf_consistency"]
    assert cons["nees"]["dof"] == 9 and cons["nis"]["dof"] == 6
    assert "NEES mean" in capsys.readouterr().out
