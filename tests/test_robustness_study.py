"""scripts/robustness_study.py, the study of docs/results.md ("Robustness"): its specs are the
factorial the docs describe, and its slices and rankings pick the right runs (on rows made up
so that every number says where it came from)."""

from __future__ import annotations

import importlib.util
import itertools
import math
from pathlib import Path

import pytest

from deltaest import sweeps as sw

REPO = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location(
    "robustness_study", REPO / "scripts" / "robustness_study.py"
)
assert _spec is not None and _spec.loader is not None
study = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(study)

COMPENSATIONS = ["none", "akf", "lfdm", "amb", "momentum", "eso", "akf_model"]


def test_the_specs_are_the_documented_factorial() -> None:
    analytic = sw.SweepSpec.from_file(study.SPECS["analytic"])
    assert len(analytic.points()) == 7 * 4 * 3 * 3
    assert {p["compensate"] for p in analytic.points()} == set(COMPENSATIONS)
    scenario = analytic.scenario_of(analytic.points()[0])
    assert scenario["controller"]["observers"] == ["momentum", "eso", "akf_model"]
    # One noise realisation for every run of both sweeps, so that the plants compare on it.
    assert {analytic.scenario_of(p)["seed"] for p in analytic.points()} == {1}
    for keys, nominal in study.FACTORS.values():
        for k, v in zip(keys, nominal, strict=True):
            assert v in {p[k] for p in analytic.points()}, k
    mujoco = sw.SweepSpec.from_file(study.SPECS["mujoco"])
    assert len(mujoco.points()) == 7 * 2
    assert mujoco.scenario_of(mujoco.points()[0])["plant"]["kind"] == "mujoco"
    assert {mujoco.scenario_of(p)["seed"] for p in mujoco.points()} == {1}


def _rows() -> list[dict]:
    """A factorial of made-up rows: the MSE of estimator n is (index of n + 1) · 1e-3 · mp/0.196,
    the steady RMS of a compensation c is (index of c + 1) · 1e-3 · (1 + la − 0.18)."""
    rows = []
    mps, models, noises = (0.098, 0.196), ((0.162, 0.1764), (0.18, 0.196)), (1e-5, 1e-3)
    for c, mp, (la, mmp), noise in itertools.product(COMPENSATIONS, mps, models, noises):
        row = {"compensate": c, "robot.mp": mp, "model.la": la, "model.mp": mmp,
               "sensors.velocity_noise_var": noise, "sensors.accel_noise_var": noise}
        for i, n in enumerate(study.NAMES):
            for j in (1, 2, 3):
                row[f"mse_{n}_{j}"] = (i + 1) * 1e-3 * mp / 0.196
        for j in (1, 2, 3):
            row[f"tracking_rms_steady_{j}"] = (COMPENSATIONS.index(c) + 1) * 1e-3 * (1 + la - 0.18)
        rows.append(row)
    return rows


def test_slices_hold_the_other_factors_at_nominal() -> None:
    sl = study.slices(_rows())
    payload = sl["payload mp [kg]"]
    assert [e["value"] for e in payload] == [(0.098,), (0.196,)]
    assert payload[0]["mse"]["akf"] == pytest.approx(1e-3 * 0.5)
    assert payload[1]["mse"]["akf_model"] == pytest.approx(6e-3)
    # the model at nominal (la = 0.18) in the payload slice: no la term in the RMS
    assert payload[0]["rms"]["none"] == pytest.approx(1e-3)
    model = sl["model la [m], mp [kg]"]
    assert [e["value"] for e in model] == [(0.162, 0.1764), (0.18, 0.196)]
    assert model[0]["rms"]["eso"] == pytest.approx(6e-3 * (1 - 0.018))
    assert math.isnan(study.mean_over_joints({"mse_akf_1": 1.0}, "mse_akf"))


def test_the_rankings_count_every_combination() -> None:
    text = study.factorial_summary(_rows())
    assert "8 combinations, 56 runs, 0 with an error" in text
    assert "- AKF < LFDM < AMB < momentum < ESO < model-aided AKF: 8" in text
    assert "- PD < AKF < LFDM < AMB < momentum < ESO < model-aided AKF: 8" in text
