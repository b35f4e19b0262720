"""k11_sim: the K11 rover simulator on the graph.

A thin node over ``k11_core.rover.Simulator``: it declares parameters, turns
wheel commands and fault-injection requests into calls on the core, publishes
sensors, ground truth, standard-message mirrors and ``/clock``. No physics here.

Time modes (parameter ``time_mode``):
* ``blocks``: as fast as the graph allows, reproducibly. Simulated time
  advances in sync blocks of ``block_period_s`` (k11_core.sync): after each
  block the simulator publishes SyncBlock and waits until every participant
  named in ``sync_participants`` has acknowledged it. The wheel commands come
  from a controller in this process (``k11_sim sim_lc``) sample by sample, or,
  without one, from /k11/wheel_cmd (held between blocks). Deterministic given
  the seed when the controller is in process.
* ``lockstep``: per sample across processes: after publishing the sensors of
  time t the simulator waits for the WheelCommand computed from them (stamp >= t),
  then steps; if none comes within ``lockstep_timeout_s`` of wall time, it
  steps with the held command. For a controller in another process.
* ``realtime``: one simulated second per wall second.
* ``scaled``: ``time_scale`` simulated seconds per wall second.

In every mode a command passes the shared command safety of the real rover
(k11_core.command_safety: non-finite refusal, clamp, acceleration limit) and is
held only for ``command_timeout_s`` of simulated time (the motor controllers'
CAN timeout); then the wheels are commanded to zero, logged. Each step (sensors,
the controller in process, command safety, the simulator) is the core's
``k11_core.loop.ClosedLoop``, the loop in-process evaluation runs
(``k11_core.stream.ClosedLoopRun``): the same seed, scenario and plan give the same
samples in process and through the graph.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Dict, List, Optional, Tuple

from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import BatteryState, Imu, JointState, MagneticField, NavSatFix
from std_srvs.srv import SetBool

from k11_conversions import topics
from k11_conversions.convert import (
    seconds_to_time,
    sensors_batch_msg,
    sensors_to_msg,
    time_to_seconds,
    truth_to_msg,
)
from k11_conversions.fault_service import answer_clear_faults, injection_from_request
from k11_conversions.fault_service import describe as describe_injection
from k11_conversions.mirrors import odometry_msg, sensor_mirrors
from k11_conversions.node_main import quiet_publisher, quiet_subscription, run_node
from k11_conversions.params import Param, ParameterError, declare_parameters
from k11_conversions.sync import counts_fields
from k11_core.command_safety import CommandDecision, CommandSafety
from k11_core.loop import ClosedLoop, simulator_safety_limits
from k11_core.rover import Simulator, load_rover_parameters, load_scenario
from k11_core.sync import DEFAULT_BLOCK_PERIOD_S, BlockCoordinator, block_end_s
from k11_core.timing import PeriodicGate
from k11_core.types import per_string_mean
from k11_msgs.msg import GroundTruth, Sensors, SensorsBatch, SyncAck, SyncBlock, WheelCommand
from k11_msgs.srv import ClearFaults, InjectFault

if TYPE_CHECKING:
    import numpy.typing as npt
    from rclpy.publisher import Publisher

    from k11_core.rover import RoverParameters, TruthState
    from k11_core.sync import PublicationCounter
    from k11_core.types import SensorReading
    from k11_lc.lc_node import LcNode

TIME_MODES = ('blocks', 'lockstep', 'realtime', 'scaled')

PARAMETERS = (
    Param('seed', -1, 'Seed of every random generator of the simulator; -1 = the '
          "scenario's seed (1 without a scenario)", (-1, 2**31 - 1)),
    Param('sensor_rate_hz', 20.0, 'Rate of /k11/sensors in simulated time, Hz', (1.0, 1000.0)),
    Param('time_mode', 'lockstep', 'How simulated time advances against wall time',
          choices=TIME_MODES),
    Param('time_scale', 10.0, 'Simulated seconds per wall second in scaled mode',
          (0.01, 1.0e5)),
    Param('lockstep_timeout_s', 0.5, 'Wall time, s, to wait for the wheel command of the '
          'current step before stepping with the last one (lockstep mode)', (0.001, 60.0)),
    Param('block_period_s', DEFAULT_BLOCK_PERIOD_S, 'Simulated seconds per sync block and per '
          '/k11/sensors_batch message (a whole number of samples)', (0.01, 100.0)),
    Param('sync_participants', '', 'Comma-separated participant names whose SyncAck each '
          'block waits for (blocks mode), e.g. "k11_recorder,k11_dx"; empty = none'),
    Param('sync_warn_s', 10.0, 'Wall time, s, a block may wait for acks before the missing '
          'participants are logged (and again every such interval)', (0.1, 3600.0)),
    Param('command_timeout_s', 0.5, 'Simulated time, s, a wheel command is held without a '
          "new one before the wheels are commanded to zero (the motor controllers' CAN "
          'timeout)', (0.01, 60.0)),
    Param('max_wheel_accel_rad_s2', 4.0, 'Acceleration limit of the commanded wheel speed, '
          "rad/s^2 (the motor controllers' ramp, as the hardware bridge applies it)",
          (0.01, 1.0e6)),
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
          'rate (every step); in blocks mode at most once per block. Lower it to spare '
          'subscribers a callback per step', (0.1, 1000.0)),
    Param('truth_rate_hz', 20.0, 'Rate of /k11/ground_truth in simulated time, Hz',
          (0.1, 1000.0)),
    Param('mirror_rate_hz', 5.0, 'Rate of the sensor_msgs/nav_msgs mirrors in simulated time, '
          'Hz; 0 = off', (0.0, 1000.0)),
)


def parse_participants(text: str) -> Tuple[str, ...]:
    """'a, b' -> ('a', 'b'); ParameterError on an empty or repeated name."""
    names = tuple(n.strip() for n in text.split(',')) if text.strip() else ()
    if any(not n for n in names) or len(set(names)) != len(names):
        raise ParameterError(f"parameter 'sync_participants' = {text!r}: expected distinct "
                             'comma-separated names')
    return names


@dataclass(frozen=True)
class SimSetup:
    """What the simulator node makes of its parameters (``sim_setup``): also what the
    in-process engine (``k11_inprocess.engine``) steps."""

    simulator: Simulator
    rover: RoverParameters
    seed: int
    initial_soc: float
    dt_s: float
    duration_s: float
    """Stop stepping at this simulated time, s; 0 = never."""
    scenario_name: str
    max_wheel_accel_rad_s2: float
    command_timeout_s: float

    def safety(self) -> CommandSafety:
        """The command safety of the simulated rover (a new one, holding no command)."""
        return CommandSafety(simulator_safety_limits(
            self.rover, self.dt_s, max_accel_rad_s2=self.max_wheel_accel_rad_s2,
            watchdog_timeout_s=self.command_timeout_s))


def sim_setup(cfg: Dict[str, Any]) -> SimSetup:
    """The simulator of the node's parameters ``cfg`` (its scenario's faults scheduled);
    ParameterError (one line naming the file or parameter) when it cannot be made."""
    scenario = None
    if cfg['scenario_file']:
        try:
            scenario = load_scenario(cfg['scenario_file'])
        except (OSError, ValueError) as exc:
            # One line naming the file and the key (k11_core.yamlfile / scenario).
            text = ' '.join(str(exc).split())
            raise ParameterError(text if cfg['scenario_file'] in text else
                                 f"scenario_file '{cfg['scenario_file']}': {text}") from None
    # A scenario may carry parameter overrides of its own; the file goes on top.
    try:
        rover = load_rover_parameters(cfg['rover_parameters_file'],
                                      scenario.parameters if scenario is not None else None)
    except ValueError as exc:
        raise ParameterError(str(exc)) from None
    seed = cfg['seed'] if cfg['seed'] >= 0 else (scenario.seed if scenario else 1)
    initial_soc = cfg['initial_soc']
    if initial_soc < 0.0:
        initial_soc = (scenario.initial_soc if scenario is not None
                       else rover.nominal_initial_soc)
    dt_s = 1.0 / cfg['sensor_rate_hz']
    steps_per_block = cfg['block_period_s'] / dt_s
    if abs(steps_per_block - round(steps_per_block)) > 1e-6:
        raise ParameterError(f"parameter 'block_period_s' = {cfg['block_period_s']}: not a "
                             f"whole number of {dt_s:g} s samples")
    sim = Simulator(rover, seed=seed, initial_soc=initial_soc,
                    sensor_rate_hz=cfg['sensor_rate_hz'])
    for fault in (scenario.faults if scenario is not None else ()):
        sim.inject(fault)
    duration_s = cfg['duration_s'] or (scenario.duration_s if scenario else 0.0) or 0.0
    return SimSetup(sim, rover, seed, initial_soc, dt_s, duration_s,
                    scenario.name if scenario is not None else 'nominal',
                    cfg['max_wheel_accel_rad_s2'], cfg['command_timeout_s'])


class SimNode(Node):
    """``controller``: an object with ``on_reading(reading) -> command``,
    ``refresh_outputs()``, ``received`` (topic -> count), ``INPUT_TOPICS`` and
    ``input_listener`` — the k11_lc node when both run in one process."""

    def __init__(self, controller: Optional[LcNode] = None,
                 counter: Optional[PublicationCounter] = None) -> None:
        super().__init__('k11_sim')
        cfg = declare_parameters(self, PARAMETERS)
        self._cfg = cfg
        setup = sim_setup(cfg)
        mode = cfg['time_mode']
        participants = parse_participants(cfg['sync_participants'])
        if participants and mode != 'blocks':
            raise ParameterError(f"parameter 'sync_participants' needs time_mode 'blocks' "
                                 f"(time_mode is '{mode}')")
        rover, seed, initial_soc = setup.rover, setup.seed, setup.initial_soc
        self._rover = rover
        self._dt_s = setup.dt_s
        self.sim = setup.simulator
        self._duration_s = setup.duration_s
        self._scenario_name = setup.scenario_name
        # The step (k11_core.loop, as in-process evaluation runs it): sensors, the
        # controller in process (else the commands from /k11/wheel_cmd), command safety.
        self._loop = ClosedLoop(self.sim, None if controller is None else controller.on_reading,
                                setup.safety(), self._dt_s)
        self._watchdog_logged = False
        self._warned = {}
        self._eol_reported = 0
        self._finished = False
        # Decimated streams on the grid t = k / rate, so recorders can join them.
        self._truth_gate = PeriodicGate(1.0 / cfg['truth_rate_hz'])
        self._clock_gate = PeriodicGate(1.0 / cfg['clock_rate_hz'])
        self._mirror_gate = (PeriodicGate(1.0 / cfg['mirror_rate_hz'])
                             if cfg['mirror_rate_hz'] > 0 else None)
        self._controller = controller
        self._coordinator = BlockCoordinator(participants, cfg['block_period_s'])
        if counter is not None:
            self._coordinator.own = counter
        self._counter = self._coordinator.own
        self._block = 0
        self._block_readings = []
        self._block_commands = []
        self._wait_started = time.monotonic()
        self._wait_warned = self._wait_started
        self._last_reading = None

        quiet = quiet_publisher()
        self._pub_sensors = self.create_publisher(Sensors, topics.SENSORS, topics.STREAM_QOS,
                                                  event_callbacks=quiet)
        self._pub_batch = self.create_publisher(SensorsBatch, topics.SENSORS_BATCH,
                                                topics.BATCH_QOS, event_callbacks=quiet)
        self._pub_truth = self.create_publisher(GroundTruth, topics.GROUND_TRUTH,
                                                topics.STREAM_QOS, event_callbacks=quiet)
        self._pub_clock = (self.create_publisher(ClockMsg, '/clock', topics.CLOCK_QOS,
                                                 event_callbacks=quiet)
                           if cfg['publish_clock'] else None)
        self._pub_battery = [self.create_publisher(BatteryState, name, topics.MIRROR_QOS,
                                                   event_callbacks=quiet)
                             for name in topics.STD_BATTERY]
        self._pub_imu = self.create_publisher(Imu, topics.STD_IMU, topics.MIRROR_QOS,
                                              event_callbacks=quiet)
        self._pub_navsat = self.create_publisher(NavSatFix, topics.STD_NAVSAT, topics.MIRROR_QOS,
                                                 event_callbacks=quiet)
        self._pub_mag = self.create_publisher(MagneticField, topics.STD_MAG, topics.MIRROR_QOS,
                                              event_callbacks=quiet)
        self._pub_joints = self.create_publisher(JointState, topics.STD_JOINTS,
                                                 topics.MIRROR_QOS, event_callbacks=quiet)
        self._pub_odom = self.create_publisher(Odometry, topics.STD_ODOM_TRUTH,
                                               topics.MIRROR_QOS, event_callbacks=quiet)
        self._pub_block = self.create_publisher(SyncBlock, topics.SYNC_BLOCK, topics.SYNC_QOS)
        self._mirror_pubs = (*self._pub_battery, self._pub_imu, self._pub_navsat, self._pub_mag,
                             self._pub_joints, self._pub_odom)
        # Outside blocks mode every stream is always published (a tool may join
        # at any time); in blocks mode a stream nobody subscribes to is skipped,
        # checked once per block.
        self._wanted = {}
        self._refresh_wanted(force=mode != 'blocks')
        if controller is None:
            self.create_subscription(WheelCommand, topics.WHEEL_CMD, self._on_wheel_command,
                                     topics.COMMAND_QOS, event_callbacks=quiet_subscription())
        else:
            controller.input_listener = self._maybe_run_block
        self.create_subscription(SyncAck, topics.SYNC_ACK, self._on_ack, topics.SYNC_READER_QOS)
        self.create_service(InjectFault, topics.INJECT_FAULT, self._on_inject_fault)
        self.create_service(ClearFaults, topics.CLEAR_FAULTS, self._on_clear_faults)
        # Pause (the ground station, issue 28): no new block (blocks mode) or step starts.
        self._paused = False
        self.create_service(SetBool, topics.SIM_PAUSE, self._on_pause)

        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._last_publish_wall = time.monotonic()
        if mode == 'blocks':
            # Acks and controller inputs trigger the next block; the timer runs
            # blocks when nobody is waited for, and logs long waits.
            self.create_timer(0.001 if not participants else 0.05, self._maybe_run_block,
                              clock=wall)
            self._publish_block()
        elif mode == 'lockstep':
            # Polls for the lockstep timeout; commands normally trigger the step.
            self.create_timer(min(0.01, cfg['lockstep_timeout_s'] / 2), self._on_lockstep_timer,
                              clock=wall)
            self._publish_outputs()
        else:
            scale = 1.0 if mode == 'realtime' else cfg['time_scale']
            self.create_timer(self._dt_s / scale, self._advance, clock=wall)
            self._publish_outputs()
        where = ('controller in process' if controller is not None else
                 'commands from ' + topics.WHEEL_CMD)
        self.get_logger().info(
            f"k11_sim up: scenario '{self._scenario_name}', {mode} at "
            f"{cfg['sensor_rate_hz']:g} Hz ({where}), initial SOC {initial_soc:.3f}, seed {seed}, "
            f"{len(self.sim.faults)} fault(s) scheduled"
            + (f', sync participants {list(participants)}' if mode == 'blocks' else ''))

    # -- inputs ---------------------------------------------------------------
    def _on_wheel_command(self, msg: WheelCommand) -> None:
        self._take_command(msg.wheel_speed_rad_s, msg.source)
        stamp_s = time_to_seconds(msg.header.stamp)
        if self._cfg['time_mode'] == 'lockstep' and stamp_s >= self.sim.t_s - 1e-9:
            self._advance()

    def _take_command(self, speeds: npt.ArrayLike, source: str) -> None:
        self._log_decision(self._loop.command(speeds), source)

    def _log_decision(self, decision: CommandDecision, source: str) -> None:
        if decision.reason:
            # Each kind of bad command is logged, a repeated one at most every 2 s.
            now = time.monotonic()
            kind = decision.reason.replace('refused: ', '').split(' ')[0]
            if self._warned.get(kind, -math.inf) < now - 2.0:
                self._warned[kind] = now
                self.get_logger().warning(f"wheel command from '{source}': {decision.reason}")
        if decision.accepted and self._watchdog_logged:
            self._watchdog_logged = False
            self.get_logger().info(f'wheel commands again at t={self.sim.t_s:.2f} s')

    def _on_inject_fault(self, request: InjectFault.Request,
                         response: InjectFault.Response) -> InjectFault.Response:
        """The request as k11_conversions.fault_service reads it (a past or NaN onset
        means now; beyond MAX_TIME_S refused), then the simulator's own checks
        (stacking on the faults it holds). Ids are monotonic, never reused."""
        try:
            fault = injection_from_request(request, self.sim.t_s)
            injection_id = self.sim.inject(fault)
        except ValueError as exc:
            response.success = False
            response.message = str(exc)
            response.injection_id = 0
            self.get_logger().warning(f'inject_fault refused: {exc}')
            return response
        response.success = True
        response.injection_id = injection_id
        response.message = f'{describe_injection(fault)} (injection {injection_id})'
        self.get_logger().info(f'inject_fault: {response.message}')
        return response

    def _on_clear_faults(self, request: ClearFaults.Request,
                         response: ClearFaults.Response) -> ClearFaults.Response:
        return answer_clear_faults(request, response, self.sim.clear_faults, self.get_logger())

    def _on_pause(self, request: SetBool.Request, response: SetBool.Response
                  ) -> SetBool.Response:
        """data true: hold simulated time after the block (or step) under way; false:
        go on. Pausing changes when blocks run, never what they hold."""
        was, self._paused = self._paused, bool(request.data)
        response.success = True
        response.message = (f"{'paused' if self._paused else 'resumed'} at "
                            f't={self.sim.t_s:.2f} s' + ('' if was != self._paused
                                                         else ' (already)'))
        self.get_logger().info(f'pause: {response.message}')
        if not self._paused:
            self._maybe_run_block()
        return response

    # -- sync blocks ----------------------------------------------------------
    def _on_ack(self, msg: SyncAck) -> None:
        counts = dict(zip(msg.topics, (int(n) for n in msg.published_counts)))
        # An ack of a block not published yet is another graph's (a second run on the
        # domain) or a stranger's: ignored, or it would release the block too early.
        if not self._coordinator.record_ack(msg.participant, int(msg.index), counts,
                                            msg.input_topics, current=self._block):
            n = self._coordinator.intrusions
            if int(msg.index) > self._block and (n <= 10 or n % 100 == 0):
                self.get_logger().warning(
                    f"sync: ignored {msg.participant!r}'s SyncAck of block {msg.index}, "
                    f'after the last block published ({self._block}; {n} so far): another '
                    'publisher on /k11/sync/ack?')
        self._maybe_run_block()

    def _inputs_complete(self) -> bool:
        """Every message the members published is in: the acks, and what the
        in-process controller subscribes to."""
        coordinator = self._coordinator
        if not coordinator.complete(self._block):
            return False
        if self._controller is not None:
            totals = coordinator.totals()
            received = self._controller.received
            if any(received.get(t, 0) < totals.get(t, 0) for t in self._controller.INPUT_TOPICS):
                return False
        if self._block == 0:
            # Ready: every participant's inputs that we publish are matched.
            for topic, names in coordinator.input_topics().items():
                pub = self._publisher_of(topic)
                if pub is not None and pub.get_subscription_count() < len(names):
                    return False
        return True

    def _publisher_of(self, topic: str) -> Optional[Publisher]:
        for pub in (self._pub_sensors, self._pub_batch, self._pub_truth, self._pub_clock,
                    self._pub_block, *self._mirror_pubs):
            if pub is not None and pub.topic_name == topic:
                return pub
        if self._controller is not None:
            return self._controller.publisher_of(topic)
        return None

    def _maybe_run_block(self) -> None:
        if self._cfg['time_mode'] != 'blocks' or self._finished or self._paused:
            return
        if not self._inputs_complete():
            now = time.monotonic()
            if now - self._wait_warned >= self._cfg['sync_warn_s']:
                self._wait_warned = now
                self.get_logger().warning(self._waiting_text(now - self._wait_started))
            return
        self._run_block()
        self._wait_started = self._wait_warned = time.monotonic()

    def _waiting_text(self, waited_s: float) -> str:
        missing = self._coordinator.missing(self._block)
        what = (f"participant(s) {', '.join(missing)}" if missing
                else "the controller's inputs or the participants' subscriptions")
        return (f'sync block {self._block} (t={self.sim.t_s:.2f} s): waited {waited_s:.1f} s '
                f'for {what}')

    def _refresh_wanted(self, force: bool = False) -> None:
        for pub in (self._pub_sensors, self._pub_batch, self._pub_truth, *self._mirror_pubs):
            self._wanted[pub] = force or pub.get_subscription_count() > 0
        if self._controller is not None:
            self._controller.refresh_outputs()

    def _run_block(self) -> None:
        """Simulate one block of samples, publish them, then the SyncBlock."""
        end_s = block_end_s(self._block + 1, self._cfg['block_period_s'])
        self._refresh_wanted()
        while self.sim.t_s < end_s - 1e-9 and not self._finished:
            self._advance()
        self._block += 1
        self._publish_block()

    def _publish_block(self) -> None:
        if self._block_readings:
            self._send_batch()
        t_s = self.sim.t_s
        if self._pub_clock is not None and self._block > 0:
            self._pub_clock.publish(ClockMsg(clock=seconds_to_time(t_s)))
        msg = SyncBlock(index=self._block, period_s=float(self._cfg['block_period_s']),
                        participants=list(self._coordinator.participants))
        msg.header.stamp = seconds_to_time(block_end_s(self._block,
                                                       self._cfg['block_period_s']))
        msg.topics, msg.published_counts = counts_fields(self._coordinator.totals())
        self._pub_block.publish(msg)

    def _send_batch(self) -> None:
        if self._wanted.get(self._pub_batch):
            self._send(self._pub_batch, sensors_batch_msg(self._block_readings,
                                                          self._block_commands))
        self._block_readings = []
        self._block_commands = []

    def _send(self, pub: Publisher, msg: Any) -> None:
        pub.publish(msg)
        self._counter.add(pub.topic_name)

    # -- stepping -------------------------------------------------------------
    def _on_lockstep_timer(self) -> None:
        if time.monotonic() - self._last_publish_wall >= self._cfg['lockstep_timeout_s']:
            self._advance()

    def _advance(self) -> None:
        """One sample: read the sensors of time t, get the command, step to t + dt."""
        if self._finished:
            return
        blocks = self._cfg['time_mode'] == 'blocks'
        if self._paused and not blocks:
            return   # paused: time holds (in blocks mode the block under way completes)
        t_s = self.sim.t_s
        if blocks:
            reading = self._publish_sample(t_s)
        else:
            reading = self._last_reading
        sample = self._loop.respond(reading)
        if sample.decision is not None:
            self._log_decision(sample.decision, 'k11_lc (in process)')
        if sample.watchdog_tripped:
            self._watchdog_logged = True
            self.get_logger().warning(
                f'no wheel command for {self._cfg["command_timeout_s"]:g} s at t={t_s:.2f} s: '
                'commanding zero (motor controller timeout)')
        self._block_readings.append(reading)
        self._block_commands.append(sample.command_rad_s)
        self._loop.advance()
        if not blocks:
            self._publish_outputs()
            if len(self._block_readings) * self._dt_s >= self._cfg['block_period_s'] - 1e-9:
                self._send_batch()
        self._report_events()
        if self._duration_s and self.sim.t_s >= self._duration_s - 1e-9:
            self._finished = True
            self.get_logger().info(f'duration {self._duration_s:g} s reached; holding')

    def _report_events(self) -> None:
        events = self.sim.eol_events
        for event in events[self._eol_reported:]:
            self.get_logger().warning(f'EOL event {event.name} at t={event.t_s:.2f} s: '
                                      f'{event.detail}')
        self._eol_reported = len(events)

    def _publish_sample(self, t_s: float) -> SensorReading:
        """Publish the sample of time t_s (sensors, and truth and mirrors when due)."""
        wanted = self._wanted
        reading = self._loop.sense()
        if wanted[self._pub_sensors]:
            self._send(self._pub_sensors, sensors_to_msg(reading))
        truth = None
        if self._truth_gate.due(t_s) and wanted[self._pub_truth]:
            truth = self.sim.truth()
            self._send(self._pub_truth, truth_to_msg(truth, self.sim.faults))
        if self._mirror_gate is not None and self._mirror_gate.due(t_s) \
                and any(wanted[p] for p in self._mirror_pubs):
            self._publish_mirrors(reading, truth if truth is not None else self.sim.truth())
        return reading

    def _publish_outputs(self) -> None:
        """Outside blocks mode: the sample of the current time, and /clock."""
        t_s = self.sim.t_s
        if self._pub_clock is not None and self._clock_gate.due(t_s):
            self._pub_clock.publish(ClockMsg(clock=seconds_to_time(t_s)))
        self._last_reading = self._publish_sample(t_s)
        self._last_publish_wall = time.monotonic()

    def _publish_mirrors(self, reading: SensorReading, truth: TruthState) -> None:
        mirrors = sensor_mirrors(
            reading, self._rover.encoder_counts_per_rev, self._rover.cell_cmax_c / 3600.0,
            string_current_a=truth.string_current_a,
            string_soc=per_string_mean(truth.cell_soc))
        for pub, msg in zip(self._pub_battery, mirrors.batteries):
            self._send(pub, msg)
        self._send(self._pub_imu, mirrors.imu)
        self._send(self._pub_navsat, mirrors.navsat)
        self._send(self._pub_mag, mirrors.magnetic_field)
        self._send(self._pub_joints, mirrors.wheel_joints)
        self._send(self._pub_odom, odometry_msg(truth.t_s, truth.x_m, truth.y_m, truth.theta_rad,
                                                truth.v_m_s, truth.omega_rad_s))


def main(args: Optional[List[str]] = None) -> None:
    run_node(SimNode, 'k11_sim', args)


if __name__ == '__main__':
    main()
