"""K11 PDM testbed core library (ROS-free).

Modules:
    faults         the fault catalogue (stable fault ids, units, ranges)
    types          plain data types mirroring k11_msgs (SensorReading, ...)
    sensor_faults  sensor fault substitution shared by simulator and bridge
    rover          the rover physics model, simulator, batch simulator, scenarios
    lc             locomotion control: pose estimator, paper controllers, waypoint following
    mission        missions (waypoints, rewards), exact shortest tours
    report         run records (reproducible .npz), summaries, the mission picture
    sync           the graph's sync point: block bookkeeping for the simulator and participants
    command_safety wheel-command safety (refusal, clamp, ramp, watchdog) for simulator and bridge
    timing         decimation of sampled streams on a fixed time grid
"""
