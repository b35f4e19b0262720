"""Waypoint following and the locomotion controller's per-message step (paper §5, §6).

``WaypointFollower`` turns an ordered plan and the estimated pose into guidance
(cruise speed, heading error) and arrival events. ``LocomotionController``
combines PoseEstimator + WaypointFollower + the §6 controllers into the one
function the ROS node calls for every Sensors message.

Guidance rules (all parameters in ``FollowerParams``):

* heading error e_theta = wrap(atan2(dy, dx) - theta_hat), in [-pi, pi];
* turn in place (cruise 0) when |e_theta| > turn_in_place_error_rad, until it
  falls below turn_in_place_resume_rad (hysteresis): a skid-steer rover that
  arcs with a large error draws a wide loop and may circle a waypoint;
* otherwise cruise = leg speed x max(cos e_theta, 0), so moderate errors are
  corrected on a tighter arc;
* within slow_down_radius_m of the target the cruise ramps down linearly to
  min_approach_speed_m_s, so the rover does not overshoot the arrival circle
  when the next leg needs a sharp turn;
* the turn demand P_theta e_theta is capped at max_turn_side_speed_m_s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from ..types import SensorReading, validate_wheel_command
from .controllers import (FrictionDiagnosis, differential_speed_command,
                          friction_coefficients, proportional_command)
from .estimator import (DEFAULT_P0, EstimatorNoise, PoseEstimate, PoseEstimator,
                        SensorGeometry, _wrap)


@dataclass(frozen=True)
class PlanWaypoint:
    """One entry of an ordered plan: where (m, local ENU of w0), how fast to get there (m/s)."""

    id: int
    x_m: float
    y_m: float
    speed_m_s: float
    reward: float = 0.0


@dataclass(frozen=True)
class FollowerParams:
    """Waypoint-following parameters (SI units)."""

    arrival_radius_m: float = 2.0
    heading_gain_m_s_per_rad: float = 0.3
    """P_theta of eqs 46-47: side-speed difference per rad of heading error."""
    max_turn_side_speed_m_s: float = 0.25
    turn_in_place_error_rad: float = math.radians(60.0)
    turn_in_place_resume_rad: float = math.radians(20.0)
    slow_down_radius_m: float = 4.0
    min_approach_speed_m_s: float = 0.2
    stale_timeout_s: float = 1.0
    """No usable SensorReading for this long -> zero command, state 'stale'."""

    def __post_init__(self) -> None:
        for name, value in self.__dict__.items():
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0.0:
                raise ValueError(f'FollowerParams.{name} must be finite and >= 0, got {value!r}')
        if self.arrival_radius_m <= 0.0 or self.stale_timeout_s <= 0.0:
            raise ValueError('FollowerParams: arrival_radius_m and stale_timeout_s must be > 0')
        if self.turn_in_place_resume_rad > self.turn_in_place_error_rad:
            raise ValueError('FollowerParams: turn_in_place_resume_rad must be <= '
                             'turn_in_place_error_rad')


@dataclass(frozen=True)
class ReachedEvent:
    """A waypoint declared reached (within the arrival radius) at t_s."""

    waypoint_id: int
    t_s: float
    reward: float
    x_m: float
    y_m: float


@dataclass(frozen=True)
class Progress:
    """Mission progress, as published to the decision maker."""

    current_waypoint_id: Optional[int]
    reached: Tuple[Tuple[int, float], ...]
    """(waypoint id, time reached in s), in the order reached."""
    reward_collected: float
    distance_travelled_m: float
    remaining_ids: Tuple[int, ...]
    finished: bool


@dataclass(frozen=True)
class Guidance:
    """Follower output for one pose."""

    mode: str
    """'idle' (no plan), 'drive', 'turn_in_place' or 'finished'."""
    cruise_speed_m_s: float
    heading_error_rad: float
    """True heading error to the target (rad, wrapped)."""
    control_heading_error_rad: float
    """Heading error fed to eqs 46-47, capped so P_theta e <= max_turn_side_speed."""
    target_id: Optional[int]
    distance_to_target_m: float
    events: Tuple[ReachedEvent, ...] = ()


def plan_from_mission(mission, order: Sequence[int], speed_m_s) -> List[PlanWaypoint]:
    """Plan over a mission's waypoints in ``order``; speed_m_s: one value or one per leg."""
    speeds = [speed_m_s] * len(order) if np.isscalar(speed_m_s) else list(speed_m_s)
    if len(speeds) != len(order):
        raise ValueError(f'{len(speeds)} speeds for {len(order)} waypoints')
    out = []
    for wid, v in zip(order, speeds):
        w = mission.waypoint(wid)
        out.append(PlanWaypoint(w.id, w.x_m, w.y_m, float(v), w.reward))
    return out


def validate_plan(plan, max_speed_m_s: float) -> Tuple[Optional[Tuple[PlanWaypoint, ...]], str]:
    """(plan as a tuple, '') if valid, else (None, reason naming the bad entry)."""
    if plan is None or isinstance(plan, (str, bytes)):
        return None, f'plan must be a sequence of PlanWaypoint, got {type(plan).__name__}'
    try:
        entries = list(plan)
    except TypeError:
        return None, f'plan must be a sequence of PlanWaypoint, got {type(plan).__name__}'
    seen = set()
    for k, w in enumerate(entries):
        if not isinstance(w, PlanWaypoint):
            return None, f'plan[{k}] is a {type(w).__name__}, not a PlanWaypoint'
        if isinstance(w.id, bool) or not isinstance(w.id, (int, np.integer)):
            return None, f'plan[{k}]: id must be an integer, got {w.id!r}'
        if w.id < 0:
            return None, f'plan[{k}]: id must be >= 0 (uint32 in k11_msgs), got {w.id}'
        if w.id in seen:
            return None, f'plan[{k}]: duplicate waypoint id {w.id}'
        seen.add(w.id)
        for name in ('x_m', 'y_m', 'speed_m_s', 'reward'):
            value = getattr(w, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) \
                    or not math.isfinite(value):
                return None, f'plan[{k}] (id {w.id}): {name} must be a finite number, got {value!r}'
        if w.speed_m_s <= 0.0:
            return None, f'plan[{k}] (id {w.id}): speed_m_s must be > 0, got {w.speed_m_s}'
        if w.speed_m_s > max_speed_m_s:
            return None, (f'plan[{k}] (id {w.id}): speed_m_s {w.speed_m_s} above the limit '
                          f'{max_speed_m_s:.3f} m/s')
    return tuple(entries), ''


class WaypointFollower:
    """Drives through an ordered plan; keeps reached waypoints across plan changes."""

    def __init__(self, params: FollowerParams = FollowerParams(),
                 max_speed_m_s: float = 0.75) -> None:
        if not math.isfinite(max_speed_m_s) or max_speed_m_s <= 0.0:
            raise ValueError(f'max_speed_m_s must be finite and > 0, got {max_speed_m_s}')
        self.params = params
        self.max_speed_m_s = float(max_speed_m_s)
        self._plan: Tuple[PlanWaypoint, ...] = ()
        self._has_plan = False
        self._reached: Dict[int, ReachedEvent] = {}
        self._reached_order: List[int] = []
        self._distance_m = 0.0
        self._last_t: Optional[float] = None
        self._turning = False
        # Caches of _remaining() and of the plan part of progress() (None: recompute),
        # cleared whenever the plan or the arrivals change (set_plan, an arrival).
        self._pending: Optional[List[PlanWaypoint]] = None
        self._progress_parts: Optional[tuple] = None

    @property
    def plan(self) -> Tuple[PlanWaypoint, ...]:
        return self._plan

    def set_plan(self, plan) -> Tuple[bool, str]:
        """Replace the plan. Invalid plans are rejected (reason given), the old one kept.

        Waypoints already reached stay reached and are skipped in the new plan.
        """
        checked, reason = validate_plan(plan, self.max_speed_m_s)
        if checked is None:
            return False, reason
        self._plan = checked
        self._has_plan = True
        self._turning = False
        self._pending = self._progress_parts = None
        return True, ''

    def _remaining(self) -> List[PlanWaypoint]:
        """Plan entries not reached yet, in plan order (do not modify the list)."""
        if self._pending is None:
            self._pending = [w for w in self._plan if w.id not in self._reached]
        return self._pending

    def progress(self) -> Progress:
        parts = self._progress_parts
        if parts is None:
            remaining = self._remaining()
            reached = tuple((i, self._reached[i].t_s) for i in self._reached_order)
            parts = self._progress_parts = (
                remaining[0].id if remaining else None, reached,
                float(sum(self._reached[i].reward for i in self._reached_order)),
                tuple(w.id for w in remaining), self._has_plan and not remaining)
        current, reached, reward, remaining_ids, finished = parts
        return Progress(current, reached, reward, self._distance_m, remaining_ids, finished)

    def update(self, pose: PoseEstimate, t_s: float) -> Guidance:
        """Guidance for this pose; records arrivals (never mutates pose)."""
        x, y, th = pose.x_m, pose.y_m, pose.theta_rad
        # Integrate the estimated speed, not position increments: GPS corrections jitter
        # the position by centimetres each fix, which would add up while standing still.
        if self._last_t is not None and t_s > self._last_t:
            self._distance_m += abs(pose.v_m_s) * (t_s - self._last_t)
        self._last_t = float(t_s)
        events = []
        p = self.params
        while True:
            remaining = self._remaining()
            if not remaining:
                mode = 'finished' if self._has_plan else 'idle'
                return Guidance(mode, 0.0, 0.0, 0.0, None, 0.0, tuple(events))
            target = remaining[0]
            dist = math.hypot(target.x_m - x, target.y_m - y)
            if dist > p.arrival_radius_m:
                break
            event = ReachedEvent(target.id, float(t_s), float(target.reward), x, y)
            self._reached[target.id] = event
            self._reached_order.append(target.id)
            self._pending = self._progress_parts = None
            events.append(event)
            self._turning = False
        error = float(_wrap(math.atan2(target.y_m - y, target.x_m - x) - th))
        if self._turning and abs(error) < p.turn_in_place_resume_rad:
            self._turning = False
        elif not self._turning and abs(error) > p.turn_in_place_error_rad:
            self._turning = True
        if self._turning:
            cruise = 0.0
        else:
            cruise = target.speed_m_s * max(math.cos(error), 0.0)
            if dist < p.slow_down_radius_m:
                ramp = dist / p.slow_down_radius_m
                cruise = min(cruise, max(target.speed_m_s * ramp, p.min_approach_speed_m_s))
        cap = p.max_turn_side_speed_m_s / max(p.heading_gain_m_s_per_rad, 1e-12)
        control_error = min(max(error, -cap), cap)
        return Guidance('turn_in_place' if self._turning else 'drive', cruise, error,
                        control_error, target.id, dist, tuple(events))


@dataclass(frozen=True)
class LcStatus:
    """What one LocomotionController step did (the node publishes parts of it)."""

    t_s: float
    state: str
    """'initialising', 'idle', 'drive', 'turn_in_place', 'finished', 'stale' or 'stopped'."""
    controller: str
    """'proportional' (eqs 46-51) or 'differential' (eqs 52-55)."""
    pose: Optional[PoseEstimate]
    target_id: Optional[int]
    heading_error_rad: float
    distance_to_target_m: float
    cruise_speed_m_s: float
    progress: Progress
    events: Tuple[ReachedEvent, ...] = ()
    message: str = ''
    """Why the command is zero or was clamped, or a note on the last input; '' if nothing."""
    control_heading_error_rad: float = 0.0
    """e_theta actually fed to eqs 46-47 (capped turn demand)."""


class LocomotionController:
    """Estimator + follower + §6 controller: one ``step`` per Sensors message.

    ``controller='auto'`` uses the differential-speed controller when a friction
    fault is identified (some multiplier != 1) and the proportional one
    otherwise; ``'proportional'`` always uses eqs 46-51 (the paper's non-robust LC).
    """

    def __init__(self, geometry: SensorGeometry, max_wheel_speed_rad_s: float,
                 nominal_friction_nms: float, params: FollowerParams = FollowerParams(),
                 noise: EstimatorNoise = EstimatorNoise(), x0=None, P0=None,
                 controller: str = 'auto') -> None:
        if controller not in ('auto', 'proportional'):
            raise ValueError(f"controller must be 'auto' or 'proportional', got {controller!r}")
        if not math.isfinite(max_wheel_speed_rad_s) or max_wheel_speed_rad_s <= 0.0:
            raise ValueError(f'max_wheel_speed_rad_s must be > 0, got {max_wheel_speed_rad_s}')
        friction_coefficients(nominal_friction_nms, {})  # validates the nominal value
        self.geometry = geometry
        self.params = params
        self.noise = noise
        self.max_wheel_speed_rad_s = float(max_wheel_speed_rad_s)
        self.nominal_friction_nms = float(nominal_friction_nms)
        self.controller_choice = controller
        self.follower = WaypointFollower(
            params, self.max_wheel_speed_rad_s * geometry.wheel_radius_m)
        self._P0 = P0
        self.estimator: Optional[PoseEstimator] = None
        if x0 is not None:
            self.estimator = PoseEstimator(x0, DEFAULT_P0 if P0 is None else P0, noise,
                                           geometry)
        self._excluded_channels: frozenset = frozenset()
        self._multipliers: Dict[str, float] = {}
        self._friction = friction_coefficients(self.nominal_friction_nms, {})
        self._last_fresh_t: Optional[float] = None
        self._stop_reason = ''

    @classmethod
    def from_rover_parameters(cls, p, **kwargs) -> 'LocomotionController':
        """Build from a RoverParameters (wheel radius, limits, GPS origin, mu_f)."""
        return cls(SensorGeometry.from_rover_parameters(p), float(p.max_wheel_speed_rad_s),
                   float(p.axle_viscous_friction_nms), **kwargs)

    @property
    def max_speed_m_s(self) -> float:
        return self.follower.max_speed_m_s

    @property
    def controller_in_use(self) -> str:
        if self.controller_choice == 'auto' and any(m != 1.0 for m in self._multipliers.values()):
            return 'differential'
        return 'proportional'

    @property
    def friction_multipliers(self) -> Dict[str, float]:
        return dict(self._multipliers)

    def set_plan(self, plan) -> Tuple[bool, str]:
        """Give a new ordered plan (list of PlanWaypoint); see WaypointFollower.set_plan."""
        return self.follower.set_plan(plan)

    def set_diagnosis(self, multipliers: FrictionDiagnosis) -> Tuple[bool, str]:
        """Set identified friction multipliers (wheel -> factor); {} means no friction fault.

        A bad diagnosis is rejected with the reason and the previous one kept.
        """
        try:
            mu = friction_coefficients(self.nominal_friction_nms, dict(multipliers))
        except (ValueError, TypeError, AttributeError) as exc:
            return False, str(exc)
        self._multipliers = {w: float(f) for w, f in dict(multipliers).items()}
        self._friction = mu
        return True, ''

    def set_faulty_sensors(self, channels) -> Tuple[bool, str]:
        """Stop using these sensor channels in the pose estimate (e.g. from
        ``pose_channels_from_candidates``); an empty set uses every channel again.

        Unknown channels are rejected with the reason and the previous set kept.
        """
        try:
            if isinstance(channels, str):
                raise ValueError(f'expected a collection of channel names, got {channels!r}')
            chosen = frozenset(channels)
            if self.estimator is not None:
                self.estimator.set_excluded_channels(chosen)
            else:
                PoseEstimator([0.0] * 5, DEFAULT_P0, self.noise, self.geometry,
                              excluded_channels=chosen)   # validates only
        except (ValueError, TypeError) as exc:
            return False, str(exc)
        self._excluded_channels = chosen
        return True, ''

    def stop(self, reason: str) -> None:
        """Hold the rover (zero command, state 'stopped') until ``resume``, e.g. on an EOL
        event. The estimator keeps running and the plan and progress are kept."""
        self._stop_reason = str(reason) or 'stopped'

    def resume(self) -> None:
        self._stop_reason = ''

    @property
    def faulty_sensors(self) -> frozenset:
        return self._excluded_channels

    def progress(self) -> Progress:
        return self.follower.progress()

    def _status(self, t_s, state, pose, guidance: Optional[Guidance], message,
                events=()) -> LcStatus:
        g = guidance
        return LcStatus(float(t_s), state, self.controller_in_use, pose,
                        g.target_id if g else None, g.heading_error_rad if g else 0.0,
                        g.distance_to_target_m if g else math.nan,
                        g.cruise_speed_m_s if g else 0.0, self.follower.progress(),
                        events=tuple(events), message=message,
                        control_heading_error_rad=g.control_heading_error_rad if g else 0.0)

    def check_stale(self, t_s: float) -> Tuple[np.ndarray, Optional[LcStatus]]:
        """For a timer: (zeros, 'stale' status) if no usable reading for stale_timeout_s.

        Returns (zeros, None) when the data is fresh (the last step's command stands).
        """
        if self._last_fresh_t is None or t_s - self._last_fresh_t > self.params.stale_timeout_s:
            age = math.inf if self._last_fresh_t is None else t_s - self._last_fresh_t
            pose = self.estimator.estimate() if self.estimator else None
            return np.zeros(4), self._status(t_s, 'stale', pose, None,
                                             f'no usable sensor reading for {age:.2f} s '
                                             f'(> {self.params.stale_timeout_s} s); commanding 0')
        return np.zeros(4), None

    def step(self, reading: SensorReading, t_s: float) -> Tuple[np.ndarray, LcStatus]:
        """Fuse one reading, follow the plan, return (wheel command rad/s WHEELS order, status).

        The command is always finite and within +-max_wheel_speed_rad_s.
        """
        if not math.isfinite(t_s):
            return np.zeros(4), self._status(math.nan, 'stale', None, None,
                                             f't_s must be finite, got {t_s}; commanding 0')
        stamp = reading.stamp_s if math.isfinite(reading.stamp_s) else t_s
        if t_s - stamp > self.params.stale_timeout_s:
            pose = self.estimator.estimate() if self.estimator else None
            return np.zeros(4), self._status(t_s, 'stale', pose, None,
                                             f'reading stamped {stamp:.3f} s is {t_s - stamp:.2f}'
                                             f' s old; commanding 0')
        if self.estimator is None:
            usable = reading
            for channel in self._excluded_channels:    # never initialise from a faulty sensor
                usable = usable.with_channel(channel, math.nan)
            self.estimator = PoseEstimator.from_first_reading(usable, self.noise, self.geometry,
                                                              self._P0)
            if self.estimator is not None:
                self.estimator.set_excluded_channels(self._excluded_channels)
            else:
                return np.zeros(4), self._status(t_s, 'initialising', None, None,
                                                 'waiting for a GPS fix and a magnetometer '
                                                 'reading to initialise the pose')
        pose = self.estimator.update(reading, stamp)
        if pose.used:
            self._last_fresh_t = t_s
        elif self._last_fresh_t is None or t_s - self._last_fresh_t > self.params.stale_timeout_s:
            return self.check_stale(t_s)
        guidance = self.follower.update(pose, t_s)
        if self._stop_reason:
            return np.zeros(4), self._status(t_s, 'stopped', pose, guidance, self._stop_reason,
                                             guidance.events)
        if guidance.mode in ('idle', 'finished'):
            return np.zeros(4), self._status(t_s, guidance.mode, pose, guidance,
                                             'no plan' if guidance.mode == 'idle'
                                             else 'plan finished', guidance.events)
        r_w = self.geometry.wheel_radius_m
        gain = self.params.heading_gain_m_s_per_rad
        if self.controller_in_use == 'differential':
            command = differential_speed_command(guidance.control_heading_error_rad,
                                                 guidance.cruise_speed_m_s, gain, r_w,
                                                 self.max_wheel_speed_rad_s, self._friction)
        else:
            command = proportional_command(guidance.control_heading_error_rad,
                                           guidance.cruise_speed_m_s, gain, r_w,
                                           self.max_wheel_speed_rad_s)
        safe, reason = validate_wheel_command(command, self.max_wheel_speed_rad_s)
        return safe, self._status(t_s, guidance.mode, pose, guidance, reason, guidance.events)

