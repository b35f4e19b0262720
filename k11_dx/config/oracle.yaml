# k11_dx oracle_node parameters: the ground-truth oracle diagnoser (scoring and
# LC/PX/DM evaluation only). The mission runner starts it with
# --oracle-diagnosis DELAY_S (node name k11_dx_oracle, delay_s from the option).
k11_dx_oracle:
  ros__parameters:
    use_sim_time: true
    delay_s: 0.0        # s after each onset
    sync: true          # a participant of the sync point under the node's name
