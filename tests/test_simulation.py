"""The closed loop in C++ against the NumPy-reference loop, the compensation facts, the
integrator convergence claim of docs/simulation.md, scenarios and refused trajectories."""

from __future__ import annotations

import json

import numpy as np
import pytest

import deltaest as de
from deltaest import reference as ref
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
    ],
    ids=["pd", "akf", "lfdm", "amb-encoder-bias", "akf-decoupled", "true-circle", "akf-adept"],
)
def test_cpp_loop_equals_reference_loop(config) -> None:
    """0.5 s, same seed: every recorded channel agrees to 1e-9 (substeps reduced so that the
    reference loop stays quick; both sides use the same value)."""
    cfg = {"duration": 0.5, "substeps": 4, **config}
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
        a = de.simulate({"compensate": compensate, "substeps": 100}).theta
        b = de.simulate({"compensate": compensate, "substeps": 200}).theta
        assert np.max(np.abs(a - b)) < 1e-8


def test_same_seed_same_bits_other_seed_other_noise() -> None:
    a = de.simulate({"duration": 1.0, "seed": 4, "substeps": 10})
    b = de.simulate({"duration": 1.0, "seed": 4, "substeps": 10})
    c = de.simulate({"duration": 1.0, "seed": 5, "substeps": 10})
    np.testing.assert_array_equal(a.zeta_hat_akf, b.zeta_hat_akf)
    assert not np.array_equal(a.zeta_hat_akf, c.zeta_hat_akf)


def test_unreachable_trajectory_is_refused_before_the_run() -> None:
    with pytest.raises(ValueError, match=r"t = 0\.\d+ s, p = \[.*out of reach"):
        de.simulate({"trajectory": {"kind": "circle", "radius": 0.4}})
    with pytest.raises(ValueError, match="out of reach"):
        de.simulate({"trajectory": {"kind": "adept", "scale": 3.0}})


@pytest.mark.parametrize(
    ("config", "message"),
    [
        ({"compensate": "kalman"}, "compensate"),
        ({"trajectory": {"kind": "spiral"}}, "kind"),
        ({"trajectory": {"kind": "circle", "height": 0.1}}, "do not apply"),
        ({"akf": {"n_rr": 3}}, "n_rr"),
        ({"durration": 3}, "durration"),
        ({"robot": {"la": -0.1}}, "la"),
        ({"duration": -1.0}, "duration"),
        ({"sensors": {"accel_noise_var": -1.0}}, "accel_noise_var"),
        ({"controller": {"k_t": 1.5}}, "k_t"),
        ({"akf": {"r0": [0.1, 0.1]}}, "r0"),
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
    """Short AKF windows make eq. (14) drive R negative (docs/estimators.md): the run stops with
    a ValueError naming the estimator, the time and the pose, never with NaN in the record."""
    with pytest.raises(ValueError, match=r"control step \(AKF\) failed at t = 0\.00\d+ s, theta"):
        de.simulate({"duration": 0.1, "substeps": 4, "akf": {"n_r": 100, "n_q": 100}})
