# The default graph of `./k11 mission`: the simulator and the locomotion
# controller in one process (k11_sim sim_lc, sync blocks of 1 s), the runner's
# recorder joining through the sync point. ROS 2's YAML launch format: on a
# system Jazzy, `ros2 launch tools/graphs/reference.launch.yaml` starts the same
# processes (the runner's recorder is then yours to provide). Here,
# `./k11 mission --graph FILE` reads it (tools/k11_graph.py, the subset used).
#
# Arguments the runner sets from its options (--scenario, --max-sim-time,
# --controller, ...). `sync_participants` lists every process the simulator
# waits for at each block: the runner adds its recorder and the DX/PX/DM
# processes it starts with --dx/--px/--dm.
launch:
- arg: {name: scenario_file, default: "$(find-pkg-share k11_core)/scenarios/nominal.yaml",
        description: "scenario YAML (initial SOC, duration, faults)"}
- arg: {name: max_sim_time, default: "30000.0", description: "stop stepping at this simulated time, s"}
- arg: {name: controller, default: auto, description: "locomotion control law: auto | proportional | friction_robust"}
- arg: {name: truth_rate_hz, default: "1.0", description: "rate of /k11/ground_truth, Hz"}
- arg: {name: sync_participants, default: "k11_recorder",
        description: "comma-separated names the simulator waits for at each block"}
- node:
    pkg: k11_sim
    exec: sim_lc
    output: screen
    param:
    - {from: "$(find-pkg-share k11_sim)/config/sim_lc.yaml"}
    # Two nodes share this process: each parameter is aimed at one of them by
    # name, and none of these is also in sim_lc.yaml (no order dependence).
    ros_args: >-
      -p k11_sim:scenario_file:=$(var scenario_file)
      -p k11_sim:duration_s:=$(var max_sim_time)
      -p k11_sim:truth_rate_hz:=$(var truth_rate_hz)
      -p k11_sim:sync_participants:=$(var sync_participants)
      -p k11_lc:controller:=$(var controller)
