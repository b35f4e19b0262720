"""What the locomotion controller tells the rest of the graph, and when; and how it takes
the combined diagnosis (ROS-free: the ``k11_lc`` node and the in-process engine,
``k11_inprocess.engine``, both follow these rules).

* :class:`OutputSchedule`: the odometry mirror on its period's grid (t = k * period, so
  a recorder joins it with ground truth on the same grid), the mission progress at every
  change of state or reached waypoint and at least every ``progress_period_s``.
* :func:`apply_book`: the diagnosis book's combined result (friction multipliers per
  wheel, the pose channels to leave out) handed to the controller, with what changed as
  log lines (level, text).
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, List, Optional, Tuple

from ..timing import PeriodicGate

if TYPE_CHECKING:
    from ..diagnosis import DiagnosisBook
    from .locomotion import LcStatus, LocomotionController


class OutputSchedule:
    """When the odometry mirror and the mission progress are due (see the module)."""

    def __init__(self, odometry_period_s: float, progress_period_s: float) -> None:
        self._odom_gate = PeriodicGate(odometry_period_s)
        self.progress_period_s = float(progress_period_s)
        self.last_status: Optional[LcStatus] = None
        self._last_progress_t = -math.inf

    def odometry_due(self, status: LcStatus, stamp_s: float) -> bool:
        """The odometry of this step is due (a pose, on the grid); call once per step."""
        return status.pose is not None and self._odom_gate.due(stamp_s)

    def progress_due(self, status: LcStatus, stamp_s: float) -> bool:
        """The progress of this step is due; call once per step, after
        :meth:`odometry_due` (it takes the status as the last one)."""
        last = self.last_status
        self.last_status = status
        changed = last is None or bool(status.events) or status.state != last.state
        if changed or stamp_s - self._last_progress_t >= self.progress_period_s:
            self._last_progress_t = stamp_s
            return True
        return False


def apply_book(lc: LocomotionController, book: DiagnosisBook) -> List[Tuple[str, str]]:
    """Hand the book's combined result to the controller; (level, line) for what changed
    ('info', 'warning' or 'error')."""
    lines: List[Tuple[str, str]] = []
    multipliers = book.friction_multipliers()
    if multipliers != lc.friction_multipliers:
        accepted, reason = lc.set_diagnosis(multipliers)
        if not accepted:
            lines.append(('error', f'friction diagnosis {multipliers} rejected: {reason}'))
        elif multipliers:
            sources = {w: ', '.join(s) for w, s in book.friction_sources().items()}
            lines.append(('info', f'friction diagnosis {multipliers}: controller '
                                  f'{lc.controller_in_use} (from {sources})'))
        else:
            lines.append(('info', f'friction diagnosis cleared: controller '
                                  f'{lc.controller_in_use}'))
    channels = book.pose_channels()
    before = lc.faulty_sensors
    if channels != before:
        accepted, reason = lc.set_faulty_sensors(channels)
        if not accepted:
            lines.append(('error', f'sensor faults {sorted(channels)} not applied: {reason}'))
            return lines
        added, restored = sorted(channels - before), sorted(before - channels)
        if added:
            sources = book.channel_sources()
            who = sorted({s for c in added for s in sources[c]})
            lines.append(('warning', f"sensor fault: {added} excluded from the pose estimate "
                                     f"(diagnosed by {', '.join(who)}); excluded now: "
                                     f'{sorted(channels)}'))
        if restored:
            lines.append(('info', f'sensor channels {restored} restored to the pose estimate; '
                                  f'excluded now: {sorted(channels)}'))
    return lines
