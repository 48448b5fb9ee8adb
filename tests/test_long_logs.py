"""Logs in bounded memory (docs/logs.md, "Memory"): a log read in chunks gives the arrays of the
whole-file reader, with the same errors where a problem lies on a chunk boundary; the streamed
estimation equals ``de.estimate`` bit for bit (estimates, MSE, estimates.csv) for chunk sizes
that do not divide the log, down to one row; the online consistency report does not depend on
the chunking and equals the whole-array computation to rounding; the figures' envelopes hold the
min and max of every bin."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest

import deltaest as de
from deltaest import consistency as cons
from deltaest import envelopes
from deltaest.logs import LogError, iter_log, load_log, make_log, save_log

FIELDS = ("t", "theta", "tau", "dtheta", "accel", "zeta")


@pytest.fixture(scope="module")
def sim_log() -> de.Log:
    """A 1.2 s simulated log (ground truth, accelerometer) with dropped samples, one gap
    spanning the boundary between rows 299 and 300 and one ending at row 700."""
    full = de.simulate({"duration": 1.2, "substeps": 4, "compensate": "akf",
                        "trajectory": {"kind": "adept", "start": "trajectory"}}).to_log()
    keep = np.ones(full.n, dtype=bool)
    keep[[40, 41, 302, 303, 304, 705, 706]] = False  # rows 300 and 700 follow gaps
    return make_log(full.t[keep], full.theta[keep], full.tau[keep], full.dtheta[keep],
                    full.accel[keep], full.zeta[keep], dt=full.dt, source="sim")


def _joined(stream) -> dict[str, np.ndarray]:
    parts = list(stream)
    out = {}
    for name in (*FIELDS, "velocity", "index"):
        values = [getattr(p, name) for p in parts]
        out[name] = None if values[0] is None else np.concatenate(values)
    assert [p.first_row for p in parts] == list(np.cumsum([0] + [p.n for p in parts[:-1]]))
    return out


# ---- the reader --------------------------------------------------------------------------------


@pytest.mark.parametrize("suffix", [".csv", ".parquet", ".npz"])
@pytest.mark.parametrize("chunk", [1, 7, 300, 50_000])
def test_a_log_read_in_chunks_is_the_whole_log(tmp_path, sim_log, suffix, chunk) -> None:
    if suffix == ".parquet":
        pytest.importorskip("pyarrow")
    path = save_log(sim_log, tmp_path / f"log{suffix}")
    whole = load_log(path)
    stream = iter_log(path, chunk=chunk)
    got = _joined(stream)
    for name in FIELDS:
        assert np.array_equal(got[name], getattr(whole, name)), name
    assert np.array_equal(got["index"], whole.index)
    assert np.array_equal(got["velocity"], whole.velocity())
    assert (stream.rows, stream.samples, stream.dropped, stream.dt) == (
        whole.n, whole.samples, whole.dropped, whole.dt)
    assert stream.groups == ("dtheta", "accel", "zeta")


@pytest.mark.parametrize("chunk", [1, 3, 5])
def test_the_backward_difference_and_the_held_torque_reach_across_chunks(tmp_path, chunk) -> None:
    """Without θ̇ the velocity is the backward difference, and torque="at_sample" shifts the
    torque one row: both take the row of the chunk before; T is inferred from the intervals
    of the whole file (no recorded dt), read in a first pass over t."""
    rng = np.random.default_rng(3)
    t = np.array([0, 1, 2, 3, 5, 6, 7, 10, 11, 12, 13]) * 1e-3 + rng.normal(0, 2e-5, 11)
    rows = np.column_stack([t, rng.normal(size=(11, 6))])
    path = tmp_path / "r.csv"
    np.savetxt(path, rows, delimiter=",", header="t,theta1,theta2,theta3,tau1,tau2,tau3",
               comments="", fmt="%.17g")
    for torque in ("held", "at_sample"):
        whole = load_log(path, torque=torque)
        got = _joined(iter_log(path, chunk=chunk, torque=torque))
        for name in ("t", "theta", "tau", "index"):
            assert np.array_equal(got[name], getattr(whole, name)), (torque, name)
        assert np.array_equal(got["velocity"], whole.velocity()), torque
        assert whole.dropped > 0 and "dt_recorded" not in whole.meta


def _rows(n: int) -> list[list[float]]:
    return [[k * 1e-3, 0.1 * k, 0, 0, 1, 2, 3] for k in range(n)]


BASIC = ["t", "theta1", "theta2", "theta3", "tau1", "tau2", "tau3"]


def _write(path, rows) -> None:
    if path.suffix == ".csv":
        path.write_text(",".join(BASIC) + "\n" + "".join(",".join(map(repr, r)) + "\n"
                                                          for r in rows))
    else:
        pa = pytest.importorskip("pyarrow")
        pq = pytest.importorskip("pyarrow.parquet")
        pq.write_table(pa.table({c: [r[i] for r in rows] for i, c in enumerate(BASIC)}), path)


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda r: r[6].__setitem__(0, r[5][0]), r"row 6.*column t: t = 0\.005 s repeats the time"),
        (lambda r: r[6].__setitem__(0, 0.0045), r"row 6.*column t: t = 0\.0045 s goes back"),
        (lambda r: r[6].__setitem__(0, 0.0064),
         r"row 6.*column t: interval 0\.0014 s .*not a whole number"),
        (lambda r: r[6].__setitem__(2, float("inf")), r"row 6.*column theta2: must be finite"),
    ],
    ids=["repeat", "back", "off-grid", "inf"],
)
def test_an_error_on_a_chunk_boundary_is_the_whole_file_error(tmp_path, suffix, edit,
                                                              message) -> None:
    """Row 6 is the first row of a chunk of 3 (and of 2, and a chunk of its own with 1): the
    error is the one load_log raises, naming the same row (and line)."""
    rows = _rows(12)
    edit(rows)
    path = tmp_path / f"b{suffix}"
    _write(path, rows)
    with pytest.raises(LogError, match=message) as whole:
        load_log(path, dt=1e-3)
    for chunk in (1, 2, 3, 4, 100):
        with pytest.raises(LogError) as streamed:
            list(iter_log(path, chunk=chunk, dt=1e-3))
        assert str(streamed.value) == str(whole.value), chunk
        assert (streamed.value.row, streamed.value.line) == (whole.value.row, whole.value.line)


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_bad_input_errors_are_unchanged(tmp_path, suffix) -> None:
    rows = _rows(1)
    path = tmp_path / f"one{suffix}"
    _write(path, rows)
    for read in (lambda: load_log(path), lambda: list(iter_log(path, chunk=1))):
        with pytest.raises(LogError, match="column t: needs at least two samples, got 1"):
            read()
    bad = tmp_path / "cell.csv"
    text = ",".join(BASIC) + "\n" + "".join(",".join(map(repr, r)) + "\n" for r in _rows(9))
    bad.write_text(text.replace("0.007,", "0.007,abc,", 1).replace("abc,0.7", "abc", 1))
    with pytest.raises(LogError) as whole:
        load_log(bad)
    with pytest.raises(LogError) as streamed:
        list(iter_log(bad, chunk=4))
    assert str(streamed.value) == str(whole.value) and "row 7 (line 9)" in str(whole.value)
    with pytest.raises(LogError, match="chunk must be a positive whole number of rows, got 0"):
        iter_log(path, chunk=0)


# ---- the estimation ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def whole(sim_log) -> de.EstimationResult:
    return de.estimate(sim_log, estimators=de.estimation.KNOWN)


@pytest.mark.parametrize("chunk", [1, 7, 300, 50_000])
def test_the_streamed_estimation_is_the_one_pass_estimation(sim_log, whole, chunk) -> None:
    stream = de.estimate_stream(sim_log, estimators=de.estimation.KNOWN, after=0.2, chunk=chunk)
    parts = list(stream)
    for name in whole.estimates:
        got = np.concatenate([p.estimates[name] for p in parts])
        assert np.array_equal(got, whole.estimates[name]), name
    for key in whole.akf:
        got = np.concatenate([p.akf[key] for p in parts])
        assert np.array_equal(got, whole.akf[key], equal_nan=True), key
    mse = stream.mse()
    for name, value in whole.mse().items():
        assert np.array_equal(mse[name], value), name  # the same running sums, bit for bit
    # the consistency: the same report for every chunking, bit for bit ...
    one = de.estimate_stream(sim_log, estimators=("akf",), after=0.2, chunk=10**6).run()
    assert json.dumps(stream.consistency()) == json.dumps(one.consistency())
    assert json.dumps(stream.consistency(0)) == json.dumps(one.consistency(0))
    # ... and the whole-array report to rounding
    _close_reports(stream.consistency(), whole.consistency(after=0.2))
    _close_reports(stream.consistency(0), whole.consistency())


def _close_reports(got: dict, expected: dict) -> None:
    assert got.keys() == expected.keys()
    for part in ("nis", "nees"):
        g, e = got[part], expected[part]
        assert g["samples"] == e["samples"] and g["fraction_outside"] == e["fraction_outside"]
        assert g["mean"] == pytest.approx(e["mean"], rel=1e-12)
        assert g["mean_bounds"] == e["mean_bounds"]
    w, we = got["whiteness"], expected["whiteness"]
    assert (w["lags"], w["bound"]) == (we["lags"], we["bound"])
    for name, rho in we["lag1"].items():
        assert abs(w["lag1"][name] - rho) < 1e-12, name


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_a_streamed_file_gives_the_same_estimates_csv(tmp_path, sim_log, whole, suffix) -> None:
    if suffix == ".parquet":
        pytest.importorskip("pyarrow")
    path = save_log(sim_log, tmp_path / f"log{suffix}")
    expected = io.StringIO()
    np.savetxt(expected, np.column_stack(list(whole.columns().values())), delimiter=",",
               header=",".join(whole.columns()), comments="", fmt="%.17g")
    out = io.StringIO()
    stream = de.estimate_stream(path, estimators=de.estimation.KNOWN, chunk=333).run(out)
    assert out.getvalue() == expected.getvalue()
    summary = stream.summary()
    reference = whole.summary()
    assert summary["log"] == {**reference["log"], "source": str(path)}
    assert summary["mse"] == reference["mse"]
    with pytest.raises(RuntimeError, match="runs once"):
        list(stream)


def test_an_estimator_error_names_the_row_in_every_chunk(sim_log) -> None:
    theta = sim_log.theta.copy()
    theta[300] = [3.0, 0.0, 0.0]  # out of reach, the first row of a chunk of 100 and of 300
    bad = make_log(sim_log.t, theta, sim_log.tau, sim_log.dtheta, sim_log.accel,
                   source="bad.csv", dt=sim_log.dt)
    with pytest.raises(LogError) as whole_error:
        de.estimate(bad, estimators=("amb",))
    assert "Amb.run: row 300: " in str(whole_error.value)
    for chunk in (1, 100, 300, 301):
        with pytest.raises(LogError) as streamed:
            de.estimate_stream(bad, estimators=("amb",), chunk=chunk).run()
        assert str(streamed.value) == str(whole_error.value), chunk


def test_the_stream_checks_its_arguments(sim_log) -> None:
    with pytest.raises(ValueError, match="unknown estimator 'ekf'"):
        de.estimate_stream(sim_log, estimators=("ekf",))
    with pytest.raises(ValueError, match="after must be"):
        de.estimate_stream(sim_log, after=-1.0)
    stream = de.estimate_stream(sim_log, after=0.2)
    with pytest.raises(RuntimeError, match="not been run"):
        stream.mse()
    stream.run()
    with pytest.raises(ValueError, match="after = 0 and 0.2 s only, got 0.3"):
        stream.consistency(0.3)


# ---- the online consistency ----------------------------------------------------------------------


def _coloured(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Innovations with a mean far from zero and coloured (AR(1)), NaN where samples were
    dropped, NIS and NEES of χ² scale."""
    rng = np.random.default_rng(seed)
    e = np.empty((n, 6))
    e[0] = rng.normal(size=6)
    noise = rng.normal(size=(n, 6))
    for k in range(1, n):
        e[k] = 0.6 * e[k - 1] + noise[k]
    e = 3.0 + 0.01 * e
    nis = rng.chisquare(6, n)
    nees = rng.chisquare(3, n)
    e[rng.integers(0, n, 40)] = np.nan
    nis[rng.integers(0, n, 40)] = np.nan
    return e, nis, nees


@pytest.mark.parametrize("block", [64, cons.BLOCK])
def test_the_online_consistency_is_the_whole_array_one(monkeypatch, block) -> None:
    monkeypatch.setattr(cons, "BLOCK", block)
    e, nis, nees = _coloured(140_000 if block == cons.BLOCK else 3_000, 5)
    expected = cons.consistency(e, nis, nees, 3)
    rng = np.random.default_rng(9)
    reports = []
    for sizes in ([e.shape[0]], [1, 1, 50, 1, 7, 63, 64, 65] + [997] * 2, None):
        acc = cons.OnlineConsistency(3)
        start = 0
        while start < e.shape[0]:
            step = (sizes.pop(0) if sizes else 1_000) if sizes is not None \
                else int(rng.integers(1, 3 * block))
            s = slice(start, start + step)
            acc.add(e[s], nis[s], nees[s])
            start += step
        reports.append(acc.report())
        rho = acc.autocorrelation()
        ok = np.isfinite(nis) & np.all(np.isfinite(e), axis=1)
        whole_rho = cons.autocorrelation(e[ok])
        assert np.max(np.abs(rho - whole_rho)) < 1e-12
        assert np.max(np.abs(whole_rho)) > 0.3  # coloured: the test sees the lagged products
    assert json.dumps(reports[0]) == json.dumps(reports[1]) == json.dumps(reports[2])
    _close_reports(reports[0], expected)
    assert reports[0]["whiteness"]["fraction_outside"] == expected["whiteness"]["fraction_outside"]


# ---- the figures -------------------------------------------------------------------------------


def test_an_envelope_holds_the_min_max_and_mean_of_each_bin(monkeypatch) -> None:
    monkeypatch.setattr(envelopes, "MAX_BINS", 50)
    rng = np.random.default_rng(4)
    n = 3_333
    t = np.arange(n) * 1e-3
    x = rng.normal(size=(n, 2))
    x[17, 1] = np.nan
    env = envelopes.Envelope(2)
    start = 0
    while start < n:
        step = int(rng.integers(1, 300))
        env.add(t[start:start + step], x[start:start + step])
        start += step
    assert env.width == 64 and env.t.size <= 100  # 3,333 samples: the smallest 2^k within 100
    for b in range(env.t.size):
        s = slice(b * env.width, (b + 1) * env.width)
        assert env.t[b] == t[s][0]
        np.testing.assert_array_equal(env.lo[b], np.nanmin(x[s], axis=0))
        np.testing.assert_array_equal(env.hi[b], np.nanmax(x[s], axis=0))
        np.testing.assert_allclose(env.mean()[b], np.nanmean(x[s], axis=0), rtol=1e-12)
    short = envelopes.Envelope(2)
    short.add(t[:80], x[:80])
    assert short.width == 1 and np.array_equal(short.lo, x[:80], equal_nan=True)


def test_the_stream_draws_the_figures_of_the_result(monkeypatch, sim_log, whole) -> None:
    monkeypatch.setattr(envelopes, "MAX_BINS", 100)
    stream = de.estimate_stream(sim_log, estimators=de.estimation.KNOWN, chunk=77).run()
    figs = stream.figures()
    assert set(figs) == {"estimates.png", "error.png", "consistency.png"}
    assert "min–max band and mean of each 8 samples" in figs["estimates.png"].get_suptitle()
    mine = whole.figures()
    for name, fig in figs.items():
        for ax, ref in zip(fig.axes, mine[name].axes, strict=True):
            for line, other in zip(ax.lines, ref.lines, strict=True):
                assert np.array_equal(line.get_ydata(), other.get_ydata(), equal_nan=True) or \
                    np.allclose(line.get_ydata(), other.get_ydata(), rtol=1e-12,
                                equal_nan=True), name


# ---- the command line ----------------------------------------------------------------------------


@pytest.mark.parametrize("suffix", [".parquet", ".npz"])
def test_the_command_line_streams_every_format(tmp_path, sim_log, whole, suffix) -> None:
    """deltaest estimate reads the log in chunks: its estimates.csv and MSE are de.estimate's,
    and a log shorter than twice --warmup reports the consistency over every sample."""
    if suffix == ".parquet":
        pytest.importorskip("pyarrow")
    from deltaest.cli import main

    path = save_log(sim_log, tmp_path / f"log{suffix}")
    out = tmp_path / "o"
    assert main(["estimate", str(path), "--estimators", ",".join(de.estimation.KNOWN),
                 "--out", str(out), "--no-figures"]) == 0
    expected = io.StringIO()
    np.savetxt(expected, np.column_stack(list(whole.columns().values())), delimiter=",",
               header=",".join(whole.columns()), comments="", fmt="%.17g")
    assert (out / "estimates.csv").read_text() == expected.getvalue()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["mse"] == {k: list(v) for k, v in whole.mse().items()}
    assert summary["consistency"]["after"] == 0.5
    short = make_log(sim_log.t[:500], sim_log.theta[:500], sim_log.tau[:500], dt=sim_log.dt)
    path = save_log(short, tmp_path / f"short{suffix}")
    assert main(["estimate", str(path), "--out", str(tmp_path / "s"), "--no-figures"]) == 0
    summary = json.loads((tmp_path / "s" / "summary.json").read_text())
    reference = de.estimate(short).consistency()
    assert summary["consistency"]["after"] == 0.0
    assert summary["consistency"]["nis"]["samples"] == reference["nis"]["samples"] == 500
