"""Fault detection and isolation with bounds from the healthy posterior predictive.

**Measurements** (what a small UAV logs): rotor speed at ``speed_hz`` (100 Hz) with noise
``sigma_omega``; pack voltage and battery current at ``battery_hz`` (1 Hz) with ``sigma_v`` and
``sigma_i``, the current being the mean over each sample interval (a coulomb counter's reading).

**Healthy posterior predictive**: replications of the healthy powertrain at a hover operating
point, each with its own draw of every uncertainty source, tagged by its registry category. A
run starts from the motor's equilibrium on a rested cell and hovers ``warmup_s`` unmonitored
before the monitored horizon. It integrates the ``"dq"`` mode (rotor-frame averages; a switch
fault acts there through its positive-sequence voltage, see :mod:`~uavuq_bayes.health.faults`),
the only one cheap enough for thousands of replications of minutes of flight.

* ``model_parameter``: a posterior draw of the cell (``q_mobile``, ``R_o``) and of the motor
  (``B, J, R_s, L_M, k_e``); a component without a posterior draws from its registry priors;
* ``measure_equipment``: sensor noise with the same draw's ``sigma_*`` (a noise scale no
  posterior gives is drawn from its registry prior);
* ``input_external``: the propeller load off nominal by ``C_q_multiplier`` (registry prior);
* ``input_operational``: an unknown band-limited jitter of the throttle the model is given;
* ``input_initial_condition``: the initial state of charge ``soc_0`` (registry prior);
* ``method_numerical``: the solver's tolerance, measured as the deviation from a tight solve.

**Indicators**. Residuals ``e = y - mu(t)`` against the predictive mean ``mu``, referenced to
their own mean over an in-flight baseline window (the first seconds monitored, before any onset):
the run-constant part of a parameter or load draw shifts a whole run and is no fault, and this
takes it out. ``z = r / s(t)`` standardises them by the healthy predictive spread ``s(t)``.
Per channel a two-sided CUSUM ``S± = max(0, S± ± z - kappa)`` (recursive, the GLR for a mean
shift of ``2 kappa`` standard deviations); the run's indicator is ``G(t) = max_c g_c(t) /
scale_c`` with ``g_c = max(S+, S-)`` and ``scale_c`` the median healthy maximum of channel
``c`` (so that a fast and a slow channel weigh alike).

**Threshold** for a stated false-alarm rate ``alpha`` per run: an order statistic of ``max_t G``
over ``N`` healthy calibration runs (each scored against references fitted without it,
:func:`fit_detector`), the smallest that keeps the rate below ``alpha`` with probability
``confidence`` over calibration sets (:func:`pac_threshold`; distribution-free for exchangeable
runs). The rate is then measured on separate healthy test runs, with a Clopper-Pearson
interval. After an alarm the CUSUMs restart.

**Isolation** compares fault hypotheses by their posterior probabilities given the data from
the end of the baseline to ``isolation_window_s`` after the alarm: each channel's residual means
over :data:`N_ISOLATION_WINDOWS` windows (so that a step, a lagged step and a ramp differ). Under
hypothesis ``k`` with magnitude ``m`` and onset ``tau`` their mean is the fault's simulated
response (nominal model, :mod:`~uavuq_bayes.health.faults`) from ``tau``, and their covariance
the healthy predictive one over the same windows (calibration runs): a Gaussian likelihood whose
spread carries every uncertainty source above. Magnitude (log-spaced grid) and onset (every
battery sample before the alarm) are marginalised, hypotheses are equally likely a priori, and
the most probable one is the isolation. This uses the physics' fault signatures
rather than a classifier: no labelled fault data are needed (there are none for a new UAV), a
new fault type is one more hypothesis, and the healthy uncertainty enters the decision instead
of being learnt away on the same simulator the campaign then scores.

One module per part: :mod:`.settings` (the campaign file), :mod:`.healthy` (posteriors),
:mod:`.replications`, :mod:`.detection`, :mod:`.isolation`, :mod:`.budget` (the uncertainty
budget), :mod:`.campaign` (its stages and :func:`run_campaign`), :mod:`.outputs`.
"""

from uavuq_bayes.health.diagnosis.campaign import (
    Design,
    Scores,
    Simulated,
    clopper_pearson,
    design,
    run_campaign,
    scoring,
    simulation,
    summary,
    tables,
)
from uavuq_bayes.health.diagnosis.detection import (
    Detector,
    cusum,
    fit_detector,
    indicator,
    pac_threshold,
    referenced,
)
from uavuq_bayes.health.diagnosis.healthy import (
    BATTERY_PARAMETERS,
    MOTOR_PARAMETERS,
    HealthyModel,
    check_coverage,
    read_posteriors,
)
from uavuq_bayes.health.diagnosis.isolation import (
    Isolator,
    fit_isolator,
    isolate,
    magnitude_grid,
    signature_faults,
)
from uavuq_bayes.health.diagnosis.outputs import OUTPUT_FILES, assess_faults, write_results
from uavuq_bayes.health.diagnosis.replications import (
    RANDOM_CATEGORIES,
    Replications,
    measure,
    sample_replications,
    simulate,
)
from uavuq_bayes.health.diagnosis.settings import (
    CHANNELS,
    NOISE,
    Campaign,
    FaultEntry,
    load_campaign,
)

__all__ = [
    "BATTERY_PARAMETERS",
    "CHANNELS",
    "MOTOR_PARAMETERS",
    "NOISE",
    "OUTPUT_FILES",
    "RANDOM_CATEGORIES",
    "Campaign",
    "Design",
    "Detector",
    "FaultEntry",
    "HealthyModel",
    "Isolator",
    "Replications",
    "Scores",
    "Simulated",
    "assess_faults",
    "check_coverage",
    "clopper_pearson",
    "cusum",
    "design",
    "fit_detector",
    "fit_isolator",
    "indicator",
    "isolate",
    "load_campaign",
    "magnitude_grid",
    "measure",
    "pac_threshold",
    "read_posteriors",
    "referenced",
    "run_campaign",
    "sample_replications",
    "scoring",
    "signature_faults",
    "simulate",
    "simulation",
    "summary",
    "tables",
    "write_results",
]
