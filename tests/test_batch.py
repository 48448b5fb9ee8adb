"""Batch estimation: every estimator's ``run`` equals N calls of ``step`` bit for bit, stops at a
bad sample naming its index with the estimator as after the last good sample, and its optional
outputs (x̂, diag P, innovations, NIS, NEES) agree with what the filter exposes per step."""

from __future__ import annotations

import numpy as np
import pytest

import deltaest as de
from deltaest.reference.estimators import akf_matrices

N = 300
RNG = np.random.default_rng(3)


@pytest.fixture(scope="module")
def run_data() -> dict[str, np.ndarray]:
    """Measured signals of a short closed-loop run (a realistic operating point)."""
    r = de.simulate({"duration": N * 1e-3, "substeps": 4, "compensate": "akf"})
    tau_held = np.vstack([np.zeros((1, 3)), r.tau[:-1]])
    return {"theta": r.theta_m, "dtheta": r.dtheta_m, "accel": r.accel_m, "tau": tau_held,
            "truth": np.hstack([r.theta, r.dtheta, r.zeta])}


def _filters() -> list[tuple[str, object]]:
    return [("Akf", de.Akf), ("AkfDecoupled", de.AkfDecoupled)]


@pytest.mark.parametrize("name", ["Akf", "AkfDecoupled"])
def test_akf_run_equals_steps_bit_for_bit(run_data, name) -> None:
    cls = getattr(de, name)
    cfg = de.AkfConfig(n_r=1e4, n_q=1e4)
    z = np.hstack([run_data["theta"], run_data["dtheta"]])
    u = run_data["tau"]
    dropped = np.zeros(N, dtype=bool)
    dropped[[17, 18, 120]] = True
    one = cls(cfg)
    per_step, xs, ps = [], [], []
    for k in range(N):
        per_step.append(one.predict(u[k]) if dropped[k] else one.step(z[k], u[k]))
        xs.append(one.x)
        ps.append(np.diag(one.P))
    batch = cls(cfg)
    out = batch.run(z, u, dropped, state=True)
    assert np.array_equal(out["zeta_hat"], np.array(per_step))
    assert np.array_equal(out["x"], np.array(xs))
    assert np.array_equal(out["p_diag"], np.array(ps))
    assert np.array_equal(batch.P, one.P) and np.array_equal(batch.Q, one.Q)
    assert np.array_equal(batch.R, one.R)
    # chunks continue where the last one stopped
    chunked = cls(cfg)
    parts = [chunked.run(z[s], u[s], dropped[s]) for s in (slice(0, 100), slice(100, N))]
    assert np.array_equal(np.vstack(parts), out["zeta_hat"])
    # plain call: the estimates only
    assert np.array_equal(cls(cfg).run(z, u, dropped), out["zeta_hat"])


def test_lfdm_and_amb_run_equal_steps(run_data) -> None:
    lf1, lf2 = de.Lfdm(sigma=[5.0, 4.0, 6.0]), de.Lfdm(sigma=[5.0, 4.0, 6.0])
    steps = np.array([lf1.step(v, t) for v, t in zip(run_data["dtheta"], run_data["tau"],
                                                      strict=True)])
    assert np.array_equal(lf2.run(run_data["dtheta"], run_data["tau"]), steps)
    robot = de.DeltaRobot()
    a1, a2 = de.Amb(robot), de.Amb(robot)
    args = [run_data[k] for k in ("theta", "dtheta", "accel", "tau")]
    steps = np.array([a1.step(*row) for row in zip(*args, strict=True)])
    assert np.array_equal(a2.run(*args), steps)


def test_a_bad_sample_stops_the_run_and_keeps_the_last_good_state(run_data) -> None:
    z = np.hstack([run_data["theta"], run_data["dtheta"]])
    u = run_data["tau"].copy()
    u[57, 1] = np.nan
    ref = de.Akf()
    for k in range(57):
        ref.step(z[k], u[k])
    akf = de.Akf()
    with pytest.raises(de.Error, match=r"Akf\.run: sample 57: .*left as after sample 56") as err:
        akf.run(z, u)
    assert err.value.field == "sample 57" and err.value.status == de.Status.NON_FINITE_INPUT
    assert np.array_equal(akf.x, ref.x) and np.array_equal(akf.P, ref.P)
    assert np.array_equal(akf.Q, ref.Q) and np.array_equal(akf.R, ref.R)

    lf = de.Lfdm()
    with pytest.raises(ValueError, match=r"Lfdm\.run: sample 57"):
        lf.run(run_data["dtheta"], u)
    ref_lf = de.Lfdm()
    ref_lf.run(run_data["dtheta"][:57], u[:57])
    assert np.array_equal(lf.estimate, ref_lf.estimate)

    amb = de.Amb(de.DeltaRobot())
    theta = run_data["theta"].copy()
    theta[3] = [3.0, 0.0, 0.0]  # out of reach
    with pytest.raises(ValueError, match=r"Amb\.run: sample 3: "):
        amb.run(theta, run_data["dtheta"], run_data["accel"], run_data["tau"])
    assert np.array_equal(amb.estimate, de.Amb(de.DeltaRobot()).run(
        theta[:3], run_data["dtheta"][:3], run_data["accel"][:3], run_data["tau"][:3])[-1])


def test_run_checks_shapes() -> None:
    akf = de.Akf()
    with pytest.raises(ValueError, match=r"u must have shape \(4, 3\), got \(5, 3\)"):
        akf.run(np.zeros((4, 6)), np.zeros((5, 3)))
    with pytest.raises(ValueError, match=r"z must have shape \(N, 6\), got \(4,\)"):
        akf.run(np.zeros(4), np.zeros((4, 3)))
    with pytest.raises(ValueError, match=r"dropped must be n = 4 booleans .*, got shape \(3,\)"):
        akf.run(np.zeros((4, 6)), np.zeros((4, 3)), np.zeros(3, dtype=bool))
    assert akf.run(np.zeros((0, 6)), np.zeros((0, 3))).shape == (0, 3)


def test_innovations_nis_and_nees_from_first_principles(run_data) -> None:
    """e = z − H x⁻ and S = H P⁻ Hᵀ + R(k−1), recomputed here from the filter's x, P, Q, R
    with the A_d, B_d of eq. (8); NEES from x̂, P and the truth."""
    cfg = de.AkfConfig(n_r=1e4, n_q=1e4)
    z = np.hstack([run_data["theta"], run_data["dtheta"]])
    u = run_data["tau"]
    truth = run_data["truth"].copy()
    truth[:, :3] = np.nan  # θ unknown: NEES over θ̇ and ζ
    out = de.Akf(cfg).run(z, u, innovations=True, truth=truth, state=True)
    f = de.Akf(cfg)
    T, inertia = f.dt, f.inertia
    A, B, _ = akf_matrices(T, inertia)  # eq. (8), the independent reference
    for k in range(N):
        xm = A @ f.x + B @ u[k]
        Pm = A @ f.P @ A.T + f.Q
        e = z[k] - xm[:6]
        S = Pm[:6, :6] + f.R
        np.testing.assert_allclose(out["innovation"][k], e, rtol=1e-9, atol=1e-12)
        assert out["nis"][k] == pytest.approx(e @ np.linalg.solve(S, e), rel=1e-8)
        f.step(z[k], u[k])
        dx = (truth[k] - f.x)[3:]
        nees = dx @ np.linalg.solve(f.P[3:, 3:], dx)
        assert out["nees"][k] == pytest.approx(nees, rel=1e-7)
