regenerate: make data  (python -m uavuq_bayes.datagen)
files:
  battery_cc_2a.csv:
    kind: battery
    generator: progpy.models.BatteryElectroChemEOD.simulate_to_threshold
    versions:
      progpy: 1.9.0
      numpy: 2.4.6
    integration:
      method: rk4
      dt_s: 0.125
      saved_every_s: 1.0
      stop: EOD event (V <= V_EOD = 3.0 V)
    load:
      kind: constant current
      current_a: 2.0
    true_parameters:
      q_mobile: 7420.0
      R_o: 0.123
      t_diffusion: 7420000.0
    other_parameters: progpy BatteryElectroChemEOD defaults (= BatteryParams())
    process_noise:
      sigma_q_sp: 0.5
      sigma_q_bp: 1.0
      unit: C/s^0.5
      progpy_process_noise: 'qpS, qpB: sigma / sqrt(dt_s) (progpy adds dt*N(0, s))'
    measurement_noise:
      sigma_v: 0.004
      sigma_i: 0.01
      sigma_t: 0.1
      unit: V, A, degC; Gaussian, iid
    seed:
      progpy_process_noise: numpy.random.seed(1)
      sensor_noise: numpy.random.default_rng(1)
    current_convention: current_a[k] is applied over (time_s[k-1], time_s[k]]
    sha256: 8d3bd7c50ad95d4201f38a4231cf4ee1f306d82dd5e88e569887596b2efb797e
  battery_cc_4a.csv:
    kind: battery
    generator: progpy.models.BatteryElectroChemEOD.simulate_to_threshold
    versions:
      progpy: 1.9.0
      numpy: 2.4.6
    integration:
      method: rk4
      dt_s: 0.125
      saved_every_s: 1.0
      stop: EOD event (V <= V_EOD = 3.0 V)
    load:
      kind: constant current
      current_a: 4.0
    true_parameters:
      q_mobile: 7420.0
      R_o: 0.123
      t_diffusion: 7420000.0
    other_parameters: progpy BatteryElectroChemEOD defaults (= BatteryParams())
    process_noise:
      sigma_q_sp: 0.5
      sigma_q_bp: 1.0
      unit: C/s^0.5
      progpy_process_noise: 'qpS, qpB: sigma / sqrt(dt_s) (progpy adds dt*N(0, s))'
    measurement_noise:
      sigma_v: 0.004
      sigma_i: 0.01
      sigma_t: 0.1
      unit: V, A, degC; Gaussian, iid
    seed:
      progpy_process_noise: numpy.random.seed(2)
      sensor_noise: numpy.random.default_rng(2)
    current_convention: current_a[k] is applied over (time_s[k-1], time_s[k]]
    sha256: 0ca53a039aa209be3d843f737f3209d0eb5db60c3eec340ee245d47698b523fa
  battery_params.yaml:
    kind: parameters
    generator: uavuq_bayes.datagen (the true values of BATTERY_TRUTH not calibrated)
    sha256: d68a6db0f22a970cb7ea7e0d16c7c2a341498b410607fc6a8c9e089960a5ab7b
  battery_step.csv:
    kind: battery
    generator: progpy.models.BatteryElectroChemEOD.simulate_to_threshold
    versions:
      progpy: 1.9.0
      numpy: 2.4.6
    integration:
      method: rk4
      dt_s: 0.125
      saved_every_s: 1.0
      stop: EOD event (V <= V_EOD = 3.0 V)
    load:
      kind: step profile, repeated
      segments_a_s:
      - - 3.5
        - 120.0
      - - 2.0
        - 300.0
      - - 5.0
        - 60.0
      - - 0.0
        - 60.0
      - - 3.0
        - 180.0
    true_parameters:
      q_mobile: 7420.0
      R_o: 0.123
      t_diffusion: 7420000.0
    other_parameters: progpy BatteryElectroChemEOD defaults (= BatteryParams())
    process_noise:
      sigma_q_sp: 0.5
      sigma_q_bp: 1.0
      unit: C/s^0.5
      progpy_process_noise: 'qpS, qpB: sigma / sqrt(dt_s) (progpy adds dt*N(0, s))'
    measurement_noise:
      sigma_v: 0.004
      sigma_i: 0.01
      sigma_t: 0.1
      unit: V, A, degC; Gaussian, iid
    seed:
      progpy_process_noise: numpy.random.seed(3)
      sensor_noise: numpy.random.default_rng(3)
    current_convention: current_a[k] is applied over (time_s[k-1], time_s[k]]
    sha256: e2d641c209938e5fffdd312cc79a1d9bb0829744b9de646aa7d1988f1032e99f
  flight_survey.csv:
    kind: flight
    generator: progpy.models.BatteryElectroChemEOD.simulate_to_threshold (uavuq_bayes.datagen.battery.progpy_flight)
    versions:
      progpy: 1.9.0
      numpy: 2.4.6
      jax: 0.10.2
    integration:
      method: rk4
      dt_s: 0.125
      saved_every_s: 1.0
      stop: EOD event (V <= V_EOD = 3.0 V)
    load:
      kind: power, i = P / V
      mission: mission_survey.csv
      phase_multipliers:
      - 0.988128
      - 1.122159
      - 1.142061
      - 1.136236
      - 1.276042
      - 1.030267
      - 0.902077
      - 0.965636
      - 1.065901
      - 0.866287
      - 0.988373
      - 0.893811
      - 0.838223
      - 0.769572
      - 0.815795
      - 0.989701
      - 0.897224
      - 0.916428
      - 0.908668
      - 0.945863
      - 0.977906
      - 1.061309
      - 1.024634
      - 1.162496
      multipliers_from: MissionLoad.sample_multipliers(jax.random.key(11), 1)
    true_parameters:
      q_mobile: 7420.0
      R_o: 0.123
      t_diffusion: 7420000.0
    other_parameters: progpy BatteryElectroChemEOD defaults (= BatteryParams())
    process_noise:
      sigma_q_sp: 0.5
      sigma_q_bp: 1.0
      unit: C/s^0.5
    measurement_noise:
      sigma_v: 0.004
      sigma_i: 0.01
    seed:
      progpy_process_noise: numpy.random.seed(11)
      sensor_noise: numpy.random.default_rng(11)
    eod_true_s: 2223.9827
    current_convention: current_a[k] is applied over (time_s[k-1], time_s[k]]
    sha256: b4f7f90f59e75bd28e3c174a84c2262f93e16286b4bb4a7988ebebf945fab0e1
  motor_spinup_a_d030.csv:
    kind: motor
    motor: a
    generator: uavuq_bayes.physics.powertrain.simulate_powertrain, mode switching (uavuq_bayes.datagen.motor)
    versions:
      uavuq_bayes: 0.1.0
      jax: 0.10.2
      numpy: 2.4.6
    integration:
      method: Heun (RK2), ESC square waves averaged exactly over each step
      dt_s: 3.125e-06
      f_st_hz: 16000.0
    inputs:
      duty: 0.3
      supply_voltage_v: 11.1
      duration_s: 0.5
      start: motor at rest, duty stepped at t = 0, rotor commutation
    true_parameters:
      B: 0.000127
      J: 2.46e-05
      R_s: 0.086
      L_M: 7.9e-05
      k_e: 0.0269
    other_parameters:
      pole_pairs: 14
      C_q: 5.33040556436997e-09
      propeller: PropellerParams() defaults
      esc: ESCParams() defaults (healthy switch matrix)
    measurement_noise:
      sigma_omega: 0.5
      sigma_current: 0.05
      unit: rad/s, A; Gaussian, iid
    seed:
      sensor_noise: numpy.random.default_rng(1100)
    sampling: speed_rad_s and current_a at time_s[k] are means over (time_s[k-1], time_s[k]] (encoder
      count, averaging DAQ); current_a is the DC supply current; row 0 is the motor at rest
    sha256: 01acc7ab99df069a6e35ea6466299670ef75b78c2af835e96d5cc2ccb30ea6a0
  motor_spinup_a_d050.csv:
    kind: motor
    motor: a
    generator: uavuq_bayes.physics.powertrain.simulate_powertrain, mode switching (uavuq_bayes.datagen.motor)
    versions:
      uavuq_bayes: 0.1.0
      jax: 0.10.2
      numpy: 2.4.6
    integration:
      method: Heun (RK2), ESC square waves averaged exactly over each step
      dt_s: 3.125e-06
      f_st_hz: 16000.0
    inputs:
      duty: 0.5
      supply_voltage_v: 11.1
      duration_s: 0.5
      start: motor at rest, duty stepped at t = 0, rotor commutation
    true_parameters:
      B: 0.000127
      J: 2.46e-05
      R_s: 0.086
      L_M: 7.9e-05
      k_e: 0.0269
    other_parameters:
      pole_pairs: 14
      C_q: 5.33040556436997e-09
      propeller: PropellerParams() defaults
      esc: ESCParams() defaults (healthy switch matrix)
    measurement_noise:
      sigma_omega: 0.5
      sigma_current: 0.05
      unit: rad/s, A; Gaussian, iid
    seed:
      sensor_noise: numpy.random.default_rng(1101)
    sampling: speed_rad_s and current_a at time_s[k] are means over (time_s[k-1], time_s[k]] (encoder
      count, averaging DAQ); current_a is the DC supply current; row 0 is the motor at rest
    sha256: fff8ad0ea59d4deb0a72443dc4e914a56f80d640a033dce751b3d145f977c885
  motor_spinup_a_d070.csv:
    kind: motor
    motor: a
    generator: uavuq_bayes.physics.powertrain.simulate_powertrain, mode switching (uavuq_bayes.datagen.motor)
    versions:
      uavuq_bayes: 0.1.0
      jax: 0.10.2
      numpy: 2.4.6
    integration:
      method: Heun (RK2), ESC square waves averaged exactly over each step
      dt_s: 3.125e-06
      f_st_hz: 16000.0
    inputs:
      duty: 0.7
      supply_voltage_v: 11.1
      duration_s: 0.5
      start: motor at rest, duty stepped at t = 0, rotor commutation
    true_parameters:
      B: 0.000127
      J: 2.46e-05
      R_s: 0.086
      L_M: 7.9e-05
      k_e: 0.0269
    other_parameters:
      pole_pairs: 14
      C_q: 5.33040556436997e-09
      propeller: PropellerParams() defaults
      esc: ESCParams() defaults (healthy switch matrix)
    measurement_noise:
      sigma_omega: 0.5
      sigma_current: 0.05
      unit: rad/s, A; Gaussian, iid
    seed:
      sensor_noise: numpy.random.default_rng(1102)
    sampling: speed_rad_s and current_a at time_s[k] are means over (time_s[k-1], time_s[k]] (encoder
      count, averaging DAQ); current_a is the DC supply current; row 0 is the motor at rest
    sha256: 8f65a2d65705622c7eb52f5381bd7e1872383f3b1652ecd32f8ea65457ac2324
  motor_spinup_a_d090.csv:
    kind: motor
    motor: a
    generator: uavuq_bayes.physics.powertrain.simulate_powertrain, mode switching (uavuq_bayes.datagen.motor)
    versions:
      uavuq_bayes: 0.1.0
      jax: 0.10.2
      numpy: 2.4.6
    integration:
      method: Heun (RK2), ESC square waves averaged exactly over each step
      dt_s: 3.125e-06
      f_st_hz: 16000.0
    inputs:
      duty: 0.9
      supply_voltage_v: 11.1
      duration_s: 0.5
      start: motor at rest, duty stepped at t = 0, rotor commutation
    true_parameters:
      B: 0.000127
      J: 2.46e-05
      R_s: 0.086
      L_M: 7.9e-05
      k_e: 0.0269
    other_parameters:
      pole_pairs: 14
      C_q: 5.33040556436997e-09
      propeller: PropellerParams() defaults
      esc: ESCParams() defaults (healthy switch matrix)
    measurement_noise:
      sigma_omega: 0.5
      sigma_current: 0.05
      unit: rad/s, A; Gaussian, iid
    seed:
      sensor_noise: numpy.random.default_rng(1103)
    sampling: speed_rad_s and current_a at time_s[k] are means over (time_s[k-1], time_s[k]] (encoder
      count, averaging DAQ); current_a is the DC supply current; row 0 is the motor at rest
    sha256: 17cc2237a02e9d8ee766fe62f19ee348eda6b8ebfe2b8b24e6f037f2df5e2447
  motor_spinup_b_d025.csv:
    kind: motor
    motor: b
    generator: uavuq_bayes.physics.powertrain.simulate_powertrain, mode switching (uavuq_bayes.datagen.motor)
    versions:
      uavuq_bayes: 0.1.0
      jax: 0.10.2
      numpy: 2.4.6
    integration:
      method: Heun (RK2), ESC square waves averaged exactly over each step
      dt_s: 3.125e-06
      f_st_hz: 16000.0
    inputs:
      duty: 0.25
      supply_voltage_v: 14.8
      duration_s: 0.5
      start: motor at rest, duty stepped at t = 0, rotor commutation
    true_parameters:
      B: 8.0e-05
      J: 3.0e-05
      R_s: 0.078
      L_M: 8.6e-05
      k_e: 0.0259
    other_parameters:
      pole_pairs: 14
      C_q: 5.33040556436997e-09
      propeller: PropellerParams() defaults
      esc: ESCParams() defaults (healthy switch matrix)
    measurement_noise:
      sigma_omega: 0.5
      sigma_current: 0.05
      unit: rad/s, A; Gaussian, iid
    seed:
      sensor_noise: numpy.random.default_rng(2200)
    sampling: speed_rad_s and current_a at time_s[k] are means over (time_s[k-1], time_s[k]] (encoder
      count, averaging DAQ); current_a is the DC supply current; row 0 is the motor at rest
    sha256: 5ad19546304d62ee00ce695296e41dca790942d5d64262ed1999ed69a96dee89
  motor_spinup_b_d050.csv:
    kind: motor
    motor: b
    generator: uavuq_bayes.physics.powertrain.simulate_powertrain, mode switching (uavuq_bayes.datagen.motor)
    versions:
      uavuq_bayes: 0.1.0
      jax: 0.10.2
      numpy: 2.4.6
    integration:
      method: Heun (RK2), ESC square waves averaged exactly over each step
      dt_s: 3.125e-06
      f_st_hz: 16000.0
    inputs:
      duty: 0.5
      supply_voltage_v: 14.8
      duration_s: 0.5
      start: motor at rest, duty stepped at t = 0, rotor commutation
    true_parameters:
      B: 8.0e-05
      J: 3.0e-05
      R_s: 0.078
      L_M: 8.6e-05
      k_e: 0.0259
    other_parameters:
      pole_pairs: 14
      C_q: 5.33040556436997e-09
      propeller: PropellerParams() defaults
      esc: ESCParams() defaults (healthy switch matrix)
    measurement_noise:
      sigma_omega: 0.5
      sigma_current: 0.05
      unit: rad/s, A; Gaussian, iid
    seed:
      sensor_noise: numpy.random.default_rng(2201)
    sampling: speed_rad_s and current_a at time_s[k] are means over (time_s[k-1], time_s[k]] (encoder
      count, averaging DAQ); current_a is the DC supply current; row 0 is the motor at rest
    sha256: 85a407c987b970938d993a82fb6797a705c918edd15ac84758f13470e2ea8bc9
  motor_spinup_b_d075.csv:
    kind: motor
    motor: b
    generator: uavuq_bayes.physics.powertrain.simulate_powertrain, mode switching (uavuq_bayes.datagen.motor)
    versions:
      uavuq_bayes: 0.1.0
      jax: 0.10.2
      numpy: 2.4.6
    integration:
      method: Heun (RK2), ESC square waves averaged exactly over each step
      dt_s: 3.125e-06
      f_st_hz: 16000.0
    inputs:
      duty: 0.75
      supply_voltage_v: 14.8
      duration_s: 0.5
      start: motor at rest, duty stepped at t = 0, rotor commutation
    true_parameters:
      B: 8.0e-05
      J: 3.0e-05
      R_s: 0.078
      L_M: 8.6e-05
      k_e: 0.0259
    other_parameters:
      pole_pairs: 14
      C_q: 5.33040556436997e-09
      propeller: PropellerParams() defaults
      esc: ESCParams() defaults (healthy switch matrix)
    measurement_noise:
      sigma_omega: 0.5
      sigma_current: 0.05
      unit: rad/s, A; Gaussian, iid
    seed:
      sensor_noise: numpy.random.default_rng(2202)
    sampling: speed_rad_s and current_a at time_s[k] are means over (time_s[k-1], time_s[k]] (encoder
      count, averaging DAQ); current_a is the DC supply current; row 0 is the motor at rest
    sha256: 6d3d4c001fce500652665bd73471b72258f9e4278ef4e62b4ff338e244651833
  motor_spinup_b_d100.csv:
    kind: motor
    motor: b
    generator: uavuq_bayes.physics.powertrain.simulate_powertrain, mode switching (uavuq_bayes.datagen.motor)
    versions:
      uavuq_bayes: 0.1.0
      jax: 0.10.2
      numpy: 2.4.6
    integration:
      method: Heun (RK2), ESC square waves averaged exactly over each step
      dt_s: 3.125e-06
      f_st_hz: 16000.0
    inputs:
      duty: 1.0
      supply_voltage_v: 14.8
      duration_s: 0.5
      start: motor at rest, duty stepped at t = 0, rotor commutation
    true_parameters:
      B: 8.0e-05
      J: 3.0e-05
      R_s: 0.078
      L_M: 8.6e-05
      k_e: 0.0259
    other_parameters:
      pole_pairs: 14
      C_q: 5.33040556436997e-09
      propeller: PropellerParams() defaults
      esc: ESCParams() defaults (healthy switch matrix)
    measurement_noise:
      sigma_omega: 0.5
      sigma_current: 0.05
      unit: rad/s, A; Gaussian, iid
    seed:
      sensor_noise: numpy.random.default_rng(2203)
    sampling: speed_rad_s and current_a at time_s[k] are means over (time_s[k-1], time_s[k]] (encoder
      count, averaging DAQ); current_a is the DC supply current; row 0 is the motor at rest
    sha256: 2241d80093059c803207f4971a6e2035715c2f6ad6bf14139b1337afa5004ada
