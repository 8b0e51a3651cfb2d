"""Calibration figures read at the report's width: one panel per experiment, labelled axes,
no text over another panel's text, legends off the data."""

import arviz as az
import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from tests.report.conftest import write_posterior  # noqa: E402
from uavuq_bayes.report import calibration  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def motor(tmp_path_factory):
    path = write_posterior(tmp_path_factory.mktemp("fig") / "motor_posterior.nc", gate_passed=True)
    return az.from_netcdf(path)


def _battery_like():
    """Block means of three discharges on one ``block`` axis, told apart by an ``experiment``
    coordinate with each block's time."""
    rng = np.random.default_rng(1)
    names, times = [], []
    for name, n in (("cc_2a", 30), ("cc_4a", 20), ("step", 25)):
        names += [name] * n
        times += list(10.0 * np.arange(n))
    v = 4.1 - 0.01 * np.asarray(times) / 10
    idata = az.from_dict(
        posterior={"R_o": 0.12 + 0.001 * rng.standard_normal((2, 50))},
        observed_data={"voltage_v": v + 0.003 * rng.standard_normal(v.size)},
        posterior_predictive={"voltage_v": v + 0.003 * rng.standard_normal((1, 60, v.size))},
        dims={"voltage_v": ["block"]},
    )
    idata.observed_data = idata.observed_data.assign_coords(
        experiment=("block", names), time_s=("block", times)
    )
    return idata


def _motor_pointwise():
    """Two spin-up tests as flat points (ArviZ's pointwise layout): speed on ``point`` with
    ``test``/``time_s`` coordinates, current on its own ``current_point`` with prefixed ones."""
    rng = np.random.default_rng(2)
    tests = np.repeat(["d030", "d050"], 40)
    times = np.tile(np.linspace(0, 0.5, 40), 2)
    speed = np.where(tests == "d030", 50.0, 80.0) * (1 - np.exp(-times / 0.02))
    current = 2.0 * np.exp(-times / 0.01)
    idata = az.from_dict(
        posterior={"k_e": 0.027 + 1e-5 * rng.standard_normal((2, 50))},
        observed_data={"speed_rad_s": speed, "current_a": current[:60]},
        posterior_predictive={
            "speed_rad_s": speed + rng.standard_normal((1, 50, speed.size)),
            "current_a": current[:60] + 0.01 * rng.standard_normal((1, 50, 60)),
        },
        dims={"speed_rad_s": ["point"], "current_a": ["current_point"]},
    )
    idata.observed_data = idata.observed_data.assign_coords(
        test=("point", tests), time_s=("point", times),
        current_test=("current_point", tests[:60]), current_time_s=("current_point", times[:60]),
    )  # fmt: skip
    return idata


def test_pointwise_observations_are_split_by_their_test_coordinate_with_time_as_x():
    coverage = calibration.plot_predictive_bands(_motor_pointwise())
    axes = _visible_axes(plt.gcf())  # rows: tests; columns: speed, current
    assert [ax.get_title().split(":")[0] for ax in axes] == ["d030", "d030", "d050", "d050"]
    assert [ax.get_ylabel() for ax in axes] == ["speed (rad/s)", "current (A)"] * 2
    assert [len(ax.lines[-1].get_xdata()) for ax in axes] == [40, 40, 40, 20]
    assert axes[2].get_xlabel() == axes[3].get_xlabel() == "time (s)"
    np.testing.assert_allclose(axes[2].lines[-1].get_xdata(), np.linspace(0, 0.5, 40))
    assert list(coverage.index) == ["d030", "d050"]


def test_held_out_points_are_checked_against_their_measured_values_by_test():
    rng = np.random.default_rng(3)
    tests = np.repeat(["d030", "d050"], 10)
    times = np.tile(np.linspace(0.05, 0.45, 10), 2)
    speed = np.where(tests == "d030", 50.0, 80.0) + 0 * times
    idata = az.from_dict(
        posterior={"k_e": 0.027 + 1e-5 * rng.standard_normal((2, 50))},
        predictions={"speed_rad_s": speed + rng.standard_normal((2, 50, speed.size))},
        predictions_constant_data={"speed_rad_s": speed + 10.0 * (tests == "d050")},
        dims={"speed_rad_s": ["point_held_out"]},
        pred_dims={"speed_rad_s": ["point_held_out"]},
    )
    for group in ("predictions", "predictions_constant_data"):
        idata[group] = idata[group].assign_coords(
            test=("point_held_out", tests), time_s=("point_held_out", times)
        )
    assert calibration.plot_predictive_bands(idata, "posterior_predictive") is None
    coverage = calibration.plot_predictive_bands(idata, "predictions")
    assert plt.gcf().get_suptitle() == "posterior predictive at held-out points"
    # d050's measured values lie 10 sd off its predictions: none inside; d030's inside.
    assert coverage.iloc[:, 0].tolist()[1] == "0.0 %"
    assert float(coverage.iloc[:, 0].tolist()[0].removesuffix(" %")) > 50


def _visible_axes(fig):
    return [ax for ax in fig.axes if ax.get_visible()]


def test_the_predictive_check_has_one_labelled_panel_per_test_and_quantity(motor):
    coverage = calibration.plot_predictive_bands(motor)
    fig = plt.gcf()
    axes = _visible_axes(fig)
    assert len(axes) == 2  # two tests, one observed quantity
    assert [ax.get_title().split(":")[0] for ax in axes] == ["spinup_d030", "spinup_d050"]
    assert all(ax.get_ylabel() == "speed (rad/s)" for ax in axes)
    assert axes[-1].get_xlabel() == "time (s)"
    assert list(coverage.index) == ["spinup_d030", "spinup_d050"]
    assert list(coverage.columns) == ["speed (rad/s): inside the 90 % band"]


def test_experiments_sharing_one_axis_are_split_into_panels_by_their_coordinate():
    coverage = calibration.plot_predictive_bands(_battery_like())
    axes = _visible_axes(plt.gcf())
    assert [ax.get_title().split(":")[0] for ax in axes] == ["cc_2a", "cc_4a", "step"]
    assert axes[-1].get_xlabel() == "time (s)"
    assert axes[0].get_ylabel() == "voltage (V)"
    # Each panel holds its own experiment's points only.
    assert [len(ax.lines[-1].get_xdata()) for ax in axes] == [30, 20, 25]
    assert len(coverage) == 3


def _boxes(fig, texts):
    renderer = fig.canvas.get_renderer()
    return [t.get_window_extent(renderer) for t in texts if t.get_visible() and t.get_text()]


def _overlap(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def test_prior_against_posterior_titles_clear_the_ticks_above_and_the_legend_clears_the_data(
    motor,
):
    fig = calibration.plot_prior_vs_posterior(motor, columns=1)  # panels stacked: the worst case
    fig.canvas.draw()
    axes = _visible_axes(fig)
    assert len(axes) == 2
    assert [ax.get_xlabel() for ax in axes] == ["k_e (V s/rad)", "R_s (ohm)"]
    assert "learned" in axes[0].get_title() and "not informed" in axes[1].get_title()
    upper, lower = axes
    below_upper = _boxes(fig, [*upper.get_xticklabels(), upper.xaxis.label])
    (title,) = _boxes(fig, [lower.title])
    assert not any(_overlap(title, box) for box in below_upper)
    renderer = fig.canvas.get_renderer()
    (legend,) = fig.legends
    box = legend.get_window_extent(renderer)
    assert not any(_overlap(box, ax.get_window_extent(renderer)) for ax in axes)


def test_tick_labels_tell_close_ticks_apart_without_an_offset():
    assert calibration._tick_labels([0.02688, 0.0269, 0.02692]) == ["0.02688", "0.02690", "0.02692"]
    assert calibration._tick_labels([1.225e-4, 1.25e-4, 1.275e-4]) == [
        "1.225e-04", "1.25e-04", "1.275e-04"
    ]  # fmt: skip
    assert calibration._tick_labels([0.0, 0.5, 1.0]) == ["0.0", "0.5", "1.0"]
    assert calibration._tick_labels([7400, 7420, 7440]) == ["7400", "7420", "7440"]
