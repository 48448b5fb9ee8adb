"""Friction identification on simulated logs whose friction is drawn at random away from Table 3:
the identified τ_F(θ̇) matches the true curve to within 5 % RMS over the visited velocity range;
and what the data cannot identify is said."""

from __future__ import annotations

import numpy as np
import pytest

import deltaest as de
from deltaest.identify import NAMES, friction_torque

SCENARIO = {
    "duration": 3.2,
    "substeps": 20,
    "trajectory": {"kind": "adept", "start": "trajectory"},
}


def _random_friction(seed: int) -> dict[str, list[float]]:
    rng = np.random.default_rng(seed)
    ranges = {"gamma1": (0.3, 1.5), "gamma2": (15, 40), "gamma3": (1, 5), "gamma4": (0.2, 1.0),
              "gamma5": (5, 30), "gamma6": (0.3, 1.5)}
    return {n: list(rng.uniform(*ranges[n], size=3)) for n in NAMES}


def _curve_error(fit: de.FrictionFit, true: dict[str, list[float]]) -> np.ndarray:
    err = []
    for j, jf in enumerate(fit.joints):
        lo, hi = jf.velocity_range
        v = np.linspace(lo, hi, 1001)
        g_true = [true[n][j] for n in NAMES]
        t_true, t_fit = friction_torque(v, g_true), friction_torque(v, jf.gamma)
        err.append(np.sqrt(np.mean((t_fit - t_true) ** 2)) / np.sqrt(np.mean(t_true**2)))
    return np.array(err)


@pytest.mark.parametrize("seed", [1, 2])
def test_identified_friction_matches_the_true_curve(seed, tmp_path) -> None:
    friction = _random_friction(seed)
    run = de.simulate({**SCENARIO, "seed": seed, "friction": friction})
    fit = de.identify_friction(run.save_log(tmp_path / "run.npz"))
    err = _curve_error(fit, friction)
    assert np.all(err < 0.05), err
    # the velocity range is the one the data visit
    for j, jf in enumerate(fit.joints):
        assert jf.velocity_range[0] < 0 < jf.velocity_range[1]
        assert jf.velocity_range[1] <= np.max(run.dtheta[:, j]) * 1.05
    # the fitted parameters give back a usable [friction] section
    toml = fit.to_toml()
    assert toml.count("gamma") >= 6 and "[friction]" in toml
    sc = de.Scenario({"friction": {n: list(fit.gamma(i + 1)) for i, n in enumerate(NAMES)}})
    assert sc["friction"]["gamma6"] == pytest.approx(list(fit.gamma(6)))


def test_without_accelerometer_the_akf_and_theta_derivatives_are_used() -> None:
    friction = _random_friction(3)
    run = de.simulate({**SCENARIO, "seed": 3, "friction": friction})
    log = run.to_log()
    bare = de.logs.make_log(log.t, log.theta, log.tau, log.dtheta, dt=log.dt)
    fit = de.identify_friction(bare)
    assert "AKF" in fit.source["zeta"] and "Savitzky-Golay" in fit.source["ddtheta"]
    # the AKF's estimate lags ζ, so this fit is looser; it still follows the curve
    assert np.all(_curve_error(fit, friction) < 0.25)


def test_table3_friction_leaves_the_stribeck_term_unidentifiable() -> None:
    """Table 3 has γ2 = γ3: the Stribeck term vanishes, and the report says so."""
    run = de.simulate({**SCENARIO, "duration": 1.6})
    fit = de.identify_friction(run.to_log())
    assert any("Stribeck term" in n for n in fit.notes)
    true = {n: np.broadcast_to(getattr(de.FrictionParams(), n), 3) for n in NAMES}
    assert np.all(_curve_error(fit, true) < 0.05)
    fig = fit.figure(true=de.FrictionParams())
    assert len(fig.axes) == 3


def test_friction_jacobian_against_finite_differences() -> None:
    from deltaest.identify import friction_jacobian

    v = np.linspace(-2, 2, 41)
    g = np.array([0.8, 30.0, 3.0, 0.5, 12.0, 0.7])
    jac = friction_jacobian(v, g)
    for i in range(6):
        h = 1e-6 * max(1.0, abs(g[i]))
        gp, gm = g.copy(), g.copy()
        gp[i] += h
        gm[i] -= h
        fd = (friction_torque(v, gp) - friction_torque(v, gm)) / (2 * h)
        np.testing.assert_allclose(jac[:, i], fd, rtol=1e-6, atol=1e-8)
    # and eq. (36) itself against the C++ model
    f = de.Friction(de.FrictionParams(**{n: [g[i]] * 3 for i, n in enumerate(NAMES)}))
    for w in (-1.3, -0.01, 0.0, 0.02, 0.7):
        assert friction_torque(np.array([w]), g)[0] == pytest.approx(f.torque([w, w, w])[0],
                                                                    rel=1e-12, abs=1e-15)
