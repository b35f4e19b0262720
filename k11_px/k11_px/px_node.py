"""k11_px: the prognoser on the graph (paper 7.2), a thin node over ``PrognoserCore``.

It declares its parameters, converts messages and calls the core; predictions run in
a worker thread off the sensor path (``schedule``: periodic and on every new
diagnosis or plan, published at a fixed simulated delay in a synced run so that
runs are reproducible). No estimation or prediction code here.

Inputs: /k11/sensors_batch (``input: batch``) or /k11/sensors + /k11/wheel_cmd
(``input: stream``); /k11/diagnosis; /k11/plan; /k11/mission_progress (the waypoints
already reached); /k11/std/odom (the controller's estimated pose). Outputs:
/k11/prognosis (k11_msgs/Prognosis), /diagnostics, and the service
/k11/predict_plans (k11_msgs/PredictPlans, the what-if interface).
"""
from __future__ import annotations

import math
import threading
from typing import Any, Dict, List, Optional, Tuple

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from nav_msgs.msg import Odometry
from rclpy.node import Node

from k11_conversions import topics
from k11_conversions.convert import (
    batch_msg_to_readings,
    msg_to_sensors,
    odometry_pose,
    seconds_to_time,
    time_to_seconds,
)
from k11_conversions.node_main import quiet_subscription, run_nodes
from k11_conversions.params import Param, ParameterError, declare_parameters
from k11_conversions.plans import msg_to_goals, msg_to_plan
from k11_conversions.sync import SyncParticipant
from k11_core.rover import load_rover_parameters
from k11_msgs.msg import (
    Diagnosis,
    EolPrediction,
    MissionProgress,
    PlanOutcome,
    Prognosis,
    Sensors,
    SensorsBatch,
    WaypointList,
    WheelCommand,
)
from k11_msgs.srv import PredictPlans
from k11_px.capacity_store import load_capacity, save_capacity
from k11_px.core import CONTROL_LAWS, METHODS, PrognoserConfig, PrognoserCore, PrognosisResult
from k11_px.future import check_plan

PREDICT_PLANS = f'{topics.NS}/predict_plans'

PARAMETERS = (
    Param('prognoser_name', 'k11_px/ukf', 'Prognosis.prognoser of the messages'),
    Param('sync_participant', '', "Name acknowledged at the sync point (one of the "
          "simulator's sync_participants); '' = the node's name (k11_px); unused when no "
          'sync blocks come'),
    Param('input', 'batch', "'batch' = /k11/sensors_batch; 'stream' = /k11/sensors with "
          '/k11/wheel_cmd', choices=('batch', 'stream')),
    Param('rover_parameters_file', '', 'YAML of RoverParameters overrides (the model the '
          'estimator and the predictor use); empty = the calibrated defaults'),
    Param('diagnoser', '', "Diagnoser whose diagnosis sets the estimator's fault priors; "
          "'' = the latest of any"),
    Param('method', 'ut', "Prediction: 'ut' (unscented transform) or 'mc' (Monte Carlo)",
          choices=METHODS),
    Param('mc_samples', 50, 'Monte Carlo samples per prediction', (2, 10000)),
    Param('seed', 1, 'Seed of the Monte Carlo draws', (0, 2 ** 31 - 1)),
    Param('horizon_s', 20000.0, 'How far ahead a prediction looks, s', (1.0, 1e7)),
    Param('prediction_period_s', 300.0, 'Sensor time between periodic predictions, s',
          (1.0, 1e7)),
    Param('publish_delay_s', 10.0, "Sensor time from a prediction's snapshot to its "
          'publication in a synced run (the worker has that long before the graph waits '
          'for it), s', (0.0, 1e4)),
    Param('whatif_samples', 3, 'Samples per candidate of /k11/predict_plans: 3 (mean and '
          'the stress axis) or 1', (1, 3)),
    Param('control_law', '', "Locomotion law the predictions drive with: '' or 'auto' = the "
          'one k11_lc will use given the diagnoses (friction-robust on an IDENTIFIED '
          "friction); or fixed", choices=('', 'auto', *(law for law in CONTROL_LAWS if law))),
    Param('capacity_file', '', 'JSON file of per-cell capacity factors: read at start as '
          "the prior, written at shutdown; '' = nominal prior, nothing written"),
    Param('diagnostics_period_s', 1.0, 'Period of /diagnostics (ROS time), s', (0.05, 60.0)),
)

_LEVELS = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR,
           DiagnosticStatus.STALE)


def eol_msgs(events, t0_s: float) -> List[EolPrediction]:
    return [EolPrediction(event=e.event, time_of_event_s=float(e.time_of_event_mean_s),
                          rul_mean_s=float(e.rul_mean_s), rul_std_s=float(e.rul_std_s),
                          percentiles=[float(p) for p in e.percentiles],
                          rul_percentiles_s=[float(r) for r in e.rul_percentiles_s],
                          probability_within_horizon=float(e.probability_within_horizon))
            for e in events]


def prognosis_msg(result: PrognosisResult, prognoser: str) -> Prognosis:
    job, pred = result.job, result.prediction
    msg = Prognosis(prognoser=prognoser, horizon_s=float(pred.horizon_s),
                    plan_id=int(job.plan_id),
                    conditioned_speed_m_s=float(job.conditioned_speed_m_s))
    msg.header.stamp = seconds_to_time(job.t_s)
    msg.prediction_time = seconds_to_time(job.t_s)
    msg.events = eol_msgs(pred.events, job.t_s)
    return msg


def outcome_msg(k: int, o) -> PlanOutcome:
    return PlanOutcome(candidate_index=k, valid=True, completes=bool(o.completed),
                       predicted_energy_j=float(o.energy_j),
                       predicted_duration_s=float(o.duration_s) if o.completed else math.nan,
                       predicted_health_margin_s=float(o.health_margin_s),
                       events=eol_msgs(o.events, 0.0),
                       message=f'completion probability {o.completion_probability:.2f}')


def px_from_parameters(cfg: Dict[str, Any]) -> Tuple[PrognoserCore, str]:
    """The prognoser core of the node's parameters ``cfg`` (the capacity prior read from
    ``capacity_file``) and what the prior says of itself ('' = nothing); ParameterError
    naming the parameter or file."""
    try:
        rover = load_rover_parameters(cfg['rover_parameters_file'])
    except ValueError as exc:
        raise ParameterError(str(exc)) from None
    if cfg['whatif_samples'] == 2:
        raise ParameterError("parameter 'whatif_samples' must be 1 or 3, got 2")
    prior = None
    if cfg['capacity_file']:
        try:
            prior = load_capacity(cfg['capacity_file'])
        except ValueError as exc:
            raise ParameterError(f"parameter 'capacity_file': {exc}") from None
    try:
        pcfg = PrognoserConfig(
            horizon_s=cfg['horizon_s'], method=cfg['method'], mc_samples=cfg['mc_samples'],
            seed=cfg['seed'], prediction_period_s=cfg['prediction_period_s'],
            publish_delay_s=cfg['publish_delay_s'], diagnoser=cfg['diagnoser'],
            whatif_samples=cfg['whatif_samples'],
            control_law='' if cfg['control_law'] == 'auto' else cfg['control_law'])
    except ValueError as exc:
        raise ParameterError(str(exc)) from None
    core = PrognoserCore(rover, pcfg, capacity_prior=prior, name=cfg['prognoser_name'])
    return core, (prior.message if prior is not None else '')


class PxNode(Node):

    def __init__(self) -> None:
        super().__init__('k11_px')
        cfg = declare_parameters(self, PARAMETERS)
        self.capacity_file = cfg['capacity_file']
        self.core, prior_message = px_from_parameters(cfg)
        if prior_message:
            self.get_logger().info(prior_message)
        self.prognoser = cfg['prognoser_name']
        self.refused = 0
        self.published = 0
        self.waits = 0                 # blocks that had to wait for the worker
        self.synced = False
        self._worker: Optional[threading.Thread] = None
        self._result: Optional[PrognosisResult] = None
        self._error = ''
        self._lock = threading.Lock()
        self._pending = None           # (stamp, reading) waiting for its command (stream)
        self._held = np.zeros(4)

        self._pub = self.create_publisher(Prognosis, topics.PROGNOSIS,
                                          topics.LATCHED_HISTORY_QOS)
        self._pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        quiet = quiet_subscription()
        inputs = [topics.DIAGNOSIS, topics.PLAN, topics.MISSION_PROGRESS,
                  topics.STD_ODOM_ESTIMATE, topics.MISSION_GOALS]
        if cfg['input'] == 'batch':
            self.create_subscription(SensorsBatch, topics.SENSORS_BATCH, self._on_batch,
                                     topics.BATCH_QOS, event_callbacks=quiet)
            inputs.append(topics.SENSORS_BATCH)
        else:
            self.create_subscription(Sensors, topics.SENSORS, self._on_sensors,
                                     topics.STREAM_QOS, event_callbacks=quiet)
            self.create_subscription(WheelCommand, topics.WHEEL_CMD, self._on_command,
                                     topics.COMMAND_QOS, event_callbacks=quiet)
        self.create_subscription(Diagnosis, topics.DIAGNOSIS, self._on_diagnosis,
                                 topics.LATCHED_READER_QOS, event_callbacks=quiet)
        self.create_subscription(WaypointList, topics.PLAN, self._on_plan,
                                 topics.LATCHED_READER_QOS, event_callbacks=quiet)
        self.create_subscription(WaypointList, topics.MISSION_GOALS, self._on_goals,
                                 topics.LATCHED_READER_QOS, event_callbacks=quiet)
        self.create_subscription(MissionProgress, topics.MISSION_PROGRESS, self._on_progress,
                                 topics.LATCHED_READER_QOS, event_callbacks=quiet)
        self.create_subscription(Odometry, topics.STD_ODOM_ESTIMATE, self._on_odom,
                                 topics.MIRROR_RELIABLE_QOS, event_callbacks=quiet)
        self.create_service(PredictPlans, PREDICT_PLANS, self._on_predict_plans)
        self.sync = SyncParticipant(self, cfg['sync_participant'] or self.get_name(), inputs,
                                    self._on_block)
        self.create_timer(cfg['diagnostics_period_s'], self._publish_diagnostics)
        self.create_timer(0.05, self._poll_unsynced)

    # -- inputs -----------------------------------------------------------------
    def _on_batch(self, msg: SensorsBatch) -> None:
        try:
            readings, commands = batch_msg_to_readings(msg)
        except ValueError as exc:
            self.refused += 1
            self.get_logger().error(f'sensors batch refused: {exc}')
        else:
            for reading, command in zip(readings, commands):
                self.core.update(reading, command)
        self.sync.received(topics.SENSORS_BATCH)

    def _on_sensors(self, msg: Sensors) -> None:
        if self._pending is not None:
            self.core.update(self._pending[1], self._held)
        reading = msg_to_sensors(msg)
        self._pending = (reading.stamp_s, reading)

    def _on_command(self, msg: WheelCommand) -> None:
        command = np.asarray(msg.wheel_speed_rad_s, dtype=float)
        if command.shape != (4,) or not np.all(np.isfinite(command)):
            self.refused += 1
            self.get_logger().warning(f'wheel command refused: {list(command)}')
            return
        self._held = command
        if self._pending is not None and self._pending[0] == time_to_seconds(msg.header.stamp):
            self.core.update(self._pending[1], command)
            self._pending = None

    # A diagnosis sets the estimator's priors from its state and a plan the future use:
    # both are held until the block they belong to is handled (SyncParticipant.received),
    # so that they meet the same state whatever the order in which messages arrive.
    def _on_diagnosis(self, msg: Diagnosis) -> None:
        self.sync.received(topics.DIAGNOSIS, lambda: self._apply_diagnosis(msg))

    def _apply_diagnosis(self, msg: Diagnosis) -> None:
        line = self.core.on_diagnosis(msg.diagnoser, int(msg.status), list(msg.candidates),
                                      time_to_seconds(msg.header.stamp))
        if not line.endswith('no change'):
            self.get_logger().info(line)

    def _on_plan(self, msg: WaypointList) -> None:
        self.sync.received(topics.PLAN, lambda: self._apply_plan(msg))

    def _on_goals(self, msg: WaypointList) -> None:
        # State from before the first block (the runner publishes the goals first): at once.
        line = self.core.on_goals(msg_to_goals(msg))
        if 'refused' in line:
            self.refused += 1
            self.get_logger().error(line)
        else:
            self.get_logger().info(line)
        self.sync.received(topics.MISSION_GOALS)

    def _apply_plan(self, msg: WaypointList) -> None:
        plan, why = msg_to_plan(msg)
        if plan is None:
            self.refused += 1
            self.core.refuse_plan(int(msg.plan_id), (tuple(msg_to_goals(msg)),
                                                     tuple(msg.leg_speed_m_s)))
            self.get_logger().warning(f'plan refused: {why}')
            return
        line = self.core.on_plan(msg.plan_id, [w.id for w in plan],
                                 [(w.x_m, w.y_m) for w in plan], [w.speed_m_s for w in plan])
        if 'refused' in line:
            self.refused += 1
            self.get_logger().warning(line)
        else:
            self.get_logger().info(line)

    def _on_progress(self, msg: MissionProgress) -> None:
        self.core.on_progress(msg.plan_id, list(msg.reached_ids))
        self.sync.received(topics.MISSION_PROGRESS)

    def _on_odom(self, msg: Odometry) -> None:
        self.core.on_pose(*odometry_pose(msg))
        self.sync.received(topics.STD_ODOM_ESTIMATE)

    # -- predictions ------------------------------------------------------------
    def _start(self, t_s: float) -> None:
        job = self.core.start_prediction(t_s)
        if job is None:
            return
        if self.core.fallback_reason and self.core.plan is not None:
            self.get_logger().warning(self.core.fallback_reason)

        def work():
            try:
                result = self.core.run(job)
            except Exception as exc:   # a prediction that fails must not kill the node
                with self._lock:
                    self._error = f'prediction at {job.t_s:.1f} s failed: {exc!r}'
                    self._result = None
            else:
                with self._lock:
                    self._result = result

        self._worker = threading.Thread(target=work, name='k11_px_predict', daemon=True)
        self._worker.start()

    def _finish(self) -> None:
        """Publish the in-flight prediction (waiting for it) and free the scheduler."""
        if self._worker is not None:
            self._worker.join()
            self._worker = None
        with self._lock:
            result, error = self._result, self._error
            self._result, self._error = None, ''
        self.core.scheduler.finished()
        if result is not None:
            self.sync.publish(self._pub, prognosis_msg(result, self.prognoser), topics.PROGNOSIS)
            self.published += 1
        elif error:
            self.get_logger().error(error)

    def _on_block(self, index: int, end_s: float) -> bool:
        self.synced = True
        if self.core.scheduler.publish_due(end_s):
            if self._worker is not None and self._worker.is_alive():
                self.waits += 1
            self._finish()
        self._start(end_s)
        return True

    def _poll_unsynced(self) -> None:
        """Without a sync point: start on the sample clock, publish when ready."""
        if self.synced or not math.isfinite(self.core.t_s):
            return
        if self.core.scheduler.in_flight is not None:
            if self._worker is not None and not self._worker.is_alive():
                self._finish()
            return
        self._start(self.core.t_s)

    # -- what-if ----------------------------------------------------------------
    def _on_predict_plans(self, request, response):
        response.prognoser = self.prognoser
        horizon = request.horizon_s if (math.isfinite(request.horizon_s)
                                        and request.horizon_s > 0) else None
        valid, outcomes = [], []
        for k, cand in enumerate(request.candidates):
            try:
                wp, sp = check_plan([(w.x_m, w.y_m) for w in cand.waypoints],
                                    list(cand.leg_speed_m_s), name=f'candidates[{k}]')
            except ValueError as exc:
                outcomes.append(PlanOutcome(candidate_index=k, valid=False, completes=False,
                                            predicted_energy_j=math.nan,
                                            predicted_duration_s=math.nan,
                                            predicted_health_margin_s=math.nan,
                                            message=str(exc)))
            else:
                valid.append((k, (wp, sp)))
        try:
            t0, results = self.core.what_if([c for _, c in valid], horizon)
        except ValueError as exc:
            response.success, response.message = False, str(exc)
            return response
        outcomes += [outcome_msg(k, o) for (k, _), o in zip(valid, results)]
        response.outcomes = sorted(outcomes, key=lambda o: o.candidate_index)
        response.prediction_time = seconds_to_time(t0)
        response.success = True
        response.message = f'{len(valid)} of {len(request.candidates)} candidates predicted'
        return response

    # -- /diagnostics -----------------------------------------------------------
    def _publish_diagnostics(self) -> None:
        level, text = self.core.estimator.health()
        if self.core.samples == 0:
            level, text = 3, 'no sensor samples yet'
        status = DiagnosticStatus(level=_LEVELS[min(max(int(level), 0), 3)],
                                  name=self.prognoser, hardware_id='k11', message=text)
        status.values = [
            KeyValue(key='samples', value=str(self.core.samples)),
            KeyValue(key='prognoses_published', value=str(self.published)),
            KeyValue(key='blocks_waited_for_a_prediction', value=str(self.waits)),
            KeyValue(key='refused_messages', value=str(self.refused)),
            KeyValue(key='control_law', value=self.core.controller),
            KeyValue(key='plan_id', value=str(self.core.plan.plan_id if self.core.plan
                                              else 0))]
        out = DiagnosticArray(status=[status])
        out.header.stamp = self.get_clock().now().to_msg()
        self._pub_diag.publish(out)

    def save_capacity(self) -> None:
        if self.capacity_file and self.core.samples:
            save_capacity(self.capacity_file, self.core.current_estimate())
            self.get_logger().info(f'capacity estimate written to {self.capacity_file}')


def _on_stop(nodes, why: str) -> None:
    for node in nodes:
        try:
            node.save_capacity()
        except (OSError, ValueError) as exc:
            node.get_logger().error(f'capacity file not written: {exc}')


def main(args: Optional[List[str]] = None) -> None:
    run_nodes([PxNode], 'k11_px', args, on_stop=_on_stop)


if __name__ == '__main__':
    main()
