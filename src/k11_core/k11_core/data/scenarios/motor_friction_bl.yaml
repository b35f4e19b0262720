name: motor_friction_bl
description: >-
  Back-left motor friction fault (paper 8.2): friction factor x10 (the axle torque at
  0.5 m/s ten times the healthy one, the added part partly Coulomb: fault catalogue),
  abrupt at 50 s. With the proportional LC at 0.5 m/s the BL winding passes 70 degC about 1423 s
  after the fault (paper); the scenario runs until that or the battery EOD.
seed: 1
duration_s: 18000.0
sensor_rate_hz: 20.0
cruise_speed_m_s: 0.5
parameters: {}
stop_on: [battery_eod, winding_overtemp]
faults:
  - fault_id: motor_friction:BL
    magnitude: 10.0
    onset_time_s: 50.0
    progression: abrupt
