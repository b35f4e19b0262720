"""k11_hw bridge node: the K11 rover's CAN bus and phone on the ROS 2 graph (lifecycle).

Thin: every decision lives in :class:`k11_hw.bridge.BridgeCore`; this node only
converts. Lifecycle:

* configure: read parameters, build the core, open the CAN interface and the
  phone socket -- a failure (no such interface, bus down) fails the transition
  with the reason in the log;
* activate: start receiving; publish /k11/sensors (k11_msgs/Sensors) at
  ``sample_rate_hz`` and /diagnostics (1 Hz); follow /k11/wheel_cmd; serve
  /k11/inject_fault and /k11/clear_faults;
* deactivate: zero set-points to every controller (sent at once), stop receiving;
* cleanup / shutdown: close the bus.

With ``autostart`` (default) main() configures and activates at once (there is
no ``ros2 lifecycle`` CLI on every machine). On SIGINT or SIGTERM (and any other
exit of main()) it sends zero set-points to all four controllers, gives the
interface a moment to put them on the wire, and only then closes the bus.
"""
from __future__ import annotations

import dataclasses
import signal
import sys
import time
from typing import Any, List, Optional

import rclpy
import rclpy.logging
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.lifecycle import Node as LifecycleNode
from rclpy.lifecycle import State, TransitionCallbackReturn
from sensor_msgs.msg import BatteryState, Imu, JointState, MagneticField, NavSatFix

from k11_conversions import topics
from k11_conversions.convert import seconds_to_time, sensors_to_msg
from k11_conversions.fault_service import answer_clear_faults, injection_from_request
from k11_conversions.fault_service import describe as describe_injection
from k11_conversions.mirrors import sensor_mirrors
from k11_conversions.node_main import run_nodes
from k11_conversions.params import Param, declare_parameters
from k11_msgs.msg import Sensors, WheelCommand
from k11_msgs.srv import ClearFaults, InjectFault

from .bridge import BridgeConfig, BridgeCore, BridgeOpenError, FaultInjectionRefused

PARAMETERS = (
    Param('interface', 'socketcan', 'python-can interface name (socketcan, pcan, kvaser, '
          'slcan, virtual, udp_multicast, ...)'),
    Param('channel', 'can0', 'python-can channel (e.g. can0)'),
    Param('bitrate', 500000, 'CAN bit rate, bit/s (interfaces that set it)', (10000, 1000000)),
    Param('dbc_path', '', 'K11 DBC file; empty = the installed share/k11_hw/dbc/k11.dbc'),
    Param('sample_rate_hz', 20.0, 'Rate of /k11/sensors, Hz', (0.1, 1000.0)),
    Param('command_rate_hz', 20.0, 'Set-point refresh rate to the motor controllers, Hz',
          (1.0, 1000.0)),
    Param('bms_timeout_s', 0.25, 'BMS silent longer than this: its fields NaN + WARN, s',
          (0.01, 60.0)),
    Param('daq_timeout_s', 0.25, 'DAQ silent longer than this: its fields NaN + WARN, s',
          (0.01, 60.0)),
    Param('mc_timeout_s', 0.25, 'A motor controller silent longer than this: its fields NaN '
          '+ WARN, s', (0.01, 60.0)),
    Param('phone_timeout_s', 0.5, 'Phone silent longer than this: its fields NaN + WARN, s',
          (0.01, 60.0)),
    Param('phone_enabled', True, 'Receive the phone UDP datagrams (PHONE_UDP.md)'),
    Param('phone_host', '127.0.0.1', 'Address to bind the phone UDP socket to'),
    Param('phone_port', 47011, 'UDP port of the phone datagrams', (0, 65535)),
    Param('phone_allow_non_loopback', False, 'Allow binding a non-loopback address '
          '(a real phone on Wi-Fi)'),
    Param('allow_fault_injection', False, 'Accept /k11/inject_fault (software faults: '
          'sensor substitution, controller disable/zero, rheostat)'),
    Param('max_speed_rad_s', 8.0, 'Wheel set-point limit, rad/s (clamped beyond)',
          (0.01, 30.0)),
    Param('max_accel_rad_s2', 4.0, 'Wheel set-point rate limit, rad/s^2', (0.01, 1000.0)),
    Param('watchdog_timeout_s', 0.5, 'No wheel command for this long: zero speed to all '
          'controllers, s', (0.01, 60.0)),
    Param('reconnect_initial_s', 0.1, 'First back-off before reopening a failed bus, s',
          (0.001, 60.0)),
    Param('reconnect_max_s', 5.0, 'Longest back-off between reopen attempts, s',
          (0.001, 600.0)),
    Param('reconnect_reset_after_s', 10.0, 'The back-off returns to reconnect_initial_s only '
          'after the reopened bus has stayed healthy this long, s', (0.001, 86400.0)),
    Param('tx_failures_for_bus_off', 3, 'Consecutive send failures treated as bus-off',
          (1, 1000)),
    Param('shed_frames_older_than_s', 0.5, 'Drop (count) received frames older than this '
          'when the bridge falls behind, s; 0 = never', (0.0, 60.0)),
    Param('record_path', '', 'Record raw CAN traffic to this .log (candump) / .asc file; '
          'empty = off'),
    Param('diagnostics_rate_hz', 1.0, 'Rate of /diagnostics, Hz', (0.1, 100.0)),
    Param('mirror_rate_hz', 5.0, 'Rate of the sensor_msgs mirrors (/k11/std/*), Hz; 0 = off',
          (0.0, 1000.0)),
    Param('encoder_counts_per_rev', 0.0, 'Encoder counts per wheel revolution (for the '
          'JointState mirror); 0 = RoverParameters.default().encoder_counts_per_rev',
          (0.0, 1.0e9)),
    Param('autostart', True, 'main(): configure and activate at start'),
)
_NODE_ONLY = ('diagnostics_rate_hz', 'mirror_rate_hz', 'encoder_counts_per_rev', 'autostart')


# After the zero set-points and before closing the bus: time for an interface with its
# own transmit queue (USB adapters) to send them (4 frames take < 1 ms at 500 kbit/s).
STOP_DRAIN_S = 0.05


class BridgeNode(LifecycleNode):

    def __init__(self, **kwargs: Any) -> None:
        # kwargs go to rclpy's Node (context, parameter_overrides: in-process tests)
        super().__init__('k11_hw_bridge', **kwargs)
        self._cfg = declare_parameters(self, PARAMETERS)
        self.core = None
        self._timers = []
        self._pub_sensors = None
        self._pub_diag = None
        self._mirrors = None
        self._sub = None
        self._services = []

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # ------------------------------------------------------------ lifecycle
    def on_configure(self, state: State) -> TransitionCallbackReturn:
        try:
            config = BridgeConfig.from_dict(
                {k: v for k, v in self._cfg.items() if k not in _NODE_ONLY})
            self.core = BridgeCore(config)
            self.core.open()
        except (BridgeOpenError, KeyError, ValueError, OSError) as exc:
            self.get_logger().error(f'configure failed: {exc}')
            self.core = None
            return TransitionCallbackReturn.FAILURE
        self._pub_sensors = self.create_lifecycle_publisher(Sensors, topics.SENSORS,
                                                            topics.STREAM_QOS)
        self._pub_diag = self.create_lifecycle_publisher(DiagnosticArray, '/diagnostics', 10)
        self._mirrors = None
        from k11_core.rover import RoverParameters  # the rover model's figures, as k11_sim's
        rover = RoverParameters.default()
        self._counts_per_rev = (self._cfg['encoder_counts_per_rev']
                                or float(rover.encoder_counts_per_rev))
        self._cell_capacity_ah = rover.cell_cmax_c / 3600.0  # for the BatteryState mirrors
        if self._cfg['mirror_rate_hz'] > 0:
            pub = self.create_lifecycle_publisher
            self._mirrors = {
                'battery': [pub(BatteryState, name, topics.MIRROR_QOS)
                            for name in topics.STD_BATTERY],
                'imu': pub(Imu, topics.STD_IMU, topics.MIRROR_QOS),
                'navsat': pub(NavSatFix, topics.STD_NAVSAT, topics.MIRROR_QOS),
                'mag': pub(MagneticField, topics.STD_MAG, topics.MIRROR_QOS),
                'joints': pub(JointState, topics.STD_JOINTS, topics.MIRROR_QOS)}
        self.get_logger().info(
            f'CAN {config.interface}:{config.channel} open (DBC {self.core.protocol.dbc_path}); '
            f'phone UDP {self.core.phone_address}; fault injection '
            f'{"ALLOWED" if config.allow_fault_injection else "disabled"}')
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: State) -> TransitionCallbackReturn:
        cfg = self.core.config
        self.core.start()
        self._timers = [
            self.create_timer(1.0 / cfg.sample_rate_hz, self._publish_sensors),
            self.create_timer(1.0 / cfg.command_rate_hz, self._tick),
            self.create_timer(1.0 / self._cfg['diagnostics_rate_hz'], self._publish_diagnostics),
        ]
        if self._mirrors:
            self._timers.append(self.create_timer(1.0 / self._cfg['mirror_rate_hz'],
                                                  self._publish_mirrors))
        self._sub = self.create_subscription(WheelCommand, topics.WHEEL_CMD, self._on_wheel_cmd,
                                             topics.COMMAND_QOS)
        self._services = [
            self.create_service(InjectFault, topics.INJECT_FAULT, self._on_inject_fault),
            self.create_service(ClearFaults, topics.CLEAR_FAULTS, self._on_clear_faults)]
        return super().on_activate(state)

    def _deactivate_entities(self) -> None:
        for timer in self._timers:
            self.destroy_timer(timer)
        self._timers = []
        if self._sub is not None:
            self.destroy_subscription(self._sub)
            self._sub = None
        for srv in self._services:
            self.destroy_service(srv)
        self._services = []
        if self.core is not None:
            self.core.stop_wheels()   # zero set-points now, before we stop listening
            self.core.stop()

    def on_deactivate(self, state: State) -> TransitionCallbackReturn:
        self._deactivate_entities()
        return super().on_deactivate(state)

    def on_cleanup(self, state: State) -> TransitionCallbackReturn:
        if self.core is not None:
            self.core.close()
            self.core = None
        pubs = [self._pub_sensors, self._pub_diag]
        if self._mirrors:
            pubs += self._mirrors.pop('battery') + list(self._mirrors.values())
        for pub in pubs:
            if pub is not None:
                self.destroy_publisher(pub)
        self._pub_sensors = self._pub_diag = self._mirrors = None
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: State) -> TransitionCallbackReturn:
        self._deactivate_entities()
        if self.core is not None:
            self.core.close()
            self.core = None
        return TransitionCallbackReturn.SUCCESS

    # ------------------------------------------------------------ streams
    def _publish_sensors(self) -> None:
        now = self._now_s()
        reading = dataclasses.replace(self.core.sample(fault_time_s=now), stamp_s=now)
        self._pub_sensors.publish(sensors_to_msg(reading))

    def _publish_mirrors(self) -> None:
        """sensor_msgs views of the measured stream for ecosystem tools (as k11_sim does;
        the hardware has no ground truth, so no odometry truth and no battery current)."""
        now = self._now_s()
        reading = dataclasses.replace(self.core.sample(fault_time_s=now), stamp_s=now)
        mirrors = sensor_mirrors(reading, self._counts_per_rev, self._cell_capacity_ah)
        for pub, msg in zip(self._mirrors['battery'], mirrors.batteries):
            pub.publish(msg)
        self._mirrors['imu'].publish(mirrors.imu)
        self._mirrors['navsat'].publish(mirrors.navsat)
        self._mirrors['mag'].publish(mirrors.magnetic_field)
        self._mirrors['joints'].publish(mirrors.wheel_joints)

    def _tick(self) -> None:
        self.core.tick(fault_time_s=self._now_s())

    def _publish_diagnostics(self) -> None:
        msg = DiagnosticArray()
        msg.header.stamp = seconds_to_time(self._now_s())
        for h in self.core.health():
            msg.status.append(DiagnosticStatus(
                level=bytes([h.level]), name=h.name, message=h.message,
                hardware_id=f'k11:{self.core.config.interface}:{self.core.config.channel}',
                values=[KeyValue(key=k, value=v) for k, v in h.values.items()]))
        self._pub_diag.publish(msg)

    def _on_wheel_cmd(self, msg: WheelCommand) -> None:
        decision = self.core.command_wheels(list(msg.wheel_speed_rad_s),
                                            fault_time_s=self._now_s())
        if decision.reason:
            self.get_logger().warning(f'wheel command from {msg.source!r}: {decision.reason}',
                                      throttle_duration_sec=1.0)

    # ------------------------------------------------------------ services
    def _on_inject_fault(self, request: InjectFault.Request,
                         response: InjectFault.Response) -> InjectFault.Response:
        """The request as k11_conversions.fault_service reads it, as the simulator
        does (a past or NaN onset means now), then the bridge's own checks (what
        its hardware can inject, stacking on what it holds)."""
        try:
            fault = injection_from_request(request, self._now_s())
            response.injection_id = self.core.inject_fault(fault)
        except (ValueError, FaultInjectionRefused) as exc:
            response.success, response.message, response.injection_id = False, str(exc), 0
            self.get_logger().warning(f'inject_fault refused: {exc}')
            return response
        response.success = True
        response.message = f'{describe_injection(fault)} (injection {response.injection_id})'
        self.get_logger().warning(f'inject_fault: {response.message}')
        return response

    def _on_clear_faults(self, request: ClearFaults.Request,
                         response: ClearFaults.Response) -> ClearFaults.Response:
        return answer_clear_faults(request, response, self.core.clear_faults, self.get_logger())


def _stop_and_close(node: BridgeNode, why: str) -> None:
    """Zero set-points on the bus, then close it (main()'s last act, whatever ended it)."""
    # A second Ctrl-C / SIGTERM must not cut this short: ignore both until the bus is
    # closed (bounded: a send times out after 10 ms, the receiver joins within 2 s).
    # rclpy.try_shutdown() later restores the handlers it had replaced.
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            signal.signal(sig, signal.SIG_IGN)
        except (ValueError, OSError):   # not the main thread: nothing to guard
            pass
    core, node.core = node.core, None
    state = core.bus_state
    try:
        sent = core.stop_wheels()
        time.sleep(STOP_DRAIN_S)
    finally:
        core.close()
    text = (f'{why}: zero set-points sent to all 4 motor controllers, CAN bus closed' if sent
            else f'{why}: zero set-points could NOT be sent (bus {state}); the controllers '
                 'zero themselves after their 0.5 s command timeout; CAN bus closed')
    try:
        # After SIGINT/SIGTERM the context is shut down: the node's logger would also try
        # (and fail, noisily) to publish on /rosout, so log to the console only.
        logger = node.get_logger() if node.context.ok() else \
            rclpy.logging.get_logger('k11_hw_bridge_main')
        if sent:
            logger.info(text)
        else:
            logger.warning(text)
    except Exception:   # logging after rclpy's shutdown must not hide the stop
        print(f'k11_hw bridge_node: {text}', file=sys.stderr)


def _autostart(nodes: List[BridgeNode]) -> int:
    """configure + activate when ``autostart``; 1 when configure failed (reason logged)."""
    node = nodes[0]
    if node._cfg['autostart']:
        node.trigger_configure()
        if node.core is None:
            return 1
        node.trigger_activate()
    return 0


def _stop(nodes: List[BridgeNode], why: str) -> None:
    node = nodes[0]
    if node.core is not None:
        _stop_and_close(node, why)


def main(args: Optional[List[str]] = None) -> int:
    # The shared main() idiom (events executor, exit 2 naming a bad parameter),
    # with the bridge's own start (lifecycle autostart) and stop (zero set-points
    # on the bus before it closes, on SIGINT and SIGTERM alike).
    return run_nodes([BridgeNode], 'k11_hw_bridge', args, on_start=_autostart, on_stop=_stop)


if __name__ == '__main__':
    sys.exit(main())
