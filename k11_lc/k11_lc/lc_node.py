"""k11_lc: the locomotion controller on the graph (paper §5-6).

A thin node over ``k11_core.lc.LocomotionController``: every /k11/sensors
message goes through the core's ``step`` (pose estimation from sensors only,
waypoint following, proportional or friction-robust control); the wheel command
is published stamped with the sensor sample it answers (the simulator's
lockstep mode waits for exactly that). Plans come from /k11/plan, the friction
diagnosis from /k11/diagnosis. No estimation or control logic here.

In the simulator's process (``k11_sim sim_lc``) the same node is handed each
sample directly (``on_reading``) and returns the command, as rclcpp's
intra-process delivery would; it then does not subscribe /k11/sensors, and
publishes its streams only while someone subscribes to them.
"""
import math

import numpy as np
from k11_conversions import topics
from k11_conversions.convert import msg_to_sensors, seconds_to_time, wheel_command_msg
from k11_conversions.mirrors import odometry_msg
from k11_conversions.node_main import quiet_publisher, quiet_subscription, run_node
from k11_conversions.params import Param, ParameterError, declare_parameters
from k11_core.rover import load_rover_parameters
from k11_core.lc import (FollowerParams, LocomotionController, PlanWaypoint,
                         friction_multipliers_from_candidates)
from k11_core.timing import PeriodicGate
from k11_msgs.msg import (Diagnosis, MissionProgress, Sensors, VehicleState, WaypointList,
                          WheelCommand)
from nav_msgs.msg import Odometry
from rclpy.node import Node

PARAMETERS = (
    Param('controller', 'auto', "Control law: 'auto' = friction-robust differential speed "
          "(eqs. 52-57) when a friction fault is identified, else proportional (eqs. 46-51); "
          "'proportional' = always eqs. 46-51", choices=('auto', 'proportional')),
    Param('arrival_radius_m', 2.0, 'A waypoint is reached within this distance, m',
          (0.1, 100.0)),
    Param('heading_gain_m_s_per_rad', 0.3, 'P_theta of eqs. 46-47, m/s per rad', (0.0, 10.0)),
    Param('stale_timeout_s', 1.0, 'No usable Sensors message for this long -> zero command, s',
          (0.05, 60.0)),
    Param('rover_parameters_file', '', 'YAML of RoverParameters overrides (wheel radius, '
          'speed limit, GPS origin, nominal friction); empty = defaults'),
    Param('diagnoser', '', "Use only Diagnosis messages from this diagnoser; '' = any"),
    Param('progress_period_s', 1.0, 'Period of /k11/mission_progress besides reached events, s',
          (0.05, 60.0)),
    Param('odometry_period_s', 0.0, 'Period of the /k11/std/odom mirror, s; 0 = every '
          'Sensors message', (0.0, 60.0)),
)

_STATE = {'initialising': MissionProgress.STATE_IDLE, 'idle': MissionProgress.STATE_IDLE,
          'drive': MissionProgress.STATE_DRIVING, 'turn_in_place': MissionProgress.STATE_DRIVING,
          'finished': MissionProgress.STATE_COMPLETE, 'stale': MissionProgress.STATE_STALE}


class LcNode(Node):
    """``in_process``: driven by ``on_reading`` from the simulator's process instead
    of /k11/sensors; ``counter``: a k11_core.sync.PublicationCounter that counts
    what this node publishes (the simulator's sync bookkeeping)."""

    INPUT_TOPICS = (topics.PLAN, topics.DIAGNOSIS)

    def __init__(self, in_process: bool = False, counter=None):
        super().__init__('k11_lc')
        cfg = declare_parameters(self, PARAMETERS)
        self._cfg = cfg
        try:
            rover = load_rover_parameters(cfg['rover_parameters_file'])
        except ValueError as exc:
            raise ParameterError(str(exc)) from None
        follower = FollowerParams(arrival_radius_m=cfg['arrival_radius_m'],
                                  heading_gain_m_s_per_rad=cfg['heading_gain_m_s_per_rad'],
                                  stale_timeout_s=cfg['stale_timeout_s'])
        self.lc = LocomotionController.from_rover_parameters(
            rover, params=follower, controller=cfg['controller'])
        self._plan_id = 0
        self._last_status = None
        self._last_progress_t = -math.inf
        self._odom_gate = PeriodicGate(cfg['odometry_period_s'])
        self._in_process = in_process
        self._counter = counter
        self.received = {topic: 0 for topic in self.INPUT_TOPICS}
        """Messages received per input topic (the simulator's sync point checks them)."""
        self.input_listener = None
        """Called after each plan / diagnosis message (the simulator's process sets it)."""

        quiet = quiet_publisher()
        self._pub_cmd = self.create_publisher(WheelCommand, topics.WHEEL_CMD,
                                              topics.COMMAND_QOS, event_callbacks=quiet)
        self._pub_state = self.create_publisher(VehicleState, topics.VEHICLE_STATE,
                                                topics.STREAM_QOS, event_callbacks=quiet)
        self._pub_odom = self.create_publisher(Odometry, topics.STD_ODOM_ESTIMATE,
                                               topics.MIRROR_RELIABLE_QOS,
                                               event_callbacks=quiet)
        self._pub_progress = self.create_publisher(MissionProgress, topics.MISSION_PROGRESS,
                                                   topics.LATCHED_QOS)
        # In process, every stream is published only while someone listens
        # (refresh_outputs, once per sync block); standalone, always.
        self._wanted = {pub: True for pub in (self._pub_cmd, self._pub_state, self._pub_odom)}
        latched_reader = topics.LATCHED_READER_QOS if in_process else topics.LATCHED_QOS
        if not in_process:
            self.create_subscription(Sensors, topics.SENSORS, self._on_sensors,
                                     topics.STREAM_QOS, event_callbacks=quiet_subscription())
            self.create_timer(max(cfg['stale_timeout_s'] / 2.0, 0.05), self._on_stale_timer)
        self.create_subscription(WaypointList, topics.PLAN, self._on_plan, latched_reader)
        self.create_subscription(Diagnosis, topics.DIAGNOSIS, self._on_diagnosis,
                                 latched_reader)
        self.get_logger().info(f"k11_lc up: controller '{cfg['controller']}', arrival radius "
                               f"{cfg['arrival_radius_m']:g} m")

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # -- inputs ---------------------------------------------------------------
    def _on_sensors(self, msg: Sensors):
        reading = msg_to_sensors(msg)
        command, status = self.lc.step(reading, max(self._now_s(), reading.stamp_s))
        self._publish(command, status, reading.stamp_s)

    def on_reading(self, reading) -> np.ndarray:
        """One sensor sample handed over in process; returns the wheel command (rad/s).

        Time is the sample's stamp: in process the simulator is the clock.
        """
        command, status = self.lc.step(reading, reading.stamp_s)
        self._publish(command, status, reading.stamp_s)
        return command

    def refresh_outputs(self) -> None:
        """Publish each stream only while it has a subscriber (checked per block)."""
        for pub in self._wanted:
            self._wanted[pub] = pub.get_subscription_count() > 0

    def publisher_of(self, topic: str):
        """This node's publisher of ``topic``, or None."""
        for pub in (*self._wanted, self._pub_progress):
            if pub.topic_name == topic:
                return pub
        return None

    def _count_input(self, topic: str) -> None:
        self.received[topic] += 1
        if self.input_listener is not None:
            self.input_listener()

    def _send(self, publisher, msg) -> None:
        publisher.publish(msg)
        if self._counter is not None:
            self._counter.add(publisher.topic_name)

    def _on_plan(self, msg: WaypointList):
        try:
            self._apply_plan(msg)
        finally:
            self._count_input(topics.PLAN)

    def _on_diagnosis(self, msg: Diagnosis):
        try:
            self._apply_diagnosis(msg)
        finally:
            self._count_input(topics.DIAGNOSIS)

    def _apply_plan(self, msg: WaypointList):
        if not msg.ordered:
            self.get_logger().warning('ignoring an unordered WaypointList on the plan topic')
            return
        if len(msg.leg_speed_m_s) != len(msg.waypoints):
            self.get_logger().error(
                f'plan {msg.plan_id} rejected: {len(msg.leg_speed_m_s)} leg speeds for '
                f'{len(msg.waypoints)} waypoints; keeping plan {self._plan_id}')
            return
        plan = [PlanWaypoint(int(w.id), float(w.x_m), float(w.y_m), float(v), float(w.reward))
                for w, v in zip(msg.waypoints, msg.leg_speed_m_s)]
        accepted, reason = self.lc.set_plan(plan)
        if not accepted:
            self.get_logger().error(f'plan {msg.plan_id} rejected: {reason}; keeping plan '
                                    f'{self._plan_id}')
            return
        self._plan_id = msg.plan_id
        self.get_logger().info(f"plan {msg.plan_id} from '{msg.planner}': "
                               f"{[w.id for w in msg.waypoints]}")

    def _apply_diagnosis(self, msg: Diagnosis):
        if self._cfg['diagnoser'] and msg.diagnoser != self._cfg['diagnoser']:
            return
        identified = ([(c.fault_id, c.magnitude) for c in msg.candidates]
                      if msg.status == Diagnosis.STATUS_IDENTIFIED else [])
        try:
            multipliers = friction_multipliers_from_candidates(identified)
        except ValueError as exc:
            self.get_logger().error(f"diagnosis from '{msg.diagnoser}' rejected: {exc}")
            return
        accepted, reason = self.lc.set_diagnosis(multipliers)
        if not accepted:
            self.get_logger().error(f"diagnosis from '{msg.diagnoser}' rejected: {reason}")
        elif multipliers:
            self.get_logger().info(f'friction diagnosis {multipliers}: controller '
                                   f'{self.lc.controller_in_use}')

    def _on_stale_timer(self):
        now = self._now_s()
        command, status = self.lc.check_stale(now)
        if status is not None and self._last_status is not None \
                and self._last_status.state != 'stale':
            self.get_logger().warning(status.message)
            self._publish(command, status, now)

    # -- outputs --------------------------------------------------------------
    def _publish(self, command: np.ndarray, status, stamp_s: float):
        wanted = self._wanted
        if wanted[self._pub_cmd]:
            self._send(self._pub_cmd, wheel_command_msg(command, stamp_s,
                                                        f'k11_lc/{status.controller}'))
        pose = status.pose
        if pose is not None and wanted[self._pub_state]:
            stamp = seconds_to_time(stamp_s)
            state = VehicleState(x_m=pose.x_m, y_m=pose.y_m, theta_rad=pose.theta_rad,
                                 v_m_s=pose.v_m_s, omega_rad_s=pose.omega_rad_s,
                                 estimator='k11_lc/ekf')
            state.header.stamp = stamp
            state.header.frame_id = 'map'
            state.covariance = np.asarray(pose.covariance, dtype=float).reshape(25)
            self._send(self._pub_state, state)
        # On the period's grid (t = k * period), so recorders can join it with
        # ground truth published on the same grid.
        if pose is not None and self._odom_gate.due(stamp_s) and wanted[self._pub_odom]:
            self._send(self._pub_odom, odometry_msg(stamp_s, pose.x_m, pose.y_m, pose.theta_rad,
                                                pose.v_m_s, pose.omega_rad_s))
        changed = (self._last_status is None or status.events
                   or status.state != self._last_status.state)
        if changed or stamp_s - self._last_progress_t >= self._cfg['progress_period_s']:
            self._publish_progress(status, stamp_s)
        self._last_status = status

    def _publish_progress(self, status, stamp_s: float):
        progress = status.progress
        msg = MissionProgress()
        msg.header.stamp = seconds_to_time(stamp_s)
        msg.state = _STATE.get(status.state, MissionProgress.STATE_STOPPED)
        msg.plan_id = self._plan_id
        msg.current_waypoint_id = (-1 if progress.current_waypoint_id is None
                                   else int(progress.current_waypoint_id))
        msg.reached_ids = [int(i) for i, _ in progress.reached]
        msg.reached_times_s = [float(t) for _, t in progress.reached]
        msg.last_reached_id = int(status.events[-1].waypoint_id) if status.events else (
            msg.reached_ids[-1] if msg.reached_ids else -1)
        msg.reward_collected = float(progress.reward_collected)
        msg.distance_travelled_m = float(progress.distance_travelled_m)
        msg.distance_to_waypoint_m = float(status.distance_to_target_m)
        msg.message = status.message or status.state
        self._send(self._pub_progress, msg)
        self._last_progress_t = stamp_s
        for event in status.events:
            self.get_logger().info(f'reached waypoint {event.waypoint_id} at '
                                   f'{event.t_s:.1f} s (reward {event.reward:g})')


def main(args=None):
    run_node(LcNode, 'k11_lc', args)


if __name__ == '__main__':
    main()
