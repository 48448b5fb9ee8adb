"""Findings: where we agree with the paper and where not, each quoting the numbers behind it.

:data:`FINDINGS` is the registry: one :class:`Finding` per statement of the paper that our
runs test, with the paper's claim and the function that judges it from the results. Every
number of the paper a text quotes comes from :data:`deltaest.paper.data.PAPER`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..simulation import ESTIMATORS
from .data import PAPER, quoted_lambda_text, scalar
from .evidence import loglog_fit
from .metrics import METHODS

Results = Mapping[str, Any]


def _mean(values: Sequence[float]) -> float:
    return float(np.mean(values))


def _point(table: Mapping[str, Any], value: float | str) -> Mapping[str, Any]:
    for p in table["points"]:
        if p["value"] == value:
            return p
    raise KeyError(value)


def _ok(points: Sequence[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    return [p for p in points if "mse" in p]


def _ratio(ours: Sequence[float], theirs: Sequence[float]) -> list[float]:
    return [o / t for o, t in zip(ours, theirs, strict=True)]


def _fmt(values: Sequence[float], fmt: str = ".2g") -> str:
    return "/".join(format(v, fmt) for v in values)


def _within_factor_two(ratio: Sequence[float]) -> bool:
    return all(0.5 <= r <= 2.0 for r in ratio)


def _exponent_text(value: float) -> str:
    """``1e6`` for 1e6, ``2.5e-3`` for 0.0025: %g's mantissa with a bare exponent."""
    mantissa, _, exponent = f"{value:e}".partition("e")
    return f"{float(mantissa):g}e{int(exponent)}"


def _transient(results: Results) -> tuple[bool, str]:
    """Figure 5's description: AMB 'very high overshoot', AKF best in overshoot."""
    peak = results["runs"]["pd"]["estimate_peak_error_transient"]
    end = results["definitions"]["transient_end"]
    worst = {name: max(values) for name, values in peak.items()}
    order = sorted(ESTIMATORS, key=lambda name: worst[name])
    agrees = order[0] == "akf" and order[-1] == "amb"
    text = (
        f"Start transient (Figure 5): largest |zeta - zeta_hat| over t < {end:g} s, joints "
        "1/2/3: "
        + "; ".join(f"{n.upper()} {_fmt(peak[n], '.2g')} N m" for n in ESTIMATORS)
        + ". The paper reports a 'very high overshoot' of AMB and the AKF best; here "
        f"{order[0].upper()} has the smallest and {order[-1].upper()} the largest start error"
    )
    if order[0] == "amb":
        text += (
            ": our AMB has no transient at all, since it is algebraic in the measurements and "
            "the model it inverts is the plant's (see the AMB MSE for what would produce one)"
        )
    return agrees, text + "."


def _size_text(name: str, results: Mapping[str, Any]) -> tuple[bool, str]:
    ours, theirs = results["mse"][name], PAPER.mse[name]
    ratio = _ratio(ours, theirs)
    text = (
        f"{name.upper()} MSE {_fmt(ours)} vs paper {_fmt(theirs)} (joints 1/2/3; "
        f"ours/paper {_fmt(ratio)})."
    )
    return _within_factor_two(ratio), text


def _ranking(results: Results) -> tuple[bool, str]:
    ours, theirs = results["ranking"]["ours"], results["ranking"]["paper"]
    same = ours == theirs
    parts = [
        f"joint {j + 1} ours {' < '.join(ours[j])}, paper {' < '.join(theirs[j])}" for j in range(3)
    ]
    text = (
        "MSE ranking, best first, "
        + ("agrees with" if same else "differs from")
        + " Table 5: "
        + "; ".join(parts)
        + "."
    )
    return same, text


def _amb(results: Results) -> tuple[bool, str]:
    agrees, text = _size_text("amb", results)
    ev = results.get("evidence")
    if ev:
        fit, late = ev["amb_noise_fit"], ev["amb_torque_one_sample_late"]
        vel = _ok(ev["velocity_noise"]["points"])
        text += (
            " Our AMB inverts the same model the plant uses, so its error is the sensor noise "
            "mapped through I*J^-1 (and, weakly, the velocity noise through J'*dtheta). Over "
            "the accel_noise sweep the AMB MSE (mean over joints) follows "
            f"{fit['c0']:.2g} + {fit['c1']:.2g}*var within {100 * fit['max_relative_misfit']:.2g} "
            f"%; reaching the paper's mean {fit['paper_mse_mean']:.2g} would take a variance of "
            f"{fit['variance_for_paper_mse']:.2g} m^2/s^4, {fit['factor_over_stated']:.0f} times "
            f"the stated {PAPER.noise_variance:g}. Velocity-noise variances "
            f"{_fmt([p['value'] for p in vel])} give AMB MSE "
            f"{_fmt([_mean(p['mse']['amb']) for p in vel])}. The stated noise therefore cannot "
            "produce the paper's AMB error or its 'very high overshoot'. One mechanism of the "
            "right size, computed from the same run: pairing the acceleration with the torque of "
            "the same sample instead of the torque held over the preceding interval gives MSE "
            f"{_fmt(late['mse'])} and a start spike of {_fmt(late['max_abs_error_start'])} N m "
            f"(ours: {_fmt(late['amb_max_abs_error_start'])} N m). A model mismatch in the "
            "inversion (absent here: the AMB uses the plant's parameters) would add error too."
        )
    return agrees, text


def _akf(results: Results) -> tuple[bool, str]:
    agrees, text = _size_text("akf", results)
    ev = results.get("evidence")
    if not ev:
        return agrees, text
    ours = results["mse"]["akf"]
    samples = results["scenario"]["duration"] / results["scenario"]["dt"]
    window = _exponent_text(results["scenario"]["akf"]["n_r"])
    fixed = _point(ev["akf_adaptation"], "fixed Q, R")
    change = (
        max(abs(f / o - 1.0) for f, o in zip(fixed["mse"]["akf"], ours, strict=True))
        if "mse" in fixed
        else math.nan
    )
    vel = _ok(ev["velocity_noise"]["points"])
    windows = ", ".join(
        f"{p['value']:.0e}: "
        + (_fmt(p["mse"]["akf"]) if "mse" in p else "the filter fails at once")
        for p in ev["akf_window"]["points"]
    )
    win_ok = _ok(ev["akf_window"]["points"])
    win_ratio = [_mean(p["mse"]["akf"]) / _mean(win_ok[0]["mse"]["akf"]) for p in win_ok]
    per = _ok(ev["trajectory_period"]["points"])
    fric = ev["friction"]["points"]
    start = _point(ev["start"], "trajectory")
    text += (
        f" With N_R = N_Q = {window} and {samples:.0f} samples the adaptation is frozen: fixing Q "
        f"and R changes the AKF MSE by at most {100 * change:.1f} %. The error is not noise: "
        f"velocity-noise variances {_fmt([p['value'] for p in vel])} give AKF MSE "
        f"{_fmt([_mean(p['mse']['akf']) for p in vel])} (mean over joints). It is the lag of "
        "the random-walk disturbance model behind fast changes of zeta: after the start "
        f"transient the MSE is {_fmt(fric[0]['mse_after_transient']['akf'])} with Table 3 "
        "friction"
    )
    if all("mse" in f for f in fric):
        text += (
            f", {_fmt(fric[1]['mse_after_transient']['akf'])} without the Coulomb term "
            f"and {_fmt(fric[2]['mse_after_transient']['akf'])} without friction"
        )
    text += (
        f"; for trajectory periods {_fmt([p['value'] for p in per])} s it is "
        f"{_fmt([_mean(p['mse_after_transient']['akf']) for p in per])} (mean over joints). "
        f"The velocity reverses {_fmt(ev['velocity_reversals'], 'd')} times per joint after the "
        "transient, and the friction turns sharply at each reversal. The start from home adds "
        "its own transient: starting on the trajectory gives "
        f"{_fmt(start['mse']['akf']) if 'mse' in start else 'a failure'}; a slower trajectory "
        f"(period {per[-1]['value']:g} s) gives {_fmt(per[-1]['mse']['akf'])} over the whole "
        f"run. Shorter windows let the adaptation act (N_R = N_Q = {windows}), changing the "
        f"mean MSE by factors {_fmt(win_ratio)}. The paper's smaller AKF MSE fits a slower or "
        "smoother motion and a smaller start transient than ours; it states neither its "
        "trajectory nor its start pose."
    )
    return agrees, text


def _lfdm(results: Results) -> tuple[bool, str]:
    agrees, text = _size_text("lfdm", results)
    ev = results.get("evidence")
    if not ev:
        return agrees, text
    lag = ev["lfdm_lag_only"]
    sig = _ok(ev["lfdm_sigma"]["points"])
    slope, _ = loglog_fit([p["value"] for p in sig], [_mean(p["mse"]["lfdm"]) for p in sig])
    text += (
        " The LFDM returns Z[zeta], the disturbance low-pass filtered with sigma = "
        f"{lag['sigma']:g} rad/s (a lag of {1 / lag['sigma']:.2g} s). Filtering the TRUE zeta "
        f"the same way gives MSE {_fmt(lag['lag_only_mse'])}: the whole LFDM error is this "
        f"designed lag (noise adds {_fmt(lag['lfdm_minus_lag_only_mse'])}). After the "
        f"transient the lag removes a fraction {_fmt(lag['lag_fraction'])} of zeta's variance "
        f"{_fmt(lag['zeta_variance'])} (N m)^2"
    )
    if "sinusoid_fraction" in lag:
        text += (
            f"; for a sinusoid at the trajectory's frequency (period {lag['trajectory_period']:g}"
            f" s) a first-order lag leaves omega^2/(omega^2 + sigma^2) = "
            f"{lag['sinusoid_fraction']:.2f} as error (ours is larger because zeta also has "
            "harmonics above the fundamental). A sinusoidal zeta of our variance would give the "
            f"paper's LFDM MSE only at periods of {_fmt(lag['period_for_paper_mse'], '.0f')} s"
        )
    text += (
        f". Over sigma = {_fmt([p['value'] for p in sig])} rad/s the MSE falls as "
        f"sigma^{slope:.2f} ({_fmt([_mean(p['mse']['lfdm']) for p in sig])}). An LFDM as "
        "accurate as the paper's needs a much slower or much smaller disturbance than ours."
    )
    return agrees, text


def _lambda(results: Results) -> tuple[bool, str]:
    runs = results["runs"]
    ctrl = results["scenario"]["controller"]
    e_m, k_t = float(scalar(ctrl["e_m"])), float(scalar(ctrl["k_t"]))
    ours = {m: results["lambda_start"][m] for m in ESTIMATORS}
    e0 = np.asarray(runs["akf"]["initial_abs_error"])
    predicted = np.clip(1.0 - (1.0 - k_t) * e0 / e_m, k_t, 1.0)
    from_start = all(np.allclose(ours[m], predicted, atol=1e-9) for m in ESTIMATORS)
    peak_at_start = all(
        np.allclose(runs[m]["max_abs_error"], runs[m]["initial_abs_error"]) for m in ESTIMATORS
    )
    implied = [(1.0 - v) * e_m / (1.0 - k_t) for v in PAPER.lambda_start["akf"] if v is not None]
    implied_lfdm = [(1.0 - v) * e_m / (1.0 - k_t) for v in PAPER.lambda_start_any_joint.values()]
    text = (
        f"lambda start values: ours {_fmt(ours['akf'], '.3f')} (AKF), "
        f"{_fmt(ours['lfdm'], '.3f')} (LFDM), {_fmt(ours['amb'], '.3f')} (AMB); paper "
        f"{quoted_lambda_text()}. "
    )
    if from_start:
        text += (
            "Ours all equal 1 - (1 - k_t)|e(0)|/e_m = "
            f"{_fmt(predicted.tolist(), '.3f')} with the initial error |e(0)| = "
            f"{_fmt(e0.tolist(), '.3f')} rad"
        )
        text += (
            ", since in no run does the tracking error exceed its initial value: lambda "
            "starts at its minimum whatever the estimator. "
            if peak_at_start
            else ". "
        )
    text += (
        f"The paper's values mean |e| = {_fmt(implied, '.2f')} rad (AKF) and "
        f"{_fmt(implied_lfdm, '.2f')} rad (LFDM) during its transient, i.e. another start "
        "pose or a large overshoot. They are set by the unstated trajectory and are not "
        "comparable with ours."
    )
    return False, text + _lambda_settling(runs, results["definitions"]["steady_after"])


def _lambda_settling(runs: Mapping[str, Any], steady_after: float) -> str:
    """The paper: the LFDM's λ settles with fewer oscillations than the AKF's."""
    spread = {m: _mean(runs[m]["lambda_std_steady"]) for m in ("akf", "lfdm")}
    calmer = spread["lfdm"] < spread["akf"]
    return (
        " The paper also finds the LFDM's lambda settling with fewer oscillations than the "
        f"AKF's; here the standard deviation of lambda for t >= "
        f"{steady_after:g} s is {spread['akf']:.2g} (AKF) and "
        f"{spread['lfdm']:.2g} (LFDM), "
        + (
            "as in the paper."
            if calmer
            else "the reverse: the "
            "LFDM's lagging compensation leaves the larger tracking error, and lambda follows it."
        )
    )


def _steady_means(results: Mapping[str, Any]) -> dict[str, float]:
    return {m: _mean(v) for m, v in results["tracking_rms_steady"].items()}


def _compensation(results: Results) -> tuple[bool, str]:
    """Which compensation tracks best (the paper: AKF; AMB 'not recommended')."""
    steady = _steady_means(results)
    order = sorted(METHODS, key=lambda m: steady[m])
    agrees = order[0] == "akf"
    text = (
        "Steady tracking RMS (t >= "
        f"{results['definitions']['steady_after']:g} s, mean over joints, mrad): "
        + ", ".join(f"{m} {1e3 * steady[m]:.3g}" for m in METHODS)
        + f". Best: {order[0]}. The paper finds AKF best and does not recommend AMB."
    )
    ref = results.get("evidence", {}).get("true_compensation", {})
    if order[0] == "amb" and all("tracking_rms_steady" in ref.get(k, {}) for k in ("amb", "true")):
        amb, true = (_mean(ref[k]["tracking_rms_steady"]) for k in ("amb", "true"))
        text += (
            f" Here AMB compensation comes within {100 * abs(amb / true - 1):.1f} % of "
            f"compensating the true disturbance ({1e3 * amb:.3g} vs {1e3 * true:.3g} mrad, "
            f"both on {ref['plant']}), because our AMB estimate is exact up "
            "to a small noise (see the AMB MSE)."
        )
    return agrees, text


def _lfdm_steady_error(results: Results) -> tuple[bool, str]:
    """The paper: LFDM compensation 'has steady state error' (Figure 8)."""
    steady = _steady_means(results)
    kept = {m: steady[m] / steady["pd"] for m in ("akf", "lfdm", "amb")}
    agrees = kept["lfdm"] > 2.0 * kept["akf"]
    text = (
        "As the paper says of Figure 8, LFDM compensation leaves a steady-state error"
        if agrees
        else "Unlike the paper's Figure 8, LFDM compensation leaves no larger steady-state error"
    )
    text += (
        f": of the PD-alone steady RMS it keeps {100 * kept['lfdm']:.0f} %, AKF "
        f"{100 * kept['akf']:.0f} %, AMB {100 * kept['amb']:.0f} % (its estimate lags zeta by "
        "1/sigma, see the LFDM MSE)."
    )
    return agrees, text


@dataclass(frozen=True)
class Finding:
    """One statement of the paper that the runs test, and how it is judged."""

    topic: str
    #: What the paper says, in its words where it has them.
    paper: str
    #: results → (do we agree, the text quoting the numbers behind it).
    judge: Callable[[Results], tuple[bool, str]]


FINDINGS: tuple[Finding, ...] = (
    Finding("mse_ranking", "Table 5 ranks the estimators by MSE, the AKF best", _ranking),
    Finding("amb_mse", "Table 5: the AMB's MSE", _amb),
    Finding("akf_mse", "Table 5: the AKF's MSE", _akf),
    Finding("lfdm_mse", "Table 5: the LFDM's MSE", _lfdm),
    Finding(
        "estimation_transient",
        "Figure 5: the AMB has a 'very high overshoot', the AKF the smallest",
        _transient,
    ),
    Finding("lambda_start", "section 6.2: the values lambda starts from", _lambda),
    Finding(
        "compensation_ranking",
        "section 6.2: AKF compensation is the best; the AMB is not recommended",
        _compensation,
    ),
    Finding(
        "lfdm_steady_state_error",
        "Figure 8: LFDM compensation 'has steady state error'",
        _lfdm_steady_error,
    ),
)


def findings(results: Results) -> list[dict[str, Any]]:
    """Each finding judged on ``results``: ``topic``, ``paper`` (the claim), ``agrees``, ``text``.

    Without ``results["evidence"]`` the texts state the differences only.
    """
    out = []
    for finding in FINDINGS:
        agrees, text = finding.judge(results)
        out.append({"topic": finding.topic, "paper": finding.paper, "agrees": agrees, "text": text})
    return out
