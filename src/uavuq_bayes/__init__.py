"""uavuq_bayes: Bayesian uncertainty quantification for small-UAV electric powertrains.

Implements Corbetta & Kulkarni, "An approach for uncertainty quantification and management
of unmanned aerial vehicle health" (PHM 2019): a Li-ion electrochemistry battery, an
electronic speed controller, a brushless DC motor and a propeller, written in JAX, wrapped in
numpyro generative models and calibrated by NUTS.

The functions a notebook calls — :func:`fit`, :func:`forecast`, :func:`assess`,
:func:`load_posterior` (:mod:`uavuq_bayes.api`) and :func:`run_workflow`
(:mod:`uavuq_bayes.workflow`) — are imported on first use, so importing the package stays light.

Importing the package enables float64 in JAX: the Redlich-Kister terms of the battery's
equilibrium potential cancel numbers of order 1e6 and lose millivolts in float32.
"""

import importlib

import jax

jax.config.update("jax_enable_x64", True)

__version__ = "0.1.0"

_LAZY = {
    "fit": "uavuq_bayes.api",
    "forecast": "uavuq_bayes.api",
    "assess": "uavuq_bayes.api",
    "load_posterior": "uavuq_bayes.api",
    "run_workflow": "uavuq_bayes.workflow",
}
__all__ = ["__version__", *_LAZY]


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'uavuq_bayes' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
