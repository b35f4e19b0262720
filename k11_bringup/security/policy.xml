<?xml version="1.0" encoding="UTF-8"?>
<!-- The K11 graph's SROS2 policy. Generated from the topic map (tools/sros2_enclaves.py): do not edit. -->
<policy version="0.2.0">
  <enclaves>
    <enclave path="/k11/sim_lc">
      <profiles>
        <profile ns="/" node="k11_sim">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/k11/ground_truth</topic>
            <topic>/k11/mission_progress</topic>
            <topic>/k11/sensors</topic>
            <topic>/k11/sensors_batch</topic>
            <topic>/k11/std/battery_a</topic>
            <topic>/k11/std/battery_b</topic>
            <topic>/k11/std/imu</topic>
            <topic>/k11/std/magnetic_field</topic>
            <topic>/k11/std/navsat</topic>
            <topic>/k11/std/odom</topic>
            <topic>/k11/std/odom_truth</topic>
            <topic>/k11/std/wheel_joints</topic>
            <topic>/k11/sync/block</topic>
            <topic>/k11/vehicle_state</topic>
            <topic>/k11/wheel_cmd</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/k11/diagnosis</topic>
            <topic>/k11/manual_cmd</topic>
            <topic>/k11/mission_goals</topic>
            <topic>/k11/plan</topic>
            <topic>/k11/sensors</topic>
            <topic>/k11/sync/ack</topic>
            <topic>/k11/wheel_cmd</topic>
          </topics>
          <services reply="ALLOW">
            <service>/k11_sim/describe_parameters</service>
            <service>/k11_sim/get_parameter_types</service>
            <service>/k11_sim/get_parameters</service>
            <service>/k11_sim/get_type_description</service>
            <service>/k11_sim/list_parameters</service>
            <service>/k11_sim/set_parameters</service>
            <service>/k11_sim/set_parameters_atomically</service>
            <service>/k11/clear_faults</service>
            <service>/k11/inject_fault</service>
            <service>/k11/sim/pause</service>
          </services>
        </profile>
        <profile ns="/" node="k11_lc">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/k11/ground_truth</topic>
            <topic>/k11/mission_progress</topic>
            <topic>/k11/sensors</topic>
            <topic>/k11/sensors_batch</topic>
            <topic>/k11/std/battery_a</topic>
            <topic>/k11/std/battery_b</topic>
            <topic>/k11/std/imu</topic>
            <topic>/k11/std/magnetic_field</topic>
            <topic>/k11/std/navsat</topic>
            <topic>/k11/std/odom</topic>
            <topic>/k11/std/odom_truth</topic>
            <topic>/k11/std/wheel_joints</topic>
            <topic>/k11/sync/block</topic>
            <topic>/k11/vehicle_state</topic>
            <topic>/k11/wheel_cmd</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/k11/diagnosis</topic>
            <topic>/k11/manual_cmd</topic>
            <topic>/k11/mission_goals</topic>
            <topic>/k11/plan</topic>
            <topic>/k11/sensors</topic>
            <topic>/k11/sync/ack</topic>
            <topic>/k11/wheel_cmd</topic>
          </topics>
          <services reply="ALLOW">
            <service>/k11_lc/describe_parameters</service>
            <service>/k11_lc/get_parameter_types</service>
            <service>/k11_lc/get_parameters</service>
            <service>/k11_lc/get_type_description</service>
            <service>/k11_lc/list_parameters</service>
            <service>/k11_lc/set_parameters</service>
            <service>/k11_lc/set_parameters_atomically</service>
            <service>/k11/clear_faults</service>
            <service>/k11/inject_fault</service>
            <service>/k11/sim/pause</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/k11/k11_sim">
      <profiles>
        <profile ns="/" node="k11_sim">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/k11/ground_truth</topic>
            <topic>/k11/sensors</topic>
            <topic>/k11/sensors_batch</topic>
            <topic>/k11/std/battery_a</topic>
            <topic>/k11/std/battery_b</topic>
            <topic>/k11/std/imu</topic>
            <topic>/k11/std/magnetic_field</topic>
            <topic>/k11/std/navsat</topic>
            <topic>/k11/std/odom_truth</topic>
            <topic>/k11/std/wheel_joints</topic>
            <topic>/k11/sync/block</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/k11/sync/ack</topic>
            <topic>/k11/wheel_cmd</topic>
          </topics>
          <services reply="ALLOW">
            <service>/k11_sim/describe_parameters</service>
            <service>/k11_sim/get_parameter_types</service>
            <service>/k11_sim/get_parameters</service>
            <service>/k11_sim/get_type_description</service>
            <service>/k11_sim/list_parameters</service>
            <service>/k11_sim/set_parameters</service>
            <service>/k11_sim/set_parameters_atomically</service>
            <service>/k11/clear_faults</service>
            <service>/k11/inject_fault</service>
            <service>/k11/sim/pause</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/k11/k11_lc">
      <profiles>
        <profile ns="/" node="k11_lc">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
            <topic>/k11/mission_progress</topic>
            <topic>/k11/std/odom</topic>
            <topic>/k11/vehicle_state</topic>
            <topic>/k11/wheel_cmd</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/k11/diagnosis</topic>
            <topic>/k11/manual_cmd</topic>
            <topic>/k11/mission_goals</topic>
            <topic>/k11/plan</topic>
            <topic>/k11/sensors</topic>
          </topics>
          <services reply="ALLOW">
            <service>/k11_lc/describe_parameters</service>
            <service>/k11_lc/get_parameter_types</service>
            <service>/k11_lc/get_parameters</service>
            <service>/k11_lc/get_type_description</service>
            <service>/k11_lc/list_parameters</service>
            <service>/k11_lc/set_parameters</service>
            <service>/k11_lc/set_parameters_atomically</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/k11/k11_dx">
      <profiles>
        <profile ns="/" node="k11_dx">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
            <topic>/diagnostics</topic>
            <topic>/k11/diagnosis</topic>
            <topic>/k11/sync/ack</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/k11/sensors</topic>
            <topic>/k11/sensors_batch</topic>
            <topic>/k11/sync/block</topic>
            <topic>/k11/wheel_cmd</topic>
          </topics>
          <services reply="ALLOW">
            <service>/k11_dx/describe_parameters</service>
            <service>/k11_dx/get_parameter_types</service>
            <service>/k11_dx/get_parameters</service>
            <service>/k11_dx/get_type_description</service>
            <service>/k11_dx/list_parameters</service>
            <service>/k11_dx/set_parameters</service>
            <service>/k11_dx/set_parameters_atomically</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/k11/k11_dx_oracle">
      <profiles>
        <profile ns="/" node="k11_dx_oracle">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
            <topic>/k11/diagnosis</topic>
            <topic>/k11/sync/ack</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/k11/ground_truth</topic>
            <topic>/k11/sync/block</topic>
          </topics>
          <services reply="ALLOW">
            <service>/k11_dx_oracle/describe_parameters</service>
            <service>/k11_dx_oracle/get_parameter_types</service>
            <service>/k11_dx_oracle/get_parameters</service>
            <service>/k11_dx_oracle/get_type_description</service>
            <service>/k11_dx_oracle/list_parameters</service>
            <service>/k11_dx_oracle/set_parameters</service>
            <service>/k11_dx_oracle/set_parameters_atomically</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/k11/k11_px">
      <profiles>
        <profile ns="/" node="k11_px">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
            <topic>/diagnostics</topic>
            <topic>/k11/prognosis</topic>
            <topic>/k11/sync/ack</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/k11/diagnosis</topic>
            <topic>/k11/mission_goals</topic>
            <topic>/k11/mission_progress</topic>
            <topic>/k11/plan</topic>
            <topic>/k11/sensors</topic>
            <topic>/k11/sensors_batch</topic>
            <topic>/k11/std/odom</topic>
            <topic>/k11/sync/block</topic>
            <topic>/k11/wheel_cmd</topic>
          </topics>
          <services reply="ALLOW">
            <service>/k11_px/describe_parameters</service>
            <service>/k11_px/get_parameter_types</service>
            <service>/k11_px/get_parameters</service>
            <service>/k11_px/get_type_description</service>
            <service>/k11_px/list_parameters</service>
            <service>/k11_px/set_parameters</service>
            <service>/k11_px/set_parameters_atomically</service>
            <service>/k11/predict_plans</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/k11/k11_dm">
      <profiles>
        <profile ns="/" node="k11_dm">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
            <topic>/diagnostics</topic>
            <topic>/k11/plan</topic>
            <topic>/k11/sync/ack</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/k11/diagnosis</topic>
            <topic>/k11/mission_goals</topic>
            <topic>/k11/mission_progress</topic>
            <topic>/k11/prognosis</topic>
            <topic>/k11/sensors_batch</topic>
            <topic>/k11/std/odom</topic>
            <topic>/k11/sync/block</topic>
          </topics>
          <services reply="ALLOW">
            <service>/k11_dm/describe_parameters</service>
            <service>/k11_dm/get_parameter_types</service>
            <service>/k11_dm/get_parameters</service>
            <service>/k11_dm/get_type_description</service>
            <service>/k11_dm/list_parameters</service>
            <service>/k11_dm/set_parameters</service>
            <service>/k11_dm/set_parameters_atomically</service>
          </services>
          <services request="ALLOW">
            <service>/k11/predict_plans</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/k11/k11_recorder">
      <profiles>
        <profile ns="/" node="k11_mission_runner">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
            <topic>/k11/mission_goals</topic>
            <topic>/k11/plan</topic>
            <topic>/k11/sync/ack</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/k11/diagnosis</topic>
            <topic>/k11/ground_truth</topic>
            <topic>/k11/mission_progress</topic>
            <topic>/k11/plan</topic>
            <topic>/k11/prognosis</topic>
            <topic>/k11/std/odom</topic>
            <topic>/k11/sync/ack</topic>
            <topic>/k11/sync/block</topic>
          </topics>
          <services reply="ALLOW">
            <service>/k11_mission_runner/describe_parameters</service>
            <service>/k11_mission_runner/get_parameter_types</service>
            <service>/k11_mission_runner/get_parameters</service>
            <service>/k11_mission_runner/get_type_description</service>
            <service>/k11_mission_runner/list_parameters</service>
            <service>/k11_mission_runner/set_parameters</service>
            <service>/k11_mission_runner/set_parameters_atomically</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/k11/k11_bag_recorder">
      <profiles>
        <profile ns="/" node="k11_bag_recorder">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
            <topic>/k11/sync/ack</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/diagnostics</topic>
            <topic>/k11/diagnosis</topic>
            <topic>/k11/ground_truth</topic>
            <topic>/k11/mission_goals</topic>
            <topic>/k11/mission_progress</topic>
            <topic>/k11/plan</topic>
            <topic>/k11/prognosis</topic>
            <topic>/k11/sensors</topic>
            <topic>/k11/sensors_batch</topic>
            <topic>/k11/std/battery_a</topic>
            <topic>/k11/std/battery_b</topic>
            <topic>/k11/std/imu</topic>
            <topic>/k11/std/magnetic_field</topic>
            <topic>/k11/std/navsat</topic>
            <topic>/k11/std/odom</topic>
            <topic>/k11/std/odom_truth</topic>
            <topic>/k11/std/wheel_joints</topic>
            <topic>/k11/sync/ack</topic>
            <topic>/k11/sync/block</topic>
            <topic>/k11/vehicle_state</topic>
            <topic>/k11/wheel_cmd</topic>
          </topics>
          <services reply="ALLOW">
            <service>/k11_bag_recorder/describe_parameters</service>
            <service>/k11_bag_recorder/get_parameter_types</service>
            <service>/k11_bag_recorder/get_parameters</service>
            <service>/k11_bag_recorder/get_type_description</service>
            <service>/k11_bag_recorder/list_parameters</service>
            <service>/k11_bag_recorder/set_parameters</service>
            <service>/k11_bag_recorder/set_parameters_atomically</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/k11/k11_hw_bridge">
      <profiles>
        <profile ns="/" node="k11_hw_bridge">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
            <topic>/diagnostics</topic>
            <topic>/k11/sensors</topic>
            <topic>/k11/std/battery_a</topic>
            <topic>/k11/std/battery_b</topic>
            <topic>/k11/std/imu</topic>
            <topic>/k11/std/magnetic_field</topic>
            <topic>/k11/std/navsat</topic>
            <topic>/k11/std/wheel_joints</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/k11/wheel_cmd</topic>
          </topics>
          <services reply="ALLOW">
            <service>/k11_hw_bridge/describe_parameters</service>
            <service>/k11_hw_bridge/get_parameter_types</service>
            <service>/k11_hw_bridge/get_parameters</service>
            <service>/k11_hw_bridge/get_type_description</service>
            <service>/k11_hw_bridge/list_parameters</service>
            <service>/k11_hw_bridge/set_parameters</service>
            <service>/k11_hw_bridge/set_parameters_atomically</service>
            <service>/k11/clear_faults</service>
            <service>/k11/inject_fault</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/k11/k11_gs">
      <profiles>
        <profile ns="/" node="k11_gs">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
            <topic>/k11/manual_cmd</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/clock</topic>
            <topic>/k11/diagnosis</topic>
            <topic>/k11/ground_truth</topic>
            <topic>/k11/mission_goals</topic>
            <topic>/k11/mission_progress</topic>
            <topic>/k11/plan</topic>
            <topic>/k11/prognosis</topic>
            <topic>/k11/sensors</topic>
            <topic>/k11/sensors_batch</topic>
            <topic>/k11/std/odom</topic>
          </topics>
          <services reply="ALLOW">
            <service>/k11_gs/describe_parameters</service>
            <service>/k11_gs/get_parameter_types</service>
            <service>/k11_gs/get_parameters</service>
            <service>/k11_gs/get_type_description</service>
            <service>/k11_gs/list_parameters</service>
            <service>/k11_gs/set_parameters</service>
            <service>/k11_gs/set_parameters_atomically</service>
          </services>
          <services request="ALLOW">
            <service>/k11/clear_faults</service>
            <service>/k11/inject_fault</service>
            <service>/k11/sim/pause</service>
          </services>
        </profile>
      </profiles>
    </enclave>
  </enclaves>
</policy>
