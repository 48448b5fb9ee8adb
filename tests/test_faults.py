"""The [faults] section and the control loop's fault policy (docs/realtime.md and
docs/simulation.md, "Faults"): the C++ loop against the NumPy reference's loop with every kind of
fault on, the paper run through dropouts and NaN channels, health records against the injected
faults, a failing estimator, a stuck encoder, saturation, and what results.json and the console
say."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import deltaest as de
from deltaest import cli
from deltaest import reference as ref
from deltaest.reference.control import PdController
from deltaest.reference.estimators import Lfdm as RefLfdm
from deltaest.reference.model import DeltaParams, nominal_inertia
from deltaest.simulation import CHANNELS, ESTIMATORS, HEALTH, failure_lines

FRESH, HELD, FAILED = (HEALTH.index(h) for h in ("fresh", "held", "failed"))

#: ζ̂₁(0) = 4e153 N·m: the AKF's θ̇ innovation grows by (T/Ī)·ζ̂₁ per sample until its square
#: overflows in eq. (14), a genuine numerical failure a few samples in (docs/estimators.md).
OVERFLOWING_X0 = [0.0] * 6 + [4e153, 0.0, 0.0]
#: A torque limit [N·m] above the PD's own torques that keeps the plant finite while that ζ̂ is
#: compensated or its predicted θ̂ stands in for a missing reading.
TORQUE_LIMIT = 30.0


def _health_matrix(result: de.SimulationResult) -> np.ndarray:
    """The reference's health record (every estimator, OFF for a baseline not run)."""
    out = np.full((result.t.size, len(ref.simulation.NAMES)), ref.simulation.OFF, dtype=np.int8)
    for name in result.estimators:
        out[:, ref.simulation.NAMES.index(name)] = result.health[name]
    return out


@pytest.mark.parametrize(
    "config",
    [
        {
            "compensate": "akf",
            "faults": {"dropout_prob": 0.05, "nan_prob": 0.02, "accel_dropout_prob": 0.05},
        },
        {
            "compensate": "lfdm",
            "controller": {"fade_samples": 10},
            "faults": {"stuck_encoder": [1, 0.1, 0.3], "torque_limit": 0.3, "nan_prob": 0.01},
        },
        {
            "compensate": "amb",
            "controller": {"torque_limit": [0.4, 0.5, 0.6]},
            "faults": {"nan_prob": 0.03},
            "seed": 4,
        },
        {
            # No missing θ before the failure: the PD would act on the AKF's predicted θ̂, whose
            # huge drift the reference and the C++ loop round differently.
            "akf": {"x0": OVERFLOWING_X0},
            "controller": {"fade_samples": 20},
            "faults": {"accel_dropout_prob": 0.1, "stuck_encoder": [2, 0.1, 0.2]},
        },
        {
            "compensate": "akf",
            "akf": {"decoupled": True},
            "faults": {"dropout_prob": 0.1, "accel_dropout_prob": 0.1},
        },
    ],
    ids=["akf-dropout-nan-accel", "lfdm-stuck-saturation", "amb-nan-limit", "akf-fails",
         "akf-decoupled-dropout"],
)
def test_cpp_loop_with_faults_equals_reference_loop(config) -> None:
    """0.5 s with faults: every channel agrees to 1e-9 (NaN where the other has NaN), and the
    health records, failures and fault counts are equal."""
    cfg = {"duration": 0.5, "substeps": 4, **config}
    run = de.simulate(cfg)
    ours = run.arrays()
    theirs = ref.simulate(cfg)
    for name in ("t", *CHANNELS):
        finite = np.isfinite(theirs[name])
        scale = max(1.0, float(np.max(np.abs(theirs[name][finite]))))
        np.testing.assert_array_equal(np.isnan(ours[name]), np.isnan(theirs[name]), err_msg=name)
        np.testing.assert_allclose(
            ours[name], theirs[name], rtol=0, atol=1e-9 * scale, err_msg=name
        )
    np.testing.assert_array_equal(_health_matrix(run), theirs["health"])
    assert {k: f["sample"] for k, f in run.failures.items()} == theirs["failures"]
    assert run.fault_counts == theirs["fault_counts"]
    assert np.all(np.isfinite(run.tau))


@pytest.fixture(scope="module")
def faulty_paper_runs() -> dict[str, de.SimulationResult]:
    faults = {"dropout_prob": 0.05, "nan_prob": 0.01}
    return {c: de.simulate({"compensate": c, "faults": faults}) for c in ("none", "akf")}


def test_paper_run_through_dropouts_and_nan_channels(faulty_paper_runs) -> None:
    """10 s of the paper run, 5 % of the samples missing and 1 % of the channels NaN: a finite
    torque at every sample, and AKF compensation still beats PD alone on every joint."""
    pd, akf = faulty_paper_runs["none"], faulty_paper_runs["akf"]
    assert akf.t.size == 10000
    assert np.all(np.isfinite(akf.tau)) and np.all(np.isfinite(pd.tau))
    assert 400 < akf.fault_counts["dropped"] < 600  # 5 % of 10⁴, ±4.5 σ
    assert 600 < akf.fault_counts["nan_channels"] < 1200  # 1 % of the ~9·9500 channels left
    assert np.all(akf.tracking_rms() < pd.tracking_rms())
    assert not akf.failures and not pd.failures


def test_health_counts_match_the_injected_faults(faulty_paper_runs) -> None:
    """Held samples are exactly those with a missing input: every dropped sample holds all three
    estimators; a NaN θ or θ̇ holds the AKF, a NaN θ̇ the LFDM, any NaN the AMB."""
    run = faulty_paper_runs["akf"]
    missing = {
        "akf": np.isnan(np.hstack([run.theta_m, run.dtheta_m])).any(axis=1),
        "lfdm": np.isnan(run.dtheta_m).any(axis=1),
        "amb": np.isnan(np.hstack([run.theta_m, run.dtheta_m, run.accel_m])).any(axis=1),
    }
    dropped = np.isnan(np.hstack([run.theta_m, run.dtheta_m, run.accel_m])).all(axis=1)
    assert dropped.sum() == run.fault_counts["dropped"]
    for name in ESTIMATORS:
        np.testing.assert_array_equal(run.health[name] == HELD, missing[name], err_msg=name)
        assert run.health_counts()[name]["failed"] == 0
    # Dropouts alone: the number of held samples is the number of dropped samples drawn.
    only = de.simulate({"duration": 2.0, "faults": {"dropout_prob": 0.05}})
    for name in ESTIMATORS:
        assert only.health_counts()[name]["held"] == only.fault_counts["dropped"] > 50


def test_faults_off_runs_bit_for_bit_as_without_the_section() -> None:
    """An absent [faults], an empty one and every key at its default give the same bits; the
    fault draws do not touch the sensor noise: with accelerometer dropouts alone (and PD, which
    the AMB does not feed) every other channel stays bit-identical."""
    base = {"duration": 1.0, "compensate": "akf"}
    a = de.simulate(base)
    for faults in ({}, {"dropout_prob": 0, "nan_prob": 0.0, "stuck_encoder": [-1, 0, 0],
                        "torque_limit": [0, 0, 0]}):
        b = de.simulate({**base, "faults": faults})
        for name, value in a.arrays().items():
            np.testing.assert_array_equal(b.arrays()[name], value, err_msg=name)
    c = de.simulate({**base, "compensate": "none"})
    d = de.simulate({**base, "compensate": "none", "faults": {"accel_dropout_prob": 0.2}})
    for name in CHANNELS:
        if name not in ("accel_m", "zeta_hat_amb"):
            np.testing.assert_array_equal(d.arrays()[name], c.arrays()[name], err_msg=name)
    gone = np.isnan(d.accel_m).all(axis=1)
    assert gone.sum() == d.fault_counts["accel_dropped"] > 100
    np.testing.assert_array_equal(d.accel_m[~gone], c.accel_m[~gone])
    np.testing.assert_array_equal(d.health["amb"] == HELD, gone)


def test_numerical_failure_is_reported_and_the_run_goes_on() -> None:
    """An overflowing innovation (OVERFLOWING_X0): the AKF is failed from the sample the
    reference's filter fails at, the run finishes, and with PD alone (which does not depend on
    the AKF) the LFDM and AMB results equal those of a healthy run bit for bit."""
    cfg = {"duration": 0.3, "substeps": 4, "akf": {"x0": OVERFLOWING_X0}}
    run = de.simulate(cfg)
    assert run.t.size == 300
    failure = run.failures["akf"]
    assert failure["status"] == de.Status.NUMERICAL_FAILURE
    k = failure["sample"]
    assert k > 0
    assert failure["t"] == pytest.approx(k * 1e-3)
    assert k == ref.simulate(cfg)["failures"]["akf"]
    np.testing.assert_array_equal(run.health["akf"][:k], FRESH)
    np.testing.assert_array_equal(run.health["akf"][k:], FAILED)
    assert set(run.failures) == {"akf"}
    healthy = de.simulate({"duration": 0.3, "substeps": 4})
    for name in ("zeta_hat_lfdm", "zeta_hat_amb", "tau", "theta"):
        np.testing.assert_array_equal(getattr(run, name), getattr(healthy, name), err_msg=name)
    # The AKF's estimate stays at its last good value.
    np.testing.assert_array_equal(run.zeta_hat_akf[k:], np.tile(run.zeta_hat_akf[k - 1], (300 - k, 1)))
    (line,) = failure_lines(run.fault_report()["failures"])
    assert line.startswith(f"AKF failed at sample {k} (t = {k * 1e-3:g} s): NUMERICAL_FAILURE")


def test_failing_compensating_estimator_fades_to_pd_alone() -> None:
    """AKF compensation with the failing filter: after fade_samples the torque is PD alone."""
    cfg = {"duration": 0.3, "substeps": 4, "compensate": "akf", "akf": {"x0": OVERFLOWING_X0},
           "controller": {"fade_samples": 10, "torque_limit": TORQUE_LIMIT}}
    run = de.simulate(cfg)
    k = run.failures["akf"]["sample"]
    assert ref.simulate(cfg)["failures"] == {"akf": k}
    pd = PdController(25.0, 1.0, 100.0, 1e-3)  # the PD law alone, on this run's θ_m
    tau_pd = np.array([pd.step(e) for e in run.theta_d - run.theta_m])
    np.testing.assert_allclose(run.tau[k + 10 :], tau_pd[k + 10 :], rtol=0, atol=1e-12)
    assert not np.allclose(run.tau[: k + 5], tau_pd[: k + 5], rtol=0, atol=1e-9)


def test_stuck_encoder_policy() -> None:
    """The frozen reading is finite and so not detected (every estimate stays fresh): the loop
    acts on it, the torque stays finite, and tracking recovers once the reading follows again."""
    fault = {"stuck_encoder": [0, 1.0, 1.2]}
    run = de.simulate({"duration": 3.0, "compensate": "akf", "faults": fault})
    clean = de.simulate({"duration": 3.0, "compensate": "akf"})
    t = run.t
    during = (t >= 1.0) & (t < 1.2)
    last_before = np.flatnonzero(t < 1.0)[-1]
    np.testing.assert_array_equal(run.theta_m[during, 0], clean.theta_m[last_before, 0])
    np.testing.assert_array_equal(run.theta_m[t < 1.0], clean.theta_m[t < 1.0])
    assert run.fault_counts["stuck"] == during.sum() == 200
    for name in ESTIMATORS:
        assert run.health_counts()[name]["fresh"] == t.size
    assert np.all(np.isfinite(run.tau))
    err = np.abs(run.theta_d - run.theta)[:, 0]
    clean_err = np.abs(clean.theta_d - clean.theta)[:, 0]
    assert err[during].max() > 5 * clean_err[during].max()  # the frozen error misleads the PD
    late = t >= 2.5
    assert err[late].max() < 2 * clean_err[late].max() + 1e-4  # and it recovers


def test_torque_limit_of_the_loop_and_of_the_drives() -> None:
    """controller.torque_limit: the output never exceeds it, and the estimators saw the clipped
    torque (an independent LFDM fed the recorded torque reproduces the loop's). The drives'
    limit (faults.torque_limit) saturates the plant whatever the loop outputs."""
    limit = 0.35
    run = de.simulate({"duration": 1.0, "compensate": "akf", "controller": {"torque_limit": limit}})
    assert np.max(np.abs(run.tau)) <= limit
    assert np.count_nonzero(np.abs(run.tau) == limit) > 20
    unlimited = de.simulate({"duration": 1.0, "compensate": "akf"})
    assert np.max(np.abs(unlimited.tau)) > limit
    lfdm = RefLfdm(dt=1e-3, inertia=nominal_inertia(DeltaParams()))
    tau_held = np.vstack([np.zeros((1, 3)), run.tau[:-1]])
    mine = np.array([lfdm.step(v, u) for v, u in zip(run.dtheta_m, tau_held, strict=True)])
    np.testing.assert_allclose(run.zeta_hat_lfdm, mine, rtol=0, atol=1e-9)

    drives = de.simulate({"duration": 1.0, "compensate": "akf", "faults": {"torque_limit": limit}})
    assert np.max(np.abs(drives.tau)) > limit  # the loop does not know of the drives' limit
    assert drives.fault_counts["saturated"] > 20
    assert not np.array_equal(drives.theta, unlimited.theta)


def test_faults_section_is_checked_and_round_trips(tmp_path: Path) -> None:
    with pytest.raises(de.Error, match=r"faults\.dropout_prob must be a probability") as exc:
        de.Scenario({"faults": {"dropout_prob": 1.5}})
    assert exc.value.field == "faults.dropout_prob"
    with pytest.raises(de.Error, match=r"faults\.stuck_encoder\[0\]") as exc:
        de.Scenario({"faults": {"stuck_encoder": [3, 0.0, 1.0]}})
    with pytest.raises(de.Error, match=r"faults\.stuck_encoder must be \[joint, start, stop\]"):
        de.Scenario({"faults": {"stuck_encoder": 1}})
    with pytest.raises(de.Error, match=r"controller\.fade_samples") as exc:
        de.Scenario({"controller": {"fade_samples": 0}})
    assert exc.value.field == "controller.fade_samples"
    with pytest.raises(de.Error, match=r"unknown key faults\.drop"):
        de.Scenario({"faults": {"drop": 0.1}})
    defaults = de.Scenario({}).resolved().to_dict()
    assert defaults["faults"] == {
        "dropout_prob": 0.0,
        "nan_prob": 0.0,
        "accel_dropout_prob": 0.0,
        "stuck_encoder": [-1, 0.0, 0.0],
        "torque_limit": [0.0, 0.0, 0.0],
    }
    assert defaults["controller"]["fade_samples"] == 50
    path = tmp_path / "s.toml"
    path.write_text("[faults]\nstuck_encoder = [2, 0.5, 1.0]\nnan_prob = 0.01\n")
    s = de.Scenario.from_file(path)
    assert s.config.faults.stuck_encoder == [2, 0.5, 1.0]
    assert de.Scenario(s.resolved().to_dict()) == s
    # The reference reads the section itself, with the same defaults.
    assert set(ref.simulation._FAULT_DEFAULTS) == set(defaults["faults"])


def test_results_json_and_console_name_the_failed_estimator(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    status = cli.main(
        # P(0) and Q(0) of ζ₁ = 1e308: the first prediction P⁻ = A_d P A_dᵀ + Q overflows, so
        # the AKF fails at once and its estimate stays at x̂(0) = 0
        ["simulate", "--duration", "0.2", "--set", "akf.p0=[100, 100, 100, 100, 100, 100, 1e308, 100, 100]",
         "--set", "akf.q0=[1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e308, 1e-3, 1e-3]",
         "--set", "faults.dropout_prob=0.1", "--no-figures", "--out", str(tmp_path)]
    )
    out = capsys.readouterr().out
    assert status == 0
    results = json.loads((tmp_path / "results.json").read_text())
    failure = results["faults"]["failures"]["akf"]
    assert failure["status"] == "NUMERICAL_FAILURE"
    assert "numerical failure" in failure["reason"]
    assert results["faults"]["health"]["akf"]["failed"] == 200 - failure["sample"]
    assert results["faults"]["injected"]["dropped"] > 5
    assert results["faults"]["health"]["lfdm"]["held"] == results["faults"]["injected"]["dropped"]
    assert f"AKF failed at sample {failure['sample']} (t = " in out
    assert "the run went on without it" in out
    assert "skipped" in results["akf_consistency"]
    with np.load(tmp_path / "run.npz") as npz:
        np.testing.assert_array_equal(npz["health_akf"][failure["sample"] :], FAILED)
