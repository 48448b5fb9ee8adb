"""The plant's adaptive Dormand–Prince integrator (docs/simulation.md, "Plant integration"):
the NumPy reference's implementation against closed-form solutions, the C++ loop against the
reference loop, and the accuracy and cost claims on the 10 s paper run."""

from __future__ import annotations

import math

import numpy as np
import pytest

import deltaest as de
from deltaest import reference as ref
from deltaest.reference.simulation import DormandPrince
from deltaest.simulation import CHANNELS

DP = {"plant": {"integrator": "dormand_prince"}}
RK4 = {"plant": {"integrator": "rk4"}}


def _oscillator(omega: float, zeta: float, u: float):
    """θ̈ = −ω²θ − 2ζωθ̇ + u on y = (θ, θ̇) and its exact flow over t (underdamped)."""

    def f(y: np.ndarray) -> np.ndarray:
        return np.array([y[1], -(omega**2) * y[0] - 2 * zeta * omega * y[1] + u])

    def exact(y: np.ndarray, t: float) -> np.ndarray:
        xe = u / omega**2
        sig, wd = -zeta * omega, omega * math.sqrt(1 - zeta**2)
        a, b = y[0] - xe, (y[1] - sig * (y[0] - xe)) / wd
        e, c, s = math.exp(sig * t), math.cos(wd * t), math.sin(wd * t)
        return np.array(
            [xe + e * (a * c + b * s), e * (sig * (a * c + b * s) + wd * (b * c - a * s))]
        )

    return f, exact


def test_reference_dormand_prince_follows_the_exact_solution_across_input_jumps() -> None:
    rng = np.random.default_rng(3)
    dp = DormandPrince(tolerance=1e-10)
    y = np.array([0.3, -1.0])
    y_exact = y.copy()
    worst = 0.0
    for _ in range(1000):
        f, exact = _oscillator(60.0, 0.1, float(rng.uniform(-50, 50)))  # u jumps every 1 ms
        y = dp.advance(f, y, 1e-3)
        y_exact = exact(y_exact, 1e-3)
        worst = max(worst, abs(y[0] - y_exact[0]))
    assert worst < 1e-9
    # One fresh evaluation per interval (the input changed), six per step attempt.
    assert dp.evaluations == 1000 + 6 * (dp.accepted + dp.rejected)


def test_reference_dormand_prince_is_fifth_order() -> None:
    # One step of length h from the same state: the local error of the 5th-order solution
    # falls as h⁶. A huge tolerance accepts every step as it is.
    f, exact = _oscillator(60.0, 0.1, 7.0)
    y0 = np.array([0.3, -1.0])
    errors = []
    for h in (4e-3, 2e-3):
        dp = DormandPrince(tolerance=0.5)
        errors.append(float(np.max(np.abs(dp.advance(f, y0, h) - exact(y0, h)))))
        assert dp.accepted == 1 and dp.rejected == 0
    assert 2**6 * 0.8 < errors[0] / errors[1] < 2**6 * 1.25


def test_reference_dormand_prince_rejects_and_refuses_bad_settings() -> None:
    # θ̈ = −λθ̇ with λ = 5000 s⁻¹ (the friction slope near θ̇ = 0): the first try, one 1 ms step,
    # is outside the stability region and must be rejected.
    dp = DormandPrince(tolerance=1e-10)
    y = dp.advance(lambda y: np.array([y[1], -5000.0 * y[1]]), np.array([0.0, 1.0]), 1e-3)
    assert dp.rejected >= 1
    assert y[1] == pytest.approx(math.exp(-5.0), abs=1e-9)
    assert y[0] == pytest.approx((1 - math.exp(-5.0)) / 5000.0, abs=1e-12)
    for bad in (0.0, -1.0, 1.0, 1e-17, math.nan):
        with pytest.raises(ValueError, match="tolerance"):
            DormandPrince(tolerance=bad)
    with pytest.raises(FloatingPointError, match="more than 2 steps"):
        DormandPrince(tolerance=1e-10, max_steps=2).advance(
            lambda y: np.array([y[1], -5000.0 * y[1]]), np.array([0.0, 1.0]), 1e-3
        )


@pytest.mark.parametrize(
    "config",
    [
        {"compensate": "none"},
        {"compensate": "akf", "seed": 4},
        {"compensate": "amb", "trajectory": {"kind": "adept"}},
    ],
    ids=["pd", "akf", "amb-adept"],
)
def test_cpp_loop_equals_reference_loop_with_dormand_prince(config) -> None:
    cfg = {"duration": 0.5, **DP, **config}
    ours = de.simulate(cfg)
    theirs = ref.simulate(cfg)
    for name in ("t", *CHANNELS):
        scale = max(1.0, float(np.max(np.abs(theirs[name]))))
        np.testing.assert_allclose(
            getattr(ours, name), theirs[name], rtol=0, atol=1e-9 * scale, err_msg=name
        )


@pytest.fixture(scope="module")
def paper_pd_runs() -> dict[str, de.SimulationResult]:
    """The 10 s paper run, PD alone: the default (adaptive) plant, RK4 at its default of 100
    substeps, and RK4 at 200 substeps (twice RK4's default resolution) as the reference."""
    return {
        "dp": de.simulate({}),
        "rk4": de.simulate(RK4),
        "rk4_fine": de.simulate({**RK4, "substeps": 200}),
    }


def test_dormand_prince_is_as_accurate_as_rk4_over_the_paper_run(paper_pd_runs) -> None:
    runs = paper_pd_runs
    fine = runs["rk4_fine"].theta
    assert float(np.max(np.abs(runs["dp"].theta - fine))) < 1e-8
    assert float(np.max(np.abs(runs["rk4"].theta - fine))) < 1e-8


def test_dormand_prince_needs_ten_times_fewer_evaluations(paper_pd_runs) -> None:
    runs = paper_pd_runs
    n = runs["dp"].t.size - 1  # samples integrated
    assert runs["rk4"].plant_evaluations == 400 * n
    assert runs["rk4_fine"].plant_evaluations == 800 * n
    dp = runs["dp"]
    assert dp.scenario.resolved()["plant"]["integrator"] == "dormand_prince"  # the default
    assert dp.plant_evaluations <= 40 * n
    assert dp.plant_evaluations == n + 6 * (dp.plant_steps + dp.plant_rejected)


def test_plant_section_is_checked() -> None:
    with pytest.raises(ValueError, match="integrator"):
        de.simulate({"duration": 0.01, "plant": {"integrator": "euler"}})
    with pytest.raises(ValueError, match="tolerance"):
        de.simulate({"duration": 0.01, "plant": {"integrator": "dormand_prince", "tolerance": 0}})
    with pytest.raises(ValueError, match="unknown"):
        de.simulate({"duration": 0.01, "plant": {"order": 5}})
    resolved = de.Scenario(DP).resolved()
    assert resolved["plant"]["integrator"] == "dormand_prince"
    assert resolved["plant"]["tolerance"] == 1e-8
