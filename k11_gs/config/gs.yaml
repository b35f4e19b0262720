# k11_gs gs_node's parameters (their descriptions: k11_gs/README.md, or
# `ros2 param describe /k11_gs NAME`).
k11_gs:
  ros__parameters:
    host: 127.0.0.1
    port: 8011
    allow_remote: false
    push_hz: 10.0
    sensor_stream: false
    stale_after_s: 3.0
    max_manual_speed_m_s: 0.25
    max_manual_turn_rad_s: 0.3
    deadman_timeout_s: 0.3
