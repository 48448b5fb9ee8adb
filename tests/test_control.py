"""The PD controller (eq. 37) and the adaptive gain (eq. 35) against the NumPy reference and
their closed forms."""

from __future__ import annotations

import numpy as np
import pytest

import deltaest as de
from deltaest import reference as ref


def test_pd_equals_reference(rng) -> None:
    ours = de.PdController(de.PdConfig(kp=[25.0, 20.0, 30.0], kd=[1.0, 0.5, 2.0], n=100.0), dt=1e-3)
    theirs = ref.PdController([25.0, 20.0, 30.0], [1.0, 0.5, 2.0], 100.0, 1e-3)
    for e in np.cumsum(rng.normal(0, 0.01, (2000, 3)), axis=0):
        np.testing.assert_allclose(ours.step(e), theirs.step(e), rtol=1e-13, atol=1e-15)


def test_pd_step_response_is_the_sampled_continuous_response() -> None:
    """For a unit step of e at t = 0 (after a zero sample), PD(s) gives
    k_p + k_d N e^(−N t) exactly at the samples (step invariance)."""
    kp, kd, n, dt = 25.0, 1.0, 100.0, 1e-3
    pd = de.PdController(de.PdConfig(kp=kp, kd=kd, n=n), dt=dt)
    pd.step(np.zeros(3))
    out = np.array([pd.step(np.ones(3))[0] for _ in range(50)])
    t = np.arange(50) * dt
    np.testing.assert_allclose(out, kp + kd * n * np.exp(-n * t), rtol=1e-12)


def test_pd_has_no_derivative_kick_on_the_first_sample() -> None:
    pd = de.PdController()
    np.testing.assert_allclose(pd.step([0.1, -0.2, 0.3]), 25.0 * np.array([0.1, -0.2, 0.3]))
    pd.reset()
    np.testing.assert_allclose(pd.step([0.2, 0.0, 0.0]), [5.0, 0.0, 0.0])


def test_adaptive_gain_closed_form_and_bounds(rng) -> None:
    for e in rng.uniform(-2, 2, (500, 3)):
        lam = de.adaptive_gain(e, de.AdaptiveGainConfig(e_m=[1.0, 0.5, 2.0], k_t=[0.3, 0.5, 0.1]))
        expected = np.clip(
            1 - (1 - np.array([0.3, 0.5, 0.1])) * np.abs(e) / [1.0, 0.5, 2.0], [0.3, 0.5, 0.1], 1.0
        )
        np.testing.assert_allclose(lam, expected, rtol=1e-15)
        np.testing.assert_allclose(lam, ref.adaptive_gain(e, [1.0, 0.5, 2.0], [0.3, 0.5, 0.1]))
    np.testing.assert_array_equal(de.adaptive_gain([0.0, 0.0, 0.0]), [1.0, 1.0, 1.0])
    np.testing.assert_allclose(de.adaptive_gain([1.0, 5.0, -1.0]), [0.3, 0.3, 0.3])


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda: de.AdaptiveGainConfig(k_t=0.0), "k_t[0]"),
        (lambda: de.AdaptiveGainConfig(e_m=-1), "e_m[0]"),
        (lambda: de.PdConfig(n=-1.0), "n"),
        (lambda: de.PdController(dt=0.0), "dt"),
        (lambda: de.PdController().step([0, np.nan, 0]), "e"),
        (lambda: de.adaptive_gain([0, 0]), "e"),
    ],
)
def test_bad_controller_input(call, field: str) -> None:
    with pytest.raises(de.Error) as info:
        call()
    assert info.value.field == field, str(info.value)


def test_a_failed_controller_step_leaves_its_state() -> None:
    pd, twin = de.PdController(), de.PdController()
    for e in ([0.1, 0.0, 0.0], [0.2, 0.1, 0.0]):
        pd.step(e)
        twin.step(e)
    with pytest.raises(de.Error):
        pd.step([0.0, np.inf, 0.0])
    np.testing.assert_array_equal(pd.step([0.3, 0.1, 0.0]), twin.step([0.3, 0.1, 0.0]))
