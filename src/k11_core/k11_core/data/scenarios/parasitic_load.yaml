name: parasitic_load
description: >-
  Battery parasitic load fault (paper 8.1): 0.1 A drawn from the bus, abrupt at 50 s.
  Paper: EOD 3.83 h (6.9 km) instead of 4.54 h.
seed: 1
duration_s: 18000.0
sensor_rate_hz: 20.0
cruise_speed_m_s: 0.5
parameters: {}
stop_on: [battery_eod]
faults:
  - fault_id: parasitic_load
    magnitude: 0.1
    onset_time_s: 50.0
    progression: abrupt
