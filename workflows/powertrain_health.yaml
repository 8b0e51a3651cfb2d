# The main job: shipped characterisation data -> NUTS calibration of the battery and the
# motor (prior and posterior predictive checks inside each fit) -> end-of-discharge forecast
# on the shipped survey mission, scored on a flight with known EOD -> fault-assessment campaign
# -> one report.html.
#   uavuq run workflows/powertrain_health.yaml --out runs/powertrain_health
# (`make demo` runs exactly this.) Re-running into the same --out skips unchanged steps.
# The forecast and the assessment do not run on a fit whose diagnostics gate failed (their
# manifest records say blocked_by); `allow_failed_gate: true` in a step runs it anyway.
name: powertrain_health
seed: 2019
steps:
  - step: fit
    id: battery
    component: battery
    data: [../data/battery_cc_2a.csv, ../data/battery_cc_4a.csv, ../data/battery_step.csv]
    # What the bench already knows of this cell (its diffusion time), held fixed; the rest of
    # the cell is the BatteryParams defaults. The fit reads nothing of data/MANIFEST.yaml.
    params: ../data/battery_params.yaml
    chains: 4
    warmup: 1000
    draws: 1000
  - step: fit
    id: motor
    component: motor
    data: [../data/motor_spinup_a_d030.csv, ../data/motor_spinup_a_d050.csv,
           ../data/motor_spinup_a_d070.csv, ../data/motor_spinup_a_d090.csv]
    chains: 4
    warmup: 1000
    draws: 1000
  - step: forecast
    from_step: battery
    profile: ../data/mission_survey.csv
    samples: 2000
    # A flight through the mission with a known EOD (data/MANIFEST.yaml): forecasts from the
    # pad and from 25/50/75/90 % of it, scored (alpha-lambda, horizon, CRA, convergence).
    flight: ../data/flight_survey.csv
  - step: assess
    from_steps: [battery, motor]
  - step: report
