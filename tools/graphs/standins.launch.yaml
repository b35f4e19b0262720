# The reference graph plus stand-in DX, PX and DM processes that take what the
# real ones will (the sensor batches; plan, diagnosis, prognosis, progress)
# and answer the sync point, but do no reasoning: the benchmark's second
# configuration (k11_lc/benchmarks/bench_graph.py). `workspace` is the
# repository root (the runner sets it).
launch:
- arg: {name: scenario_file, default: "$(find-pkg-share k11_core)/scenarios/nominal.yaml"}
- arg: {name: max_sim_time, default: "30000.0"}
- arg: {name: controller, default: auto}
- arg: {name: truth_rate_hz, default: "1.0"}
- arg: {name: sync_participants, default: "k11_recorder,k11_dx,k11_px,k11_dm"}
- arg: {name: workspace, default: "."}
- node:
    pkg: k11_sim
    exec: sim_lc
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
- executable:
    name: k11_dx
    cmd: "python3 $(var workspace)/k11_lc/benchmarks/standin_node.py --role dx"
- executable:
    name: k11_px
    cmd: "python3 $(var workspace)/k11_lc/benchmarks/standin_node.py --role px"
- executable:
    name: k11_dm
    cmd: "python3 $(var workspace)/k11_lc/benchmarks/standin_node.py --role dm"
