"""The prognoser as one ROS-free object: what ``px_node`` wraps (and what the paper-figure
tool and the tests run in process).

``PrognoserCore`` joins the estimator (``estimator``), the diagnosis it follows, the
plan being executed and the predictor (``predictor``):

* ``update(reading, command)`` per sensor sample (the estimator's input);
* ``on_diagnosis(diagnoser, status, candidates)``: the estimator's priors follow the
  latest diagnosis of the diagnoser named by ``PrognoserConfig.diagnoser`` (any, when
  empty); the control law in force is taken the way the locomotion controller takes it
  (``k11_core.diagnosis.DiagnosisBook``: friction-robust as soon as any accepted
  diagnoser has an IDENTIFIED friction), so the prediction drives the rover the way the
  controller will;
* ``on_plan(plan)`` and ``on_progress(plan_id, reached_ids)``: the future use is the
  rest of the plan, from the estimated pose (``on_pose``); with no plan, the command
  held;
* ``snapshot(t_s)`` freezes what a prediction needs (``PredictionJob``) and ``run(job)``
  computes it, so the node can run it in a worker thread while samples keep coming;
* ``what_if(candidates)``: candidate plans from the estimate of the latest snapshot (a
  fixed point of the sensor clock, so a decision maker asking after a prognosis gets
  the same answer on every run).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Optional, Sequence, Tuple

import numpy as np

from k11_core.diagnosis import DiagnosisBook
from k11_core.plan import Waypoint
from k11_core.plan_check import NEW, REPEAT, MissionGoals, PlanSequence
from k11_core.rover.params import RoverParameters
from k11_core.types import SensorReading

from .capacity_store import CapacityPrior
from .estimate import RoverEstimate
from .estimator import Estimator
from .estimator_config import EstimatorConfig
from .future import FutureUse, future_use_from_estimate
from .predictor import Prediction, Predictor
from .schedule import PredictionScheduler

METHODS = ('ut', 'mc')
CONTROL_LAWS = ('', 'proportional', 'friction_robust')


@dataclass(frozen=True)
class PrognoserConfig:
    """Settings of the prognoser (the node's parameters of the same names)."""

    horizon_s: float = 20000.0
    """s, how far ahead a prediction looks (the nominal mission is 4.5 h = 16 200 s)."""
    method: str = 'ut'
    """'ut' (unscented transform over the reduced uncertain vector) or 'mc'."""
    mc_samples: int = 50
    """Monte Carlo samples per prediction (method 'mc')."""
    seed: int = 1
    """Seed of the Monte Carlo draws (the same seed gives the same prediction)."""
    prediction_period_s: float = 300.0
    """s of sensor time between periodic predictions."""
    publish_delay_s: float = 10.0
    """s of sensor time from a prediction's snapshot to its publication (synced runs)."""
    diagnoser: str = ''
    """The diagnoser whose diagnosis sets the estimator's priors; '' = the latest of any."""
    whatif_samples: int = 3
    """Samples per candidate in what_if: 3 (mean and the stress axis) or 1 (mean only)."""
    control_law: str = ''
    """The locomotion law the predictions drive with: '' = the one the controller will
    use given the diagnoses (friction-robust on an IDENTIFIED friction), or fixed
    'proportional' / 'friction_robust' (a controller configured not to switch)."""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.horizon_s) and self.horizon_s > 0):
            raise ValueError(f'horizon_s must be finite and > 0, got {self.horizon_s}')
        if self.method not in METHODS:
            raise ValueError(f'method must be one of {METHODS}, got {self.method!r}')
        if not (isinstance(self.mc_samples, int) and 2 <= self.mc_samples <= 10000):
            raise ValueError(f'mc_samples must be an integer in [2, 10000], got '
                             f'{self.mc_samples!r}')
        if self.control_law not in CONTROL_LAWS:
            raise ValueError(f'control_law must be one of {CONTROL_LAWS}, got '
                             f'{self.control_law!r}')
        if self.whatif_samples not in (1, 3):
            raise ValueError(f'whatif_samples must be 1 or 3, got {self.whatif_samples!r}')
        PredictionScheduler(self.prediction_period_s, self.publish_delay_s)   # checks both


@dataclass(frozen=True)
class PlanView:
    """The plan being executed: ordered waypoint ids, positions (k, 2) m, leg speeds m/s."""

    plan_id: int
    ids: Tuple[int, ...]
    waypoints: np.ndarray
    leg_speeds_m_s: np.ndarray


@dataclass(frozen=True)
class PredictionJob:
    """Everything one prediction needs, frozen at ``t_s`` (sensor clock)."""

    t_s: float
    reason: str
    estimate: RoverEstimate
    future: FutureUse
    plan_id: int
    conditioned_speed_m_s: float


@dataclass(frozen=True)
class PrognosisResult:
    job: PredictionJob
    prediction: Prediction


@dataclass
class PrognoserCore:
    params: RoverParameters = field(default_factory=RoverParameters.default)
    config: PrognoserConfig = field(default_factory=PrognoserConfig)
    estimator_config: Optional[EstimatorConfig] = None
    capacity_prior: Optional[CapacityPrior] = None
    name: str = 'k11_px/ukf'

    def __post_init__(self) -> None:
        self.estimator = Estimator(self.params, self.estimator_config, self.capacity_prior)
        self.predictor = Predictor(self.params, n_mc=self.config.mc_samples,
                                   seed=self.config.seed)
        self.scheduler = PredictionScheduler(self.config.prediction_period_s,
                                             self.config.publish_delay_s)
        self.book = DiagnosisBook()
        self.plan: Optional[PlanView] = None
        self.reached: Tuple[int, ...] = ()
        # The controller's rule for whose plan to follow (k11_core.plan_check): the mission's
        # goals and the planner's sequence of plan ids; another node's plan is refused.
        self.goals = MissionGoals()
        self.plan_sequence = PlanSequence()
        self.pose: Tuple[float, float, float] = (math.nan, math.nan, math.nan)
        self.held_command = np.zeros(4)
        self.t_s = math.nan
        self.samples = 0
        self.estimator.set_controller(self.controller)
        self.last_job: Optional[PredictionJob] = None
        self.fallback_reason = ''
        """Why the latest prediction drove the held command instead of the plan ('' =
        it did not)."""

    # -- inputs ----------------------------------------------------------------
    def update(self, reading: SensorReading, command_rad_s) -> None:
        command = np.asarray(command_rad_s, dtype=float)
        if command.shape == (4,) and np.all(np.isfinite(command)):
            self.held_command = command.copy()
        self.estimator.update(reading, self.held_command, reading.stamp_s)
        self.t_s = reading.stamp_s
        self.samples += 1

    def on_diagnosis(self, diagnoser: str, status: int, candidates: Sequence,
                     stamp_s: float = math.nan) -> str:
        """Take a diagnosis; returns a log line (raises nothing: a bad one is reported)."""
        before = self.controller
        update = self.book.update(diagnoser, status, candidates, stamp_s)
        if not update.accepted:
            return f'diagnosis from {diagnoser!r} refused: {update.message}'
        lines = []
        if self.controller != before:
            self.estimator.set_controller(self.controller)
            lines.append(f'control law -> {self.controller}')
        if not self.config.diagnoser or diagnoser == self.config.diagnoser:
            try:
                changed = self.estimator.apply_diagnosis(int(status), candidates)
            except ValueError as exc:
                lines.append(f'priors kept: {exc}')
            else:
                if changed != 'no change':
                    lines.append(f'priors: {changed}')
        if lines:
            self.scheduler.trigger('diagnosis')
        return f'diagnosis from {diagnoser}: ' + ('; '.join(lines) or 'no change')

    @property
    def controller(self) -> str:
        if self.config.control_law:
            return self.config.control_law
        return 'friction_robust' if self.book.friction_multipliers() else 'proportional'

    def on_goals(self, goals: Sequence[Waypoint]) -> str:
        """The mission's goals (``k11_core.plan.Waypoint``s): fixed once known; plans must
        fit."""
        accepted, reason = self.goals.set(goals)
        if not accepted:
            return f'mission goals refused: {reason}'
        return f'mission goals: {reason or f"{len(goals)} goals"}'

    def refuse_plan(self, plan_id: int, key: object) -> None:
        """A plan message that is no plan still takes its place in the planner's sequence."""
        if self.plan_sequence.check(int(plan_id), key)[0] == NEW:
            self.plan_sequence.take(int(plan_id), key)

    def on_plan(self, plan_id: int, ids: Sequence[int], waypoints, leg_speeds_m_s) -> str:
        """A plan: predictions follow it when it fits the mission's goals and continues the
        planner's sequence of plan ids (k11_core.plan_check); else 'plan k refused: ...'."""
        wp = np.array(waypoints, dtype=float).reshape(-1, 2)
        sp = np.array(leg_speeds_m_s, dtype=float).reshape(-1)
        key = (tuple(int(i) for i in ids), wp.tobytes(), sp.tobytes())
        verdict, why = self.plan_sequence.check(int(plan_id), key)
        if verdict == REPEAT:
            return why
        if verdict != NEW:
            return f'plan {plan_id} refused: {why}'
        self.plan_sequence.take(int(plan_id), key)
        if len(ids) != wp.shape[0] or sp.shape[0] != wp.shape[0]:
            return (f'plan {plan_id} refused: {len(ids)} ids, {wp.shape[0]} waypoints, '
                    f'{sp.shape[0]} speeds')
        if not (np.all(np.isfinite(wp)) and np.all(np.isfinite(sp)) and np.all(sp > 0)):
            return f'plan {plan_id} refused: non-finite waypoint or speed <= 0'
        problem = self.goals.check([Waypoint(i, x, y) for i, (x, y) in zip(ids, wp.tolist())],
                                   rewards=False)
        if problem:
            return f'plan {plan_id} refused: {problem}'
        self.plan_sequence.followed()
        self.plan = PlanView(int(plan_id), tuple(int(i) for i in ids), wp, sp)
        self.reached = ()
        self.scheduler.trigger('plan')
        return f'plan {plan_id}: {len(ids)} waypoints'

    def on_progress(self, plan_id: int, reached_ids: Sequence[int]) -> None:
        if self.plan is not None and int(plan_id) == self.plan.plan_id:
            self.reached = tuple(int(i) for i in reached_ids)

    def on_pose(self, x_m: float, y_m: float, heading_rad: float) -> None:
        self.pose = (float(x_m), float(y_m), float(heading_rad))

    # -- predictions -----------------------------------------------------------
    def remaining_plan(self) -> Optional[Tuple[np.ndarray, np.ndarray]]:
        if self.plan is None:
            return None
        keep = [k for k, i in enumerate(self.plan.ids) if i not in set(self.reached)]
        return self.plan.waypoints[keep], self.plan.leg_speeds_m_s[keep]

    def current_estimate(self) -> RoverEstimate:
        return replace(self.estimator.estimate(), pose=self.pose, controller=self.controller)

    def snapshot(self, t_s: float, reason: str) -> PredictionJob:
        est = self.current_estimate()
        rest = self.remaining_plan()
        try:
            if rest is None:
                raise ValueError('no plan')
            future = future_use_from_estimate(self.params, est, rest[0], rest[1])
            plan_id = self.plan.plan_id
            speed = float(np.mean(rest[1])) if rest[1].size else 0.0
        except ValueError as exc:
            self.fallback_reason = f'prediction at {t_s:.1f} s with the held command: {exc}'
            future = future_use_from_estimate(self.params, est, None,
                                              held_command_rad_s=self.held_command)
            plan_id = 0
            speed = float(np.mean(self.held_command)) * self.params.wheel_radius_m
        else:
            self.fallback_reason = ''
        job = PredictionJob(float(t_s), reason, est, future, plan_id, speed)
        self.last_job = job
        return job

    def start_prediction(self, t_s: float) -> Optional[PredictionJob]:
        """At the block end ``t_s``: the prediction the scheduler says is due (its snapshot,
        the scheduler told it started), or None (none due, or no sample yet). The node runs
        the job in a worker thread, the in-process engine at once; both publish its result
        at the block end where ``scheduler.publish_due`` says so."""
        reason = self.scheduler.start_due(t_s)
        if reason is None or self.samples == 0:
            return None
        job = self.snapshot(t_s, reason)
        self.scheduler.started(t_s, reason)
        return job

    def run(self, job: PredictionJob) -> PrognosisResult:
        pred = self.predictor.predict(job.estimate, job.future, self.config.horizon_s,
                                      method=self.config.method, seed=self.config.seed)
        return PrognosisResult(job, pred)

    def what_if(self, candidates, horizon_s: Optional[float] = None) -> Tuple[float, list]:
        """(estimate time, outcomes) for candidate plans, from the latest snapshot's
        estimate (the current one before any prediction)."""
        est = self.last_job.estimate if self.last_job is not None else self.current_estimate()
        return est.t_s, self.predictor.what_if(est, candidates, horizon_s,
                                               n_samples=self.config.whatif_samples)
