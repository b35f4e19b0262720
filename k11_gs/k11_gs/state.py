"""The ground station's picture of the graph (ROS-free): the latest value of every stream
and bounded, decimated histories, as one JSON-ready snapshot.

The node (``gs_node``) converts each message with k11_conversions and hands the result to
:class:`GsState`; the web server takes :meth:`GsState.snapshot` at its own wall-clock rate
(>= 5 Hz, whatever the simulation speed). Nothing here queues: a stream that arrives
faster than the page is shown keeps only its newest value, and every history is a
:class:`DecimatedSeries` of bounded length (when full, every other point is dropped and
the spacing doubled), so a run 65x faster than real time costs the page what a real-time
one does. Times: ``t_s`` simulated (the messages' stamps), ``wall_s`` the caller's
monotonic clock.
"""
from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from typing import Any, Dict, List, Optional, Sequence, Tuple

from k11_core.diagnosis import DiagnosisStatus
from k11_core.types import STRING_SLICES, per_string_mean
from k11_core.vehicle import WHEELS

SOURCES = ('simulator', 'hardware', 'bag', 'unknown')
MAX_EVENTS = 300


def _num(value: Any) -> Optional[float]:
    """A float for JSON: NaN and infinities become None (JSON has neither)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def _nums(values: Sequence[Any]) -> List[Optional[float]]:
    return [_num(v) for v in values]


class DecimatedSeries:
    """Points (t, values...) of at most ``capacity``, at least ``min_dt_s`` apart in t.

    A point closer than the current spacing to the last kept one replaces nothing and is
    dropped (the latest value is kept elsewhere); when the series is full, every other
    point goes and the spacing doubles. A t that goes back (a new run, a bag restarted)
    clears the series."""

    def __init__(self, capacity: int = 600, min_dt_s: float = 0.0) -> None:
        if capacity < 4:
            raise ValueError(f'DecimatedSeries: capacity must be >= 4, got {capacity}')
        self.capacity = int(capacity)
        self.min_dt_s = float(min_dt_s)
        self._dt = float(min_dt_s)
        self.points: List[Tuple[float, ...]] = []

    def add(self, t_s: float, *values: Any) -> bool:
        """Keep (t_s, values) if due; returns whether it was kept."""
        if not math.isfinite(t_s):
            return False
        if self.points:
            last = self.points[-1][0]
            if t_s < last:
                self.clear()
            elif t_s - last < self._dt or t_s == last:
                return False
        self.points.append((float(t_s), *values))
        if len(self.points) >= self.capacity:
            self.points = self.points[::2]
            span = self.points[-1][0] - self.points[0][0]
            self._dt = max(2.0 * self._dt, span / self.capacity)
        return True

    def clear(self) -> None:
        self.points = []
        self._dt = self.min_dt_s

    def __len__(self) -> int:
        return len(self.points)

    def to_json(self) -> List[List[Optional[float]]]:
        return [[_num(v) if not isinstance(v, str) else v for v in p] for p in self.points]


class RateMeter:
    """Simulated seconds per wall second, over a sliding window of wall time."""

    def __init__(self, window_s: float = 3.0) -> None:
        self.window_s = float(window_s)
        self._marks: List[Tuple[float, float]] = []   # (wall, sim)

    def add(self, wall_s: float, t_s: float) -> None:
        if self._marks and t_s < self._marks[-1][1] - 1.0:
            self._marks = []   # time went back: a new run
        elif self._marks and t_s <= self._marks[-1][1]:
            return             # an older sample (a batch after the stream's newest)
        if self._marks and wall_s - self._marks[-1][0] < 0.05:
            self._marks[-1] = (self._marks[-1][0], t_s)   # keep the newest sim time
            return
        self._marks.append((wall_s, t_s))
        while len(self._marks) > 2 and wall_s - self._marks[0][0] > self.window_s:
            self._marks.pop(0)

    def rate(self, wall_s: float) -> Optional[float]:
        """None until two marks span 0.5 s of wall time; 0 when time has stopped."""
        if len(self._marks) < 2:
            return None
        (w0, t0), (w1, t1) = self._marks[0], self._marks[-1]
        if wall_s - w1 > self.window_s:
            return 0.0
        span = w1 - w0
        return (t1 - t0) / span if span >= 0.5 else None


@dataclass(frozen=True)
class GsLimits:
    """What the page draws limits with (from the rover parameters)."""

    winding_temp_limit_degc: float = 70.0
    stale_after_s: float = 3.0


STREAMS = ('sensors', 'truth', 'estimate', 'progress')


class GsState:
    """Everything the page shows; thread-safe (the ROS executor writes, the web server
    reads). Each ``on_*`` takes the already-converted values and the wall time."""

    def __init__(self, limits: GsLimits = GsLimits(), path_capacity: int = 1000,
                 series_capacity: int = 600) -> None:
        self.limits = limits
        self._lock = threading.Lock()
        self._path_capacity = path_capacity
        self._series_capacity = series_capacity
        self.source = 'unknown'
        self.source_detail = ''
        self.injection_allowed = True
        self.paused: Optional[bool] = None   # None: the simulator offers no pause
        self.manual = {'active': False, 'v_m_s': 0.0, 'omega_rad_s': 0.0, 'client': ''}
        self._rate = RateMeter()
        self._seen: Dict[str, float] = {}
        self.t_s: Optional[float] = None
        self.sensors: Dict[str, Any] = {}
        self.truth: Dict[str, Any] = {}
        self.estimate: Dict[str, Any] = {}
        self.progress: Dict[str, Any] = {}
        self.goals: List[Dict[str, Any]] = []
        self.plans: List[Dict[str, Any]] = []
        self.diagnoses: Dict[str, Dict[str, Any]] = {}
        self.prognosis: Dict[str, Any] = {}
        self.events: List[Dict[str, Any]] = []
        self._event_seq = 0
        self.true_path = DecimatedSeries(path_capacity)
        self.est_path = DecimatedSeries(path_capacity)
        self.battery_series = DecimatedSeries(series_capacity, 0.5)
        self.motor_series = DecimatedSeries(series_capacity, 0.5)
        self.rul_series: Dict[str, DecimatedSeries] = {}
        self._faults_seen: Tuple[str, ...] = ()
        self._reached_seen = 0

    # -- helpers --------------------------------------------------------------------
    def _mark(self, stream: str, wall_s: float, t_s: Optional[float]) -> None:
        self._seen[stream] = wall_s
        if t_s is not None and math.isfinite(t_s):
            if self.t_s is not None and t_s + 1.0 < self.t_s and stream == 'sensors':
                self._restart()
            if self.t_s is None or t_s > self.t_s or stream == 'sensors':
                self.t_s = float(t_s)
            if stream == 'sensors':
                self._rate.add(wall_s, float(t_s))

    def _restart(self) -> None:
        """Simulated time went back (a new run or a bag replayed again): forget the run."""
        for series in (self.true_path, self.est_path, self.battery_series, self.motor_series,
                       *self.rul_series.values()):
            series.clear()
        self.plans, self.events, self.diagnoses, self.prognosis = [], [], {}, {}
        self._faults_seen, self._reached_seen = (), 0

    def _event(self, t_s: Optional[float], kind: str, text: str) -> None:
        self._event_seq += 1
        self.events.append({'seq': self._event_seq, 't_s': _num(t_s), 'kind': kind,
                            'text': text})
        if len(self.events) > MAX_EVENTS:
            del self.events[:len(self.events) - MAX_EVENTS]

    def event(self, t_s: Optional[float], kind: str, text: str) -> None:
        """An event of the ground station itself (a control taken, refused)."""
        with self._lock:
            self._event(self.t_s if t_s is None else t_s, kind, text)

    # -- inputs ---------------------------------------------------------------------
    def on_sensors(self, wall_s: float, t_s: float, cell_voltage_v: Sequence[float],
                   bus_current_a: float, motor_current_a: Sequence[float],
                   motor_temperature_degc: Sequence[float], wheel_speed_rad_s: Sequence[float],
                   cell_temperature_degc: Sequence[float],
                   wheel_cmd_rad_s: Optional[Sequence[float]] = None) -> None:
        cells = [float(v) for v in cell_voltage_v]
        strings_v = [sum(cells[s]) for s in STRING_SLICES]
        finite = [v for v in cells if math.isfinite(v)]
        spread = (max(finite) - min(finite)) if finite else math.nan
        with self._lock:
            newest = self.sensors.get('t_s')
            if newest is not None and newest - 1.0 <= t_s < newest:
                return   # older than the newest shown (a batch after the stream)
            self._mark('sensors', wall_s, t_s)
            self.sensors = {
                't_s': _num(t_s), 'string_voltage_v': _nums(strings_v),
                'cell_spread_v': _num(spread), 'cell_min_v': _num(min(finite) if finite
                                                                  else math.nan),
                'bus_current_a': _num(bus_current_a),
                'motor_current_a': _nums(motor_current_a),
                'motor_temperature_degc': _nums(motor_temperature_degc),
                'wheel_speed_rad_s': _nums(wheel_speed_rad_s),
                'cell_temperature_max_degc': _num(max(cell_temperature_degc)),
                'wheel_cmd_rad_s': (_nums(wheel_cmd_rad_s) if wheel_cmd_rad_s is not None
                                    else self.sensors.get('wheel_cmd_rad_s')),
            }
            soc = self.truth.get('string_soc') or [None, None]
            self.battery_series.add(t_s, *strings_v, float(bus_current_a),
                                    *(s if s is not None else math.nan for s in soc))
            self.motor_series.add(t_s, *[float(v) for v in motor_temperature_degc],
                                  *[float(v) for v in motor_current_a])

    def on_truth(self, wall_s: float, t_s: float, x_m: float, y_m: float, theta_rad: float,
                 v_m_s: float, cell_soc: Sequence[float], winding_temp_degc: Sequence[float],
                 string_current_a: Sequence[float], active_faults: Sequence[str]) -> None:
        with self._lock:
            self._mark('truth', wall_s, t_s)
            self.truth = {'t_s': _num(t_s), 'x_m': _num(x_m), 'y_m': _num(y_m),
                          'theta_rad': _num(theta_rad), 'v_m_s': _num(v_m_s),
                          'string_soc': _nums(per_string_mean(cell_soc)),
                          'winding_temp_degc': _nums(winding_temp_degc),
                          'string_current_a': _nums(string_current_a),
                          'active_faults': list(active_faults)}
            self.true_path.add(t_s, float(x_m), float(y_m))
            faults = tuple(active_faults)
            for f in faults:
                if f not in self._faults_seen:
                    self._event(t_s, 'fault', f'fault in force: {f}')
            for f in self._faults_seen:
                if f not in faults:
                    self._event(t_s, 'fault', f'fault cleared: {f}')
            self._faults_seen = faults

    def on_estimate(self, wall_s: float, t_s: float, x_m: float, y_m: float,
                    theta_rad: float) -> None:
        with self._lock:
            self._mark('estimate', wall_s, t_s)
            self.estimate = {'t_s': _num(t_s), 'x_m': _num(x_m), 'y_m': _num(y_m),
                             'theta_rad': _num(theta_rad)}
            self.est_path.add(t_s, float(x_m), float(y_m))

    def on_goals(self, wall_s: float, goals: Sequence[Any]) -> None:
        """``goals``: k11_core.plan.Waypoint-like (id, x_m, y_m, reward)."""
        with self._lock:
            self._seen['goals'] = wall_s
            self.goals = [{'id': int(w.id), 'x_m': _num(w.x_m), 'y_m': _num(w.y_m),
                           'reward': _num(w.reward)} for w in goals]

    def on_plan(self, wall_s: float, record: Any) -> None:
        """``record``: a k11_core.records.PlanRecord."""
        with self._lock:
            self._seen['plan'] = wall_s
            entry = {'plan_id': int(record.plan_id), 'planner': str(record.planner),
                     't_s': _num(record.stamp_s), 'ids': [int(i) for i in record.ids],
                     'speeds_m_s': _nums(record.leg_speed_m_s),
                     'predicted_reward': _num(record.predicted_reward),
                     'predicted_energy_wh': _num(record.predicted_energy_j / 3600.0),
                     'predicted_duration_s': _num(record.predicted_duration_s)}
            if self.plans and self.plans[-1]['plan_id'] == entry['plan_id']:
                self.plans[-1] = entry
                return
            self.plans.append(entry)
            del self.plans[:-50]
            self._event(record.stamp_s, 'plan',
                        f"plan {entry['plan_id']} ({entry['planner']}): {entry['ids']}, "
                        f"reward {entry['predicted_reward']}")

    def on_diagnosis(self, wall_s: float, record: Any) -> None:
        """``record``: a k11_core.records.DiagnosisRecord."""
        try:
            status = DiagnosisStatus(record.status).name
        except ValueError:
            status = f'status {record.status}'
        cands = sorted(record.candidates, key=lambda c: -(c.weight if math.isfinite(c.weight)
                                                          else 0.0))
        with self._lock:
            self._seen['diagnosis'] = wall_s
            name = record.diagnoser or '?'
            before = self.diagnoses.get(name, {}).get('status')
            self.diagnoses[name] = {
                'diagnoser': name, 't_s': _num(record.stamp_s), 'status': status,
                'detection_time_s': _num(record.detection_time_s),
                'isolation_time_s': _num(record.isolation_time_s),
                'n_candidates': len(cands),
                'candidates': [{'fault_id': c.fault_id, 'weight': _num(c.weight),
                                'magnitude': _num(c.magnitude),
                                'magnitude_std': _num(c.magnitude_std)} for c in cands[:12]]}
            if status != before:
                top = ', '.join(c.fault_id for c in cands[:3])
                self._event(record.stamp_s, 'diagnosis',
                            f'{name}: {status}' + (f' ({top})' if top else ''))

    def on_prognosis(self, wall_s: float, record: Any) -> None:
        """``record``: a k11_core.records.PrognosisRecord."""
        with self._lock:
            self._seen['prognosis'] = wall_s
            events = []
            for e in record.events:
                pct = dict(zip(e.percentiles, e.rul_percentiles_s))
                low, mid, high = (self._pick(pct, q) for q in (5.0, 50.0, 95.0))
                if mid is None:
                    mid = _num(e.rul_mean_s)
                events.append({'event': e.event, 'rul_mean_s': _num(e.rul_mean_s),
                               'rul_p05_s': low, 'rul_p50_s': mid, 'rul_p95_s': high,
                               'probability': _num(e.probability_within_horizon)})
                series = self.rul_series.setdefault(
                    e.event, DecimatedSeries(self._series_capacity))
                series.add(record.prediction_time_s, *(v if v is not None else math.nan
                                                       for v in (low, mid, high)))
            self.prognosis = {'prognoser': record.prognoser,
                              't_s': _num(record.prediction_time_s),
                              'horizon_s': _num(record.horizon_s), 'plan_id': record.plan_id,
                              'events': events}

    @staticmethod
    def _pick(pct: Dict[float, float], q: float) -> Optional[float]:
        for key, value in pct.items():
            if abs(key - q) < 1e-6 or abs(key - q / 100.0) < 1e-9:
                return _num(value)
        return None

    def on_progress(self, wall_s: float, t_s: float, state: int, state_name: str,
                    plan_id: int, current_id: int, reached_ids: Sequence[int],
                    reached_times_s: Sequence[float], reward: float, distance_m: float,
                    message: str) -> None:
        with self._lock:
            self._mark('progress', wall_s, t_s)
            reached = [int(i) for i in reached_ids]
            self.progress = {'t_s': _num(t_s), 'state': state_name, 'plan_id': int(plan_id),
                             'current_id': int(current_id), 'reached_ids': reached,
                             'reward': _num(reward), 'distance_m': _num(distance_m),
                             'message': message}
            if len(reached) < self._reached_seen:
                self._reached_seen = 0
            for k in range(self._reached_seen, len(reached)):
                when = reached_times_s[k] if k < len(reached_times_s) else t_s
                self._event(when, 'waypoint', f'waypoint {reached[k]} reached')
            self._reached_seen = len(reached)

    def set_source(self, source: str, detail: str = '') -> None:
        if source not in SOURCES:
            raise ValueError(f'source must be one of {", ".join(SOURCES)}, got {source!r}')
        with self._lock:
            self.source, self.source_detail = source, detail

    def set_manual(self, active: bool, v_m_s: float = 0.0, omega_rad_s: float = 0.0,
                   client: str = '') -> None:
        with self._lock:
            self.manual = {'active': bool(active), 'v_m_s': float(v_m_s),
                           'omega_rad_s': float(omega_rad_s), 'client': client}

    # -- output ---------------------------------------------------------------------
    def stale(self, wall_s: float) -> Dict[str, Optional[float]]:
        """Per stream seen at least once: the wall seconds since its last message, when
        that is more than the limit (else None)."""
        out = {}
        for stream in STREAMS:
            seen = self._seen.get(stream)
            if seen is not None:
                age = wall_s - seen
                out[stream] = round(age, 1) if age > self.limits.stale_after_s else None
        return out

    def snapshot(self, wall_s: float, since_event: int = 0, heavy: bool = True
                 ) -> Dict[str, Any]:
        """The page's state as JSON-ready data (events after ``since_event`` only).
        ``heavy`` False leaves out the histories (paths, series: the bulk of the bytes;
        the page keeps the last ones it got) and sends the last 50 events only."""
        with self._lock:
            plan = self.plans[-1] if self.plans else None
            reached = set(self.progress.get('reached_ids', []))
            planned = set(plan['ids']) if plan else set()
            first_plan = set(self.plans[0]['ids']) if self.plans else set()
            goals = [dict(g, reached=g['id'] in reached,
                          dropped=bool(plan) and g['id'] not in planned and g['id'] != 0
                          and (g['id'] in first_plan or not first_plan))
                     for g in self.goals]
            events = [e for e in self.events if e['seq'] > since_event]
            out = {
                'heavy': heavy, 'wall_s': wall_s, 't_s': _num(self.t_s),
                'rate': _num(self._rate.rate(wall_s)),
                'source': self.source, 'source_detail': self.source_detail,
                'injection_allowed': self.injection_allowed, 'paused': self.paused,
                'stale': self.stale(wall_s), 'manual': dict(self.manual),
                'wheels': list(WHEELS),
                'limits': {'winding_temp_degc': self.limits.winding_temp_limit_degc},
                'sensors': dict(self.sensors), 'truth': dict(self.truth),
                'estimate': dict(self.estimate), 'progress': dict(self.progress),
                'goals': goals, 'plan': plan, 'plans': list(self.plans),
                'diagnoses': [self.diagnoses[k] for k in sorted(self.diagnoses)],
                'prognosis': dict(self.prognosis),
                'events': events if heavy else events[-50:],
            }
            if heavy:
                out.update({
                    'rul_series': {k: s.to_json() for k, s in sorted(self.rul_series.items())},
                    'true_path': self.true_path.to_json(), 'est_path': self.est_path.to_json(),
                    'battery_series': self.battery_series.to_json(),
                    'motor_series': self.motor_series.to_json()})
            return out
