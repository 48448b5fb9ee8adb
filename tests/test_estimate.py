"""Estimation over logs: a simulation's own log replays its estimates bit for bit, dropped
samples, errors that name the row, the MSE against a ground truth, and the consistency metrics
on data that do (and do not) follow the filter's model."""

from __future__ import annotations

import numpy as np
import pytest

import deltaest as de
from deltaest.consistency import chi2_bounds, consistency
from deltaest.logs import LogError, make_log
from deltaest.reference.estimators import akf_matrices


@pytest.mark.parametrize(
    "scenario",
    [
        {"duration": 0.6, "substeps": 4, "compensate": "akf"},
        {"duration": 0.6, "substeps": 4, "compensate": "amb", "akf": {"n_r": 1e4, "n_q": 2e4},
         "lfdm": {"sigma": [5.0, 4.0, 6.0]}, "sensors": {"encoder_counts": 4096}},
        {"duration": 0.6, "substeps": 4, "compensate": "lfdm", "akf": {"decoupled": True},
         "model": {"la": 0.1818, "ma": 0.209}},
    ],
    ids=["akf", "tuned-encoder", "decoupled-mismatch"],
)
@pytest.mark.parametrize("suffix", [".csv", ".npz", ".parquet"])
def test_replaying_a_simulation_log_reproduces_its_estimates(tmp_path, scenario, suffix) -> None:
    run = de.simulate(scenario)
    path = run.save_log(tmp_path / f"run{suffix}")
    resolved = de.Scenario(scenario).resolved()
    model = {**resolved["robot"], **resolved.to_dict().get("model", {})}
    result = de.estimate(de.load_log(path), robot=model, config=scenario)
    for name in ("akf", "lfdm", "amb"):
        assert np.array_equal(result.estimates[name], getattr(run, f"zeta_hat_{name}")), name
    assert np.array_equal(result.t, run.t)
    mse = result.mse()
    for name, value in run.mse().items():
        assert np.array_equal(mse[name], value)


def test_the_log_holds_the_measured_signals() -> None:
    """θ_m, θ̇_m, a_m are the sensor chain of docs/simulation.md applied to the true motion."""
    run = de.simulate({"duration": 0.3, "substeps": 4, "sensors": {
        "velocity_noise_var": 0.0, "accel_noise_var": 0.0}})
    log = run.to_log()
    np.testing.assert_array_equal(log.theta, run.theta)  # exact encoder
    np.testing.assert_allclose(log.dtheta[1:], np.diff(run.theta, axis=0) / 1e-3, rtol=1e-12)
    np.testing.assert_array_equal(log.tau[1:], run.tau[:-1])
    assert np.all(log.tau[0] == 0)
    robot = de.DeltaRobot()
    k = 150
    dd = robot.forward_dynamics(run.theta[k], run.dtheta[k], log.tau[k], de.Friction())
    a = robot.jacobian(run.theta[k]) @ dd + robot.jacobian_dot(run.theta[k], run.dtheta[k]) @ run.dtheta[k]
    np.testing.assert_allclose(log.accel[k], a, rtol=1e-9, atol=1e-12)


def test_dropped_samples() -> None:
    """The AKF predicts across a gap; the row after it equals a filter fed predict() there."""
    run = de.simulate({"duration": 0.2, "substeps": 4})
    full = run.to_log()
    keep = np.ones(full.n, dtype=bool)
    keep[[50, 51, 52, 120]] = False
    log = make_log(full.t[keep], full.theta[keep], full.tau[keep], full.dtheta[keep],
                   full.accel[keep], full.zeta[keep], dt=1e-3)
    assert log.dropped == 4
    res = de.estimate(log)
    akf = de.Akf(de.AkfConfig())
    expected = []
    for k in range(full.n):
        if keep[k]:
            expected.append(akf.step(np.r_[full.theta[k], full.dtheta[k]], full.tau[k]))
        else:
            # the torque of the row after the gap, held over the whole gap
            nxt = np.flatnonzero(keep[k:])[0] + k
            akf.predict(full.tau[nxt])
    assert np.array_equal(res.estimates["akf"], np.array(expected))
    assert res.estimates["lfdm"].shape == (log.n, 3)
    assert np.array_equal(res.estimates["amb"], run.zeta_hat_amb[keep])


def test_estimator_choice_and_errors(tmp_path) -> None:
    run = de.simulate({"duration": 0.1, "substeps": 4})
    log = run.to_log()
    no_accel = make_log(log.t, log.theta, log.tau)
    assert set(de.estimate(no_accel).estimates) == {"akf", "lfdm"}
    with pytest.raises(LogError, match="the AMB needs the platform acceleration"):
        de.estimate(no_accel, estimators=("amb",))
    with pytest.raises(ValueError, match="unknown estimator 'ekf'"):
        de.estimate(log, estimators=("ekf",))
    with pytest.raises(de.Error, match=r"unknown key akf\.nr in \[akf\]; accepted: r0, "):
        de.estimate(log, config={"akf": {"nr": 5}})
    with pytest.raises(LogError, match="no ground truth"):
        de.estimate(no_accel).mse()
    # a sample the AMB cannot use is named by its row in the log
    theta = log.theta.copy()
    theta[40] = [3.0, 0.0, 0.0]  # out of reach
    bad = make_log(log.t, theta, log.tau, log.dtheta, log.accel, source="bad.csv")
    with pytest.raises(LogError, match=r"bad\.csv: Amb\.run: row 40: "):
        de.estimate(bad, estimators=("amb",))


def test_progress_bar_runs_in_chunks_bit_identically(monkeypatch) -> None:
    pytest.importorskip("tqdm")
    from deltaest import estimation

    log = de.simulate({"duration": 0.3, "substeps": 4}).to_log()
    whole = de.estimate(log)
    monkeypatch.setattr(estimation, "CHUNK", 70)
    monkeypatch.setattr(estimation, "PROGRESS_MIN", 10)
    chunked = de.estimate(log, progress=True)
    for name in whole.estimates:
        assert np.array_equal(whole.estimates[name], chunked.estimates[name])
    assert np.array_equal(whole.akf["nis"], chunked.akf["nis"], equal_nan=True)


def _linear_gaussian(n: int, q: float, r: float, seed: int) -> tuple[np.ndarray, np.ndarray,
                                                                        np.ndarray]:
    """Data from the AKF's own model (eq. 8): x' = A x + B u + w, z = H x + v."""
    rng = np.random.default_rng(seed)
    akf = de.Akf()
    T, inertia = akf.dt, akf.inertia
    A, B, _ = akf_matrices(T, inertia)  # eq. (8), the independent reference
    x = np.zeros(9)
    xs, zs = [], []
    u = 0.1 * np.sin(np.arange(n)[:, None] * 1e-2 + np.arange(3))
    for k in range(n):
        x = A @ x + B @ u[k] + rng.normal(scale=np.sqrt(q), size=9)
        xs.append(x)
        zs.append(x[:6] + rng.normal(scale=np.sqrt(r), size=6))
    return np.array(zs), u, np.array(xs)


def test_consistency_on_data_that_follow_the_model() -> None:
    """A Kalman filter with the true Q and R: NIS and NEES averages within their χ² bounds,
    innovations white; with R a hundred times too large the NIS average falls below."""
    q, r = 1e-4, 1e-3
    z, u, x = _linear_gaussian(4000, q, r, seed=5)
    good = de.Akf(de.AkfConfig(adaptive=False, q0=q, r0=r, p0=1e-2)).run(
        z, u, innovations=True, truth=x)
    rep = consistency(good["innovation"][100:], good["nis"][100:], good["nees"][100:], 9)
    assert rep["nis"]["mean_within_bounds"] and rep["nees"]["mean_within_bounds"]
    assert abs(rep["nis"]["fraction_outside"] - 0.05) < 0.02
    assert all(f <= 0.2 for f in rep["whiteness"]["fraction_outside"].values())
    bad = de.Akf(de.AkfConfig(adaptive=False, q0=q, r0=100 * r, p0=1e-2)).run(
        z, u, innovations=True, truth=x)
    rep_bad = consistency(bad["innovation"][100:], bad["nis"][100:], bad["nees"][100:], 9)
    assert rep_bad["nis"]["mean"] < rep_bad["nis"]["mean_bounds"][0]
    # a filter that trusts its measurements too little has coloured innovations
    assert max(rep_bad["whiteness"]["fraction_outside"].values()) > 0.5


def test_chi2_bounds() -> None:
    stats = pytest.importorskip("scipy.stats")
    for dof, k in ((6, 1), (3, 1), (9, 1), (6, 3_600_000), (3, 123_457)):
        expected = stats.chi2.ppf([(1 - 0.95) / 2, (1 + 0.95) / 2], dof * k) / k
        assert chi2_bounds(dof, k) == tuple(expected), (dof, k)  # scipy.stats's, bit for bit
    lo, hi = chi2_bounds(6, 1)
    assert lo == pytest.approx(1.2373, abs=1e-4) and hi == pytest.approx(14.449, abs=1e-3)
    lo, hi = chi2_bounds(6, 10_000)
    assert lo < 6 < hi and hi - lo < 0.2


def test_estimate_reports_consistency_with_ground_truth() -> None:
    run = de.simulate({"duration": 0.5, "substeps": 4, "compensate": "akf"})
    res = de.estimate(run.to_log())
    rep = res.consistency(after=0.1)
    assert rep["nees"]["dof"] == 3 and rep["nis"]["dof"] == 6
    assert rep["nis"]["samples"] == int(np.sum(run.t >= 0.1))
    # the NEES of ζ from its definition, at one sample
    k = 300
    dz = run.zeta[k] - res.estimates["akf"][k]
    assert np.isfinite(res.akf["nees"][k]) and res.akf["nees"][k] > 0
    assert res.akf["nees"][k] >= dz @ dz / np.sum(res.akf["p_diag"][k, 6:]) * (1 - 1e-9)
