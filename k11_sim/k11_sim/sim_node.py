"""k11_sim: the K11 rover simulator on the graph.

A thin node over ``k11_core.rover.Simulator``: it declares parameters, turns
wheel commands and fault-injection requests into calls on the core, publishes
sensors, ground truth, standard-message mirrors and ``/clock``. No physics here.

Time modes (parameter ``time_mode``):
* ``lockstep`` (default): as fast as the locomotion controller allows. After
  publishing the sensors of time t the simulator waits for the WheelCommand
  computed from them (stamp >= t), then steps; if none comes within
  ``lockstep_timeout_s`` of wall time (no controller yet, or a slow one), it
  steps with the last command. Deterministic given the seed.
* ``realtime``: one simulated second per wall second.
* ``scaled``: ``time_scale`` simulated seconds per wall second.
"""
import math
import time

import numpy as np
from k11_conversions import topics
from k11_conversions.convert import (seconds_to_time, sensors_to_msg, time_to_seconds,
                                     truth_to_msg)
from k11_conversions.mirrors import odometry_msg, sensor_mirrors
from k11_conversions.node_main import run_node
from k11_conversions.params import (Param, ParameterError, declare_parameters,
                                    load_rover_parameters)
from k11_core.faults import FaultInjection, Progression
from k11_core.rover import Simulator, load_scenario
from k11_core.timing import PeriodicGate
from k11_core.types import validate_wheel_command
from k11_msgs.msg import Sensors, WheelCommand, GroundTruth
from k11_msgs.srv import ClearFaults, InjectFault
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import BatteryState, Imu, JointState, MagneticField, NavSatFix


PARAMETERS = (
    Param('seed', -1, 'Seed of every random generator of the simulator; -1 = the '
          "scenario's seed (1 without a scenario)", (-1, 2**31 - 1)),
    Param('sensor_rate_hz', 20.0, 'Rate of /k11/sensors in simulated time, Hz', (1.0, 1000.0)),
    Param('time_mode', 'lockstep', 'How simulated time advances against wall time',
          choices=('lockstep', 'realtime', 'scaled')),
    Param('time_scale', 10.0, 'Simulated seconds per wall second in scaled mode',
          (0.01, 1.0e5)),
    Param('lockstep_timeout_s', 0.5, 'Wall time, s, to wait for the wheel command of the '
          'current step before stepping with the last one (lockstep mode)', (0.001, 60.0)),
    Param('scenario_file', '', 'Scenario YAML (initial SOC, duration, scheduled faults); '
          'empty = nominal'),
    Param('rover_parameters_file', '', 'YAML mapping of RoverParameters overrides '
          '(SI units); empty = the calibrated defaults'),
    Param('initial_soc', -1.0, 'Initial state of charge of every cell, fraction; '
          '-1 = take it from the scenario', (-1.0, 1.0)),
    Param('duration_s', 0.0, 'Stop stepping at this simulated time, s; 0 = the scenario '
          'duration, or never', (0.0, 1.0e7)),
    Param('publish_clock', True, 'Publish /clock (the rest of the graph runs on use_sim_time)'),
    Param('clock_rate_hz', 20.0, 'Rate of /clock in simulated time, Hz; capped at the sensor '
          'rate (every step). Lower it to spare subscribers a callback per step',
          (0.1, 1000.0)),
    Param('truth_rate_hz', 20.0, 'Rate of /k11/ground_truth in simulated time, Hz',
          (0.1, 1000.0)),
    Param('mirror_rate_hz', 5.0, 'Rate of the sensor_msgs/nav_msgs mirrors in simulated time, '
          'Hz; 0 = off', (0.0, 1000.0)),
)

class SimNode(Node):

    def __init__(self):
        super().__init__('k11_sim')
        cfg = declare_parameters(self, PARAMETERS)
        self._cfg = cfg
        scenario = None
        if cfg['scenario_file']:
            try:
                scenario = load_scenario(cfg['scenario_file'])
            except (OSError, ValueError) as exc:
                raise ParameterError(f"scenario_file '{cfg['scenario_file']}': {exc}") from exc
        # A scenario may carry parameter overrides of its own; the file goes on top.
        rover = load_rover_parameters(cfg['rover_parameters_file'],
                                      scenario.parameters if scenario is not None else None)
        self._rover = rover
        seed = cfg['seed'] if cfg['seed'] >= 0 else (scenario.seed if scenario else 1)
        initial_soc = cfg['initial_soc']
        if initial_soc < 0.0:
            initial_soc = scenario.initial_soc if scenario is not None else rover.nominal_initial_soc
        self._dt_s = 1.0 / cfg['sensor_rate_hz']
        self.sim = Simulator(rover, seed=seed, initial_soc=initial_soc,
                             sensor_rate_hz=cfg['sensor_rate_hz'])
        for fault in (scenario.faults if scenario is not None else ()):
            self.sim.inject(fault)
        self._duration_s = cfg['duration_s'] or (scenario.duration_s if scenario else 0.0) or 0.0
        self._scenario_name = scenario.name if scenario is not None else 'nominal'

        self._command = np.zeros(4)
        self._warned = {}
        self._command_stamp_s = -math.inf
        self._eol_reported = 0
        self._finished = False
        # Decimated streams on the grid t = k / rate, so recorders can join them.
        self._truth_gate = PeriodicGate(1.0 / cfg['truth_rate_hz'])
        self._clock_gate = PeriodicGate(1.0 / cfg['clock_rate_hz'])
        self._mirror_gate = (PeriodicGate(1.0 / cfg['mirror_rate_hz'])
                             if cfg['mirror_rate_hz'] > 0 else None)

        self._pub_sensors = self.create_publisher(Sensors, topics.SENSORS, topics.STREAM_QOS)
        self._pub_truth = self.create_publisher(GroundTruth, topics.GROUND_TRUTH,
                                                topics.STREAM_QOS)
        self._pub_clock = (self.create_publisher(ClockMsg, '/clock', topics.CLOCK_QOS)
                           if cfg['publish_clock'] else None)
        self._pub_battery = [self.create_publisher(BatteryState, name, topics.MIRROR_QOS)
                             for name in topics.STD_BATTERY]
        self._pub_imu = self.create_publisher(Imu, topics.STD_IMU, topics.MIRROR_QOS)
        self._pub_navsat = self.create_publisher(NavSatFix, topics.STD_NAVSAT, topics.MIRROR_QOS)
        self._pub_mag = self.create_publisher(MagneticField, topics.STD_MAG, topics.MIRROR_QOS)
        self._pub_joints = self.create_publisher(JointState, topics.STD_JOINTS,
                                                 topics.MIRROR_QOS)
        self._pub_odom = self.create_publisher(Odometry, topics.STD_ODOM_TRUTH,
                                               topics.MIRROR_QOS)
        self.create_subscription(WheelCommand, topics.WHEEL_CMD, self._on_wheel_command,
                                 topics.COMMAND_QOS)
        self.create_service(InjectFault, topics.INJECT_FAULT, self._on_inject_fault)
        self.create_service(ClearFaults, topics.CLEAR_FAULTS, self._on_clear_faults)

        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._last_publish_wall = time.monotonic()
        mode = cfg['time_mode']
        if mode == 'lockstep':
            # Polls for the lockstep timeout; commands normally trigger the step.
            self.create_timer(min(0.01, cfg['lockstep_timeout_s'] / 2), self._on_lockstep_timer,
                              clock=wall)
        else:
            scale = 1.0 if mode == 'realtime' else cfg['time_scale']
            self.create_timer(self._dt_s / scale, self._advance, clock=wall)
        self._publish_outputs()
        self.get_logger().info(
            f"k11_sim up: scenario '{self._scenario_name}', {mode} at "
            f"{cfg['sensor_rate_hz']:g} Hz, initial SOC {initial_soc:.3f}, seed {seed}, "
            f"{len(self.sim.faults)} fault(s) scheduled")

    # -- inputs ---------------------------------------------------------------
    def _on_wheel_command(self, msg: WheelCommand):
        command, reason = validate_wheel_command(msg.wheel_speed_rad_s,
                                                 self._rover.max_wheel_speed_rad_s)
        if reason:
            # Each kind of bad command is logged, a repeated one at most every 2 s.
            now = time.monotonic()
            kind = reason.split(' ')[0]
            if self._warned.get(kind, -math.inf) < now - 2.0:
                self._warned[kind] = now
                self.get_logger().warning(f"wheel command from '{msg.source}': {reason}")
        self._command = command
        self._command_stamp_s = time_to_seconds(msg.header.stamp)
        if self._cfg['time_mode'] == 'lockstep' and \
                self._command_stamp_s >= self.sim.t_s - 1e-9:
            self._advance()

    def _on_inject_fault(self, request, response):
        onset = request.onset_time_s if math.isfinite(request.onset_time_s) else math.nan
        try:
            fault = FaultInjection.checked(request.fault_id, request.magnitude,
                                           max(onset, self.sim.t_s), request.progression,
                                           request.growth_rate_per_s)
            self.sim.inject(fault)
        except ValueError as exc:
            response.success = False
            response.message = str(exc)
            self.get_logger().warning(f'inject_fault refused: {exc}')
            return response
        response.success = True
        response.injection_id = len(self.sim.faults)
        response.message = (f'{fault.fault_id} magnitude {fault.magnitude:g} '
                            f"{fault.parsed.mode.unit} at t={fault.onset_time_s:.2f} s "
                            f"({Progression(fault.progression).name.lower()})")
        self.get_logger().info(f'inject_fault: {response.message}')
        return response

    def _on_clear_faults(self, request, response):
        response.cleared_count = self.sim.clear_faults(request.fault_id)
        response.success = True
        response.message = f'cleared {response.cleared_count} fault(s)'
        return response

    # -- stepping -------------------------------------------------------------
    def _on_lockstep_timer(self):
        if time.monotonic() - self._last_publish_wall >= self._cfg['lockstep_timeout_s']:
            self._advance()

    def _advance(self):
        if self._finished:
            return
        self.sim.step(self._command, self._dt_s)
        self._publish_outputs()
        if self._duration_s and self.sim.t_s >= self._duration_s - 1e-9:
            self._finished = True
            self.get_logger().info(f'duration {self._duration_s:g} s reached; holding')

    def _publish_outputs(self):
        t_s = self.sim.t_s
        if self._pub_clock is not None and self._clock_gate.due(t_s):
            self._pub_clock.publish(ClockMsg(clock=seconds_to_time(t_s)))
        reading = self.sim.sensors()
        self._pub_sensors.publish(sensors_to_msg(reading))
        truth = None
        if self._truth_gate.due(t_s):
            truth = self.sim.truth()
            self._pub_truth.publish(truth_to_msg(truth, self.sim.faults))
        if self._mirror_gate is not None and self._mirror_gate.due(t_s):
            self._publish_mirrors(reading, truth if truth is not None else self.sim.truth())
        events = self.sim.eol_events
        for event in events[self._eol_reported:]:
            self.get_logger().warning(f'EOL event {event.name} at t={event.t_s:.2f} s: '
                                      f'{event.detail}')
        self._eol_reported = len(events)
        self._last_publish_wall = time.monotonic()

    def _publish_mirrors(self, reading, truth):
        per_string = len(truth.cell_soc) // 2
        mirrors = sensor_mirrors(
            reading, self._rover.encoder_counts_per_rev, self._rover.cell_cmax_c / 3600.0,
            string_current_a=truth.string_current_a,
            string_soc=[float(np.mean(truth.cell_soc[k * per_string:(k + 1) * per_string]))
                        for k in range(2)])
        for pub, msg in zip(self._pub_battery, mirrors.batteries):
            pub.publish(msg)
        self._pub_imu.publish(mirrors.imu)
        self._pub_navsat.publish(mirrors.navsat)
        self._pub_mag.publish(mirrors.magnetic_field)
        self._pub_joints.publish(mirrors.wheel_joints)
        self._pub_odom.publish(odometry_msg(truth.t_s, truth.x_m, truth.y_m, truth.theta_rad,
                                            truth.v_m_s, truth.omega_rad_s))


def main(args=None):
    run_node(SimNode, 'k11_sim', args)


if __name__ == '__main__':
    main()
