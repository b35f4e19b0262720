name: nominal
description: >-
  Nominal mission drive (paper 8): straight-line speed hold at 0.5 m/s from the
  calibrated mission-start SOC until battery end-of-discharge (paper: 4.54 h, 8.2 km).
seed: 1
duration_s: 18000.0
sensor_rate_hz: 20.0
cruise_speed_m_s: 0.5
parameters: {}
stop_on: [battery_eod]
faults: []
