"""The momentum observer, the ESO and the model-aided AKF in ``de.estimate`` and
``deltaest estimate``: on a simulated log with a known ζ each gives a finite MSE and the same
numbers as the estimator's own run() over the log's signals; a constant disturbance on a robot
at rest is recovered with zero steady-state error; dropped samples; the friction model of the
model-aided AKF; errors that name the argument."""

from __future__ import annotations

import json

import numpy as np
import pytest

import deltaest as de
from deltaest.cli import main
from deltaest.logs import LogError, make_log

NEW = ("momentum", "eso", "akf_model")


@pytest.fixture(scope="module")
def sim() -> tuple[de.SimulationResult, de.Log]:
    run = de.simulate({"duration": 1.5, "substeps": 4, "compensate": "akf"})
    return run, run.to_log()


def test_each_new_estimator_runs_over_a_simulated_log(sim) -> None:
    run, log = sim
    res = de.estimate(log, estimators=("akf", *NEW), friction=de.Friction())
    assert list(res.estimates) == ["akf", *NEW]
    mse = res.mse()
    for name in NEW:
        assert res.estimates[name].shape == (log.n, 3)
        assert np.all(np.isfinite(mse[name])) and np.all(mse[name] > 0), name
        # an estimate, not noise: well below the variance of ζ itself
        assert np.all(mse[name] < 0.5 * np.var(run.zeta, axis=0)), name
    # the numbers are the estimators' own over the log's signals (plumbing, not a copy)
    robot, v = de.DeltaRobot(), log.velocity()
    same = {
        "momentum": de.MomentumObserver(robot, dt=log.dt).run(log.theta, v, log.tau),
        "eso": de.Eso(robot=robot, dt=log.dt).run(log.theta, log.tau),
        "akf_model": de.ModelAidedAkf(robot=robot, friction=de.Friction(), dt=log.dt).run(
            np.hstack([log.theta, v]), log.tau),
    }
    for name, expected in same.items():
        np.testing.assert_array_equal(res.estimates[name], expected, err_msg=name)


def test_the_plants_friction_model_helps_the_model_aided_akf(sim) -> None:
    """With the plant's own friction model the AKF's random walk is left only noise to follow:
    its MSE is below that of the rigid-body model alone on every joint."""
    _, log = sim
    with_friction = de.estimate(log, estimators=("akf_model",), friction=de.Friction()).mse()
    rigid = de.estimate(log, estimators=("akf_model",)).mse()
    assert np.all(with_friction["akf_model"] < rigid["akf_model"])
    # the same model given as FrictionParams, a mapping of [friction] keys or a FrictionFit-like
    # object with params(): identical numbers
    params = de.FrictionParams()
    fit_like = type("Fit", (), {"params": lambda self: params})()
    for friction in (params, {}, params._asdict(), fit_like):
        got = de.estimate(log, estimators=("akf_model",), friction=friction).estimates
        np.testing.assert_array_equal(
            got["akf_model"],
            de.estimate(log, estimators=("akf_model",), friction=de.Friction()).estimates["akf_model"],
        )


def _at_rest(n: int, drop: list[int] | None = None) -> tuple[de.Log, np.ndarray]:
    """The robot held at rest against a constant external torque d: τ = G(θ₀) + d, θ̈ = 0, so
    ζ = τ − Ī θ̈ = τ at every sample (eq. 2)."""
    robot = de.DeltaRobot()
    theta0 = robot.ik([0.03, 0.02, -0.4])
    tau = robot.gravity(theta0) + np.array([0.4, -0.3, 0.2])
    keep = np.ones(n, dtype=bool)
    if drop:
        keep[drop] = False
    t = np.arange(n)[keep] * 1e-3
    m = int(keep.sum())
    rows = np.ones((m, 1))
    log = make_log(t, rows * theta0, rows * tau, np.zeros((m, 3)), None, rows * tau, dt=1e-3)
    return log, tau


def test_a_constant_disturbance_is_recovered_with_zero_steady_state_error() -> None:
    log, tau = _at_rest(3000)
    res = de.estimate(log, estimators=("akf", *NEW))
    for name in NEW:
        err = np.abs(res.estimates[name][-500:] - tau).max()
        assert err < 1e-9, (name, err)


def test_dropped_samples_step_through_interpolated_signals() -> None:
    """At rest the interpolated angles and velocities across a gap are the true ones, so a log
    with gaps gives the full log's estimates at its rows."""
    full, _ = _at_rest(800)
    gappy, _ = _at_rest(800, drop=[100, 101, 102, 400])
    assert gappy.dropped == 4
    a = de.estimate(full, estimators=NEW).estimates
    b = de.estimate(gappy, estimators=NEW).estimates
    keep = np.setdiff1d(np.arange(800), [100, 101, 102, 400])
    for name in NEW:
        np.testing.assert_array_equal(b[name], a[name][keep], err_msg=name)


def test_errors_name_the_argument(sim) -> None:
    _, log = sim
    with pytest.raises(de.Error, match="unknown estimator 'luenberger'") as e:
        de.estimate(log, estimators=("luenberger",))
    assert e.value.field == "estimators" and "akf_model" in str(e.value)
    with pytest.raises(de.Error, match="'eso'") as e:
        de.estimate(log, estimators="eso")
    assert e.value.field == "estimators"
    with pytest.raises(de.Error, match="friction is used by the estimator 'akf_model' only") as e:
        de.estimate(log, estimators=("eso",), friction=de.Friction())
    assert e.value.field == "friction"
    with pytest.raises(de.Error, match="friction must be a Friction") as e:
        de.estimate(log, estimators=("akf_model",), friction=0.3)
    assert e.value.field == "friction" and "0.3" in str(e.value)
    with pytest.raises(de.Error, match=r"friction\.gamma9") as e:
        de.estimate(log, estimators=("akf_model",), friction={"gamma9": 1.0})
    with pytest.raises(de.Error) as e:
        de.estimate(log, estimators=("akf_model",), config={"akf": {"decoupled": True}})
    assert e.value.field == "akf.decoupled"
    # a sample an observer cannot use is named by its row in the log
    theta = log.theta.copy()
    theta[40] = [3.0, 0.0, 0.0]  # out of reach
    bad = make_log(log.t, theta, log.tau, log.dtheta, source="bad.csv")
    with pytest.raises(LogError, match=r"bad\.csv: MomentumObserver\.run: row 40: "):
        de.estimate(bad, estimators=("momentum",))


def test_the_command_line_runs_them_with_a_friction_section(sim, tmp_path, capsys) -> None:
    run, _ = sim
    path = run.save_log(tmp_path / "run.csv")
    robot = tmp_path / "robot.toml"
    robot.write_text("[friction]\ngamma2 = 10.0\n")  # Table 3's model (the plant's)
    out = tmp_path / "o"
    assert main(["estimate", str(path), "--estimators", "momentum,eso,akf_model", "--robot",
                 str(robot), "--out", str(out), "--no-figures"]) == 0
    printed = capsys.readouterr().out
    for name in NEW:
        assert f"  {name.upper()} " in printed
    data = np.genfromtxt(out / "estimates.csv", delimiter=",", names=True)
    lib = de.estimate(de.load_log(path), estimators=NEW, friction={"gamma2": 10.0})
    for name in NEW:
        got = np.column_stack([data[f"zeta_hat_{name}_{j}"] for j in (1, 2, 3)])
        assert np.array_equal(got, lib.estimates[name]), name
    summary = json.loads((out / "summary.json").read_text())
    assert summary["estimators"] == list(NEW)
    assert summary["mse"]["akf_model"] == list(lib.mse()["akf_model"])
    # without akf_model among them the [friction] section is not an error (it tunes nothing)
    assert main(["estimate", str(path), "--estimators", "eso", "--robot", str(robot), "--out",
                 str(tmp_path / "o2"), "--no-figures"]) == 0


def test_the_momentum_section_sets_the_gain_as_the_closed_form_says() -> None:
    """At rest against a constant torque d the residual is r_k = d (1 − a^k), a = e^(−K_O T),
    so ζ − ζ̂ = Ī M⁻¹ (d ∘ a^k) (docs/estimators.md): with [momentum] gain = 20, 40, 60 the
    error decays at those rates, not at the default 100 1/s."""
    log, tau = _at_rest(400)
    robot = de.DeltaRobot()
    gain = np.array([20.0, 40.0, 60.0])
    d = tau - robot.gravity(log.theta[0])
    k = np.arange(log.n)[:, None]
    mix = robot.nominal_inertia * np.linalg.inv(robot.mass_matrix(log.theta[0]))
    for config, rates in (({"momentum": {"gain": gain.tolist()}}, gain),
                          (None, np.full(3, 100.0))):
        res = de.estimate(log, estimators=("momentum",), config=config)
        expected = (d * np.exp(-rates * log.dt * k)) @ mix.T
        np.testing.assert_allclose(tau - res.estimates["momentum"], expected, rtol=0,
                                   atol=1e-12)
    # the same through the command line's --set
    slow = de.estimate(log, estimators=("momentum",), config={"momentum": {"gain": 20.0}})
    assert np.abs(tau - slow.estimates["momentum"])[50].max() > 1e-2  # still far at 50 ms


def test_the_eso_section_puts_the_poles_where_the_bandwidth_says() -> None:
    """At rest the ESO's error e_k = ((I − LH)Φ)^k e_0 has its three eigenvalues at
    β = e^(−ω_o T) (a triple pole), so by Cayley–Hamilton each component obeys
    e_{k+3} − 3β e_{k+2} + 3β² e_{k+1} − β³ e_k = 0: checked on ζ − ζ̂ with the [eso]
    bandwidths, and shown to fail with the default one."""
    log, tau = _at_rest(200)
    bandwidth = np.array([50.0, 120.0, 300.0])

    def residual(err: np.ndarray, omega: np.ndarray) -> np.ndarray:
        b = np.exp(-omega * log.dt)
        return err[3:] - 3 * b * err[2:-1] + 3 * b**2 * err[1:-2] - b**3 * err[:-3]

    res = de.estimate(log, estimators=("eso",), config={"eso": {"bandwidth": bandwidth.tolist()}})
    err = tau - res.estimates["eso"]
    assert np.abs(err[:5]).min() > 1e-2  # a real transient to test on
    assert np.abs(residual(err, bandwidth)).max() < 1e-9 * np.abs(err).max()
    assert np.abs(residual(err, np.full(3, 200.0))).max() > 1e-4
    default = tau - de.estimate(log, estimators=("eso",)).estimates["eso"]
    assert np.abs(residual(default, np.full(3, 200.0))).max() < 1e-9 * np.abs(default).max()


def test_the_tuning_sections_equal_the_simulators(tmp_path) -> None:
    """A run with non-default [momentum] and [eso] replayed through de.estimate with the run's
    own scenario as config gives the loop's baseline estimates bit for bit."""
    scenario = {"duration": 0.5, "substeps": 2, "momentum": {"gain": 35.0},
                "eso": {"bandwidth": [80.0, 90.0, 100.0]},
                "controller": {"observers": ["momentum", "eso"]}}
    run = de.simulate(scenario)
    log = de.load_log(run.save_log(tmp_path / "run.csv"))
    res = de.estimate(log, estimators=("momentum", "eso"), config=scenario)
    for name in ("momentum", "eso"):
        np.testing.assert_array_equal(res.estimates[name], getattr(run, f"zeta_hat_{name}"))
    default = de.estimate(log, estimators=("momentum", "eso")).estimates
    for name in ("momentum", "eso"):
        assert not np.array_equal(default[name], res.estimates[name]), name


@pytest.mark.parametrize(
    ("config", "field", "text"),
    [
        ({"momentum": {"gains": 30.0}}, "momentum.gains", "unknown key momentum.gains"),
        ({"momentum": {"gain": -1.0}}, "momentum.gain[0]", "must be finite and positive, got -1"),
        ({"eso": {"bandwidth": [50.0, 0.0, 50.0]}}, "eso.bandwidth[1]", "0"),
        ({"eso": {"omega": 50.0}}, "eso.omega", "unknown key eso.omega"),
    ],
)
def test_a_wrong_tuning_key_or_value_is_named(sim, config, field, text) -> None:
    _, log = sim
    with pytest.raises(ValueError, match=text) as e:
        de.estimate(log, estimators=("momentum", "eso"), config=config)
    assert isinstance(e.value, de.Error) and e.value.field == field, e.value.field
    assert field in str(e.value), str(e.value)


def test_the_command_line_reads_momentum_and_eso(sim, tmp_path) -> None:
    run, _ = sim
    path = run.save_log(tmp_path / "run.csv")
    robot = tmp_path / "robot.toml"
    robot.write_text("[momentum]\ngain = 30.0\n")
    out = tmp_path / "o"
    assert main(["estimate", str(path), "--estimators", "momentum,eso", "--robot", str(robot),
                 "--set", "eso.bandwidth=150", "--out", str(out), "--no-figures"]) == 0
    data = np.genfromtxt(out / "estimates.csv", delimiter=",", names=True)
    lib = de.estimate(de.load_log(path), estimators=("momentum", "eso"),
                      config={"momentum": {"gain": 30.0}, "eso": {"bandwidth": 150.0}})
    for name in ("momentum", "eso"):
        got = np.column_stack([data[f"zeta_hat_{name}_{j}"] for j in (1, 2, 3)])
        assert np.array_equal(got, lib.estimates[name]), name
    assert main(["estimate", str(path), "--estimators", "eso", "--set", "eso.bandwidth=-5",
                 "--out", str(tmp_path / "o2"), "--no-figures"]) == 2


def test_the_tuning_sections_equal_the_numpy_reference(sim) -> None:
    """Non-default [momentum] and [eso] tuning over a moving log: de.estimate equals the NumPy
    reference's observers stepped over the same signals."""
    from deltaest import reference as ref
    from deltaest.reference import observers as obs

    _, log = sim
    n = 400
    gain, bandwidth = [30.0, 60.0, 90.0], [80.0, 150.0, 250.0]
    res = de.estimate(log, estimators=("momentum", "eso"),
                      config={"momentum": {"gain": gain}, "eso": {"bandwidth": bandwidth}})
    v = log.velocity()
    momentum = obs.MomentumObserver(ref.DeltaParams(), gain=gain, dt=log.dt)
    eso = obs.Eso(bandwidth, dt=log.dt)
    expected_m = np.array([momentum.step(log.theta[k], v[k], log.tau[k]) for k in range(n)])
    expected_e = np.array([eso.step(log.theta[k], log.tau[k]) for k in range(n)])
    np.testing.assert_allclose(res.estimates["momentum"][:n], expected_m, rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.estimates["eso"][:n], expected_e, rtol=0, atol=1e-7)
    default = de.estimate(log, estimators=("momentum",)).estimates["momentum"][:n]
    assert np.abs(default - expected_m).max() > 1e-3  # the gain made a difference
