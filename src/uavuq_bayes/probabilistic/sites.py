"""Sample sites tagged with the paper's uncertainty category.

Every random quantity of a generative model is declared once in the registry
(:mod:`uavuq_bayes.uncertainty.taxonomy`); :func:`sample` takes its default prior from there
and records its category in the site's ``infer`` dict (``site["infer"]["uncertainty"]``), so a
trace says what kind of uncertainty each draw is, and reports can split variance by it.
"""

from __future__ import annotations

import numpyro

from uavuq_bayes.uncertainty.taxonomy import get


def sample(name: str, dist=None, **kwargs):
    """``numpyro.sample(name, dist or registry prior, ...)`` tagged with its category."""
    quantity = get(name)
    infer = {**kwargs.pop("infer", {}), "uncertainty": quantity.category.value}
    return numpyro.sample(
        name, dist if dist is not None else quantity.prior(), infer=infer, **kwargs
    )


def category_of(site: dict) -> str | None:
    """The uncertainty category recorded on a trace site, if any."""
    return site.get("infer", {}).get("uncertainty")


def categories(model, *args, **kwargs) -> dict[str, str]:
    """Site name -> uncertainty category of one prior run of ``model(*args, **kwargs)``: the
    site's tag, else (a deterministic site named after a registered quantity) the registry's."""
    from numpyro import handlers

    trace = handlers.trace(handlers.seed(model, 0)).get_trace(*args, **kwargs)
    out = {}
    for name, site in trace.items():
        category = category_of(site)
        if category is None and site["type"] in ("sample", "deterministic"):
            try:
                category = get(name).category.value
            except KeyError:
                continue
        if category is not None:
            out[name] = category
    return out
