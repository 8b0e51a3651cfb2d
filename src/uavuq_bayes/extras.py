"""Optional dependencies, installed as the package's extras (``pip install 'uavuq_bayes[report]'``).

The core (simulation, calibration, forecasts, diagnosis) needs none of them; a command that
does stops with one line naming the extra to install instead of an import traceback.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass

from uavuq_bayes.errors import InputError


@dataclass(frozen=True)
class Extra:
    """An extra of ``pyproject.toml`` and the modules it provides."""

    name: str
    modules: tuple[str, ...]

    def missing(self) -> list[str]:
        """The modules of this extra that cannot be imported here."""
        return [m for m in self.modules if importlib.util.find_spec(m) is None]

    def check(self, what: str) -> None:
        """:class:`InputError` naming ``what`` needs this extra, unless it is installed."""
        missing = self.missing()
        if missing:
            raise InputError(
                f"{what} needs {', '.join(missing)}: install the {self.name!r} extra "
                f"(pip install 'uavuq_bayes[{self.name}]')"
            )


REPORT = Extra("report", ("papermill", "nbconvert", "nbformat", "ipykernel"))
"""Notebook reports: ``uavuq report`` and the workflow step ``report``."""

DATA = Extra("data", ("progpy", "pybamm"))
"""The generators of the shipped data (``python -m uavuq_bayes.datagen``)."""
