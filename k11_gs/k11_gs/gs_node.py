"""k11_gs gs_node: the ground station, a node of the graph serving a web page.

A thin node: it subscribes to the graph's streams (topic names and QoS from
``k11_conversions.topics``), converts each message with ``k11_conversions`` and hands it to
the ROS-free :class:`k11_gs.state.GsState`; the FastAPI app of :mod:`k11_gs.server`
(uvicorn, in a thread of this process) serves the page and pushes the state over a
WebSocket at ``push_hz`` of wall time. Controls go through the graph's own interfaces: the
InjectFault / ClearFaults services, the simulator's pause service (``std_srvs/SetBool`` on
``/k11/sim/pause``, when it has one), and ``/k11/manual_cmd`` (``geometry_msgs/Twist``),
sent at 20 Hz of wall time only while the deadman (:class:`k11_gs.controls.Deadman`) is
held; the simulator's command mux gives it priority over the controller for 0.5 s after
each one.

The session token is made at start and logged in the page's URL (also written to
``url_file`` when given); without it the page is read-only. The server binds
127.0.0.1 unless ``host`` says otherwise and ``allow_remote`` is true (a warning).
"""
from __future__ import annotations

import functools
import ipaddress
import math
import os
import threading
import time
from typing import Any, Dict, List, Optional, Tuple

from ament_index_python.packages import get_package_share_directory
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from std_srvs.srv import SetBool

from k11_conversions import topics
from k11_conversions.convert import (
    batch_msg_to_readings,
    msg_to_sensors,
    odometry_pose,
    time_to_seconds,
)
from k11_conversions.node_main import quiet_subscription, run_nodes
from k11_conversions.params import Param, ParameterError, declare_parameters
from k11_conversions.plans import msg_to_goals
from k11_conversions.records import diagnosis_record, plan_record, prognosis_record
from k11_core.faults import Progression
from k11_core.rover import load_rover_parameters
from k11_msgs.msg import (
    Diagnosis,
    GroundTruth,
    MissionProgress,
    Prognosis,
    Sensors,
    SensorsBatch,
    WaypointList,
)
from k11_msgs.srv import ClearFaults, InjectFault

from .controls import MAX_DEADMAN_TIMEOUT_S, Deadman, DriveLimits, InjectRequest, new_token
from .server import ServerThread, bind_socket, create_app
from .state import GsLimits, GsState

PARAMETERS = (
    Param('host', '127.0.0.1', 'Address the web server binds; anything but a loopback '
          'address needs allow_remote'),
    Param('port', 8011, 'TCP port of the web server; 0 = any free port (see url_file)',
          (0, 65535)),
    Param('allow_remote', False, 'Allow a host other than a loopback address (a warning: '
          'anyone who reaches it and has the URL can drive)'),
    Param('url_file', '', "Write the page's URL (with the session token) to this file; "
          "'' = only log it"),
    Param('push_hz', 10.0, 'Rate of the state pushed to each page, Hz of wall time',
          (5.0, 30.0)),
    Param('sensor_stream', False, 'Also read /k11/sensors (every sample) besides the '
          'once-per-block /k11/sensors_batch: for real-time runs, the rover and bags'),
    Param('stale_after_s', 3.0, 'Wall seconds without a message before a stream is shown '
          'stale', (0.5, 600.0)),
    Param('max_manual_speed_m_s', 0.25, 'Largest forward speed manual drive may ask, m/s',
          (0.01, 1.6)),
    Param('max_manual_turn_rad_s', 0.3, 'Largest yaw rate manual drive may ask, rad/s',
          (0.01, 3.0)),
    Param('deadman_timeout_s', 0.3, "Wall seconds without the page's 'hold' before manual "
          'drive stops', (0.05, MAX_DEADMAN_TIMEOUT_S)),
    Param('service_timeout_s', 5.0, 'Wall seconds to wait for the answer of a service '
          '(inject, clear, pause)', (0.1, 60.0)),
    Param('rover_parameters_file', '', 'YAML of RoverParameters overrides (the winding '
          'temperature limit drawn); empty = the defaults'),
)
SOURCES_BY_NODE = (('k11_sim', 'simulator'), ('k11_hw_bridge', 'hardware'),
                   ('k11_bag_replay', 'bag'))
DRIVE_PERIOD_S = 0.05
SENSOR_PERIOD_S = 0.05
STATE_NAMES = {0: 'IDLE', 1: 'DRIVING', 2: 'COMPLETE', 3: 'STALE', 4: 'STOPPED'}


def is_loopback(host: str) -> bool:
    if host == 'localhost':
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class GsNode(Node):
    def __init__(self) -> None:
        super().__init__('k11_gs')
        cfg = declare_parameters(self, PARAMETERS)
        self._cfg = cfg
        if not is_loopback(cfg['host']):
            if not cfg['allow_remote']:
                raise ParameterError(f"parameter 'host' = {cfg['host']!r} is not a loopback "
                                     'address: set allow_remote:=true to serve it')
            self.get_logger().warning(
                f"serving on {cfg['host']}, not loopback (allow_remote): anyone who reaches "
                'it with the URL can inject faults and drive')
        try:
            rover = load_rover_parameters(cfg['rover_parameters_file'])
        except ValueError as exc:
            raise ParameterError(str(exc)) from None
        self.state = GsState(GsLimits(winding_temp_limit_degc=rover.winding_temp_limit_degc,
                                      stale_after_s=cfg['stale_after_s']))
        self._limits = DriveLimits(cfg['max_manual_speed_m_s'], cfg['max_manual_turn_rad_s'])
        self._deadman = Deadman(cfg['deadman_timeout_s'])
        self._drive_lock = threading.Lock()
        self._was_driving = False
        self.token = new_token()

        quiet = quiet_subscription()
        latched = topics.LATCHED_READER_QOS
        # The streams (as fast as the simulation runs) arrive serialized (raw): each one
        # replaces the last, and only the newest is deserialized and converted, at
        # SENSOR_PERIOD_S of wall time at most (decimation before any work).
        self._latest: Dict[str, Any] = {}
        streams = [(SensorsBatch, topics.SENSORS_BATCH, topics.BATCH_QOS, self._take_batch),
                   (GroundTruth, topics.GROUND_TRUTH, topics.STREAM_QOS, self._take_truth),
                   (Odometry, topics.STD_ODOM_ESTIMATE, topics.MIRROR_RELIABLE_QOS,
                    self._take_odom)]
        if cfg['sensor_stream']:
            streams.append((Sensors, topics.SENSORS, topics.STREAM_QOS, self._take_sensors))
        self._streams = {topic: (msg_type, take) for msg_type, topic, _, take in streams}
        for msg_type, topic, qos, _ in streams:
            self.create_subscription(msg_type, topic, functools.partial(self._keep, topic),
                                     qos, event_callbacks=quiet, raw=True)
        self.create_subscription(WaypointList, topics.MISSION_GOALS, self._on_goals, latched)
        self.create_subscription(WaypointList, topics.PLAN, self._on_plan, latched)
        self.create_subscription(Diagnosis, topics.DIAGNOSIS, self._on_diagnosis, latched)
        self.create_subscription(Prognosis, topics.PROGNOSIS, self._on_prognosis, latched)
        self.create_subscription(MissionProgress, topics.MISSION_PROGRESS, self._on_progress,
                                 latched)
        self._pub_manual = self.create_publisher(Twist, topics.MANUAL_CMD, topics.COMMAND_QOS)
        self._inject = self.create_client(InjectFault, topics.INJECT_FAULT)
        self._clear = self.create_client(ClearFaults, topics.CLEAR_FAULTS)
        self._pause = self.create_client(SetBool, topics.SIM_PAUSE)
        # Wall-clock timers (this node does not use simulated time).
        self.create_timer(DRIVE_PERIOD_S, self._on_drive_timer)
        self.create_timer(SENSOR_PERIOD_S, self._on_stream_timer)
        self.create_timer(1.0, self._on_graph_timer)

        try:
            sock = bind_socket(cfg['host'], cfg['port'])
        except OSError as exc:
            raise ParameterError(f"cannot serve on {cfg['host']}:{cfg['port']}: "
                                 f'{exc.strerror or exc}') from None
        static = os.path.join(get_package_share_directory('k11_gs'), 'web')
        app = create_app(self.state, self, self.token, static, self._limits,
                         push_hz=cfg['push_hz'], log=self._log)
        self._server = ServerThread(app, sock).start()
        host, port = sock.getsockname()[:2]
        shown = f'[{host}]' if ':' in host else host
        self.url = f'http://{shown}:{port}/?token={self.token}'
        if cfg['url_file']:
            with open(cfg['url_file'] + '.tmp', 'w', encoding='utf-8') as handle:
                handle.write(self.url + '\n')
            os.replace(cfg['url_file'] + '.tmp', cfg['url_file'])
        self.get_logger().info(f'ground station: {self.url} (session token {self.token}; '
                               'without it the page is read-only)')

    def _log(self, level: str, text: str) -> None:
        logger = self.get_logger()
        (logger.warning if level == 'warning' else logger.info)(text)

    # -- streams ----------------------------------------------------------------------
    def _sample(self, reading: Any, command: Optional[Any]) -> None:
        self.state.on_sensors(time.monotonic(), reading.stamp_s, reading.cell_voltage_v,
                              reading.bus_current_a, reading.motor_current_a,
                              reading.motor_temperature_degc, reading.wheel_speed_rad_s,
                              reading.cell_temperature_degc, command)

    def _keep(self, topic: str, data: bytes) -> None:
        self._latest[topic] = data

    def _on_stream_timer(self) -> None:
        latest, self._latest = self._latest, {}
        for topic, data in latest.items():
            msg_type, take = self._streams[topic]
            try:
                take(deserialize_message(data, msg_type))
            except ValueError as exc:   # a malformed message: refused, logged, not fatal
                self.get_logger().error(f'{topic} message refused: {exc}',
                                        throttle_duration_sec=5.0)

    def _take_batch(self, msg: SensorsBatch) -> None:
        readings, commands = batch_msg_to_readings(msg)
        if readings:
            self._sample(readings[-1], commands[-1])

    def _take_sensors(self, msg: Sensors) -> None:
        self._sample(msg_to_sensors(msg), None)

    def _take_truth(self, msg: GroundTruth) -> None:
        self.state.on_truth(time.monotonic(), time_to_seconds(msg.header.stamp), msg.x_m,
                            msg.y_m, msg.theta_rad, msg.v_m_s, msg.cell_soc,
                            msg.winding_temp_degc, msg.string_current_a,
                            [f.fault_id for f in msg.active_faults])

    def _take_odom(self, msg: Odometry) -> None:
        x, y, heading = odometry_pose(msg)
        self.state.on_estimate(time.monotonic(), time_to_seconds(msg.header.stamp), x, y,
                               heading)

    def _on_goals(self, msg: WaypointList) -> None:
        self.state.on_goals(time.monotonic(), msg_to_goals(msg))

    def _on_plan(self, msg: WaypointList) -> None:
        self.state.on_plan(time.monotonic(), plan_record(msg))

    def _on_diagnosis(self, msg: Diagnosis) -> None:
        self.state.on_diagnosis(time.monotonic(), diagnosis_record(msg))

    def _on_prognosis(self, msg: Prognosis) -> None:
        self.state.on_prognosis(time.monotonic(), prognosis_record(msg))

    def _on_progress(self, msg: MissionProgress) -> None:
        self.state.on_progress(time.monotonic(), time_to_seconds(msg.header.stamp),
                               int(msg.state), STATE_NAMES.get(int(msg.state), str(msg.state)),
                               int(msg.plan_id), int(msg.current_waypoint_id),
                               list(msg.reached_ids), list(msg.reached_times_s),
                               float(msg.reward_collected), float(msg.distance_travelled_m),
                               str(msg.message))

    def _on_graph_timer(self) -> None:
        """Which source feeds /k11/sensors, and which services the graph offers."""
        try:
            names = {p.node_name for p in self.get_publishers_info_by_topic(topics.SENSORS)}
            names |= {p.node_name for p in
                      self.get_publishers_info_by_topic(topics.SENSORS_BATCH)}
        except RuntimeError:   # shutting down
            return
        for node, source in SOURCES_BY_NODE:
            if node in names:
                self.state.set_source(source, node)
                break
        else:
            self.state.set_source('unknown', ', '.join(sorted(names)))
        self.state.injection_allowed = self._inject.service_is_ready()
        if self._pause.service_is_ready():
            if self.state.paused is None:
                self.state.paused = False
        else:
            self.state.paused = None

    # -- controls (called from the web server's threads) ------------------------------
    def _call(self, client: Any, request: Any, what: str) -> Tuple[bool, Any]:
        if not client.service_is_ready():
            return False, f'{what}: no server of {client.srv_name} in the graph'
        future = client.call_async(request)
        done = threading.Event()
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(self._cfg['service_timeout_s']):
            future.cancel()
            return False, (f'{what}: {client.srv_name} did not answer within '
                           f"{self._cfg['service_timeout_s']:g} s")
        if future.exception() is not None:
            return False, f'{what}: {future.exception()}'
        return True, future.result()

    def inject(self, request: InjectRequest) -> Tuple[bool, str]:
        req = InjectFault.Request(fault_id=request.fault_id, magnitude=request.magnitude,
                                  onset_time_s=math.nan, progression=request.progression,
                                  growth_rate_per_s=request.growth_rate_per_s)
        if request.progression == int(Progression.ABRUPT):
            req.growth_rate_per_s = 0.0
        ok, answer = self._call(self._inject, req, 'inject_fault')
        if not ok:
            return False, answer
        return bool(answer.success), str(answer.message)

    def clear(self, fault_id: str) -> Tuple[bool, str]:
        ok, answer = self._call(self._clear, ClearFaults.Request(fault_id=fault_id),
                                'clear_faults')
        if not ok:
            return False, answer
        return bool(answer.success), str(answer.message)

    def pause(self, paused: bool) -> Tuple[bool, str]:
        ok, answer = self._call(self._pause, SetBool.Request(data=paused), 'pause')
        if not ok:
            return False, answer
        if answer.success:
            self.state.paused = paused
        return bool(answer.success), str(answer.message)

    def drive_hold(self, v_m_s: float, omega_rad_s: float, client: str) -> None:
        from .controls import DriveRequest
        with self._drive_lock:
            first = not self._deadman.active(time.monotonic())
            self._deadman.hold(DriveRequest(v_m_s, omega_rad_s), time.monotonic(), client)
        if first:
            self.get_logger().info(f'manual drive taken by {client}')
        self.state.set_manual(True, v_m_s, omega_rad_s, client)

    def drive_release(self, client: str, why: str) -> None:
        with self._drive_lock:
            released = self._deadman.release(time.monotonic(), why, client)
        if released:
            self.get_logger().info(f'manual drive released by {client}: {why}')
            self.state.event(None, 'control', f'manual drive ended: {why}')
            self.state.set_manual(False)
            self._on_drive_timer()   # the stop goes out now, not at the next tick

    def _on_drive_timer(self) -> None:
        now = time.monotonic()
        with self._drive_lock:
            was_active = self._deadman.client != ''
            command = self._deadman.command(now)
            ended = was_active and not self._deadman.active(now)
            why = self._deadman.ended_why
        if ended:
            self.get_logger().warning(f'manual drive stopped: {why}')
            self.state.event(None, 'control', f'manual drive ended: {why}')
            self.state.set_manual(False)
        if command is None:
            return
        msg = Twist()
        msg.linear.x = float(command.v_m_s)
        msg.angular.z = float(command.omega_rad_s)
        self._pub_manual.publish(msg)

    def stop(self) -> None:
        """Stop manual drive (a zero command) and the web server."""
        with self._drive_lock:
            held = self._deadman.active(time.monotonic())
        if held:
            try:
                self._pub_manual.publish(Twist())
            except Exception:   # noqa: BLE001 (shutting down: the mux times out anyway)
                pass
        self._server.stop()


def _on_stop(nodes: List[Node], why: str) -> None:
    for node in nodes:
        if isinstance(node, GsNode):
            node.stop()


def main(args: Optional[List[str]] = None) -> None:
    run_nodes([GsNode], 'k11_gs', args, on_stop=_on_stop)


if __name__ == '__main__':
    main()
