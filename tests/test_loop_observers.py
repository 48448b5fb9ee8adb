"""The baselines in the closed loop (docs/simulation.md, "Compensation"): compensate = "momentum",
"eso" and "akf_model", [controller] observers, the [momentum] and [eso] sections. The C++ loop
against the NumPy reference's loop, clean and through faults; facts that need no reference (ESO
compensation beats PD alone with an exact model, a failing baseline fades to PD alone, baselines
that only observe do not change the run, held samples where their inputs are missing); the
scenario keys, results.json and the command line."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import deltaest as de
from deltaest import cli
from deltaest import reference as ref
from deltaest.reference.control import PdController
from deltaest.simulation import CHANNELS, ESTIMATORS, HEALTH, OBSERVERS

FRESH, HELD, FAILED = (HEALTH.index(h) for h in ("fresh", "held", "failed"))


def _health_matrix(result: de.SimulationResult) -> np.ndarray:
    out = np.full((result.t.size, len(ref.simulation.NAMES)), ref.simulation.OFF, dtype=np.int8)
    for name in result.estimators:
        out[:, ref.simulation.NAMES.index(name)] = result.health[name]
    return out


def _assert_equals_reference(cfg: dict) -> de.SimulationResult:
    run = de.simulate(cfg)
    ours = run.arrays()
    theirs = ref.simulate(cfg)
    names = ("t", *CHANNELS, *(f"zeta_hat_{n}" for n in run.estimators if n in OBSERVERS))
    assert {n for n in theirs if n.startswith("zeta_hat_")} == {
        n for n in names if n.startswith("zeta_hat_")
    }
    for name in names:
        finite = np.isfinite(theirs[name])
        scale = max(1.0, float(np.max(np.abs(theirs[name][finite]))))
        np.testing.assert_array_equal(np.isnan(ours[name]), np.isnan(theirs[name]), err_msg=name)
        np.testing.assert_allclose(
            ours[name], theirs[name], rtol=0, atol=1e-9 * scale, err_msg=name
        )
    np.testing.assert_array_equal(_health_matrix(run), theirs["health"])
    assert {k: f["sample"] for k, f in run.failures.items()} == theirs["failures"]
    assert run.fault_counts == theirs["fault_counts"]
    return run


@pytest.mark.parametrize("compensate", OBSERVERS)
@pytest.mark.parametrize("faults", [False, True], ids=["clean", "faults"])
def test_cpp_loop_compensating_with_a_baseline_equals_reference_loop(compensate, faults) -> None:
    """0.5 s compensating with each baseline, the other two observing: every channel and every
    estimate agree to 1e-9, clean and through dropouts and NaN channels (held, predicted and
    restarted baselines), the health records too."""
    cfg = {
        "duration": 0.5,
        "substeps": 4,
        "compensate": compensate,
        "controller": {"observers": [n for n in OBSERVERS if n != compensate]},
        "momentum": {"gain": [80.0, 100.0, 120.0]},
        "eso": {"bandwidth": 150.0},
    }
    if faults:
        cfg["faults"] = {"dropout_prob": 0.05, "nan_prob": 0.02}
        cfg["controller"]["fade_samples"] = 10
    run = _assert_equals_reference(cfg)
    assert run.estimators == (*ESTIMATORS, *OBSERVERS)
    if faults:
        assert run.fault_counts["dropped"] > 5
        for name in OBSERVERS:
            assert run.health_counts()[name]["held"] > 5


def test_cpp_loop_equals_reference_without_the_friction_model_and_with_model_error() -> None:
    """akf_model_friction = false (rigid-body terms only) and a mismatched [model]."""
    _assert_equals_reference(
        {
            "duration": 0.4,
            "substeps": 4,
            "compensate": "akf_model",
            "akf_model_friction": False,
            "model": {"mp": 0.3},
        }
    )


def test_observing_baselines_leave_the_run_bit_for_bit() -> None:
    """Baselines that only observe change nothing the paper's loop does; the default run records
    none of them (the same arrays as before they existed)."""
    base = {"duration": 0.5, "compensate": "akf"}
    plain = de.simulate(base)
    assert plain.estimators == ESTIMATORS
    assert plain.zeta_hat_momentum is None and plain.zeta_hat_eso is None
    assert set(plain.mse()) == set(ESTIMATORS)
    assert set(plain.arrays()) == {"t", *CHANNELS, *(f"health_{n}" for n in ESTIMATORS)}
    watched = de.simulate({**base, "controller": {"observers": list(OBSERVERS)}})
    for name, value in plain.arrays().items():
        np.testing.assert_array_equal(watched.arrays()[name], value, err_msg=name)
    assert set(watched.mse()) == {*ESTIMATORS, *OBSERVERS}
    for name in OBSERVERS:
        assert np.all(watched.health[name] == FRESH)
        assert np.all(np.isfinite(getattr(watched, f"zeta_hat_{name}")))


def test_each_baseline_compensating_beats_pd_alone_on_the_paper_run() -> None:
    """The paper's run (its friction, the exact model): with the ESO's (linear ADRC), the
    momentum observer's or the model-aided AKF's estimate fed forward, the tracking RMS after the
    start transient is well below PD alone's on every joint."""
    pd = de.simulate({"duration": 2.0}).tracking_rms(after=1.0)
    for compensate in OBSERVERS:
        rms = de.simulate({"duration": 2.0, "compensate": compensate}).tracking_rms(after=1.0)
        assert np.all(rms < 0.5 * pd), (compensate, rms, pd)


def test_baselines_estimate_zeta_on_the_paper_run() -> None:
    """Each baseline's estimate follows the true ζ: its MSE is below a quarter of ζ's own mean
    square (the MSE of a zero estimate) on every joint, start transient included."""
    run = de.simulate({"duration": 2.0, "controller": {"observers": list(OBSERVERS)}})
    power = np.mean(run.zeta**2, axis=0)
    mse = run.mse()
    for name in OBSERVERS:
        assert np.all(mse[name] < 0.25 * power), (name, mse[name], power)


def test_failing_model_aided_akf_fades_to_pd_alone() -> None:
    """ζ̂_r1(0) = 4e153 N·m makes the inner AKF's innovation overflow in eq. (14) as the AKF's
    (tests/test_faults.py): the model-aided AKF is failed from the sample the reference's fails
    at, and fade_samples later the torque is PD alone."""
    cfg = {
        "duration": 0.3,
        "substeps": 4,
        "compensate": "akf_model",
        "akf": {"x0": [0.0] * 6 + [4e153, 0.0, 0.0]},
        "controller": {"fade_samples": 10, "torque_limit": 30.0},  # above the PD's torques
    }
    run = de.simulate(cfg)
    k = run.failures["akf_model"]["sample"]
    assert run.failures["akf_model"]["status"] == de.Status.NUMERICAL_FAILURE
    assert ref.simulate(cfg)["failures"]["akf_model"] == k
    np.testing.assert_array_equal(run.health["akf_model"][k:], FAILED)
    np.testing.assert_array_equal(
        run.zeta_hat_akf_model[k:], np.tile(run.zeta_hat_akf_model[k - 1], (300 - k, 1))
    )
    pd = PdController(25.0, 1.0, 100.0, 1e-3)
    tau_pd = np.array([pd.step(e) for e in run.theta_d - run.theta_m])
    np.testing.assert_allclose(run.tau[k + 10 :], tau_pd[k + 10 :], rtol=0, atol=1e-12)
    assert not np.allclose(run.tau[: k + 5], tau_pd[: k + 5], rtol=0, atol=1e-9)


def test_baselines_are_held_exactly_where_their_inputs_are_missing() -> None:
    """The momentum observer and the model-aided AKF need θ and θ̇, the ESO θ: held exactly at
    the samples where one of those is missing, fresh elsewhere."""
    run = de.simulate(
        {
            "duration": 1.0,
            "controller": {"observers": list(OBSERVERS)},
            "faults": {"dropout_prob": 0.03, "nan_prob": 0.02},
        }
    )
    missing_z = np.isnan(np.hstack([run.theta_m, run.dtheta_m])).any(axis=1)
    missing_theta = np.isnan(run.theta_m).any(axis=1)
    assert missing_theta.sum() < missing_z.sum()
    for name, missing in (("momentum", missing_z), ("eso", missing_theta),
                          ("akf_model", missing_z)):
        np.testing.assert_array_equal(run.health[name] == HELD, missing, err_msg=name)
        assert run.health_counts()[name]["failed"] == 0


def test_momentum_and_eso_sections_tune_the_loop() -> None:
    """[momentum] gain and [eso] bandwidth reach the loop's observers: the loop's estimate equals
    the standalone observer's run on the same record."""
    cfg = {
        "duration": 0.3,
        "controller": {"observers": ["momentum", "eso"]},
        "momentum": {"gain": 40.0},
        "eso": {"bandwidth": [100.0, 150.0, 300.0]},
    }
    run = de.simulate(cfg)
    tau_held = np.vstack([np.zeros((1, 3)), run.tau[:-1]])
    mo = de.MomentumObserver(de.DeltaRobot(), gain=40.0)
    np.testing.assert_allclose(
        mo.run(run.theta_m, run.dtheta_m, tau_held), run.zeta_hat_momentum, rtol=0, atol=1e-12
    )
    eso = de.Eso(bandwidth=[100.0, 150.0, 300.0], robot=de.DeltaRobot())
    np.testing.assert_allclose(eso.run(run.theta_m, tau_held), run.zeta_hat_eso, rtol=0, atol=1e-12)


def test_scenario_keys_are_checked_and_round_trip() -> None:
    s = de.Scenario({"compensate": "eso", "controller": {"observers": ["momentum"]},
                     "momentum": {"gain": 50.0}, "eso": {"bandwidth": 300.0},
                     "akf_model_friction": False})
    again = de.Scenario(s.resolved().to_dict())
    assert again == s
    assert again.resolved().to_dict()["controller"]["observers"] == ["momentum"]
    assert s.resolved().to_dict()["eso"]["bandwidth"] == [300.0] * 3
    with pytest.raises(de.Error, match="momentum.gain") as exc:
        de.Scenario({"momentum": {"gain": -1.0}})
    assert exc.value.field.startswith("momentum.gain")
    with pytest.raises(de.Error, match="observers.*'kalman'"):
        de.Scenario({"controller": {"observers": ["kalman"]}})
    with pytest.raises(de.Error, match="eso.omega"):
        de.Scenario({"eso": {"omega": 3.0}})
    with pytest.raises(de.Error, match="akf.decoupled"):
        de.Scenario({"compensate": "akf_model", "akf": {"decoupled": True}})
    with pytest.raises(de.Error, match="compensate"):
        de.Scenario({"compensate": "kalman"})
    with pytest.raises(ValueError, match="observers"):
        ref.simulate({"controller": {"observers": ["kalman"]}})


def test_cli_simulate_compensate_eso(tmp_path: Path, capsys) -> None:
    out = tmp_path / "run"
    code = cli.main(["simulate", "--compensate", "eso", "--duration", "0.5", "--no-figures",
                     "--out", str(out), "--set", "controller.observers=[\"momentum\"]"])
    assert code == 0
    printed = capsys.readouterr().out
    assert "compensate=eso" in printed and "ESO" in printed and "momentum" in printed
    results = json.loads((out / "results.json").read_text())
    assert set(results["mse"]) == {*ESTIMATORS, "eso", "momentum"}
    assert set(results["faults"]["health"]) == {*ESTIMATORS, "eso", "momentum"}
    assert results["scenario"]["compensate"] == "eso"
    arrays = np.load(out / "run.npz")
    assert "zeta_hat_eso" in arrays and "zeta_hat_akf_model" not in arrays
