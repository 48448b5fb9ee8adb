"""deltaest.paper.linear_loop: the compensated loop of one joint, linearised, against facts that
need no reference (the Riccati recursion, the plant's discretisation) and against the simulator
(the frequency at which a compensated loop without friction oscillates, and friction's
damping making it settle)."""

from __future__ import annotations

import numpy as np
import pytest

import deltaest as de
from deltaest.paper import linear_loop as ll

#: The joint inertias the Delta's M(θ) has along the paper's run: diag M at home and at the far
#: end of the run's joint range (docs/results.md, "Why an exact compensation can oscillate").
INERTIAS = (0.0148, 0.022)
NO_FRICTION = {f"gamma{i}": [0.0] * 3 for i in (1, 2, 3, 4, 6)} | {"gamma5": [1.0] * 3}


def test_the_gain_is_the_riccati_recursion_converged() -> None:
    ibar, dt = float(de.DeltaRobot().nominal_inertia), 1e-3
    q, r = np.full(3, 1e-3), np.full(2, 0.1)
    a = np.array([[1.0, dt, 0.0], [0.0, 1.0, -dt / ibar], [0.0, 0.0, 1.0]])
    h = np.eye(2, 3)
    p = np.eye(3) * 100.0
    for _ in range(20000):  # the filter's own recursion, prior to prior
        s = h @ p @ h.T + np.diag(r)
        p = a @ (p - p @ h.T @ np.linalg.solve(s, h @ p)) @ a.T + np.diag(q)
    k = p @ h.T @ np.linalg.inv(h @ p @ h.T + np.diag(r))
    np.testing.assert_allclose(ll.akf_gain(ibar, dt, q, r), k, rtol=1e-8, atol=1e-12)


def test_the_plant_rows_are_the_inertia_held_at_the_torque() -> None:
    m, dt = 0.02, 1e-3
    t = ll.transition(m, compensate="none", lam=0.0)
    i_tau, i_w = ll.STATE.index("tau"), ll.STATE.index("dtheta")
    pd = de.PdConfig()
    kp, nkd = float(pd.kp[0]), float(pd.n * pd.kd[0])
    # θ̇_{k+1} = θ̇_k + (T/m) τ_k with τ_k = kp e_k + d_k, e = −θ and d_k = p d_{k−1} +
    # n kd (e_k − e_{k−1}): the θ column carries −(kp + n kd) T/m
    assert t[i_w, 0] == pytest.approx(-(kp + nkd) * dt / m, rel=1e-12)
    assert t[0, i_w] == pytest.approx(dt, rel=1e-12)
    # With damping b the velocity decays as e^(−b T/m) between samples.
    b = 0.5
    assert ll.transition(m, compensate="none", lam=0.0, damping=b)[i_w, i_w] == pytest.approx(
        np.exp(-b * dt / m), rel=1e-12
    )
    assert t[i_tau, 0] == pytest.approx(-(kp + nkd), rel=1e-12)


def test_compensation_without_friction_is_unstable_and_damping_settles_it() -> None:
    for m in INERTIAS:
        assert ll.poles(m, compensate="none").stable
        for comp in ("akf", "true"):
            undamped = ll.poles(m, compensate=comp)
            assert not undamped.stable, (m, comp, undamped)
            assert undamped.damping < 0
            # Table 3's friction slope at rest is 5–51 N·m·s/rad (eq. 36), γ6 = 0.9 far from it.
            assert ll.poles(m, compensate=comp, damping=5.0).stable, (m, comp)
    with pytest.raises(ValueError, match="compensate"):
        ll.transition(0.02, compensate="amb")
    with pytest.raises(ValueError, match="damping"):
        ll.transition(0.02, damping=-1.0)


def _peak_frequency(run: de.SimulationResult, after: float = 2.0) -> float:
    e = (run.theta_d - run.theta)[run.t >= after]
    spectrum = np.abs(np.fft.rfft(e - e.mean(axis=0), axis=0)).sum(axis=1)
    f = np.fft.rfftfreq(e.shape[0], float(run.t[1] - run.t[0]))
    above = f > 5.0  # above the trajectory's own harmonics
    return float(f[above][np.argmax(spectrum[above])])


@pytest.mark.parametrize("comp", ["true", "akf"])
def test_the_simulator_oscillates_where_the_linear_loop_says(comp: str) -> None:
    base = {"duration": 4.0, "substeps": 10, "compensate": comp}
    bare = de.simulate({**base, "friction": NO_FRICTION})
    predicted = [ll.poles(m, compensate=comp).frequency for m in INERTIAS]
    peak = _peak_frequency(bare)
    assert 0.75 * min(predicted) <= peak <= 1.25 * max(predicted), (peak, predicted)
    # With the paper's friction the same compensation settles: an order of magnitude less error.
    rubbed = de.simulate(base)
    steady = bare.t >= 2.0
    rms_bare = np.sqrt(np.mean((bare.theta_d - bare.theta)[steady] ** 2))
    rms_rubbed = np.sqrt(np.mean((rubbed.theta_d - rubbed.theta)[steady] ** 2))
    assert rms_rubbed < 0.1 * rms_bare, (rms_rubbed, rms_bare)
