"""The progress lines of a run (ROS-free): one line per event, in simulated-time order.

Each takes the run's records (``k11_core.records``) or plain values; the recorder
prints them once every message that could come before them is in.
"""
from __future__ import annotations

import math
from typing import Optional

from k11_core.records import DiagnosisRecord, PlanRecord, PrognosisRecord, status_name


def diagnosis_line(record: DiagnosisRecord) -> str:
    """A progress line for a diagnoser's change of status."""
    parts = []
    for c in record.candidates[:4]:
        size = '' if not math.isfinite(c.magnitude) else f' {c.magnitude:.4g}'
        weight = '?' if not math.isfinite(c.weight) else f'{c.weight:.2f}'
        parts.append(f'{c.fault_id}{size} (w {weight})')
    more = len(record.candidates) - len(parts)
    return (f'  t={record.stamp_s:8.2f} s  dx {record.diagnoser or "(unnamed)"}: '
            f'{status_name(record.status)}'
            + (f"  {', '.join(parts)}" if parts else '')
            + (f' and {more} more' if more > 0 else ''))


def fault_line(fault_id: str, magnitude: float, onset_s: float) -> str:
    """A progress line for a fault the simulator has injected (its onset time)."""
    return f'  t={onset_s:8.2f} s  fault injected: {fault_id} {magnitude:g}'


def waypoint_line(wp_id: int, t_s: float, reward: Optional[float], n_reached: int,
                  plan_id: int) -> str:
    """A progress line for a waypoint reached."""
    return (f'  t={t_s:8.2f} s  waypoint {wp_id} reached'
            + (f' (reward {reward:g})' if reward is not None else '')
            + f', {n_reached} so far, plan {plan_id}')


def plan_line(record: PlanRecord) -> str:
    """A progress line for a new plan from the decision maker."""
    speeds = sorted(set(record.leg_speed_m_s))
    return (f'  t={record.stamp_s:8.2f} s  plan {record.plan_id} '
            f'({record.planner}): {list(record.ids)} at {speeds} m/s'
            + (f', predicted reward {record.predicted_reward:g}'
               if math.isfinite(record.predicted_reward) else '')
            + (f', {record.predicted_energy_j / 3600:.1f} Wh'
               if math.isfinite(record.predicted_energy_j) else ''))


def prognosis_line(record: PrognosisRecord) -> str:
    """A progress line for a prognosis: each constraint's median RUL (the records' one rule;
    none within the horizon when infinite) and its probability within the horizon."""
    parts = []
    horizon = record.horizon_s if math.isfinite(record.horizon_s) else 0.0
    for e in record.events:
        rul = e.rul_median_s
        if not math.isfinite(rul):
            parts.append(f'{e.event} none within {horizon:.0f} s')
        else:
            p = e.probability_within_horizon
            parts.append(f'{e.event} RUL p50 {rul:.0f} s'
                         + (f' (P {p:.2f})' if math.isfinite(p) and p < 0.995 else ''))
    return (f'  t={record.prediction_time_s:8.2f} s  px {record.prognoser or "(unnamed)"}'
            f' (plan {record.plan_id}): ' + ('; '.join(parts) if parts else 'no events'))


def status_line(t_s: float, wall_s: float, x_m: float, y_m: float, soc_percent: float,
                reached: int, planned: int, next_id: object) -> str:
    """The periodic line of a running mission (every 5 s of wall time)."""
    return (f'  t={t_s:8.0f} s ({t_s / max(wall_s, 1e-9):5.0f}x)  pos=({x_m:7.1f},'
            f'{y_m:7.1f}) m  SOC {soc_percent:5.1f} %  reached {reached}/{planned}  '
            f'next w{next_id}')
