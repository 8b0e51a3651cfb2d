"""Numbers, units and file names as the report prints them.

One rule for every table of the report: a value keeps three significant digits, in fixed
point where that reads well (``0.123``, ``7420``) and in scientific notation where it is tiny
or huge (the motor's ``B`` prints as ``2.5e-05``, not ``0.000025``); a parameter's unit comes
from the uncertainty registry (:func:`uavuq_bayes.uncertainty.taxonomy.get`); a data file is
named by its file name (or its path inside the run folder) with its SHA-256, never by the
absolute path of the machine the run was made on.
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

DIGITS = 3
# Fixed point for magnitudes in [FIXED_LOW, FIXED_HIGH); scientific outside.
FIXED_LOW, FIXED_HIGH = 1e-3, 1e6


def number(x, digits: int = DIGITS) -> str:
    """``x`` to ``digits`` significant digits (integers keep all theirs): ``2.5e-05``,
    ``0.123``, ``7420``, ``1.2e+07``; ``n/a`` for a missing value."""
    if x is None:
        return "n/a"
    x = float(x)
    if math.isnan(x):
        return "n/a"
    if math.isinf(x):
        return "∞" if x > 0 else "-∞"
    if x == 0:
        return "0"
    size = abs(x)
    if not FIXED_LOW <= size < FIXED_HIGH:
        mantissa, exponent = f"{x:.{digits - 1}e}".split("e")
        return f"{mantissa.rstrip('0').rstrip('.')}e{exponent}"
    decimals = max(0, digits - 1 - math.floor(math.log10(size)))
    return f"{x:.{decimals}f}"


def percent(p, digits: int = 1) -> str:
    """A probability or rate as a percentage: ``0.473 -> "47.3 %"``."""
    if p is None or math.isnan(float(p)):
        return "n/a"
    return f"{100 * float(p):.{digits}f} %"


def unit(name: str) -> str:
    """The unit of the registered quantity ``name`` (``"ohm"``, ``"kg m^2"``); ``""`` for a
    dimensionless or unregistered one."""
    from uavuq_bayes.uncertainty import taxonomy

    if name not in taxonomy.REGISTRY:
        return ""
    u = taxonomy.get(name).unit
    return "" if u in ("-", "") else u


def with_unit(name: str) -> str:
    """``"R_o (ohm)"``, or ``name`` alone when it has no unit."""
    u = unit(name)
    return f"{name} ({u})" if u else name


# Unit suffixes of column names (DESIGN.md, "Conventions"), longest first.
_SUFFIX_UNITS = (
    ("_rad_s", "rad/s"), ("_v", "V"), ("_a", "A"), ("_s", "s"), ("_w", "W"), ("_n", "N"),
    ("_c", "°C"),
)  # fmt: skip


def column_label(name: str) -> str:
    """An axis label from a unit-suffixed column name: ``"speed_rad_s" -> "speed (rad/s)"``."""
    for suffix, u in _SUFFIX_UNITS:
        if name.endswith(suffix):
            return f"{name.removesuffix(suffix).replace('_', ' ')} ({u})"
    return name.replace("_", " ")


def table(frame, index: str | None = None):
    """A data frame as the report shows it: column names with their units (``column_label``),
    numbers through :func:`number`, booleans as yes/no, names (``speed_rad_s``,
    ``switch_open``) labelled the same way; ``index``: the column to show as the row labels."""
    import pandas as pd

    out = pd.DataFrame(index=frame.index)
    for name in frame.columns:
        column = frame[name]
        if pd.api.types.is_bool_dtype(column):
            shown = column.map({True: "yes", False: "no"})
        elif pd.api.types.is_integer_dtype(column):
            shown = column.astype(str)
        elif pd.api.types.is_numeric_dtype(column):
            shown = column.map(number)
        else:
            shown = column.astype(str).map(column_label)
        out[column_label(str(name))] = shown
    return out if index is None else out.set_index(column_label(index))


def sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for chunk in iter(lambda: handle.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def data_file(path: str | Path, run_dir: Path, recorded_sha256: str | None = None) -> str:
    """A data file as the report names it: its path inside ``run_dir`` if it lies there, else
    its file name; with its SHA-256 (the one recorded at fit time if given, else of the file
    found now, else ``"checksum not recorded, file not found"``)."""
    path = Path(path)
    try:
        shown = path.resolve().relative_to(run_dir.resolve()).as_posix()
    except ValueError:
        shown = path.name
    if recorded_sha256:
        return f"{shown} (SHA-256 {recorded_sha256[:12]}…)"
    if path.is_file():
        return f"{shown} (SHA-256 {sha256(path)[:12]}…, of the file found now)"
    return f"{shown} (checksum not recorded, file not found)"
