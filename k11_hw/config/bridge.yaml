# k11_hw bridge_node parameters (ROS 2 params file). Every key is checked: an unknown
# key fails the node's start. Units are SI and in the names.
k11_hw_bridge:
  ros__parameters:
    # CAN bus (python-can). The rover: SocketCAN can0 at 500 kbit/s (dbc/k11.dbc).
    interface: socketcan
    channel: can0
    bitrate: 500000
    dbc_path: ''                  # '' = installed share/k11_hw/dbc/k11.dbc
    # Streams
    sample_rate_hz: 20.0          # /k11/sensors (the paper's sensors step by 0.05 s)
    command_rate_hz: 20.0         # set-point refresh to the motor controllers
    diagnostics_rate_hz: 1.0
    mirror_rate_hz: 5.0           # sensor_msgs mirrors on /k11/std/* (0 = off)
    encoder_counts_per_rev: 0.0   # JointState mirror; 0 = RoverParameters.default() value
    # Freshness: a source silent longer than its timeout -> its fields NaN + WARN
    bms_timeout_s: 0.25           # 5 periods of the 50 ms BMS frames
    daq_timeout_s: 0.25
    mc_timeout_s: 0.25
    phone_timeout_s: 0.5          # Wi-Fi/UDP is jumpier than CAN
    # Phone UDP (PHONE_UDP.md)
    phone_enabled: true
    phone_host: 127.0.0.1
    phone_port: 47011
    phone_allow_non_loopback: false
    # Safety
    max_speed_rad_s: 8.0          # = RoverParameters.max_wheel_speed_rad_s (2.0 m/s at r = 0.2 m)
    max_accel_rad_s2: 4.0         # 0.8 m/s^2 at the wheel rim
    watchdog_timeout_s: 0.5       # no /k11/wheel_cmd for this long -> zero speed (= the
                                  # controllers' own 0.5 s command timeout, dbc/k11.dbc)
    # Bus failures
    reconnect_initial_s: 0.1      # back-off doubles per bus failure / failed reopen ...
    reconnect_max_s: 5.0          # ... up to this
    reconnect_reset_after_s: 10.0 # ... and falls back to initial only after this long healthy
    tx_failures_for_bus_off: 3
    shed_frames_older_than_s: 0.5
    record_path: ''               # e.g. /tmp/k11_can.log (candump -L) or .asc
    # Fault injection (paper 3.3.3, 3.3.4, 3.3.6): off unless explicitly enabled
    allow_fault_injection: false
    autostart: true
