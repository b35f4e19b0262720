# Every catalogue mode on other wheels, cells and channels than the paper's, other
# magnitudes and onsets, progressive growth, and nominal runs of several seeds. No
# diagnoser may be tuned on it: it is how a diagnoser is judged on the unseen.
name: broad
description: >-
  Each fault mode of k11_core.faults once or more (targets, sizes, onsets and
  progressions the paper set does not use), plus four nominal runs.
defaults: {seed: 11, duration_s: 200.0}
scenarios:
  - {name: nominal_seed_2, seed: 2, faults: []}
  - {name: nominal_seed_3, seed: 3, faults: []}
  - {name: nominal_seed_7, seed: 7, faults: []}
  - {name: nominal_seed_13, seed: 13, cruise_speed_m_s: 0.3, faults: []}
  - name: parasitic_load_0p3_at_80
    faults: [{fault_id: parasitic_load, magnitude: 0.3, onset_time_s: 80.0}]
  - name: parasitic_load_progressive
    seed: 12
    faults: [{fault_id: parasitic_load, magnitude: 0.5, onset_time_s: 40.0,
              progression: progressive, growth_rate_per_s: 0.005}]
  - name: parasitic_resistance_40ohm
    faults: [{fault_id: parasitic_resistance, magnitude: 40.0, onset_time_s: 70.0}]
  - name: capacity_fade_cell_17
    faults: [{fault_id: "capacity_fade:cell_17", magnitude: 0.25, onset_time_s: 0.0}]
  - name: pack_capacity_fade
    seed: 14
    faults: [{fault_id: pack_capacity_fade, magnitude: 0.15, onset_time_s: 0.0}]
  - name: charge_depletion_40pct
    faults: [{fault_id: charge_depletion, magnitude: 0.4, onset_time_s: 0.0}]
  - name: motor_driver_degradation_fr
    faults: [{fault_id: "motor_driver_degradation:FR", magnitude: 0.7, onset_time_s: 60.0}]
  - name: motor_controller_disabled_br
    faults: [{fault_id: "motor_controller_disabled:BR", onset_time_s: 90.0}]
  - name: motor_controller_zero_command_fl
    faults: [{fault_id: "motor_controller_zero_command:FL", onset_time_s: 75.0}]
  - name: motor_friction_fr_x3
    faults: [{fault_id: "motor_friction:FR", magnitude: 3.0, onset_time_s: 65.0}]
  - name: motor_friction_bl_progressive
    seed: 15
    faults: [{fault_id: "motor_friction:BL", magnitude: 8.0, onset_time_s: 30.0,
              progression: progressive, growth_rate_per_s: 0.1}]
  - name: sensor_bias_cell_voltage_20
    faults: [{fault_id: "sensor_bias:cell_voltage_20", magnitude: -0.2, onset_time_s: 100.0}]
  - name: sensor_bias_wheel_speed_br
    faults: [{fault_id: "sensor_bias:wheel_speed_BR", magnitude: 0.3, onset_time_s: 55.0}]
  - name: sensor_drift_motor_current_bl
    faults: [{fault_id: "sensor_drift:motor_current_BL", magnitude: 0.01, onset_time_s: 45.0}]
  - name: sensor_scale_motor_temperature_fl
    faults: [{fault_id: "sensor_scale:motor_temperature_FL", magnitude: 1.15,
              onset_time_s: 60.0}]
  - name: sensor_stuck_gyro_z
    faults: [{fault_id: "sensor_stuck:gyro_z", onset_time_s: 85.0}]
  - name: sensor_dropout_cell_voltage_09
    faults: [{fault_id: "sensor_dropout:cell_voltage_09", onset_time_s: 50.0}]
