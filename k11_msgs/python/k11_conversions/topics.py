"""Topic and service names of the K11 graph and the QoS of each stream."""
from rclpy.qos import (QoSDurabilityPolicy, QoSHistoryPolicy, QoSProfile,
                       QoSReliabilityPolicy)

NS = '/k11'
SENSORS = f'{NS}/sensors'
WHEEL_CMD = f'{NS}/wheel_cmd'
GROUND_TRUTH = f'{NS}/ground_truth'
VEHICLE_STATE = f'{NS}/vehicle_state'
MISSION_GOALS = f'{NS}/mission_goals'
PLAN = f'{NS}/plan'
DIAGNOSIS = f'{NS}/diagnosis'
PROGNOSIS = f'{NS}/prognosis'
MISSION_PROGRESS = f'{NS}/mission_progress'
INJECT_FAULT = f'{NS}/inject_fault'
CLEAR_FAULTS = f'{NS}/clear_faults'

# Standard-message mirrors for ecosystem tools (PlotJuggler, Foxglove).
STD_BATTERY = (f'{NS}/std/battery_a', f'{NS}/std/battery_b')
STD_IMU = f'{NS}/std/imu'
STD_NAVSAT = f'{NS}/std/navsat'
STD_MAG = f'{NS}/std/magnetic_field'
STD_JOINTS = f'{NS}/std/wheel_joints'
STD_ODOM_TRUTH = f'{NS}/std/odom_truth'
STD_ODOM_ESTIMATE = f'{NS}/std/odom'

# Streams: every sample matters (lockstep simulation, scoring), so reliable,
# keep the last 50 (2.5 s at 20 Hz) to ride out a slow subscriber.
STREAM_QOS = QoSProfile(history=QoSHistoryPolicy.KEEP_LAST, depth=50,
                        reliability=QoSReliabilityPolicy.RELIABLE,
                        durability=QoSDurabilityPolicy.VOLATILE)
# Commands: only the newest matters, but it must arrive.
COMMAND_QOS = QoSProfile(history=QoSHistoryPolicy.KEEP_LAST, depth=10,
                         reliability=QoSReliabilityPolicy.RELIABLE,
                         durability=QoSDurabilityPolicy.VOLATILE)
# Latched state: plans, goals, the latest diagnosis/prognosis — a node that
# joins late gets the current one.
LATCHED_QOS = QoSProfile(history=QoSHistoryPolicy.KEEP_LAST, depth=1,
                         reliability=QoSReliabilityPolicy.RELIABLE,
                         durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
# Mirrors for visualisation tools: best effort, like sensor_msgs drivers.
MIRROR_QOS = QoSProfile(history=QoSHistoryPolicy.KEEP_LAST, depth=10,
                        reliability=QoSReliabilityPolicy.BEST_EFFORT,
                        durability=QoSDurabilityPolicy.VOLATILE)
# /clock: reliable so a lockstep run never loses a tick; the rclpy time source
# subscribes best effort and matches.
CLOCK_QOS = QoSProfile(history=QoSHistoryPolicy.KEEP_LAST, depth=10,
                       reliability=QoSReliabilityPolicy.RELIABLE)
