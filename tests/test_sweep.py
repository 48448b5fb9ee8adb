"""Sweeps on Dask (deltaest.sweeps, de.sweep): the specification, derived seeds, a 2-worker LocalCluster
against the serial run, resuming, failures recorded, and a real `dask scheduler` + `dask worker`
pair of processes on 127.0.0.1."""

from __future__ import annotations

import csv
import os
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import deltaest as de
from deltaest import sweeps as sw
from deltaest.cli import main

pytest.importorskip("dask.distributed")

BASE = {"duration": 0.3, "compensate": "akf", "substeps": 10, "plant": {"integrator": "rk4"}}
SPEC = {
    "scenario": BASE,
    "grid": {"akf.n_r": [1e4, 1e5], "compensate": ["akf", "amb"]},
    "random": {"runs": 2, "seed": 5, "robot.mp": {"uniform": [0.1, 0.4]}},
}


def test_points_are_the_grid_times_the_draws_with_derived_seeds() -> None:
    spec = sw.SweepSpec.from_dict(SPEC)
    points = spec.points()
    assert len(points) == 2 * 2 * 2
    assert spec.swept == ["akf.n_r", "compensate", "robot.mp"]
    assert [p["akf.n_r"] for p in points] == [1e4] * 4 + [1e5] * 4
    # The same two draws for every grid combination, inside their bounds.
    draws = [p["robot.mp"] for p in points]
    assert draws[:2] == draws[2:4] == draws[4:6] == draws[6:]
    assert all(0.1 <= m <= 0.4 for m in draws) and draws[0] != draws[1]
    # Seeds: a function of the root seed and the run index only, all different.
    seeds = [p["seed"] for p in points]
    assert seeds == [sw.derived_seed(5, i) for i in range(8)]
    assert len(set(seeds)) == 8 and all(0 <= s < 2**63 for s in seeds)
    assert sw.SweepSpec.from_dict(SPEC).points() == points  # reproducible
    other = sw.SweepSpec.from_dict({**SPEC, "random": {**SPEC["random"], "seed": 6}}).points()
    assert [p["robot.mp"] for p in other] != draws
    # The scenario of a point carries its values.
    config = spec.scenario_of(points[5])
    assert config["akf"]["n_r"] == 1e5 and config["compensate"] == "akf"
    assert config["robot"]["mp"] == points[5]["robot.mp"] and config["seed"] == seeds[5]
    assert config["duration"] == 0.3


def test_keys_joined_by_commas_vary_together() -> None:
    spec = sw.SweepSpec.from_dict(
        {"grid": {"sensors.velocity_noise_var,sensors.accel_noise_var": [[1e-5, 2e-5], [1, 2]]}}
    )
    assert spec.swept == ["sensors.velocity_noise_var", "sensors.accel_noise_var"]
    points = spec.points()
    assert [(p["sensors.velocity_noise_var"], p["sensors.accel_noise_var"]) for p in points] == [
        (1e-5, 2e-5),
        (1, 2),
    ]
    assert spec.scenario_of(points[1])["sensors"] == {"velocity_noise_var": 1, "accel_noise_var": 2}
    with pytest.raises(ValueError, match="each value must be a list of 2"):
        sw.SweepSpec.from_dict({"grid": {"robot.mp,robot.la": [[0.1, 0.2], [0.3]]}})


def test_distributions_draw_what_they_say() -> None:
    rng = np.random.default_rng(1)
    normal = [sw.Distribution("normal", 2.0, 0.5).draw(rng) for _ in range(4000)]
    assert abs(np.mean(normal) - 2.0) < 0.05 and abs(np.std(normal) - 0.5) < 0.05
    logu = np.log10([sw.Distribution("loguniform", 1e2, 1e4).draw(rng) for _ in range(4000)])
    assert logu.min() >= 2 and logu.max() <= 4 and abs(np.mean(logu) - 3.0) < 0.05


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ({"grid": {"akf.nr": [1]}}, "'akf.nr' is not a scenario key"),
        ({"grid": {"robot.mp": 0.2}}, "non-empty list"),
        ({"random": {"seed": 1, "robot.mp": {"uniform": [0.1, 0.2]}}}, "runs"),
        ({"random": {"runs": 2, "robot.mp": {"beta": [1, 2]}}}, "distribution must be one of"),
        ({"random": {"runs": 2, "robot.mp": {"uniform": [0.4, 0.1]}}}, "low <= high"),
        ({"random": {"runs": 2, "robot.mp": {"normal": [0.2, -1]}}}, "deviation"),
        ({"sweep": {}}, "unknown sweep table"),
        ({"scenario": {"duraton": 1}}, "unknown scenario key 'duraton'"),
    ],
)
def test_bad_specs_name_the_key(spec, message) -> None:
    with pytest.raises(ValueError, match=message):
        sw.SweepSpec.from_dict(spec)


def test_spec_file_and_scenario_file(tmp_path: Path) -> None:
    (tmp_path / "base.toml").write_text('duration = 0.2\ncompensate = "lfdm"\n')
    (tmp_path / "spec.toml").write_text(
        'scenario = "base.toml"\n[grid]\n"lfdm.sigma" = [2.0, [5.0, 4.0, 6.0]]\n'
    )
    spec = sw.SweepSpec.from_file(tmp_path / "spec.toml")
    assert spec.scenario == {"duration": 0.2, "compensate": "lfdm"}
    assert spec.scenario_of(spec.points()[1])["lfdm"]["sigma"] == [5.0, 4.0, 6.0]


def test_serial_rows_are_the_runs_themselves() -> None:
    spec = sw.SweepSpec.from_dict({"scenario": BASE, "grid": {"akf.n_r": [1e4, 1e5]}})
    result = sw.sweep(spec, serial=True, figure=False)
    for point, row in zip(spec.points(), result.rows, strict=True):
        run = de.simulate(spec.scenario_of(point))
        mse = run.mse()
        assert row["error"] == ""
        assert row["mse_akf_2"] == float(mse["akf"][1])
        assert row["mse_amb_3"] == float(mse["amb"][2])
        assert row["tracking_rms_1"] == float(run.tracking_rms()[0])
        assert row["plant_evaluations_per_sample"] == 40.0  # RK4, 10 substeps
    assert result.rows[0]["mse_akf_1"] != result.rows[1]["mse_akf_1"]


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def test_two_worker_local_cluster_equals_the_serial_run(tmp_path: Path) -> None:
    serial = sw.sweep(SPEC, tmp_path / "serial", serial=True)
    cluster = sw.sweep(SPEC, tmp_path / "dask", workers=2)
    metrics = sw.metric_columns()
    assert len(cluster.rows) == len(serial.rows) == 8
    for a, b in zip(serial.rows, cluster.rows, strict=True):
        assert a["key"] == b["key"]
        assert {k: a.get(k) for k in metrics} == {k: b.get(k) for k in metrics}  # bit for bit
    # The files: one row per run, a column per swept key and per metric.
    rows = _rows(tmp_path / "dask" / "results.csv")
    assert len(rows) == 8
    assert {"akf.n_r", "compensate", "robot.mp", "seed", "key", "error", *metrics} <= set(rows[0])
    assert [float(r["mse_akf_1"]) for r in rows] == [r["mse_akf_1"] for r in serial.rows]
    assert (tmp_path / "dask" / "summary.png").stat().st_size > 0
    pq = pytest.importorskip("pyarrow.parquet")
    table = pq.read_table(tmp_path / "dask" / "results.parquet").to_pydict()
    assert table["mse_amb_2"] == [r["mse_amb_2"] for r in serial.rows]


def test_rerun_skips_done_points_and_a_failure_does_not_stop_the_sweep(tmp_path: Path) -> None:
    # Q(0) = 1e308: the AKF's first prediction P⁻ = A_d P A_dᵀ + Q overflows, so that run's AKF
    # fails at once (a short window no longer fails: docs/estimators.md, Numerics).
    spec = {"scenario": BASE, "grid": {"akf.q0": [1e-3, 1e308, 1e-2]}}
    first = sw.sweep(spec, tmp_path, serial=True, figure=False)
    assert [bool(r["error"]) for r in first.rows] == [False, True, False]
    assert "AKF" in first.rows[1]["error"]
    assert first.rows[2]["mse_akf_1"] > 0
    # Interrupted sweep: the journal lost its last line. The rerun runs that point (and the
    # failed one) again and takes the other from the journal.
    journal = tmp_path / sw.JOURNAL
    lines = journal.read_text().splitlines()
    journal.write_text("\n".join(lines[:-1]) + "\n" + lines[-1][:20])  # a cut-off last line
    again = sw.sweep(spec, tmp_path, serial=True, figure=False)
    assert again.skipped == 1
    assert [r["mse_akf_1"] for r in again.rows if not r["error"]] == [
        r["mse_akf_1"] for r in first.rows if not r["error"]
    ]
    third = sw.sweep(spec, tmp_path, serial=True, figure=False)
    assert third.skipped == 2
    # A change of a value that changes the resolved scenario is a new point.
    changed = sw.sweep(
        {"scenario": {**BASE, "duration": 0.2}, "grid": {"akf.n_r": [1e4]}},
        tmp_path,
        serial=True,
        figure=False,
    )
    assert changed.skipped == 0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for_workers(address: str, n: int, timeout: float = 120.0) -> None:
    from dask.distributed import Client

    with Client(address, timeout=timeout) as client:
        client.wait_for_workers(n, timeout=timeout)


def test_sweep_through_a_real_scheduler_and_worker(tmp_path: Path) -> None:
    dask = shutil.which("dask", path=str(Path(sys.executable).parent)) or shutil.which("dask")
    if dask is None:
        pytest.skip("the dask command is not installed")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    env.pop("DASK_SCHEDULER_ADDRESS", None)
    common = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "env": env}
    scheduler = subprocess.Popen(
        [dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
        **common,
    )
    worker = None
    try:
        worker = subprocess.Popen(
            [
                dask,
                "worker",
                address,
                "--host",
                "127.0.0.1",
                "--nworkers",
                "1",
                "--nthreads",
                "1",
                "--no-dashboard",
            ],
            **common,
        )
        _wait_for_workers(address, 1)
        spec = tmp_path / "spec.toml"
        spec.write_text(
            '[scenario]\nduration = 0.2\nsubsteps = 10\ncompensate = "akf"\n'
            '[grid]\n"akf.n_r" = [1e4, 1e5]\n'
        )
        out = tmp_path / "out"
        cli = subprocess.run(
            [
                sys.executable,
                "-m",
                "deltaest",
                "sweep",
                str(spec),
                "--out",
                str(out),
                "--scheduler",
                address,
                "--no-figures",
                "--no-progress",
            ],
            capture_output=True,
            text=True,
            env=env,
            check=False,
        )
        assert cli.returncode == 0, cli.stderr
        assert "2 runs (0 from an earlier sweep), 0 failed" in cli.stdout
        serial = sw.sweep(spec, serial=True, figure=False)
        rows = _rows(out / "results.csv")
        assert [float(r["mse_akf_1"]) for r in rows] == [r["mse_akf_1"] for r in serial.rows]
        assert [r["key"] for r in rows] == [r["key"] for r in serial.rows]
    finally:
        for proc in (worker, scheduler):
            if proc is not None:
                proc.terminate()
        for proc in (worker, scheduler):
            if proc is not None:
                try:
                    proc.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()


def test_cli_sweep_refuses_a_bad_spec_and_a_missing_scheduler(tmp_path: Path, capsys) -> None:
    spec = tmp_path / "spec.toml"
    spec.write_text('[grid]\n"akf.nr" = [1e4]\n')
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out")]) == 2
    assert "'akf.nr' is not a scenario key" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
    spec.write_text("[scenario]\nduration = 0.1\n")
    import dask

    with dask.config.set({"distributed.comm.timeouts.connect": "3s"}):
        code = main(
            [
                "sweep",
                str(spec),
                "--out",
                str(tmp_path / "o2"),
                "--scheduler",
                "tcp://127.0.0.1:9",
                "--no-progress",
            ]
        )
    assert code == 2
    assert capsys.readouterr().err.strip()


def test_baselines_have_their_mse_columns_where_the_run_ran_them(tmp_path: Path) -> None:
    # One run with the baselines observing, one without: their MSE columns are filled from the
    # run's own record in the first and empty in the second; the paper's three in both.
    spec = {
        "scenario": {"duration": 0.2, "substeps": 10},
        "grid": {"controller.observers": [["momentum", "eso", "akf_model"], []]},
    }
    result = sw.sweep(spec, tmp_path, serial=True, figure=False)
    with_baselines, without = result.rows
    run = de.simulate(
        {"duration": 0.2, "substeps": 10, "seed": with_baselines["seed"],
         "controller": {"observers": ["momentum", "eso", "akf_model"]}}
    )
    for name in ("momentum", "eso", "akf_model", "akf"):
        assert with_baselines[f"mse_{name}_2"] == float(run.mse()[name][1])
    assert "mse_momentum_1" not in without and without["mse_akf_1"] > 0
    rows = _rows(tmp_path / "results.csv")
    assert rows[0]["mse_eso_3"] != "" and rows[1]["mse_eso_3"] == ""
