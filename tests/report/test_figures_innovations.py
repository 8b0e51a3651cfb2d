"""The innovation check's table and figure in the calibration notebook: one row of panels per
test, the verdict in its title, a failed bound marked in the table."""

import matplotlib
import numpy as np
import pytest
import xarray as xr

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from uavuq_bayes.inference import innovations  # noqa: E402
from uavuq_bayes.report import figures_innovations  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _innovations(rng, draws=20):
    """A white test (200 blocks) and an AR(1) one (phi 0.6, 150 blocks), as from the filter."""
    white = rng.standard_normal((draws, 200))
    e = rng.standard_normal((draws, 150))
    ar = np.zeros_like(e)
    for k in range(1, e.shape[1]):
        ar[:, k] = 0.6 * ar[:, k - 1] + 0.8 * e[:, k]
    values = np.concatenate([white, ar], axis=1)
    names = ["cc_1c"] * 200 + ["pulses"] * 150
    times = np.r_[30.0 * np.arange(200), 30.0 * np.arange(150)]
    return xr.DataArray(values, dims=("sample", "block"),
                        coords={"experiment": ("block", names), "time_s": ("block", times)})  # fmt: skip


def test_white_innovations_pass_and_correlated_ones_fail_with_the_failure_marked():
    result = innovations.check(_innovations(np.random.default_rng(0)))
    assert not result.passed
    assert bool(result.table.loc["cc_1c", "lag-1 autocorrelation ok"])
    assert not result.table.loc["pulses", "lag-1 autocorrelation ok"]
    table = figures_innovations.innovation_table(result)
    assert "FAILS" in table.loc["pulses", "lag-1 autocorrelation"]
    assert "FAILS" not in "".join(table.loc["cc_1c"])


def test_the_figure_has_one_labelled_row_per_test_with_its_verdict():
    z = _innovations(np.random.default_rng(1))
    fig = figures_innovations.plot_innovations(z, innovations.check(z))
    axes = [ax for ax in fig.axes if ax.get_visible()]
    assert len(axes) == 6
    assert axes[0].get_title() == "cc_1c: passes the white-noise check"
    assert axes[3].get_title() == "pulses: FAILS the white-noise check"
    assert axes[3].get_xlabel() == "time (s)" and axes[4].get_xlabel() == "lag (blocks)"
    assert len(axes[0].lines[0].get_xdata()) == 200 and len(axes[3].lines[0].get_xdata()) == 150
