"""The paper's classification of uncertainty (Figure 1), its predictive-process spaces
(Figure 2), and the registry of every uncertain quantity of the powertrain (Figure 3).

Each uncertain quantity is declared once, in :data:`REGISTRY`: its name (the numpyro sample
site and parameter name), its category, unit, component, the equation it enters, and its
default representation as a numpyro distribution (:meth:`UncertainQuantity.prior`). The
probabilistic models read priors and category tags from here instead of restating them.

Prior centres are the physics defaults (``BatteryParams``, ``MotorParams``, ``ESCParams``), so
a datasheet value lives in one place. The spreads are assumptions of this package, chosen as
weakly informative around those values; the paper gives none (it neglects battery-parameter
uncertainty, Section 3.2, and shows only example distributions for B and J, Figure 7).
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpyro.distributions as dist

from uavuq_bayes.physics.battery import BatteryParams
from uavuq_bayes.physics.esc import ESCParams
from uavuq_bayes.physics.motor import MotorParams
from uavuq_bayes.physics.vehicle import apc_10x4_7_sf, motor_780kv


class Space(enum.Enum):
    """The four spaces of the predictive process (Figure 2), left to right."""

    MEASURE = "measure"
    INPUT = "input"
    REPRESENTATION = "representation"
    COMPUTING = "computing"


class Category(enum.Enum):
    """The leaves of Figure 1; ``macro`` is the branch they hang from."""

    MODEL_ABSTRACTION = "model_abstraction"
    MODEL_PARAMETER = "model_parameter"
    METHOD_ALGORITHM = "method_algorithm"
    METHOD_NUMERICAL = "method_numerical"
    MEASURE_INCOMPLETENESS = "measure_incompleteness"
    MEASURE_EQUIPMENT = "measure_equipment"
    MEASURE_SYSTEMATIC = "measure_systematic"
    INPUT_OPERATIONAL = "input_operational"
    INPUT_EXTERNAL = "input_external"
    INPUT_INITIAL_CONDITION = "input_initial_condition"

    @property
    def macro(self) -> str:
        """``"model"``, ``"method"``, ``"measure"`` or ``"input"``."""
        return self.value.split("_", 1)[0]

    @property
    def space(self) -> Space:
        """The space of Figure 2 where this kind of uncertainty is introduced."""
        return _SPACE_OF_MACRO[self.macro]

    @property
    def description(self) -> str:
        return CATEGORY_DESCRIPTIONS[self]


MACROS = ("model", "method", "measure", "input")

# Figure 2: measured quantities live in the measure space, inputs in the input space, models
# in the representation space and the numerical methods that combine them in the computing
# space.
_SPACE_OF_MACRO = {
    "measure": Space.MEASURE,
    "input": Space.INPUT,
    "model": Space.REPRESENTATION,
    "method": Space.COMPUTING,
}

CATEGORY_DESCRIPTIONS: Mapping[Category, str] = MappingProxyType(
    {
        Category.MODEL_ABSTRACTION: "hypotheses of the equations: neglected or simplified physics",
        Category.MODEL_PARAMETER: "coefficients of the model, fixed, ranged or random; may degrade",
        Category.METHOD_ALGORITHM: "estimation, interpolation, extrapolation algorithms (local optima)",
        Category.METHOD_NUMERICAL: "round-off and discretisation errors",
        Category.MEASURE_INCOMPLETENESS: "quantities that are not, or only partly, measured",
        Category.MEASURE_EQUIPMENT: "sensor resolution, accuracy and precision",
        Category.MEASURE_SYSTEMATIC: "bias from the measuring process, installation, human error",
        Category.INPUT_OPERATIONAL: "inputs set by the intended function (flight plan, demand)",
        Category.INPUT_EXTERNAL: "exogenous, environmental inputs (loads, wind)",
        Category.INPUT_INITIAL_CONDITION: "initial and boundary conditions, initial degradation",
    }
)

# Figure 1 as data: macro-category -> its leaves, in the figure's order.
TAXONOMY: Mapping[str, tuple[Category, ...]] = MappingProxyType(
    {macro: tuple(c for c in Category if c.macro == macro) for macro in MACROS}
)

COMPONENTS = ("battery", "esc", "motor", "propeller", "load", "sensor", "solver")


@dataclass(frozen=True)
class UncertainQuantity:
    """One uncertain quantity: where it comes from, where it enters, how it is represented."""

    name: str
    category: Category
    unit: str
    component: str
    enters: str
    description: str
    make_prior: Callable[[], dist.Distribution] = field(repr=False, compare=False)

    def prior(self) -> dist.Distribution:
        """The default representation, a fresh numpyro distribution."""
        return self.make_prior()


def describe(d: dist.Distribution) -> str:
    """A one-line text form of a distribution, e.g. ``Normal(loc=0, scale=1)``.

    Log-normals are shown by their median and log-space sigma, the numbers of Eq. (4).
    """
    if isinstance(d, dist.LogNormal):
        return f"LogNormal(median={math.exp(float(d.loc)):.4g}, sigma_ln={float(d.scale):.4g})"
    parts = []
    name = type(d).__name__
    base = getattr(d, "base_dist", None)
    if base is not None and "Truncated" in name:
        name = "Truncated" + type(base).__name__
        parts += [f"{k}={float(getattr(base, k)):.4g}" for k in base.arg_constraints]
    parts += [f"{k}={float(getattr(d, k)):.4g}" for k in d.arg_constraints]
    return f"{name}({', '.join(parts)})"


_BATTERY = BatteryParams()
_MOTOR = MotorParams()
_ESC = ESCParams()
_ROTOR = motor_780kv()  # the multirotor's motor (physics/vehicle.py)
_PROP = apc_10x4_7_sf()  # its propeller, UIUC static data at hover
# The UIUC static table of the APC 10x4.7 SF spans C_T 0.106-0.130 and C_P 0.043-0.053 over
# 2400-6500 rpm, about +-10 % about the hover row: the log-normal spread of both coefficients.
SIGMA_PROPELLER = 0.1

# Paper Figure 4: sigma^2 = 10 C^2/s for both positive-electrode charges.
SIGMA_Q_PAPER = math.sqrt(10.0)
# Eq. (3)'s log-normal factor: a dispersion of 30 % on the degradation rate (assumed).
SIGMA_ETA = 0.3
# An illustrative MOSFET failure rate of 1e-5 per hour (MTBF 1e5 h); the paper gives none.
LAMBDA_SWITCH = 1e-5 / 3600.0


def _lognormal(median: float, sigma_ln: float) -> Callable[[], dist.Distribution]:
    return lambda: dist.LogNormal(math.log(median), sigma_ln)


def _half_normal(scale: float) -> Callable[[], dist.Distribution]:
    return lambda: dist.HalfNormal(scale)


def _q(name, category, unit, component, enters, description, make_prior):
    return UncertainQuantity(name, category, unit, component, enters, description, make_prior)


_P, _A, _E = Category.MODEL_PARAMETER, Category.MODEL_ABSTRACTION, Category.MEASURE_EQUIPMENT
_MOTOR_ENTERS = "Eqs. (B.1)-(B.3); log-normal, Eq. (4)"

_QUANTITIES = (
    # Battery (Appendix A, Section 4.1).
    _q("q_mobile", _P, "C", "battery", "Eq. (A.4)-(A.5): q_max = q_mobile / (x_n_max - x_n_min)",
       "mobile Li-ion charge (capacity); fades with age", _lognormal(_BATTERY.q_mobile, 0.05)),
    _q("R_o", _P, "ohm", "battery", "Eq. (A.6): V_o = i_app R_o",
       "lumped Ohmic resistance; grows with age", _lognormal(_BATTERY.R_o, 0.10)),
    _q("sigma_q_sp", _A, "C/s^0.5", "battery", "Eq. (2): shock on q_s_p",
       "process noise of the positive surface charge", _half_normal(SIGMA_Q_PAPER)),
    _q("sigma_q_bp", _A, "C/s^0.5", "battery", "Eq. (2): shock on q_b_p",
       "process noise of the positive bulk charge", _half_normal(SIGMA_Q_PAPER)),
    _q("t_diffusion", _P, "s", "battery", "Eq. (A.2)-(A.3): bulk-surface exchange",
       "bulk-to-surface diffusion time", _lognormal(_BATTERY.t_diffusion, 1.0)),
    _q("t_sp", _P, "s", "battery", "Eq. (A.8): lag of V_eta_p",
       "positive surface-overpotential time constant", _lognormal(_BATTERY.t_sp, 1.0)),
    _q("t_sn", _P, "s", "battery", "Eq. (A.8): lag of V_eta_n",
       "negative surface-overpotential time constant", _lognormal(_BATTERY.t_sn, 1.0)),
    _q("ocv_z", _P, "-", "battery", "Eq. (A.6): (U_0p, A_p / F) = mean + L ocv_z",
       "open-circuit-voltage coefficients in the OCV stage's whitened coordinates",
       lambda: dist.Normal(0.0, 1.0)),
    _q("sigma_d", _A, "V", "battery", "y_V = V + delta(t) + e, delta an OU process",
       "size of the model discrepancy in voltage", _half_normal(0.02)),
    _q("ell_d", _A, "s", "battery", "delta(t): correlation exp(-|dt| / ell_d)",
       "correlation time of the model discrepancy", _lognormal(600.0, 1.0)),
    _q("soc_0", Category.INPUT_INITIAL_CONDITION, "-", "battery",
       "Eq. (A.9): x(0) = initial_state(soc_0)", "initial state of charge of the cell",
       lambda: dist.TruncatedNormal(0.95, 0.05, low=0.0, high=1.0)),
    # ESC (Eq. 1, Section 4.2).
    _q("f", _P, "Hz", "esc", "Eq. (1): PWM reference frequency; degrades by Eq. (3)",
       "PWM reference frequency, lowered by degraded MOSFETs", _lognormal(_ESC.f, 0.01)),
    _q("eta_f", _P, "-", "esc", "Eq. (3): f_k = f_(k-1) - |df/dt| dt exp(eta)",
       "log-factor on the frequency's degradation rate, E[exp(eta)] = 1",
       lambda: dist.Normal(-0.5 * SIGMA_ETA**2, SIGMA_ETA)),
    _q("lambda_switch", _P, "1/s", "esc", "Eq. (1): switch-matrix element -> 0 at failure",
       "failure rate of one MOSFET (exponential law)", _lognormal(LAMBDA_SWITCH, 1.0)),
    # Motor (Appendix B, Section 4.3).
    _q("B", _P, "N m s/rad", "motor", _MOTOR_ENTERS, "viscous friction coefficient",
       _lognormal(_MOTOR.B, 0.3)),
    _q("J", _P, "kg m^2", "motor", _MOTOR_ENTERS, "rotor and propeller inertia",
       _lognormal(_MOTOR.J, 0.1)),
    _q("R_s", _P, "ohm", "motor", _MOTOR_ENTERS, "phase resistance",
       _lognormal(_MOTOR.R_s, 0.05)),
    _q("L_M", _P, "H", "motor", _MOTOR_ENTERS, "self minus mutual inductance",
       _lognormal(_MOTOR.L_M, 0.05)),
    _q("k_e", _P, "V s/rad", "motor", _MOTOR_ENTERS, "back-EMF (torque) constant",
       _lognormal(_MOTOR.k_e, 0.02)),
    _q("J_rotor", _P, "kg m^2", "motor", _MOTOR_ENTERS + "; J = J_rotor + J of the propeller",
       "rotor inertia without the propeller (multirotor's 780 Kv motor)",
       _lognormal(_ROTOR.J, 0.1)),
    # Propeller (physics/propeller.py; the multirotor's APC 10x4.7 SF).
    _q("c_t", _P, "-", "propeller", "T = c_t rho D^4 omega^2",
       "thrust coefficient per (rad/s)^2", _lognormal(_PROP.c_t, SIGMA_PROPELLER)),
    _q("c_q", _P, "-", "propeller", "T_l = c_q rho D^5 omega^2",
       "torque coefficient per (rad/s)^2", _lognormal(_PROP.c_q, SIGMA_PROPELLER)),
    # Loads.
    _q("C_q_multiplier", Category.INPUT_EXTERNAL, "-", "propeller",
       "T_l = C_q_multiplier C_q omega^2", "propeller load torque off its nominal (air, gusts)",
       _lognormal(1.0, 0.1)),
    _q("load_multiplier", Category.INPUT_OPERATIONAL, "-", "load",
       "future i_app or P scaled by it", "future load demand off the planned profile",
       _lognormal(1.0, 0.1)),
    # Sensors.
    _q("sigma_v", _E, "V", "sensor", "y_V = V + N(0, sigma_v^2)", "voltage sensor noise",
       _half_normal(0.01)),
    _q("sigma_i", _E, "A", "sensor", "y_i = i_app + N(0, sigma_i^2)", "battery current sensor noise",
       _half_normal(0.05)),
    _q("sigma_omega", _E, "rad/s", "sensor", "y_omega = omega_m + N(0, sigma_omega^2)",
       "rotor speed sensor noise", _half_normal(1.0)),
    _q("sigma_thrust", _E, "N", "sensor", "y_T = C_t omega^2 + N(0, sigma_thrust^2)",
       "thrust load-cell noise", _half_normal(0.05)),
    _q("sigma_current", _E, "A", "sensor", "y_i = i_a + N(0, sigma_current^2)",
       "motor phase current sensor noise", _half_normal(0.1)),
    _q("current_offset", _A, "A", "esc", "y_i = P_in / V + current_offset + N(0, sigma_current^2)",
       "supply current the rotor-frame model does not draw: ESC quiescent draw, PWM-ripple and "
       "harmonic copper losses", _half_normal(0.05)),
    # Computing.
    _q("solver_error", Category.METHOD_NUMERICAL, "-", "solver",
       "relative error of a solved event time (EOD)",
       "integration error; below 1 ms on an EOD at rtol 1e-6 (tests/test_solve.py)",
       lambda: dist.Normal(0.0, 1e-6)),
)  # fmt: skip

REGISTRY: Mapping[str, UncertainQuantity] = MappingProxyType({q.name: q for q in _QUANTITIES})


def get(name: str) -> UncertainQuantity:
    """The registered quantity ``name``; ``KeyError`` naming the known ones otherwise."""
    try:
        return REGISTRY[name]
    except KeyError:
        raise KeyError(
            f"{name!r} is not a registered uncertain quantity (known: {', '.join(REGISTRY)})"
        ) from None


def select(
    *, component: str | None = None, category: Category | None = None
) -> tuple[UncertainQuantity, ...]:
    """The registered quantities of a component and/or category, in registry order."""
    return tuple(
        q
        for q in REGISTRY.values()
        if (component is None or q.component == component)
        and (category is None or q.category == category)
    )


TABLE_WIDTH = 100  # columns of `uavuq uncertainty list`: fits a 100-column terminal


def table(width: int = TABLE_WIDTH) -> str:
    """The registry as text (Figure 3's map): grouped by category (Figure 1) under its space
    (Figure 2), one quantity a line with where it enters wrapped beneath, within ``width``
    columns; the leaves no quantity represents are named at the end."""
    import textwrap

    header = ("name", "component", "unit", "distribution")
    groups = []
    for macro in MACROS:
        for category in TAXONOMY[macro]:
            rows = [
                (q.name, q.component, q.unit, describe(q.prior()), q.enters)
                for q in select(category=category)
            ]
            if rows:
                groups.append((category, rows))
    every = [r for _, rows in groups for r in rows]
    widths = [max(len(r[j]) for r in (header, *every)) for j in range(len(header))]

    def line(cells):
        return "  ".join(c.ljust(w) for c, w in zip(cells, widths, strict=True)).rstrip()[:width]

    lines = [line(header), "  ".join("-" * w for w in widths)[:width]]
    for category, rows in groups:
        lines += ["", f"{category.value} ({category.space.value} space)"]
        for *cells, enters in rows:
            lines.append(line(cells))
            lines += textwrap.wrap(
                f"enters: {enters}", width, initial_indent="    ", subsequent_indent="      "
            )
    missing = [c.value for c in Category if not select(category=c)]
    if missing:
        lines += [""] + textwrap.wrap(f"not represented: {', '.join(missing)}", width)
    return "\n".join(lines)
