"""k11_dx: a diagnoser on the graph (paper 7.1), one thin node for every core here.

The node declares its parameters, converts messages and calls the core
(``k11_dx.core.DiagnoserCore``: ``qed`` or ``mmae``); it publishes the core's
diagnosis on /k11/diagnosis whenever it changes and a human-readable status on
/diagnostics. No diagnosis logic here.

Input, parameter ``input``:

* ``batch`` (default; the synced graph of ``./k11 mission``): /k11/sensors_batch,
  every sample with the command that answered it.
* ``stream`` (the rover, or any unsynced graph): /k11/sensors and /k11/wheel_cmd.
  A command is stamped with the sample it answers; a sample whose command does not
  come before the next sample is taken with the command held before it.

In a synced run the node is a participant of the sync point
(``sync_participant``): each 1 s block is acknowledged after its batch is
diagnosed, so the diagnosis reaches the controller at the same simulated time on
every run.
"""
from __future__ import annotations

import dataclasses
from typing import Any, Callable, Dict, List, Optional, Tuple

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node

from k11_conversions import topics
from k11_conversions.convert import (
    batch_msg_to_readings,
    msg_to_sensors,
    seconds_to_time,
    time_to_seconds,
)
from k11_conversions.node_main import quiet_subscription, run_node, run_nodes
from k11_conversions.params import Param, ParameterError, declare_parameters
from k11_conversions.sync import SyncParticipant
from k11_core.diagnosis import DiagnosisState
from k11_core.rover import load_rover_parameters
from k11_dx.core import DiagnoserCore
from k11_msgs.msg import Diagnosis, FaultCandidate, Sensors, SensorsBatch, WheelCommand


def _qed(params) -> DiagnoserCore:
    from k11_dx.qed import QedDiagnoser
    return QedDiagnoser(params)


def _mmae(params) -> DiagnoserCore:
    from k11_dx.mmae import MmaeDiagnoser
    return MmaeDiagnoser(params)


CORES: Dict[str, Callable[..., DiagnoserCore]] = {'qed': _qed, 'mmae': _mmae}

PARAMETERS = (
    Param('algorithm', 'qed', "Diagnoser core: 'qed' (qualitative event-based, paper 7.1.1) "
          "or 'mmae' (a bank of model-based filters over fault hypotheses)",
          choices=tuple(CORES)),
    Param('diagnoser_name', '', "Diagnosis.diagnoser of the messages; '' = the algorithm's "
          'name'),
    Param('sync_participant', '', "Name acknowledged at the sync point (one of the "
          "simulator's sync_participants); '' = the node's name (k11_dx, or what "
          '__node:= renames it to); unused when no sync blocks come'),
    Param('input', 'batch', "'batch' = /k11/sensors_batch; 'stream' = /k11/sensors with "
          '/k11/wheel_cmd', choices=('batch', 'stream')),
    Param('rover_parameters_file', '', 'YAML of RoverParameters overrides (the model the '
          'observers use); empty = the calibrated defaults'),
    Param('diagnostics_period_s', 1.0, 'Period of /diagnostics (ROS time), s', (0.05, 60.0)),
)

_LEVELS = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR,
           DiagnosticStatus.STALE)


def diagnosis_msg(state: DiagnosisState, diagnoser: str) -> Diagnosis:
    """A k11_msgs/Diagnosis from a core's DiagnosisState (NaN times -> zero stamps)."""
    msg = Diagnosis(diagnoser=diagnoser, status=int(state.status))
    msg.header.stamp = seconds_to_time(state.stamp_s)
    msg.detection_time = seconds_to_time(state.detection_time_s)     # NaN -> zero time
    msg.isolation_time = seconds_to_time(state.isolation_time_s)
    msg.candidates = [FaultCandidate(fault_id=c.fault_id, magnitude=float(c.magnitude),
                                     magnitude_std=float(c.magnitude_std),
                                     weight=float(c.weight)) for c in state.candidates]
    return msg


def dx_from_parameters(cfg: Dict[str, Any]) -> Tuple[DiagnoserCore, str]:
    """The diagnoser core of the node's parameters ``cfg`` and the name its messages carry;
    ParameterError naming the file when the rover parameters cannot be read."""
    try:
        rover = load_rover_parameters(cfg['rover_parameters_file'])
    except ValueError as exc:
        raise ParameterError(str(exc)) from None
    core = CORES[cfg['algorithm']](rover)
    return core, cfg['diagnoser_name'] or core.name


class DxNode(Node):

    def __init__(self, default_algorithm: str = 'qed') -> None:
        super().__init__('k11_dx')
        table = tuple(dataclasses.replace(p, default=default_algorithm)
                      if p.name == 'algorithm' else p for p in PARAMETERS)
        cfg = declare_parameters(self, table)
        self.core, self.diagnoser = dx_from_parameters(cfg)
        self.samples = 0
        self.refused = 0
        self._last_sample_t: Optional[float] = None
        self._pending = None           # (stamp, reading) waiting for its command (stream)
        self._held_command = np.zeros(4)
        self._pub = self.create_publisher(Diagnosis, topics.DIAGNOSIS,
                                          topics.LATCHED_HISTORY_QOS)
        self._pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        quiet = quiet_subscription()
        inputs: List[str] = []
        if cfg['input'] == 'batch':
            self.create_subscription(SensorsBatch, topics.SENSORS_BATCH, self._on_batch,
                                     topics.BATCH_QOS, event_callbacks=quiet)
            inputs.append(topics.SENSORS_BATCH)
        else:
            self.create_subscription(Sensors, topics.SENSORS, self._on_sensors,
                                     topics.STREAM_QOS, event_callbacks=quiet)
            self.create_subscription(WheelCommand, topics.WHEEL_CMD, self._on_command,
                                     topics.COMMAND_QOS, event_callbacks=quiet)
        self.sync = SyncParticipant(self, cfg['sync_participant'] or self.get_name(), inputs,
                                    lambda index, end_s: True)
        self.sync.publish(self._pub, diagnosis_msg(self.core.state(), self.diagnoser),
                          topics.DIAGNOSIS)
        self._diag_period_s = cfg['diagnostics_period_s']
        self.create_timer(self._diag_period_s, self._publish_diagnostics)

    # -- input ------------------------------------------------------------------
    def _take(self, reading, command) -> None:
        self.samples += 1
        self._last_sample_t = reading.stamp_s
        state = self.core.update(reading, command)
        if state is not None:
            self.sync.publish(self._pub, diagnosis_msg(state, self.diagnoser), topics.DIAGNOSIS)

    def _on_batch(self, msg: SensorsBatch) -> None:
        try:
            readings, commands = batch_msg_to_readings(msg)
        except ValueError as exc:
            self.refused += 1
            self.get_logger().error(f'sensors batch refused: {exc}')
        else:
            for reading, command in zip(readings, commands):
                self._take(reading, command)
        self.sync.received(topics.SENSORS_BATCH)

    def _on_sensors(self, msg: Sensors) -> None:
        if self._pending is not None:      # its command never came: the held one acts
            self._take(self._pending[1], self._held_command)
        reading = msg_to_sensors(msg)
        self._pending = (reading.stamp_s, reading)

    def _on_command(self, msg: WheelCommand) -> None:
        command = np.asarray(msg.wheel_speed_rad_s, dtype=float)
        if command.shape != (4,) or not np.all(np.isfinite(command)):
            self.refused += 1
            self.get_logger().warning(f'wheel command refused: {list(command)}')
            return
        self._held_command = command
        stamp = time_to_seconds(msg.header.stamp)
        if self._pending is not None and self._pending[0] == stamp:
            self._take(self._pending[1], command)
            self._pending = None

    # -- /diagnostics -----------------------------------------------------------
    def _publish_diagnostics(self) -> None:
        level, text = self.core.health()
        state = self.core.state()
        if self.samples == 0:
            level, text = 3, 'no sensor samples yet'
        status = DiagnosticStatus(level=_LEVELS[min(max(int(level), 0), 3)],
                                  name=f'k11_dx/{self.diagnoser}', hardware_id='k11',
                                  message=f'{state.status_name}: {text}')
        status.values = [
            KeyValue(key='status', value=state.status_name),
            KeyValue(key='candidates', value=', '.join(
                f'{c.fault_id} ({c.weight:.2f})' for c in state.candidates)),
            KeyValue(key='samples', value=str(self.samples)),
            KeyValue(key='refused_messages', value=str(self.refused)),
            KeyValue(key='last_sample_s', value=f'{self._last_sample_t}')]
        out = DiagnosticArray(status=[status])
        out.header.stamp = self.get_clock().now().to_msg()
        self._pub_diag.publish(out)


def main(args: Optional[List[str]] = None) -> None:
    """``qed_node``: the node, algorithm qed unless the parameter says otherwise."""
    run_node(DxNode, 'k11_dx', args)


def mmae_main(args: Optional[List[str]] = None) -> None:
    """``mmae_node``: the same node with algorithm mmae by default."""
    run_nodes([lambda: DxNode('mmae')], 'k11_dx', args)


if __name__ == '__main__':
    main()
