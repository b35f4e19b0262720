# k11_sim parameters (see k11_sim/README.md for every parameter).
k11_sim:
  ros__parameters:
    seed: 1
    sensor_rate_hz: 20.0          # Hz; the paper's reported times step by 0.05 s
    time_mode: lockstep           # blocks | lockstep | realtime | scaled
    time_scale: 10.0              # sim s per wall s in scaled mode
    lockstep_timeout_s: 0.5       # wall s to wait for the controller's command
    command_timeout_s: 0.5        # sim s a command is held (motor controllers' CAN timeout)
    max_wheel_accel_rad_s2: 4.0
    scenario_file: ""             # "" = nominal
    rover_parameters_file: ""     # "" = calibrated defaults
    initial_soc: -1.0             # -1 = from the scenario
    duration_s: 0.0               # 0 = the scenario's, or never stop
    publish_clock: true
    truth_rate_hz: 20.0
    mirror_rate_hz: 5.0
