# k11_px prognoser node (`px_node`); every parameter with its default.
k11_px:
  ros__parameters:
    prognoser_name: k11_px/ukf
    sync_participant: ''          # '' = the node's name; the simulator's sync_participants must list it
    input: batch                  # batch = /k11/sensors_batch; stream = /k11/sensors + /k11/wheel_cmd
    rover_parameters_file: ''     # '' = the calibrated RoverParameters
    diagnoser: ''                 # '' = the latest diagnosis of any diagnoser sets the priors
    method: ut                    # ut (unscented transform) or mc (Monte Carlo)
    mc_samples: 50
    seed: 1
    horizon_s: 20000.0            # s
    prediction_period_s: 300.0    # s of sensor time between periodic predictions
    publish_delay_s: 10.0         # s of sensor time from snapshot to publication (synced runs)
    whatif_samples: 3             # 1 or 3
    control_law: ''               # '' = as k11_lc decides from the diagnoses; or proportional / friction_robust
    capacity_file: ''             # '' = nominal capacity prior, nothing written
    diagnostics_period_s: 1.0
