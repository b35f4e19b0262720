name: cell_voltage_bias
description: >-
  Voltage sensor fault (paper 8.3): +0.5 V bias on the cell 1 voltage sensor, abrupt at
  50 s. A sensor fault only: the truth (and the EOD) is the nominal one.
seed: 1
duration_s: 18000.0
sensor_rate_hz: 20.0
cruise_speed_m_s: 0.5
parameters: {}
stop_on: [battery_eod]
faults:
  - fault_id: sensor_bias:cell_voltage_01
    magnitude: 0.5
    onset_time_s: 50.0
    progression: abrupt
