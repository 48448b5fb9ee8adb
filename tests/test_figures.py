"""The figures say what matters: limits fitted to the run a figure is about, the estimation
error on its own log axis, legends beside the data, the scenario in the titles, λ only where
something is compensated, and every estimator a result holds drawn."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

import deltaest as de
from deltaest import plotting
from deltaest.cli import simulate as simulate_command
from deltaest.paper import figures

PAPER = {"duration": 1.2, "substeps": 10, "seed": 4}  # starts at home: a start transient
CIRCLE = {"duration": 1.2, "substeps": 10, "seed": 5, "trajectory": {"kind": "circle"}}


@pytest.fixture(scope="module")
def runs() -> dict[str, de.SimulationResult]:
    return {
        "pd": de.simulate(PAPER),
        "akf": de.simulate({**PAPER, "compensate": "akf"}),
        "circle": de.simulate(CIRCLE),
        "circle_amb": de.simulate({**CIRCLE, "compensate": "amb"}),
    }


def drawn(fig: Figure) -> Figure:
    FigureCanvasAgg(fig).draw()
    return fig


def data_axes(fig: Figure) -> list[Axes]:
    return [ax for ax in fig.axes if ax.lines]


def legends(fig: Figure) -> Iterator[Any]:
    for ax in fig.axes:
        if ax.get_legend() is not None:
            yield ax.get_legend()
    yield from fig.legends


def assert_no_legend_over_data(fig: Figure) -> None:
    """No legend's box (display coordinates) overlaps the box of any axes that draws data."""
    drawn(fig)
    renderer = fig.canvas.get_renderer()
    found = list(legends(fig))
    assert found, "the figure has no legend"
    for legend in found:
        box = legend.get_window_extent(renderer)
        for ax in data_axes(fig):
            assert not box.overlaps(ax.get_window_extent(renderer)), (legend, ax.get_title())


def span_of(curves: list[np.ndarray]) -> tuple[float, float]:
    return min(float(c.min()) for c in curves), max(float(c.max()) for c in curves)


def assert_fits(ax: Axes, curves: list[np.ndarray], slack: float = 0.25) -> None:
    """The y-limits hold every value of the curves and are at most ``slack`` of their range
    wider on each side."""
    lo, hi = span_of(curves)
    y0, y1 = ax.get_ylim()
    assert y0 <= lo and hi <= y1, (ax.get_title(), (y0, y1), (lo, hi))
    assert lo - y0 <= slack * (hi - lo) and y1 - hi <= slack * (hi - lo), (
        ax.get_title(), (y0, y1), (lo, hi))


# ---------------------------------------------------------------------------------------------
# helpers, against facts
# ---------------------------------------------------------------------------------------------


def test_running_rms_of_a_constant_and_of_a_sine() -> None:
    np.testing.assert_allclose(plotting.running_rms(np.full(50, -3.0), 7), 3.0, rtol=1e-12)
    n = 1000  # a sine over whole periods: RMS amplitude / sqrt(2), away from the ends too
    x = 2.0 * np.sin(2 * np.pi * np.arange(5 * n) / n)
    rms = plotting.running_rms(np.column_stack([x, 0.5 * x]), n)
    np.testing.assert_allclose(rms[:, 0], np.sqrt(2.0), rtol=1e-9)
    np.testing.assert_allclose(rms[:, 1], np.sqrt(2.0) / 2, rtol=1e-9)


def test_has_transient() -> None:
    t = np.linspace(0.0, 2.0, 201)
    steady = np.sin(2 * np.pi * t)
    assert not plotting.has_transient(t, [steady], 0.5)
    assert plotting.has_transient(t, [steady, steady + 5.0 * np.exp(-20 * t)], 0.5)


def test_an_unknown_estimator_gets_a_colour_of_its_own() -> None:
    names = ["akf", "lfdm", "amb", "new_one", "other"]
    colours = [plotting.estimator_style(n, names)["color"] for n in names]
    assert len(set(colours)) == len(colours)
    assert plotting.estimator_style("new_one", names)["label"] == "NEW_ONE"


# ---------------------------------------------------------------------------------------------
# Figure 5 and estimates.png
# ---------------------------------------------------------------------------------------------


def test_estimates_error_axis_is_logarithmic_and_its_own(runs) -> None:
    run = runs["pd"]
    fig = figures.estimates(run, "t")
    axes = np.array(fig.axes[:9]).reshape(3, 3)
    for j in range(3):
        err_ax = axes[j, 2]
        assert err_ax.get_yscale() == "log"
        names = list(figures.estimates_of(run))
        assert len(err_ax.lines) == len(names)
        # each line is the running RMS of ζ − ζ̂ and its label the MSE of eq. (38)
        for line, name in zip(err_ax.lines, names, strict=True):
            err = run.zeta[:, j] - getattr(run, f"zeta_hat_{name}")[:, j]
            assert np.all(np.asarray(line.get_ydata()) >= 0)
            assert f"{np.mean(err**2):.2e}" in line.get_label()
    assert_no_legend_over_data(fig)


def test_estimates_whole_run_is_scaled_after_the_start_peak(runs) -> None:
    run = runs["pd"]
    end = figures.windows_of(run).transient_end
    fig = figures.estimates(run, "t")
    axes = np.array(fig.axes[:9]).reshape(3, 3)
    late = run.t >= end
    est = figures.estimates_of(run)
    peaks = 0
    for j in range(3):
        curves = [run.zeta[:, j], *(z[:, j] for z in est.values())]
        assert_fits(axes[j, 0], [c[late] for c in curves], slack=0.1)
        peaks += run.zeta[:, j].max() > axes[j, 0].get_ylim()[1]
    assert peaks >= 2  # the start peak of joints 2 and 3 is outside the whole-run limits


def test_estimates_zoom_limits_fit_every_curve(runs) -> None:
    for run in (runs["pd"], runs["circle"]):
        fig = figures.estimates(run, "t", zoom=(0.0, 0.3))
        axes = np.array(fig.axes[:9]).reshape(3, 3)
        keep = run.t <= 0.3
        for j in range(3):
            assert axes[j, 1].get_xlim() == (0.0, 0.3)
            curves = [run.zeta[keep, j], *(z[keep, j] for z in figures.estimates_of(run).values())]
            assert_fits(axes[j, 1], curves, slack=0.1)


def test_estimates_draw_every_estimator_the_result_holds(runs) -> None:
    run = runs["circle"]
    extra = de.SimulationResult(run.arrays(), run.scenario)
    extra.zeta_hat_twice = 2.0 * extra.zeta  # an estimator the figures were not written for
    fig = figures.estimates(extra, "t")
    labels = [line.get_label() for line in fig.axes[0].lines]
    assert "TWICE" in labels and "AKF" in labels
    assert len(fig.axes[2].lines) == len(figures.estimates_of(run)) + 1


# ---------------------------------------------------------------------------------------------
# Figures 4, 6, 8, 10 and tracking.png
# ---------------------------------------------------------------------------------------------


def test_tracking_limits_are_set_by_the_compensated_run_in_mrad(runs) -> None:
    run, pd = runs["akf"], runs["pd"]
    fig = figures.tracking(run, "t", reference=pd, label="PD + AKF")
    axes = np.array(data_axes(fig)).reshape(4, 2)
    steady = figures.windows_of(run).steady_after
    e, e_pd = 1e3 * run.tracking_error(), 1e3 * pd.tracking_error()
    for col, x0 in enumerate((0.0, steady)):
        keep = run.t >= x0
        for j in range(3):
            ax = axes[j, col]
            assert "mrad" in ax.get_ylabel()
            assert_fits(ax, [e[keep, j]], slack=0.1)
            grey, own = ax.lines[0], ax.lines[1]
            assert grey.get_zorder() < own.get_zorder()  # PD alone behind
            np.testing.assert_array_equal(grey.get_ydata(), e_pd[:, j])
    # PD alone is larger than the compensated run after the start: clipped there
    y0, y1 = axes[0, 1].get_ylim()
    late = pd.t >= steady
    assert e_pd[late, 0].min() < y0 or e_pd[late, 0].max() > y1
    assert_no_legend_over_data(fig)


def test_tracking_legend_names_each_joint_colour_and_the_tables_rms(runs) -> None:
    run, pd = runs["akf"], runs["pd"]
    fig = figures.tracking(run, "t", reference=pd, label="PD + AKF")
    axes = np.array(data_axes(fig)).reshape(4, 2)
    steady = figures.windows_of(run).steady_after
    rms = 1e3 * run.tracking_rms(steady)
    for j in range(3):
        legend = axes[j, 1].get_legend()
        texts = [t.get_text() for t in legend.get_texts()]
        assert f"joint {j + 1}" in texts[0] and f"{rms[j]:.2f}" in texts[0]
        assert legend.legend_handles[0].get_color() == plotting.JOINT_COLORS[j]


def test_tracking_has_no_transient_column_without_a_transient(runs) -> None:
    fig = figures.tracking(runs["circle"], "t")
    assert len(data_axes(fig)) == 4
    assert len(data_axes(figures.tracking(runs["pd"], "t"))) == 8


# ---------------------------------------------------------------------------------------------
# Figures 7, 9, 11 and lambda.png
# ---------------------------------------------------------------------------------------------


def test_lambda_has_no_flat_panel_and_tells_joints_apart(runs) -> None:
    run = runs["akf"]
    window = 0.5
    fig = figures.lambda_trace(run, "t", window, (0.87, 0.38, None))
    start, *rows = data_axes(fig)
    assert len(rows) == 3
    styles = {(str(line.get_linestyle()), line.get_linewidth()) for line in start.lines[:6:2]}
    assert len(styles) == 3  # three joints, three line styles
    late = run.t >= window
    for j, ax in enumerate(rows):
        assert_fits(ax, [run.lam[late, k] for k in range(3)], slack=0.1)
        assert ax.get_ylim()[1] - ax.get_ylim()[0] < 0.2  # not the 0..1 of a flat panel
    texts = [t.get_text() for t in fig.axes[1].get_legend().get_texts()]
    start_values = run.lam[run.t < window].min(axis=0)
    for j in range(3):
        assert f"joint {j + 1}, start {start_values[j]:.3f}" in texts[j]
    assert "same as joint 2" in texts[2]  # the paper's start: joints 2 and 3 start together
    assert_no_legend_over_data(fig)


def test_written_png_has_the_pixels_of_the_default_compression(runs, tmp_path) -> None:
    """The files use a lower zlib level than matplotlib's default (cli.utils.PNG_COMPRESSION);
    a PNG is lossless, so the image is the one the default level writes, pixel for pixel."""
    from PIL import Image

    from deltaest.cli import utils

    fig = figures.lambda_trace(runs["akf"], "t", 0.5)
    ours = utils.write_figure(tmp_path / "ours.png", fig)
    # a fresh figure: a second layout of the same one can move a line by a fraction of a pixel
    figures.lambda_trace(runs["akf"], "t", 0.5).savefig(tmp_path / "default.png", dpi=plotting.DPI)
    with Image.open(ours) as a, Image.open(tmp_path / "default.png") as b:
        assert a.size == b.size == (round(fig.get_figwidth() * plotting.DPI),
                                    round(fig.get_figheight() * plotting.DPI))
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert ours.read_bytes() != (tmp_path / "default.png").read_bytes()  # another level


# ---------------------------------------------------------------------------------------------
# deltaest simulate
# ---------------------------------------------------------------------------------------------


def test_simulate_titles_name_the_scenario(runs) -> None:
    run = runs["circle_amb"]
    drawn_figs = simulate_command.simulate_figures(run, 0.5, runs["circle"])
    assert set(drawn_figs) == {"tracking.png", "estimates.png", "lambda.png"}
    for fig in drawn_figs.values():
        title = fig.get_suptitle()
        for part in ("circle trajectory", "1.2 s", "seed 5", "compensate = amb"):
            assert part in title, (part, title)


def test_simulate_without_compensation_draws_no_lambda(runs) -> None:
    drawn_figs = simulate_command.simulate_figures(runs["circle"], 0.5)
    assert set(drawn_figs) == {"tracking.png", "estimates.png"}
    assert "compensate = none" in drawn_figs["tracking.png"].get_suptitle()


def test_simulate_baseline_is_pd_alone_of_the_same_scenario_when_cheap() -> None:
    scenario = de.Scenario({**CIRCLE, "compensate": "eso" if "eso" in
                            de.scenario.COMPENSATIONS else "akf"})
    base = simulate_command.baseline_scenario(scenario)
    assert base is not None
    assert base.to_dict() == {**scenario.to_dict(), "compensate": "none"}
    assert simulate_command.baseline_scenario(de.Scenario(CIRCLE)) is None
    long = de.Scenario({**CIRCLE, "compensate": "akf", "duration": 1000.0})
    assert simulate_command.plant_substeps(long) > simulate_command.BASELINE_BUDGET
    assert simulate_command.baseline_scenario(long) is None


def test_simulate_tracking_draws_the_baseline(runs) -> None:
    fig = simulate_command.simulate_figures(runs["circle_amb"], 0.5, runs["circle"])
    ax = data_axes(fig["tracking.png"])[0]
    assert ax.lines[0].get_color() == plotting.BACKGROUND
    np.testing.assert_array_equal(
        ax.lines[0].get_ydata(), 1e3 * runs["circle"].tracking_error()[:, 0]
    )
    without = simulate_command.simulate_figures(runs["circle_amb"], 0.5)["tracking.png"]
    assert "PD alone not drawn" in without.get_suptitle()


# ---------------------------------------------------------------------------------------------
# deltaest estimate
# ---------------------------------------------------------------------------------------------


def test_log_figures_with_every_estimator(runs) -> None:
    res = de.estimate(runs["circle"].to_log(), estimators=de.estimation.KNOWN)
    assert set(res.estimates) == set(de.estimation.KNOWN)
    figs = res.figures()
    err = figs["error.png"]
    for j, ax in enumerate(err.axes[:3]):
        assert ax.get_yscale() == "log" and len(ax.lines) == len(res.estimates)
    est = figs["estimates.png"]
    colours = {line.get_color() for line in est.axes[0].lines}
    assert len(colours) == len(res.estimates) + 1  # the truth and one colour each
    for fig in (err, est, figs["consistency.png"]):
        assert_no_legend_over_data(fig)
