"""k11_lc: the locomotion controller on the graph (paper §5-6).

A thin node over ``k11_core.lc.LocomotionController``: every /k11/sensors
message goes through the core's ``step`` (pose estimation from sensors only,
waypoint following, proportional or friction-robust control); the wheel command
is published stamped with the sensor sample it answers (the simulator's
lockstep mode waits for exactly that). Plans come from /k11/plan
(k11_conversions.plans), checked against the mission's goals from
/k11/mission_goals and the planner's sequence of plan ids (k11_core.plan_check:
another node's plan is refused), diagnoses from /k11/diagnosis (the latest per
diagnoser, combined by k11_core.diagnosis.DiagnosisBook into friction multipliers and
excluded pose channels). No estimation, control or combination logic here.

In the simulator's process (``k11_sim sim_lc``) the same node is handed each
sample directly (``on_reading``) and returns the command, as rclcpp's
intra-process delivery would; it then does not subscribe /k11/sensors, and
publishes its streams only while someone subscribes to them.

Manual drive (issue 28, :class:`ManualDrive`): in both modes the controller's command goes
through a command mux (``k11_core.command_mux``, as ``twist_mux`` chooses) before it
leaves the node: the controller (priority 10, never too old) and ``/k11/manual_cmd``
(``geometry_msgs/Twist`` from the ground station's deadman; priority 100, 0.5 s of wall
time after each). The command safety of the simulator or of the CAN bridge applies after
it. With no manual command ever received, the controller's own command object goes on
untouched: the records are unchanged bit for bit.
"""
from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, Any, Dict, List, Optional, Tuple

import numpy as np
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.node import Node

from k11_conversions import topics
from k11_conversions.convert import (
    msg_to_sensors,
    seconds_to_time,
    time_to_seconds,
    wheel_command_msg,
)
from k11_conversions.mirrors import odometry_msg
from k11_conversions.node_main import quiet_publisher, quiet_subscription, run_node
from k11_conversions.params import Param, ParameterError, declare_parameters
from k11_conversions.plans import msg_to_goals, msg_to_plan
from k11_core.command_mux import CommandMux, MuxInput, twist_to_wheel_speeds
from k11_core.diagnosis import DiagnosisBook, parse_diagnosers
from k11_core.lc import CONTROLLER_CHOICES, FollowerParams, LocomotionController
from k11_core.lc.outputs import OutputSchedule, apply_book
from k11_core.rover import load_rover_parameters
from k11_msgs.msg import (
    Diagnosis,
    MissionProgress,
    Sensors,
    VehicleState,
    WaypointList,
    WheelCommand,
)

if TYPE_CHECKING:
    from rclpy.publisher import Publisher

    from k11_core.lc import LcStatus
    from k11_core.sync import PublicationCounter
    from k11_core.types import SensorReading

PARAMETERS = (
    Param('controller', 'auto', "Control law: 'auto' = friction_robust (eqs. 52-57) while "
          "a friction fault is identified, else proportional (eqs. 46-51); 'proportional' = "
          "always eqs. 46-51; 'friction_robust' = always eqs. 52-57 (equal to proportional "
          "while no friction is identified)", choices=CONTROLLER_CHOICES),
    Param('arrival_radius_m', 2.0, 'A waypoint is reached within this distance, m',
          (0.1, 100.0)),
    Param('heading_gain_m_s_per_rad', 0.3, 'P_theta of eqs. 46-47, m/s per rad', (0.0, 10.0)),
    Param('stale_timeout_s', 1.0, 'No usable Sensors message for this long -> zero command, s',
          (0.05, 60.0)),
    Param('rover_parameters_file', '', 'YAML of RoverParameters overrides (wheel radius, '
          'speed limit, GPS origin, nominal friction); empty = defaults'),
    Param('diagnosers', '', "Comma-separated names of the diagnosers acted on; '' or 'all' = "
          "every diagnoser, 'none' = none (scored runs: dx-score). The latest Diagnosis of "
          "each is kept and combined: per wheel, the friction multiplier of the IDENTIFIED "
          "ones, the larger when two disagree; the pose estimate drops every GPS, "
          "magnetometer, gyro z or wheel-speed/encoder channel that an ISOLATED or "
          "IDENTIFIED one names, until none names it any more"),
    Param('progress_period_s', 1.0, 'Period of /k11/mission_progress besides reached events, s',
          (0.05, 60.0)),
    Param('odometry_period_s', 0.0, 'Period of the /k11/std/odom mirror, s; 0 = every '
          'Sensors message', (0.0, 60.0)),
)

_STATE = {'initialising': MissionProgress.STATE_IDLE, 'idle': MissionProgress.STATE_IDLE,
          'drive': MissionProgress.STATE_DRIVING, 'turn_in_place': MissionProgress.STATE_DRIVING,
          'finished': MissionProgress.STATE_COMPLETE, 'stale': MissionProgress.STATE_STALE}


def lc_from_parameters(cfg: Dict[str, Any]) -> Tuple[LocomotionController, DiagnosisBook]:
    """The controller core and the diagnosis book of the node's parameters ``cfg``;
    ParameterError naming the file when the rover parameters cannot be read."""
    try:
        rover = load_rover_parameters(cfg['rover_parameters_file'])
    except ValueError as exc:
        raise ParameterError(str(exc)) from None
    follower = FollowerParams(arrival_radius_m=cfg['arrival_radius_m'],
                              heading_gain_m_s_per_rad=cfg['heading_gain_m_s_per_rad'],
                              stale_timeout_s=cfg['stale_timeout_s'])
    lc = LocomotionController.from_rover_parameters(rover, params=follower,
                                                    controller=cfg['controller'])
    return lc, DiagnosisBook(parse_diagnosers(cfg['diagnosers']))


MANUAL_TIMEOUT_S = 0.5
"""Wall seconds a manual command keeps priority over the controller's (the mux)."""


class ManualDrive:
    """``/k11/manual_cmd`` ahead of the controller's command, through the mux (wall time:
    the operator's clock). ``choose(command, stamp_s)`` is the command to send."""

    CONTROLLER, MANUAL = 'k11_lc', 'manual'

    def __init__(self, node: Node, track_m: float, wheel_radius_m: float) -> None:
        self._node = node
        self._geometry = (float(track_m), float(wheel_radius_m))
        self.mux = CommandMux((MuxInput(self.CONTROLLER, 10),
                               MuxInput(self.MANUAL, 100, MANUAL_TIMEOUT_S)))
        self.seen = False
        self._selected: Optional[str] = self.CONTROLLER
        node.create_subscription(Twist, topics.MANUAL_CMD, self._on_manual, topics.COMMAND_QOS)

    def _on_manual(self, msg: Twist) -> None:
        v, w = float(msg.linear.x), float(msg.angular.z)
        if not (math.isfinite(v) and math.isfinite(w)):
            self._node.get_logger().warning(f'manual command refused: not finite ({v}, {w})',
                                            throttle_duration_sec=2.0)
            return
        self.mux.offer(self.MANUAL, twist_to_wheel_speeds(v, w, *self._geometry),
                       time.monotonic())
        self.seen = True

    def choose(self, command: np.ndarray, stamp_s: float) -> np.ndarray:
        if not self.seen:
            return command   # no manual command ever: the controller's, untouched
        now = time.monotonic()
        self.mux.offer(self.CONTROLLER, command, now)
        name, chosen = self.mux.select(now)
        if name != self._selected:
            self._selected = name
            self._node.get_logger().info(
                f'command mux: {name} in force at t={stamp_s:.2f} s'
                + (' (manual drive)' if name == self.MANUAL else ' (manual drive handed back)'))
        return chosen


class LcNode(Node):
    """``in_process``: driven by ``on_reading`` from the simulator's process instead
    of /k11/sensors; ``counter``: a k11_core.sync.PublicationCounter that counts
    what this node publishes (the simulator's sync bookkeeping)."""

    INPUT_TOPICS = (topics.PLAN, topics.DIAGNOSIS, topics.MISSION_GOALS)

    def __init__(self, in_process: bool = False,
                 counter: Optional[PublicationCounter] = None) -> None:
        super().__init__('k11_lc')
        cfg = declare_parameters(self, PARAMETERS)
        self._cfg = cfg
        self.lc, self.book = lc_from_parameters(cfg)
        """The controller core, and the latest diagnosis of each diagnoser acted on,
        combined (k11_core.diagnosis.DiagnosisBook)."""
        self._ignored_diagnosers = set()
        self._schedule = OutputSchedule(cfg['odometry_period_s'], cfg['progress_period_s'])
        self._in_process = in_process
        self._counter = counter
        self.received = {topic: 0 for topic in self.INPUT_TOPICS}
        """Messages received per input topic (the simulator's sync point checks them)."""
        self.input_listener = None
        """Called after each plan / diagnosis message (the simulator's process sets it)."""
        rover = load_rover_parameters(cfg['rover_parameters_file'])
        self.manual = ManualDrive(self, rover.rover_width_m, rover.wheel_radius_m)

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
        self.create_subscription(WaypointList, topics.MISSION_GOALS, self._on_goals,
                                 latched_reader)
        # Diagnoses: a deep reader in both modes. Several diagnosers share the topic and
        # each one's latest message is state the controller keeps: a burst from two of
        # them must not overwrite one in the reader's history before it is taken.
        self.create_subscription(Diagnosis, topics.DIAGNOSIS, self._on_diagnosis,
                                 topics.LATCHED_READER_QOS)
        self.get_logger().info(
            f"k11_lc up: controller '{cfg['controller']}', arrival radius "
            f"{cfg['arrival_radius_m']:g} m, diagnosers "
            f"{', '.join(self.book.diagnosers) if self.book.diagnosers else 'all'}")

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # -- inputs ---------------------------------------------------------------
    def _on_sensors(self, msg: Sensors) -> None:
        try:
            reading = msg_to_sensors(msg)
        except ValueError as exc:
            # A malformed sample from a third-party publisher: refused, not fatal;
            # the stale timer stops the rover if no good one follows.
            self.get_logger().error(f'sensor sample refused: {exc}',
                                    throttle_duration_sec=2.0)
            return
        command, status = self.lc.step(reading, max(self._now_s(), reading.stamp_s))
        command = self.manual.choose(command, reading.stamp_s)
        self._publish(command, status, reading.stamp_s)

    def on_reading(self, reading: SensorReading) -> np.ndarray:
        """One sensor sample handed over in process; returns the wheel command (rad/s).

        Time is the sample's stamp: in process the simulator is the clock.
        """
        command, status = self.lc.step(reading, reading.stamp_s)
        command = self.manual.choose(command, reading.stamp_s)
        self._publish(command, status, reading.stamp_s)
        return command

    def refresh_outputs(self) -> None:
        """Publish each stream only while it has a subscriber (checked per block)."""
        for pub in self._wanted:
            self._wanted[pub] = pub.get_subscription_count() > 0

    def publisher_of(self, topic: str) -> Optional[Publisher]:
        """This node's publisher of ``topic``, or None."""
        for pub in (*self._wanted, self._pub_progress):
            if pub.topic_name == topic:
                return pub
        return None

    def _count_input(self, topic: str) -> None:
        self.received[topic] += 1
        if self.input_listener is not None:
            self.input_listener()

    def _send(self, publisher: Publisher, msg: Any) -> None:
        publisher.publish(msg)
        if self._counter is not None:
            self._counter.add(publisher.topic_name)

    def _on_plan(self, msg: WaypointList) -> None:
        try:
            self._apply_plan(msg)
        finally:
            self._count_input(topics.PLAN)

    def _on_diagnosis(self, msg: Diagnosis) -> None:
        try:
            self._apply_diagnosis(msg)
        finally:
            self._count_input(topics.DIAGNOSIS)

    def _on_goals(self, msg: WaypointList) -> None:
        try:
            accepted, reason = self.lc.set_goals(msg_to_goals(msg))
            if not accepted:
                self.get_logger().error(f'mission goals refused: {reason}')
            elif reason and reason != 'unchanged':
                self.get_logger().warning(reason)
            elif not reason:
                self.get_logger().info(f'mission goals: {len(msg.waypoints)} goals; plans '
                                       'must fit them')
        finally:
            self._count_input(topics.MISSION_GOALS)

    def _current_plan(self) -> str:
        return 'no plan yet' if self.lc.plan_id is None else f'plan {self.lc.plan_id}'

    def _apply_plan(self, msg: WaypointList) -> None:
        plan, error = msg_to_plan(msg)
        if plan is None:
            key = (tuple(msg_to_goals(msg)), tuple(msg.leg_speed_m_s))
            _, error = self.lc.refuse_plan(int(msg.plan_id), key, error)
            self.get_logger().error(f'plan {msg.plan_id} rejected: {error}; keeping '
                                    f'{self._current_plan()}')
            return
        keeping = self._current_plan()
        accepted, reason = self.lc.set_plan(plan, plan_id=int(msg.plan_id))
        if not accepted:
            self.get_logger().error(f'plan {msg.plan_id} rejected: {reason}; keeping {keeping}')
        elif reason:
            self.get_logger().info(reason)
        else:
            self.get_logger().info(f"plan {msg.plan_id} from '{msg.planner}': "
                                   f"{[w.id for w in plan]}")

    def _apply_diagnosis(self, msg: Diagnosis) -> None:
        name = msg.diagnoser
        # The book checks the number of candidates before reading any of them.
        update = self.book.update(name, msg.status, msg.candidates,
                                  time_to_seconds(msg.header.stamp))
        if update.ignored:
            if name not in self._ignored_diagnosers and len(self._ignored_diagnosers) < 100:
                self._ignored_diagnosers.add(name)
                self.get_logger().info(f"ignoring diagnoses from '{name}': {update.message}")
            return
        if not update.accepted:
            state = self.book.state(name)
            kept = 'none' if state is None else state.status_name
            self.get_logger().error(f"diagnosis from '{name}' rejected: {update.message}; "
                                    f"keeping its previous state ({kept})")
            return
        if update.changed:
            self._apply_book()

    def _apply_book(self) -> None:
        """Hand the book's combined result to the controller, logging what changed."""
        log = self.get_logger()
        for level, line in apply_book(self.lc, self.book):
            # one call site per severity: rclpy refuses a call site that changes it
            if level == 'error':
                log.error(line)
            elif level == 'warning':
                log.warning(line)
            else:
                log.info(line)

    def _on_stale_timer(self) -> None:
        now = self._now_s()
        command, status = self.lc.check_stale(now)
        last = self._schedule.last_status
        if status is not None and last is not None and last.state != 'stale':
            self.get_logger().warning(status.message)
            self._publish(command, status, now)

    # -- outputs --------------------------------------------------------------
    def _publish(self, command: np.ndarray, status: LcStatus, stamp_s: float) -> None:
        wanted = self._wanted
        if wanted[self._pub_cmd]:
            self._send(self._pub_cmd, wheel_command_msg(command, stamp_s,
                                                        f'k11_lc/{status.controller}'))
        pose = status.pose
        odometry_due = self._schedule.odometry_due(status, stamp_s)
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
        if odometry_due and wanted[self._pub_odom]:
            self._send(self._pub_odom, odometry_msg(stamp_s, pose.x_m, pose.y_m, pose.theta_rad,
                                                pose.v_m_s, pose.omega_rad_s))
        if self._schedule.progress_due(status, stamp_s):
            self._publish_progress(status, stamp_s)

    def _publish_progress(self, status: LcStatus, stamp_s: float) -> None:
        progress = status.progress
        msg = MissionProgress()
        msg.header.stamp = seconds_to_time(stamp_s)
        msg.state = _STATE.get(status.state, MissionProgress.STATE_STOPPED)
        msg.plan_id = self.lc.plan_id or 0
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
        for event in status.events:
            self.get_logger().info(f'reached waypoint {event.waypoint_id} at '
                                   f'{event.t_s:.1f} s (reward {event.reward:g})')


def main(args: Optional[List[str]] = None) -> None:
    run_node(LcNode, 'k11_lc', args)


if __name__ == '__main__':
    main()
