"""The closed loop in C++ against the NumPy-reference loop, the compensation facts, the
integrator convergence claim of docs/simulation.md, scenarios and refused trajectories."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import deltaest as de
from deltaest import reference as ref
from deltaest.scenario import SECTIONS, TOP_LEVEL, TRAJECTORY_KEYS
from deltaest.simulation import CHANNELS


@pytest.mark.parametrize(
    "config",
    [
        {"compensate": "none"},
        {"compensate": "akf"},
        {"compensate": "lfdm", "lfdm": {"sigma": [5.0, 4.0, 6.0]}},
        {"compensate": "amb", "sensors": {"encoder_counts": 4096, "accel_bias": [0.01, 0, -0.02]}},
        {"compensate": "akf", "akf": {"decoupled": True, "n_r": 1e4}, "seed": 9},
        {"compensate": "true", "trajectory": {"kind": "circle"}},
        {"compensate": "akf", "trajectory": {"kind": "adept"}},
        {"compensate": "amb", "model": {"la": 0.1818, "ma": 0.209, "f": 0.1005}},
        {"compensate": "amb", "sensors": {"accel_cutoff_hz": 50.0, "accel_latency": 3}},
        {"compensate": "amb", "sensors": {"accel_latency": 2}},
        {
            "compensate": "akf",
            "drive": {"delay": 2, "torque_noise_var": 1e-3, "payload_change": -0.05,
                      "payload_time": 0.1},
        },
    ],
    ids=[
        "pd",
        "akf",
        "lfdm",
        "amb-encoder-bias",
        "akf-decoupled",
        "true-circle",
        "akf-adept",
        "amb-model-mismatch",
        "amb-accel-band-latency",
        "amb-accel-latency",
        "akf-drive",
    ],
)
def test_cpp_loop_equals_reference_loop(config) -> None:
    """0.5 s, same seed: every recorded channel agrees to 1e-9 (RK4 at 4 substeps, so that the
    reference loop stays quick and both sides take the same steps; tests/test_plant.py compares
    the loops on the adaptive plant, whose step sequence can part where a step's error lies
    within rounding of the tolerance: docs/simulation.md, "The adaptive plant")."""
    cfg = {"duration": 0.5, "substeps": 4, "plant": {"integrator": "rk4"}, **config}
    ours = de.simulate(cfg).arrays()
    theirs = ref.simulate(cfg)
    for name in ("t", *CHANNELS):
        scale = max(1.0, float(np.max(np.abs(theirs[name]))))
        np.testing.assert_allclose(
            ours[name], theirs[name], rtol=0, atol=1e-9 * scale, err_msg=name
        )


@pytest.fixture(scope="module")
def paper_runs() -> dict[str, de.SimulationResult]:
    return {c: de.simulate({"compensate": c}) for c in ("none", "akf", "true")}


def test_true_disturbance_compensation_beats_pd_by_far(paper_runs) -> None:
    """With ζ itself fed forward (λ-scaled), the loop is linear PD on I θ̈ — the tracking error
    after the start-up transient falls far below PD alone."""
    pd = paper_runs["none"].tracking_rms(after=1.0)
    ideal = paper_runs["true"].tracking_rms(after=1.0)
    assert np.all(ideal < 0.2 * pd), (ideal, pd)


def test_akf_compensation_lowers_tracking_error(paper_runs) -> None:
    pd = paper_runs["none"].tracking_rms(after=1.0)
    akf = paper_runs["akf"].tracking_rms(after=1.0)
    assert np.all(akf < pd), (akf, pd)
    assert np.all(paper_runs["akf"].tracking_rms() < paper_runs["none"].tracking_rms())


def test_record_is_consistent(paper_runs) -> None:
    run = paper_runs["none"]
    robot = de.DeltaRobot()
    n = run.t.size
    assert n == 10_000 and np.all(np.diff(run.t) > 0)
    for k in (0, 1234, n - 1):
        np.testing.assert_allclose(run.p[k], robot.fk(run.theta[k]), atol=1e-13)
        np.testing.assert_allclose(run.theta_d[k], robot.ik(run.p_d[k]), atol=1e-12)
    assert np.all((run.lam >= 0.3) & (run.lam <= 1.0))
    np.testing.assert_array_equal(run.theta[0], np.zeros(3))  # starts at home
    # true ζ is τ − Īθ̈ with θ̈ of the full model (friction included)
    friction = de.Friction()
    k = 500
    dd = robot.forward_dynamics(run.theta[k], run.dtheta[k], run.tau[k - 1], friction)
    np.testing.assert_allclose(run.zeta[k], run.tau[k - 1] - robot.nominal_inertia * dd, atol=1e-12)
    mse = run.mse()
    assert set(mse) == {"akf", "lfdm", "amb"}
    np.testing.assert_allclose(mse["akf"], np.mean((run.zeta - run.zeta_hat_akf) ** 2, axis=0))


def test_integrator_convergence() -> None:
    """docs/simulation.md: halving the internal RK4 step (100 → 200 substeps) changes a 10 s
    closed-loop trajectory by less than 1e-8 rad."""
    for compensate in ("none", "akf"):
        rk4 = {"compensate": compensate, "plant": {"integrator": "rk4"}}
        a = de.simulate({**rk4, "substeps": 100}).theta
        b = de.simulate({**rk4, "substeps": 200}).theta
        assert np.max(np.abs(a - b)) < 1e-8


def test_same_seed_same_bits_other_seed_other_noise() -> None:
    a = de.simulate({"duration": 1.0, "seed": 4, "substeps": 10})
    b = de.simulate({"duration": 1.0, "seed": 4, "substeps": 10})
    c = de.simulate({"duration": 1.0, "seed": 5, "substeps": 10})
    np.testing.assert_array_equal(a.zeta_hat_akf, b.zeta_hat_akf)
    assert not np.array_equal(a.zeta_hat_akf, c.zeta_hat_akf)


def test_unreachable_trajectory_is_refused_before_the_run() -> None:
    # the circle starts at its farthest point, t = 0
    with pytest.raises(ValueError, match=r"t = 0 s, p = \[0\.4, 0, -0\.42\] m: .*out of reach"):
        de.simulate({"trajectory": {"kind": "circle", "radius": 0.4}})
    with pytest.raises(ValueError, match="out of reach"):
        de.simulate({"trajectory": {"kind": "adept", "scale": 3.0}})


@pytest.mark.parametrize(
    ("config", "message"),
    [
        ({"compensate": "kalman"}, "compensate"),
        ({"trajectory": {"kind": "spiral"}}, "kind"),
        ({"trajectory": {"kind": "circle", "height": 0.1}}, "does not apply"),
        ({"akf": {"n_rr": 3}}, "n_rr"),
        ({"durration": 3}, "durration"),
        ({"robot": {"la": -0.1}}, "la"),
        ({"model": {"la": -0.1}}, r"model\.la must be finite and positive, got -0\.1"),
        ({"model": {"lx": 0.2}}, "lx"),
        ({"duration": -1.0}, "duration"),
        ({"sensors": {"accel_noise_var": -1.0}}, "accel_noise_var"),
        ({"controller": {"k_t": 1.5}}, "k_t"),
        ({"akf": {"r0": [0.1, 0.1]}}, "r0"),
        ({"seed": -1}, "seed must be a non-negative integer, got -1"),
        ({"seed": 1.5}, "seed must be a non-negative integer, got 1.5"),
        ({"substeps": 2.5}, "substeps must be an integer, got 2.5"),
        ({"akf": {"adaptive": "yes"}}, "akf.adaptive must be true or false, got 'yes'"),
        ({"robot": {"la": "x"}}, "la must be a number, got 'x'"),
        ({"friction": {"gamma1": "x"}}, "gamma1"),
    ],
)
def test_bad_scenario_raises_value_error(config, message) -> None:
    with pytest.raises(ValueError, match=message):
        de.simulate(config)


def test_scenario_files_load(tmp_path) -> None:
    toml = tmp_path / "s.toml"
    toml.write_text(
        'duration = 0.3\ncompensate = "akf"\nsubsteps = 5\n[trajectory]\nkind = "circle"\n'
        "[akf]\nn_r = 1e5\n"
    )
    js = tmp_path / "s.json"
    js.write_text(
        json.dumps(
            {
                "duration": 0.3,
                "compensate": "akf",
                "substeps": 5,
                "trajectory": {"kind": "circle"},
                "akf": {"n_r": 1e5},
            }
        )
    )
    a, b = de.simulate(toml), de.simulate(js)
    np.testing.assert_array_equal(a.theta, b.theta)
    assert a.scenario["trajectory"]["kind"] == "circle"
    with pytest.raises(ValueError, match="must end in"):
        de.Scenario.from_file(tmp_path / "s.yaml")


def test_failure_during_the_run_names_the_estimator() -> None:
    """An absurd ζ̂₁(0) = 4e153 N·m makes the AKF's θ̇ innovation grow until its square overflows
    in eq. (14) (docs/estimators.md, Numerics): the run goes on without the AKF (the fault policy
    of docs/realtime.md) and says which estimator failed, when and why, never with NaN in the
    record."""
    run = de.simulate({"duration": 0.1, "substeps": 4, "akf": {"x0": [0] * 6 + [4e153, 0, 0]}})
    assert run.t.size == 100 and set(run.failures) == {"akf"}
    failure = run.failures["akf"]
    assert failure["status"] == de.Status.NUMERICAL_FAILURE and 0.001 < failure["t"] < 0.05
    assert "numerical failure" in failure["reason"]
    for name in CHANNELS:
        assert np.all(np.isfinite(getattr(run, name))), name


@pytest.mark.parametrize(
    "config",
    [
        {},
        {"duration": 0.2, "compensate": "akf", "trajectory": {"kind": "circle"}, "seed": 5},
        {
            "duration": 0.2,
            "compensate": "amb",
            "trajectory": {"kind": "adept"},
            "model": {"la": 0.182},
            "akf": {"decoupled": True},
        },
    ],
)
def test_resolved_scenario_is_complete_and_runs_the_same(config) -> None:
    """Scenario.resolved() writes out every value the core uses: each section holds all its keys
    (the trajectory those of its kind), resolving again changes nothing, and the resolved
    scenario runs bit for bit like the original."""
    given = de.Scenario(config)
    full = given.resolved()
    d = full.to_dict()
    assert TOP_LEVEL <= d.keys()
    for section, keys in SECTIONS.items():
        if section == "trajectory":
            assert d[section].keys() == TRAJECTORY_KEYS[d[section]["kind"]]
        elif section == "model":
            assert ("model" in d) == ("model" in config)
            if "model" in d:
                assert d["model"].keys() == keys
        else:
            assert d[section].keys() == keys, section
    assert full.resolved().to_dict() == d
    short = {**config, "duration": 0.2}
    a, b = de.simulate(short), de.simulate(full.with_overrides(duration=0.2))
    for name, value in a.arrays().items():
        np.testing.assert_array_equal(b.arrays()[name], value, err_msg=name)


# ---- model mismatch: the controller's model differs from the plant -------------------------


def _nominal_inertia(params: dict[str, float]) -> float:
    return ref.nominal_inertia(ref.DeltaParams(**params))


def test_model_equal_to_the_plant_changes_nothing() -> None:
    """An explicit model with the plant's own values, or an empty one, is the default run, bit
    for bit."""
    cfg = {"duration": 0.3, "substeps": 10, "compensate": "amb"}
    default = de.simulate(cfg).arrays()
    plant = {k: getattr(ref.DeltaParams(), k) for k in ref.DeltaParams.__dataclass_fields__}
    for model in ({}, plant):
        run = de.simulate({**cfg, "model": model}).arrays()
        for name in CHANNELS:
            np.testing.assert_array_equal(run[name], default[name], err_msg=name)


@pytest.fixture(scope="module")
def mismatch_runs() -> dict[str, de.SimulationResult]:
    cfg = {"duration": 3.0, "substeps": 20, "compensate": "akf"}
    models = {"exact": None, "mass": {"ma": 0.209}, "geometry": {"la": 0.1818}}
    return {
        name: de.simulate(cfg if model is None else {**cfg, "model": model})
        for name, model in models.items()
    }


def test_mass_only_model_error_leaves_amb_at_its_noise_floor(mismatch_runs) -> None:
    """With exact kinematics the AMB's only error is the accelerometer noise through Ī J⁻¹, and
    ζ is defined against the model's Ī (eq. 2), so a 10 % arm-mass error scales the AMB's MSE by
    (Ī_model/Ī_plant)² and no more. (Were ζ defined against the plant's Ī, the mismatch
    (Ī_model − Ī_plant) θ̈ would add to the error, ~10⁴ times the noise floor.)"""
    ratio = mismatch_runs["mass"].mse()["amb"] / mismatch_runs["exact"].mse()["amb"]
    defaults = {k: getattr(ref.DeltaParams(), k) for k in ref.DeltaParams.__dataclass_fields__}
    expected = (_nominal_inertia({**defaults, "ma": 0.209}) / _nominal_inertia(defaults)) ** 2
    assert expected > 1.05  # the mismatch is not negligible in Ī
    np.testing.assert_allclose(ratio, expected, rtol=0.03)
    # ζ itself changes: the inertia error is part of the lumped disturbance now.
    dz = mismatch_runs["mass"].zeta - mismatch_runs["exact"].zeta
    assert np.max(np.abs(dz)) > 1e-3


def test_geometry_model_error_degrades_the_amb_not_the_akf(mismatch_runs) -> None:
    """A 1 % upper-arm length error puts a wrong J in the AMB's inversion (several times its
    noise-floor MSE), while the AKF, which needs no kinematics, keeps its MSE within 5 %."""
    exact, geometry = mismatch_runs["exact"].mse(), mismatch_runs["geometry"].mse()
    assert np.all(geometry["amb"] > 2.0 * exact["amb"]), (geometry["amb"], exact["amb"])
    np.testing.assert_allclose(geometry["akf"], exact["akf"], rtol=0.05)


@pytest.mark.parametrize(
    "path",
    sorted((Path(__file__).resolve().parent.parent / "examples" / "scenarios").glob("*.toml")),
    ids=lambda p: p.name,
)
def test_example_scenarios_are_valid(path: Path) -> None:
    """Every shipped scenario file passes validation (unknown keys, kinds, values) and runs its
    first samples."""
    scenario = de.Scenario.from_file(path)
    run = de.simulate(scenario.with_overrides(duration=0.05, substeps=5))
    assert run.t.size == 50 and np.all(np.isfinite(run.theta))


def test_model_reaches_the_trajectory_and_the_estimators() -> None:
    """The model is wired where docs/simulation.md says. θ_d is the model's IK of p_d (not the
    plant's), and the AKF inside the loop is an AKF with the model's Ī: replayed offline from the
    record (exact encoder and noise-free velocity, so θ̇_m = Δθ/T), an AKF with the model's Ī
    gives the loop's ζ̂ to rounding and one with the plant's Ī does not."""
    model = {"la": 0.1818, "ma": 0.209}
    dt = 1e-3
    run = de.simulate(
        {
            "duration": 0.3,
            "substeps": 5,
            "compensate": "akf",
            "sensors": {"velocity_noise_var": 0.0},
            "model": model,
        }
    )
    plant = ref.DeltaParams()
    model_params = ref.DeltaParams(**{**plant.__dict__, **model})

    theta_d_model = np.array([ref.ik(model_params, p) for p in run.p_d])
    theta_d_plant = np.array([ref.ik(plant, p) for p in run.p_d])
    np.testing.assert_allclose(run.theta_d, theta_d_model, rtol=0, atol=1e-12)
    assert np.max(np.abs(run.theta_d - theta_d_plant)) > 1e-3  # the two are far apart

    def replay(inertia: float) -> np.ndarray:
        akf = de.Akf(de.AkfConfig(), inertia=inertia, dt=dt)
        estimates, theta_prev, u = [], run.theta[0], np.zeros(3)
        for k in range(run.t.size):
            z = np.concatenate([run.theta[k], (run.theta[k] - theta_prev) / dt])
            estimates.append(akf.step(z, u))
            theta_prev, u = run.theta[k], run.tau[k]
        return np.array(estimates)

    np.testing.assert_allclose(
        replay(ref.nominal_inertia(model_params)), run.zeta_hat_akf, rtol=0, atol=1e-12
    )
    assert np.max(np.abs(replay(ref.nominal_inertia(plant)) - run.zeta_hat_akf)) > 1e-3


def test_accelerometer_band_and_latency_reach_only_the_reading() -> None:
    """The record's a_m with a latency of d samples is the ideal sensor's a_m shifted by d (the
    noise is drawn per sample, so it is switched off here); the plant and θ_m are untouched while
    nothing compensates with the AMB."""
    base = {"duration": 0.3, "substeps": 4, "sensors": {"accel_noise_var": 0.0}}
    ideal = de.simulate(base)
    late = de.simulate({**base, "sensors": {"accel_noise_var": 0.0, "accel_latency": 5}})
    np.testing.assert_array_equal(late.accel_m[5:], ideal.accel_m[:-5])
    np.testing.assert_array_equal(late.accel_m[:5], np.repeat(ideal.accel_m[:1], 5, axis=0))
    np.testing.assert_array_equal(late.theta, ideal.theta)
    assert not np.array_equal(late.zeta_hat_amb, ideal.zeta_hat_amb)


@pytest.mark.parametrize(
    ("sensors", "message"),
    [
        ({"accel_latency": 65}, r"sensors\.accel_latency must be between 0 and 64 samples, got 65"),
        ({"accel_cutoff_hz": -1.0}, r"sensors\.accel_cutoff_hz must be"),
    ],
)
def test_bad_accelerometer_band_is_refused(sensors, message) -> None:
    with pytest.raises(de.Error, match=message):
        de.simulate({"duration": 0.01, "sensors": sensors})


def _delivered_torque(run: de.SimulationResult, robot: de.DeltaRobot) -> np.ndarray:
    """τ the plant received over [t_{k−1}, t_k], from the record alone: eq. (1) at sample k with
    θ̈ from the true ζ (ζ = τ_{k−1} − Ī θ̈, eq. 2) and the friction of eq. (36)."""
    inertia = de.DeltaRobot().nominal_inertia
    friction = de.Friction()
    tau_cmd = np.vstack([np.zeros(3), run.tau[:-1]])  # the command held before sample k
    out = np.empty_like(run.theta)
    for k in range(run.t.size):
        th, w = run.theta[k], run.dtheta[k]
        dd = (tau_cmd[k] - run.zeta[k]) / inertia
        out[k] = (
            robot.mass_matrix(th) @ dd + robot.coriolis(th, w) @ w + robot.gravity(th)
            + friction.torque(w)
        )
    return out


def test_drive_delay_delivers_the_command_of_d_samples_ago() -> None:
    d = 4
    run = de.simulate(
        {"duration": 0.3, "substeps": 10, "compensate": "akf", "drive": {"delay": d}}
    )
    delivered = _delivered_torque(run, de.DeltaRobot())
    tau_cmd = np.vstack([np.zeros(3), run.tau[:-1]])
    # Sample k ≥ 1 receives the command of sample k − 1 − d, the first command before that.
    expected = np.vstack([tau_cmd[:1], np.repeat(tau_cmd[1:2], d, axis=0), tau_cmd[1:-d]])
    np.testing.assert_allclose(delivered, expected, rtol=0, atol=1e-9)
    assert np.max(np.abs(run.tau[d + 1 :] - run.tau[1:-d])) > 1e-3  # the shift is visible


def test_drive_torque_noise_has_its_variance_and_only_its_own_stream() -> None:
    var = 0.04
    base = {"duration": 1.0, "substeps": 10, "compensate": "akf"}
    noisy = de.simulate({**base, "drive": {"torque_noise_var": var}})
    noise = (_delivered_torque(noisy, de.DeltaRobot()) - np.vstack([np.zeros(3), noisy.tau[:-1]]))[1:]
    assert abs(float(np.mean(noise))) < 0.02
    assert float(np.var(noise)) == pytest.approx(var, rel=0.1)
    # The sensor noise is drawn as before: at sample 0 the readings are those of the quiet drive.
    quiet = de.simulate(base)
    np.testing.assert_array_equal(noisy.dtheta_m[0], quiet.dtheta_m[0])
    np.testing.assert_array_equal(noisy.accel_m[0], quiet.accel_m[0])


def test_payload_change_takes_effect_at_its_time() -> None:
    dm, t_change = 0.3, 0.15
    run = de.simulate(
        {"duration": 0.3, "substeps": 10, "drive": {"payload_change": dm, "payload_time": t_change}}
    )
    robot = de.DeltaRobot()
    heavier = de.DeltaRobot(de.DeltaParams(mp=robot.params.mp + dm))
    tau_cmd = np.vstack([np.zeros(3), run.tau[:-1]])
    after = run.t >= t_change - 1e-12
    np.testing.assert_allclose(_delivered_torque(run, robot)[~after], tau_cmd[~after], atol=1e-9)
    np.testing.assert_allclose(_delivered_torque(run, heavier)[after], tau_cmd[after], atol=1e-9)
    # ...and the AKF sees the extra weight as a jump of ζ.
    assert np.max(np.abs(run.zeta[after][5:] - run.zeta[~after][-1])) > 0.1


@pytest.mark.parametrize(
    ("drive", "message"),
    [
        ({"delay": 65}, r"drive\.delay must be between 0 and 64 samples, got 65"),
        ({"torque_noise_var": -1.0}, r"drive\.torque_noise_var must be finite and non-negative"),
        ({"payload_change": -1.0}, r"drive\.payload_change must be such that robot\.mp \+ payload_change is positive, got -1"),
    ],
)
def test_bad_drive_is_refused(drive, message) -> None:
    with pytest.raises(de.Error, match=message):
        de.simulate({"duration": 0.01, "drive": drive})
