# Issue 25: the false-alarm rate of our diagnosers from 100 nominal hours, with an
# interval. 100 nominal runs of 1 h (the simulator's noise seed drawn per run), the bare
# graph (the runner's shortest tour at the cruise speed) with QED alone; the controller
# acts on no diagnosis, so a false alarm changes nothing downstream. Every node is ours:
# the pairs run in process (engine auto, the same records as the graph).
#   ./k11 campaign k11_dx/docs/false_alarms/nominal_100h.yaml \
#       --store runs/fa.duckdb --work runs/fa --ray --workers 2
#   ./k11 campaign k11_dx/docs/false_alarms/nominal_100h.yaml \
#       --store runs/fa.duckdb --report k11_dx/docs/false_alarms/report.md
name: nominal_100h_qed
description: QED on 100 nominal hours (100 runs of 1 h), for its false-alarm rate per hour.
seed: 25
scenarios: 100
mission: default
generator:
  duration_s: 3600.0
  nominal_share: 1.0
  double_share: 0.0
  progressive_share: 0.0
  onset: {distribution: uniform, range_s: [60.0, 600.0]}
  second_onset_after_s: [0.0, 300.0]
  growth_time_s: [60.0, 600.0]
  modes:
    parasitic_load: {}
  scenario:
    sensor_rate_hz: 20.0
    cruise_speed_m_s: 0.5
configurations:
  - {name: qed, dx: qed, px: none, dm: none, lc_diagnosers: none}
run:
  wall_timeout_s: 1800.0
  hang_timeout_s: 60.0
