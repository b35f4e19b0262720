"""Topic and service names of the K11 graph and the QoS of each stream."""
from rclpy.qos import QoSDurabilityPolicy, QoSHistoryPolicy, QoSProfile, QoSReliabilityPolicy

# The names are the topic map's (k11_conversions.topic_map, ROS-free): one home.
from .topic_map import (  # noqa: E402,F401 (re-exported: the nodes name topics from here)
    CLEAR_FAULTS,
    DIAGNOSIS,
    GROUND_TRUTH,
    INJECT_FAULT,
    MANUAL_CMD,
    MISSION_GOALS,
    MISSION_PROGRESS,
    NS,
    PLAN,
    PROGNOSIS,
    SENSORS,
    SENSORS_BATCH,
    SIM_PAUSE,
    STD_ODOM_ESTIMATE,
    STD_ODOM_TRUTH,
    SYNC_ACK,
    SYNC_BLOCK,
    VEHICLE_STATE,
    WHEEL_CMD,
)

# Standard-message mirrors for ecosystem tools (PlotJuggler, Foxglove).
STD_BATTERY = (f'{NS}/std/battery_a', f'{NS}/std/battery_b')
STD_IMU = f'{NS}/std/imu'
STD_NAVSAT = f'{NS}/std/navsat'
STD_MAG = f'{NS}/std/magnetic_field'
STD_JOINTS = f'{NS}/std/wheel_joints'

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
# Latched streams whose writer may publish several messages within one sync block
# (a diagnoser: each change of its diagnosis): a KEEP_LAST 1 writer may replace a
# sample before every reliable reader has it, and the sync point counts every one,
# so the writer keeps 100. A late joiner then gets up to the last 100, in order.
LATCHED_HISTORY_QOS = QoSProfile(history=QoSHistoryPolicy.KEEP_LAST, depth=100,
                                 reliability=QoSReliabilityPolicy.RELIABLE,
                                 durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
# Mirrors for visualisation tools: best effort, like sensor_msgs drivers.
MIRROR_QOS = QoSProfile(history=QoSHistoryPolicy.KEEP_LAST, depth=10,
                        reliability=QoSReliabilityPolicy.BEST_EFFORT,
                        durability=QoSDurabilityPolicy.VOLATILE)
# Decimated mirrors a recorder must not miss (the estimate's odometry at 1 Hz):
# reliable writers, which best-effort readers (tools) still match.
MIRROR_RELIABLE_QOS = QoSProfile(history=QoSHistoryPolicy.KEEP_LAST, depth=10,
                                 reliability=QoSReliabilityPolicy.RELIABLE,
                                 durability=QoSDurabilityPolicy.VOLATILE)
# /clock: reliable so a lockstep run never loses a tick; the rclpy time source
# subscribes best effort and matches.
CLOCK_QOS = QoSProfile(history=QoSHistoryPolicy.KEEP_LAST, depth=10,
                       reliability=QoSReliabilityPolicy.RELIABLE)
# Readers of latched topics inside a synced run: the writer keeps its last
# one for late joiners, but a reader must not lose one while it is busy (the
# sync point counts every message), so it keeps more history.
LATCHED_READER_QOS = QoSProfile(history=QoSHistoryPolicy.KEEP_LAST, depth=100,
                                reliability=QoSReliabilityPolicy.RELIABLE,
                                durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
# Sync point: blocks are latched (a participant that starts late gets the
# current one); each participant's last ack is latched too, so an ack sent
# before the simulator matched still arrives. Deep readers, as above.
SYNC_QOS = QoSProfile(history=QoSHistoryPolicy.KEEP_LAST, depth=1,
                      reliability=QoSReliabilityPolicy.RELIABLE,
                      durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
SYNC_READER_QOS = QoSProfile(history=QoSHistoryPolicy.KEEP_LAST, depth=100,
                             reliability=QoSReliabilityPolicy.RELIABLE,
                             durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
# Batched sensors: one message per block (1 s); keep a few blocks.
BATCH_QOS = QoSProfile(history=QoSHistoryPolicy.KEEP_LAST, depth=10,
                       reliability=QoSReliabilityPolicy.RELIABLE,
                       durability=QoSDurabilityPolicy.VOLATILE)
