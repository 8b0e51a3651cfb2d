"""Batches spread over CPU devices give the numbers of one device (uavuq_bayes.parallel).

The device count is fixed when JAX starts, so each configuration runs in its own process: the
same forecast (from the pad) and the same filtered state (EKF) with one device and with two.
Seven samples: an odd count, so the two-device run pads a row and drops it again.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]

SCRIPT = r"""
import json, sys
from uavuq_bayes import parallel
parallel.use_host_devices(int(sys.argv[1]))
import jax, jax.numpy as jnp, numpy as np
import uavuq_bayes
from uavuq_bayes import inputs
from uavuq_bayes.health import prognosis as pg
from uavuq_bayes.health.state_estimation import Flight, filter_states
from uavuq_bayes.load_models import read_mission
from uavuq_bayes.physics import battery as bat
from uavuq_bayes.solve import battery_trajectory

cell = bat.BatteryParams()
n = 7
rng = np.random.default_rng(0)
draws = {
    "q_mobile": jnp.asarray(cell.q_mobile * np.exp(0.01 * rng.normal(size=n))),
    "R_o": jnp.asarray(cell.R_o * np.exp(0.03 * rng.normal(size=n))),
    "sigma_v": jnp.full(n, 0.005),
    "sigma_q_sp": jnp.full(n, 1.0),
    "sigma_q_bp": jnp.full(n, 1.0),
}
mission = read_mission("data/mission_survey.csv")
ds = pg.forecast_eod(cell, mission, draws, jax.random.key(1), n_save=5)
tr = battery_trajectory(cell, inputs.ConstantCurrent(3.0), t_end=300.0, dt=10.0)
flight = Flight(tr["time_s"], tr["current_a"], tr["voltage_v"])
belief = filter_states(cell, flight, 250.0, draws)
print(json.dumps({
    "shards": parallel.n_shards(),
    "eod_s": ds["eod_s"].values.tolist(),
    "voltage_v": np.nan_to_num(ds["voltage_v"].values, nan=-1.0).tolist(),
    "state_mean": np.asarray(belief.mean).tolist(),
    "state_cov": np.asarray(belief.cov).tolist(),
}))
"""


def _run(devices: int) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(devices)],
        capture_output=True,
        text=True,
        check=True,
        env={**os.environ, "XLA_FLAGS": ""},
        cwd=ROOT,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="needs two cores to spread a batch")
def test_forecast_and_filter_on_two_devices_equal_one_device():
    one, two = _run(1), _run(2)
    assert (one["shards"], two["shards"]) == (1, 2)
    for name in ("eod_s", "voltage_v", "state_mean", "state_cov"):
        a, b = np.asarray(one[name]), np.asarray(two[name])
        assert a.shape == b.shape and a.shape[0] == 7, name
        np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-12, err_msg=name)
    assert np.all(np.isfinite(one["eod_s"]))
