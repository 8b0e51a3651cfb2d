"""Characterisation data: load CSV or Parquet into validated frames (the measure space).

Columns carry their unit (DESIGN.md): battery ``time_s, current_a, voltage_v[,
temperature_c]``, motor ``time_s, duty, supply_voltage_v, speed_rad_s[, current_a]``,
powertrain (thrust stand) ``time_s, throttle, voltage_v, current_a, speed_rad_s, thrust_n``. The
pandera schema of each kind (:func:`schema`) is the one authority on what a file may hold:
every column present as a finite number, time strictly increasing, each value within the range
a sensor of that kind gives (a cell voltage within 0-5 V, a duty cycle within 0-1), at least
two rows, and a battery file that discharges somewhere (positive current). It validates lazily,
and a refused file gets one :class:`~uavuq_bayes.errors.InputError` line built from its first
failure: file, row, column, value and the rule broken. Rows count data rows, 1-based, the
header not counted (row 1 is the first line after the header).

Sampling convention: row ``k`` is an instantaneous sample at ``time_s[k]``; an input column
(``current_a`` of a battery, ``duty`` of a motor, ``throttle`` of a stand) holds its value over ``(time_s[k-1],
time_s[k]]``, as a data logger that records the set-point it has just applied.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pandera.pandas as pa

from uavuq_bayes.errors import InputError


@dataclass(frozen=True)
class Column:
    """A column of a data file: its name (with unit), whether required, its sensor range."""

    name: str
    required: bool
    low: float
    high: float
    meaning: str


BATTERY_COLUMNS = (
    Column("time_s", True, -np.inf, np.inf, "sample time"),
    Column("current_a", True, -100.0, 100.0, "cell current, positive on discharge"),
    Column("voltage_v", True, 0.0, 5.0, "cell terminal voltage"),
    Column("temperature_c", False, -60.0, 150.0, "cell temperature"),
)
MOTOR_COLUMNS = (
    Column("time_s", True, -np.inf, np.inf, "sample time"),
    Column("duty", True, 0.0, 1.0, "PWM duty cycle"),
    Column("supply_voltage_v", True, 0.0, 100.0, "ESC supply voltage"),
    Column("speed_rad_s", True, -1e5, 1e5, "rotor speed"),
    Column("current_a", False, -500.0, 500.0, "supply or phase current"),
)
POWERTRAIN_COLUMNS = (
    Column("time_s", True, -np.inf, np.inf, "sample time"),
    Column("throttle", True, 0.0, 1.0, "ESC throttle command"),
    Column("voltage_v", True, 0.0, 100.0, "pack terminal voltage"),
    Column("current_a", True, -500.0, 500.0, "pack current into the ESC"),
    Column("speed_rad_s", True, -1e5, 1e5, "rotor speed"),
    Column("thrust_n", True, -1000.0, 1000.0, "thrust load cell"),
)
KINDS = {"battery": BATTERY_COLUMNS, "motor": MOTOR_COLUMNS, "powertrain": POWERTRAIN_COLUMNS}

# Check names (pandera's failure cases carry them): the rule each states.
FINITE = "is not a finite number"
INCREASING = "time must strictly increase"
TWO_ROWS = "needs at least two rows"
DISCHARGES = "column 'current_a': no row discharges the cell (all <= 0; positive is discharge)"


def _checks(column: Column) -> list[pa.Check]:
    checks = [pa.Check(np.isfinite, name=FINITE)]
    if column.name == "time_s":
        checks.append(pa.Check(lambda s: s.diff().fillna(1.0) > 0, name=INCREASING))
    else:
        checks.append(
            pa.Check.in_range(
                column.low,
                column.high,
                error=f"outside the range a {column.meaning} sensor gives "
                f"[{column.low:g}, {column.high:g}]",
            )
        )
    return checks


def schema(kind: str) -> pa.DataFrameSchema:
    """The pandera schema of a ``kind`` of data file (a key of :data:`KINDS`)."""
    if kind not in KINDS:
        raise InputError(f"unknown data kind {kind!r} (known: {', '.join(KINDS)})")
    columns = {
        c.name: pa.Column(
            float,
            checks=_checks(c),
            required=c.required,
            nullable=False,
            coerce=True,
            description=c.meaning,
        )
        for c in KINDS[kind]
    }
    checks = [pa.Check(lambda df: len(df) >= 2, name=TWO_ROWS)]
    if kind == "battery":
        checks.append(
            pa.Check(
                lambda df: "current_a" not in df or bool((df["current_a"] > 0).any()),
                name=DISCHARGES,
            )
        )
    return pa.DataFrameSchema(columns, checks=checks, strict=False)


def read_table(path: str | Path) -> pd.DataFrame:
    """Read a CSV or Parquet file (by suffix) into a raw frame."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: data file not found")
    try:
        if path.suffix.lower() in (".parquet", ".pq"):
            return pd.read_parquet(path)
        return pd.read_csv(path)
    except ImportError as err:
        raise InputError(f"{path}: reading Parquet needs pyarrow ({err})") from None
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError, OSError) as err:
        raise InputError(f"{path}: not a readable table ({err})".replace("\n", " ")) from None


def _show(value) -> str:
    """A value as the user wrote it: numbers with ``%g``, text quoted (never ``np.float64``)."""
    if isinstance(value, (int, float, np.number)) and not isinstance(value, bool):
        return f"{float(value):g}"
    return repr(str(value))


# Which failure to name first within a row: the value itself, then the rules about it.
_ORDER = {"column_in_dataframe": 0, "coerce_dtype": 1, "not_nullable": 1, FINITE: 2}


def _rank(case: dict) -> tuple:
    index = case["index"]
    row = -1 if index is None or (isinstance(index, float) and math.isnan(index)) else int(index)
    check = str(case["check"])
    kind = next((rank for key, rank in _ORDER.items() if check.startswith(key)), 3)
    return (kind != 0, row, kind)


def _message(case: dict, frame: pd.DataFrame, source: str) -> str:
    check, column, value = str(case["check"]), case["column"], case["failure_case"]
    if check == "column_in_dataframe":
        return f"{source}: missing column {value!r}"
    if check in (TWO_ROWS, DISCHARGES):
        return f"{source}: {check}" + (f", has {len(frame)}" if check == TWO_ROWS else "")
    k = int(case["index"])
    where = f"{source}: row {k + 1}: column {column!r}"
    if check == INCREASING:
        before, now = (float(frame[column].iloc[j]) for j in (k - 1, k))
        what = "repeats" if now == before else "goes back from"
        return f"{where}: time {what} {before:g} s (to {now:g} s); it must strictly increase"
    if check.startswith(("coerce_dtype", "not_nullable", "dtype")) or check == FINITE:
        return f"{where}: {_show(frame[column].iloc[k])} is not a finite number"
    return f"{where}: {_show(value)} is {check}"


def validate(frame: pd.DataFrame, kind: str, source: str) -> pd.DataFrame:
    """Check ``frame`` against the ``kind`` schema; return it with float columns, in order."""
    if kind not in KINDS:
        raise InputError(f"{source}: unknown data kind {kind!r} (known: {', '.join(KINDS)})")
    names = [c.name for c in KINDS[kind] if c.name in frame.columns]
    frame = frame.reset_index(drop=True)
    try:
        valid = schema(kind).validate(frame, lazy=True)
    except pa.errors.SchemaErrors as err:
        cases = err.failure_cases.to_dict("records")
        # A rule run on a column that failed to parse fails with a TypeError: name the value.
        cases = [c for c in cases if "TypeError(" not in str(c["failure_case"])] or cases
        raise InputError(_message(min(cases, key=_rank), frame, source)) from None
    return valid[names]


def load(path: str | Path, kind: str) -> pd.DataFrame:
    """Load and validate one data file of ``kind``."""
    return validate(read_table(path), kind, str(path))


def load_battery(path: str | Path) -> pd.DataFrame:
    """A battery discharge: ``time_s, current_a, voltage_v[, temperature_c]``."""
    return load(path, "battery")


def load_motor(path: str | Path) -> pd.DataFrame:
    """A motor spin-up test: ``time_s, duty, supply_voltage_v, speed_rad_s[, current_a]``."""
    return load(path, "motor")


def load_powertrain(path: str | Path) -> pd.DataFrame:
    """A thrust-stand test: ``time_s, throttle, voltage_v, current_a, speed_rad_s, thrust_n``."""
    return load(path, "powertrain")


def manifest_entry(path: str | Path) -> dict | None:
    """The ``MANIFEST.yaml`` entry of a file beside its manifest, or ``None``."""
    import yaml

    path = Path(path)
    manifest = path.parent / "MANIFEST.yaml"
    if not manifest.is_file():
        return None
    files = (yaml.safe_load(manifest.read_text()) or {}).get("files", {})
    return files.get(path.name)


def uniform_step(t: np.ndarray, name: str, start: str) -> float:
    """The sampling step (s) of a test's ``time_s`` column ``t``, which must start at 0 (what
    ``start`` names) and be uniformly sampled; an :class:`InputError` naming ``name`` (and the
    row) otherwise."""
    if t[0] != 0.0:
        raise InputError(f"{name}: time_s must start at 0 ({start}), got {t[0]:g}")
    steps = np.diff(t)
    dt = float(steps.mean())
    bad = np.flatnonzero(np.abs(steps - dt) > 1e-6 * dt)
    if bad.size:
        raise InputError(f"{name}: row {bad[0] + 2}: time_s is not uniformly sampled")
    return dt
