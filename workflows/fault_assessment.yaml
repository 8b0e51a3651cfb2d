# Fault-assessment campaign (uavuq_bayes.health.diagnosis): the full one, against the short
# default that `uavuq assess faults` runs without --config.
#   uavuq assess faults --posterior runs/fit/battery_posterior.nc \
#                       --posterior runs/fit/motor_posterior.nc \
#                       --config workflows/fault_assessment.yaml --seed 0 --out runs/assessment
# Every key is optional (the defaults of health/diagnosis/settings.py fill the rest); an
# unknown key or a value out of range stops the run (exit 2) naming it. A minute of hover per
# replication, three onsets, four magnitudes per fault and a larger healthy test set: some
# 4 000 replications, about ten times the default campaign's simulated time (see
# benchmarks/RESULTS.md, "Diagnosis").

operating_point:
  duty: 0.8                # throttle (modulation index)
  n_series: 6              # cells in series
  c_q: 2.0e-4              # propeller torque coefficient: 1.5 A hover draw on 6S

warmup_s: 120.0            # unmonitored hover first: the cell's 6 s and 46 s lags settle
horizon_s: 60.0            # monitored flight (s)
baseline_s: [0.0, 4.0]     # in-flight reference window of the residuals
onsets_s: [10.0, 25.0, 40.0]

sensors:
  speed_hz: 100.0          # rotor speed (sigma_omega of the motor posterior)
  battery_hz: 1.0          # pack voltage and current (sigma_v, sigma_current)

inputs:
  duty_jitter: 0.002       # relative sd of the throttle the model does not know (assumed)
  duty_jitter_band_hz: [0.02, 0.5]

detector:
  false_alarm_rate: 0.01   # per run of horizon_s
  confidence: 0.99         # of the threshold keeping it (needs >= 459 calibration runs)
  cusum_drift: 0.5         # kappa, in healthy standard deviations
  isolation_window_s: 4.0  # data after the alarm used to isolate

healthy:
  calibration: 500
  test: 1500

replications: 30           # per fault, magnitude and onset
budget_replications: 64    # per uncertainty category, for the spread of the indicators

faults:
  - type: switch_open
    element: [2, 3]        # the paper's Figure 6 (1-based row, column)
    magnitudes: [0.01, 0.02, 0.05, 0.2]
  - type: winding_resistance
    magnitudes: [0.01, 0.02, 0.05, 0.2]
  - type: friction
    magnitudes: [0.05, 0.1, 0.3, 1.0]
  - type: battery_resistance
    magnitudes: [0.01, 0.02, 0.05, 0.2]
  - type: capacity_fade
    magnitudes: [0.05, 0.1, 0.3, 0.6]
  # pwm_frequency_drop is refused: the ESC here is self-commutated and f acts only in open
  # loop (physics/esc.py), so the fault has no observable effect.

solver:
  name: kvaerno5           # implicit: the dq currents are stiff, all else is slow at hover
  rtol: 1.0e-6
  atol: 1.0e-6

chunk_size: 32             # replications per compiled batch
