"""The calibration problem of a cell the project has never seen, from its bench tests.

``uavuq fit battery --data ocv.csv --data cc_1c.csv --data pulses.csv`` takes this path when
one of the files is a low-rate (open-circuit-voltage) test, or when the OCV parameters are
asked for (``ocv=True``). Each file is one bench test of the same cell, fully charged and
rested at its first row, run to the cell's cut-off:

* the **low-rate test**: the one file that takes 9 h or more (C/9 or slower) under a
  near-constant current; it feeds the OCV stage (:mod:`uavuq_bayes.probabilistic.ocv`: the
  Redlich–Kister terms and the mole-fraction window chosen by held-out error) and only it;
* **constant-current discharges**, and **pulse trains** with rests of a minute or longer:
  the dynamic stage (:mod:`uavuq_bayes.probabilistic.new_cell`), whose OCV prior is the OCV
  stage's posterior. Each observation enters one stage only.

What the tests cannot say is fixed: the negative electrode and the Butler–Volmer constants at
the defaults, the electrode areas and heat capacity scaled to the low-rate test's charge (a
cell of a tenth of the charge at the same C-rate sees the same current density), the ambient
temperature the tests' first reading, the cut-off ``V_EOD`` the low-rate test's lowest voltage
(it runs to the cut-off), each unless the user's parameter file gives it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from uavuq_bayes import datasets, physical
from uavuq_bayes.errors import InputError
from uavuq_bayes.inference import nuts
from uavuq_bayes.physics import battery as bat
from uavuq_bayes.probabilistic import new_cell as nc
from uavuq_bayes.probabilistic import ocv

LOW_RATE_S = 9 * 3600.0  # a low-rate (C/9 or slower) test runs at least this long to cut-off
MIN_REST_S = 60.0  # a pulse train's rests last at least this long
OCV_TERMS = (6, 8, 10, 12, 13, 14)
OCV_WINDOWS = tuple(ocv.Window(0.4, e) for e in (0.85, 0.9, 0.95, 0.99))
FULL_CHARGE_V = 0.03  # V: first rested voltages of tests of one fully charged cell agree to this
# The Laplace start's dense covariance kept as the mass matrix: posterior sds span 0.002 (log
# R_o, soc_0) to 1 (OCV directions the tests leave at their prior), and warm-up's early windows
# (25-50 draws for 24 dimensions, shrunk towards 1e-3 I) mis-scale the narrow ones so far that
# trees reach their largest depth; only the step size adapts.
SAMPLER = nuts.Sampler(
    target_accept=0.8, dense_mass=True, adapt_mass_matrix=False, start=nuts.Laplace(starts=4)
)


def _rests(frame) -> list[tuple[int, int]]:
    """``(first, one-past-last)`` rows of each stretch at rest after the first row, at least
    :data:`MIN_REST_S` long; at rest: under half the file's largest current."""
    t, i = frame["time_s"].to_numpy(float), np.abs(frame["current_a"].to_numpy(float))
    resting = i < 0.5 * i.max()
    resting[0] = False
    edges = np.flatnonzero(np.diff(np.concatenate([[0], resting.astype(int), [0]])))
    return [(a, b) for a, b in zip(edges[::2], edges[1::2], strict=True)
            if t[b - 1] - t[a - 1] >= MIN_REST_S]  # fmt: skip


def is_low_rate(frame) -> bool:
    """A discharge of :data:`LOW_RATE_S` or longer at a near-constant current (the current
    averaged over each hundredth of the file stays under twice its mean): the OCV test.
    Averaged, for a C/20 current can be smaller than the current sensor's noise."""
    t, i = frame["time_s"].to_numpy(float), frame["current_a"].to_numpy(float)
    if t[-1] - t[0] < LOW_RATE_S:
        return False
    width = max(len(i) // 100, 1)
    smooth = np.convolve(i[1:], np.full(width, 1.0 / width), mode="valid")
    return bool(np.max(smooth) <= 2.0 * np.mean(i[1:]))


def check_tests(frames: Sequence, paths: Sequence[Path]) -> None:
    """Refuse, naming the file, a test that does not start from rest at full charge, and a
    load that varies without rests (a pulse train needs them)."""
    first = [float(f["voltage_v"].iloc[0]) for f in frames]
    for frame, path, v0 in zip(frames, paths, first, strict=True):
        i = np.abs(frame["current_a"].to_numpy(float))
        v = frame["voltage_v"].to_numpy(float)
        if i[0] >= 0.5 * i.max() or v0 < v.max() - 0.01 or v0 < max(first) - FULL_CHARGE_V:
            raise InputError(
                f"{path}: does not start from rest at full charge (row 1: {i[0]:.3g} A, "
                f"{v0:.4f} V; the tests' highest first voltage {max(first):.4f} V)"
            )
        if is_low_rate(frame) or _rests(frame):
            continue
        loaded = i[1:]
        if np.mean(np.abs(loaded - np.median(loaded)) > 0.2 * np.median(loaded)) > 0.1:
            raise InputError(
                f"{path}: a pulse train without rests (no stretch of {MIN_REST_S:g} s at rest "
                "after its first load); the new-cell fit takes constant-current discharges, "
                "pulse trains with rests and one low-rate test"
            )


def split_tests(frames: Sequence, paths: Sequence[Path], requested: bool) -> int | None:
    """Index of the low-rate test among ``frames`` (``None`` if there is none and the OCV was
    not asked for); refuses two, and none when ``requested``."""
    low = [k for k, f in enumerate(frames) if is_low_rate(f)]
    if len(low) > 1:
        raise InputError(
            f"{paths[low[1]]}: a second low-rate test (after {paths[low[0]]}); give one"
        )
    if not low:
        if requested:
            names = ", ".join(str(p) for p in paths)
            raise InputError(
                f"{names}: no low-rate (OCV) test among the data, but the OCV parameters are "
                f"asked for; add a discharge of {LOW_RATE_S / 3600:g} h or longer to cut-off"
            )
        return None
    if len(frames) < 2:
        raise InputError(f"{paths[low[0]]}: the low-rate test alone; add a constant-current "
                         "discharge or a pulse train with rests for the dynamic stage")  # fmt: skip
    return low[0]


def base_cell(low_rate, frames, fixed: dict, capacity_c: float) -> bat.BatteryParams:
    """The fixed part of the new cell (see the module docstring), ``fixed`` over it."""
    nominal = bat.BatteryParams()
    scale = capacity_c / nominal.q_mobile
    temperatures = [float(f["temperature_c"].iloc[0]) for f in frames if "temperature_c" in f]
    values = {
        "S_n": nominal.S_n * scale, "S_p": nominal.S_p * scale, "m_C": nominal.m_C * scale,
        "V_EOD": float(low_rate["voltage_v"].min()),
    }  # fmt: skip
    if temperatures:
        values["T_ambient"] = float(np.mean(temperatures)) + 273.15
    return dataclasses.replace(nominal, **{**values, **fixed})


def ocv_stage(low_rate) -> ocv.OcvPosterior:
    """The OCV stage's posterior from the low-rate test, terms and window by held-out error."""
    return ocv.select(ocv.ocv_points(low_rate), OCV_TERMS, OCV_WINDOWS)[0]


def problem(paths: Sequence[Path], frames: Sequence, low: int, fixed: dict, params_file):
    """The fields of the dynamic stage's
    :class:`~uavuq_bayes.inference.problems.CalibrationProblem` (which adds the fixed
    parameters' record, ``attrs["fixed_parameters"]``)."""
    taken = sorted(set(fixed) & set(nc.CALIBRATED + nc.OCV + ("x_p_max", "x_n_max")))
    if taken:
        raise InputError(f"{params_file}: {', '.join(taken)} calibrated by the new-cell fit; a "
                         "parameter file holds only the values the fit keeps fixed")  # fmt: skip
    fit = ocv_stage(frames[low])
    priors = nc.Priors.from_ocv(fit)
    cell = fit.params(base_cell(frames[low], frames, fixed, fit.capacity_c))
    cell = physical.check(cell, str(params_file or "new-cell defaults"))
    dynamic = [k for k in range(len(frames)) if k != low]
    names = [Path(paths[k]).stem for k in dynamic]
    data, voltage = nc.prepare([frames[k] for k in dynamic], cell, names)
    index = np.asarray(data.blocks.index)
    blocks = nuts.Points(
        dim="block",
        fitted=np.ones(index.shape[1], dtype=bool),
        coords={"experiment": np.asarray(names)[index[0]],
                "time_s": np.asarray(data.blocks.time_s)},
    )  # fmt: skip
    k = priors.ocv_mean.size
    labels = nuts.Labels(
        points={"voltage_v": blocks},
        dims={"soc_0": ["experiment"], "ocv_z": ["ocv_coefficient"], "A_p": ["rk_term"]},
        coords={"experiment": names, "ocv_coefficient": np.arange(k),
                "rk_term": np.arange(k - 1)},
        constant_data=nuts.sample_series([frames[j] for j in dynamic],
                                             ("time_s", "current_a")),
    )  # fmt: skip
    attrs = {
        "model": "new cell",
        "params_file": str(params_file) if params_file is not None else "none (defaults)",
        "calibrated": list(nc.CALIBRATED + nc.OCV),
        "ocv_test": str(paths[low]),
        "ocv_terms": fit.terms,
        "ocv_window": [fit.window.x_full, fit.window.x_empty],
        "ocv_prior_mean": priors.ocv_mean.tolist(),
        "ocv_prior_cov": (priors.ocv_root @ priors.ocv_root.T).ravel().tolist(),
        "ocv_rms_mv": ocv.rms_mv(fit, ocv.ocv_points(frames[low])),
        "block_samples": nc.BLOCK,
        "likelihood": "block means; Ornstein-Uhlenbeck model discrepancy in time plus sensor "
        "noise (scalar Kalman filter), one term per block",
    }
    return dict(
        model=nc.new_cell_model,
        data={"data": data, "priors": priors, "fixed": cell},
        observed={"voltage_v": voltage},
        var_names=nc.VAR_NAMES,
        sampler=SAMPLER,
        labels=labels,
        attrs=attrs,
    )


def load(paths: Sequence[Path]) -> list:
    return [datasets.load_battery(p) for p in paths]
