"""The topic map of k11_msgs/README.md as data, ROS-free: who publishes and who reads what.

One row per **role** of the graph (:data:`ROLES`): the node name it runs under by default,
the topics it publishes and subscribes to, and the services it serves and calls. Two
things are made from it, so they cannot drift apart:

* the runner's watch for strangers (``k11_runner.watch``): a node publishing on a topic
  the run reads (:data:`RUN_READS`) that its role does not publish is a stranger;
* the SROS2 permissions of each node (``tools/sros2_enclaves.py`` writes
  ``k11_bringup/security/``): a node may publish and subscribe exactly what its row says.

A row is the union over the node's modes (e.g. the controller subscribes ``/k11/sensors``
when it runs on its own, not inside the simulator's process). The names equal
:mod:`k11_conversions.topics` (a test holds them so) and every node of a run publishes and
subscribes within its row (a graph test looks at a real run).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, FrozenSet, Sequence, Tuple

NS = '/k11'
CLOCK = '/clock'
DIAGNOSTICS = '/diagnostics'
SENSORS = f'{NS}/sensors'
SENSORS_BATCH = f'{NS}/sensors_batch'
WHEEL_CMD = f'{NS}/wheel_cmd'
GROUND_TRUTH = f'{NS}/ground_truth'
VEHICLE_STATE = f'{NS}/vehicle_state'
MISSION_GOALS = f'{NS}/mission_goals'
PLAN = f'{NS}/plan'
DIAGNOSIS = f'{NS}/diagnosis'
PROGNOSIS = f'{NS}/prognosis'
MISSION_PROGRESS = f'{NS}/mission_progress'
SYNC_BLOCK = f'{NS}/sync/block'
SYNC_ACK = f'{NS}/sync/ack'
STD_ODOM_ESTIMATE = f'{NS}/std/odom'
STD_MIRRORS = (f'{NS}/std/battery_a', f'{NS}/std/battery_b', f'{NS}/std/imu',
               f'{NS}/std/navsat', f'{NS}/std/magnetic_field', f'{NS}/std/wheel_joints')
STD_ODOM_TRUTH = f'{NS}/std/odom_truth'
INJECT_FAULT = f'{NS}/inject_fault'
CLEAR_FAULTS = f'{NS}/clear_faults'
PREDICT_PLANS = f'{NS}/predict_plans'
MANUAL_CMD = f'{NS}/manual_cmd'
SIM_PAUSE = f'{NS}/sim/pause'

SYNC_INPUTS = (SYNC_BLOCK,)
"""What every sync participant subscribes to besides its inputs."""


@dataclass(frozen=True)
class RoleTopics:
    """One role of the graph: its default node name, what it publishes and subscribes to,
    the services it serves and calls."""
    role: str
    node: str
    publishes: Tuple[str, ...]
    subscribes: Tuple[str, ...]
    serves: Tuple[str, ...] = ()
    calls: Tuple[str, ...] = ()
    what: str = ''


_ROWS = (
    RoleTopics('sim', 'k11_sim',
               (CLOCK, SENSORS, SENSORS_BATCH, SYNC_BLOCK, GROUND_TRUTH, *STD_MIRRORS,
                STD_ODOM_TRUTH),
               (WHEEL_CMD, SYNC_ACK), (INJECT_FAULT, CLEAR_FAULTS, SIM_PAUSE),
               what='the simulator'),
    RoleTopics('lc', 'k11_lc',
               (WHEEL_CMD, VEHICLE_STATE, STD_ODOM_ESTIMATE, MISSION_PROGRESS),
               (SENSORS, PLAN, DIAGNOSIS, MISSION_GOALS, CLOCK, MANUAL_CMD),
               what='the locomotion controller'),
    RoleTopics('dx', 'k11_dx', (DIAGNOSIS, DIAGNOSTICS, SYNC_ACK),
               (SENSORS, SENSORS_BATCH, WHEEL_CMD, CLOCK, *SYNC_INPUTS),
               what='a diagnoser'),
    RoleTopics('oracle', 'k11_dx_oracle', (DIAGNOSIS, SYNC_ACK),
               (GROUND_TRUTH, CLOCK, *SYNC_INPUTS), what='the oracle diagnoser'),
    RoleTopics('px', 'k11_px', (PROGNOSIS, DIAGNOSTICS, SYNC_ACK),
               (SENSORS, SENSORS_BATCH, WHEEL_CMD, DIAGNOSIS, PLAN, MISSION_GOALS,
                MISSION_PROGRESS, STD_ODOM_ESTIMATE, CLOCK, *SYNC_INPUTS),
               (PREDICT_PLANS,), what='the prognoser'),
    RoleTopics('dm', 'k11_dm', (PLAN, DIAGNOSTICS, SYNC_ACK),
               (MISSION_GOALS, DIAGNOSIS, PROGNOSIS, MISSION_PROGRESS, STD_ODOM_ESTIMATE,
                SENSORS_BATCH, CLOCK, *SYNC_INPUTS),
               calls=(PREDICT_PLANS,), what='the decision maker'),
    RoleTopics('recorder', 'k11_mission_runner', (MISSION_GOALS, PLAN, SYNC_ACK),
               (GROUND_TRUTH, STD_ODOM_ESTIMATE, MISSION_PROGRESS, DIAGNOSIS, PROGNOSIS,
                PLAN, SYNC_ACK, *SYNC_INPUTS),
               what="the mission runner's recorder"),
    RoleTopics('bag_recorder', 'k11_bag_recorder', (SYNC_ACK,),
               (CLOCK, SENSORS, SENSORS_BATCH, WHEEL_CMD, GROUND_TRUTH, VEHICLE_STATE,
                MISSION_GOALS, PLAN, DIAGNOSIS, PROGNOSIS, MISSION_PROGRESS, SYNC_BLOCK,
                SYNC_ACK, DIAGNOSTICS, STD_ODOM_ESTIMATE, *STD_MIRRORS, STD_ODOM_TRUTH),
               what='the bag recorder'),
    RoleTopics('bridge', 'k11_hw_bridge', (SENSORS, DIAGNOSTICS, *STD_MIRRORS),
               (WHEEL_CMD,), (INJECT_FAULT, CLEAR_FAULTS), what="the real rover's CAN bridge"),
    RoleTopics('gs', 'k11_gs', (MANUAL_CMD,),
               (CLOCK, SENSORS, SENSORS_BATCH, GROUND_TRUTH, STD_ODOM_ESTIMATE, MISSION_GOALS,
                PLAN, DIAGNOSIS, PROGNOSIS, MISSION_PROGRESS),
               calls=(INJECT_FAULT, CLEAR_FAULTS, SIM_PAUSE), what='the ground station'),
)
ROLES: Dict[str, RoleTopics] = {row.role: row for row in _ROWS}
"""role -> its row of the topic map."""

RUN_READS: FrozenSet[str] = frozenset(
    (CLOCK, SENSORS, SENSORS_BATCH, SYNC_BLOCK, SYNC_ACK, WHEEL_CMD, GROUND_TRUTH,
     VEHICLE_STATE, MISSION_GOALS, PLAN, DIAGNOSIS, PROGNOSIS, MISSION_PROGRESS,
     STD_ODOM_ESTIMATE, MANUAL_CMD))
"""The topics a simulated run reads (some node of the run subscribes to each): a publisher
on one of them can change the run. ``/diagnostics`` and the ``/k11/std/`` mirrors other
than the estimate are for tools only."""


def publishers_of(topic: str) -> Tuple[str, ...]:
    """The roles that publish ``topic``."""
    return tuple(row.role for row in _ROWS if topic in row.publishes)


def every_topic() -> Tuple[str, ...]:
    """Every topic of the map, sorted."""
    out = set()
    for row in _ROWS:
        out.update(row.publishes)
        out.update(row.subscribes)
    return tuple(sorted(out))


__all__: Sequence[str] = ('RoleTopics', 'ROLES', 'RUN_READS', 'publishers_of', 'every_topic')
