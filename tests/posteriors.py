"""Posteriors for the tests: small battery posteriors written without a fit, for the commands
that read one, and the one small real battery and motor fit the suite shares."""

from pathlib import Path

import numpy as np


def write_battery_posterior(path: Path, n: int = 64, seed: int = 0) -> Path:
    """``n`` draws (two chains) near the default cell: q_mobile 7400 C, R_o 0.125 Ohm."""
    import arviz as az

    rng = np.random.default_rng(seed)
    posterior = {
        "q_mobile": 7400.0 * np.exp(0.01 * rng.normal(size=n)),
        "R_o": 0.125 * np.exp(0.03 * rng.normal(size=n)),
        "sigma_v": np.full(n, 0.005),
        "sigma_q_sp": np.full(n, 0.3),
        "sigma_q_bp": np.full(n, 0.3),
    }
    az.from_dict(posterior={k: v.reshape(2, n // 2) for k, v in posterior.items()}).to_netcdf(path)
    return path


# --- the suite's small real fits ------------------------------------------------------------
# Every test that needs a real (short) battery or motor fit fits the same small problem with the
# same settings, so the suite compiles each fit's programs once: the session's compilation cache
# (tests/conftest.py) serves the rest, in every worker and subprocess. A short fit fails the
# diagnostics gate, as it should; the tests check what the fit writes, not the gate.
TINY_BATTERY_FIT = {"chains": 2, "warmup": 30, "draws": 60}  # 60: finite Pareto k in az.loo
TINY_MOTOR_FIT = {"chains": 2, "warmup": 100, "draws": 100}
_DATA = Path(__file__).resolve().parents[1] / "data"


def tiny_battery_file(folder: Path) -> Path:
    """The first 400 s of the shipped 2 A discharge, as a lone file in ``folder``."""
    import pandas as pd

    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "battery_cc_2a.csv"
    pd.read_csv(_DATA / path.name).head(400).to_csv(path, index=False)
    return path


def tiny_motor_files(folder: Path) -> list[Path]:
    """The first 150 ms of motor "a"'s spin-ups at duties 0.5 and 0.9, as lone files."""
    import pandas as pd

    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for duty in ("050", "090"):
        path = folder / f"motor_spinup_a_d{duty}.csv"
        pd.read_csv(_DATA / path.name).iloc[:151].to_csv(path, index=False)
        paths.append(path)
    return paths
