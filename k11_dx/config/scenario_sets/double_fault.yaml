# The paper's double fault: a parasitic load together with a faulty bus-current sensor.
name: double_fault
description: >-
  Parasitic load with a bus-current sensor fault: at once and masking (a -0.1 A bias
  hides the extra 0.1 A in the bus current), and staggered (a gain error 40 s later).
defaults: {seed: 1, duration_s: 200.0}
scenarios:
  - name: parasitic_and_bus_bias_masking
    faults:
      - {fault_id: parasitic_load, magnitude: 0.1, onset_time_s: 50.0}
      - {fault_id: "sensor_bias:bus_current", magnitude: -0.1, onset_time_s: 50.0}
  - name: parasitic_then_bus_scale
    seed: 5
    faults:
      - {fault_id: parasitic_load, magnitude: 0.2, onset_time_s: 50.0}
      - {fault_id: "sensor_scale:bus_current", magnitude: 1.1, onset_time_s: 90.0}
