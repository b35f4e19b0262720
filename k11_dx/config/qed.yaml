# k11_dx qed diagnoser node (`qed_node`); every parameter with its default.
k11_dx:
  ros__parameters:
    algorithm: qed
    diagnoser_name: ''            # '' = the algorithm's name ("qed")
    sync_participant: ''          # '' = the node's name; the simulator's sync_participants must list it
    input: batch                  # batch = /k11/sensors_batch; stream = /k11/sensors + /k11/wheel_cmd
    rover_parameters_file: ''     # '' = the calibrated RoverParameters
    diagnostics_period_s: 1.0
