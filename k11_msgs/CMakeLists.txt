cmake_minimum_required(VERSION 3.8)
project(k11_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Sensors.msg"
  "msg/WheelCommand.msg"
  "msg/VehicleState.msg"
  "msg/Waypoint.msg"
  "msg/WaypointList.msg"
  "msg/FaultCandidate.msg"
  "msg/Diagnosis.msg"
  "msg/EolPrediction.msg"
  "msg/Prognosis.msg"
  "msg/ActiveFault.msg"
  "msg/EolEvent.msg"
  "msg/GroundTruth.msg"
  "msg/MissionProgress.msg"
  "msg/SensorsBatch.msg"
  "msg/SyncBlock.msg"
  "msg/SyncAck.msg"
  "msg/PlanOutcome.msg"
  "srv/PredictPlans.srv"
  "srv/InjectFault.srv"
  "srv/ClearFaults.srv"
  DEPENDENCIES builtin_interfaces std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
