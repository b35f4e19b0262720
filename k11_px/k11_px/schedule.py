"""When the prognoser predicts, and when a prediction is published (ROS-free).

A prediction over a 4.5 h horizon costs a few tenths of a second of wall time,
far more than one 1 s sync block of a faster-than-real-time run takes. So it runs
off the sensor path, in a worker thread, from a snapshot of the estimate at a
block end ``t0``; the estimator keeps taking samples meanwhile. To keep the run
reproducible, the result is published at a fixed simulated time: while handling
the first block that ends at or after ``t0 + publish_delay_s``, waiting for the
worker there if it is not done yet. Every run then publishes the same prognosis
at the same simulated time, whatever the machine's load, and the graph is held
back only when the worker falls behind the delay (the node counts those waits).
Without a sync point (the rover, an unsynced graph) a result is published as soon
as it is ready.

A prediction starts at the first block end at which one of these holds, and no
other prediction is in flight:

* ``period_s`` of sensor time has passed since the last start (the first one: as
  soon as the estimator has an estimate);
* a trigger is pending: a new diagnosis that changed the estimator's priors, a new
  plan, a changed control law (``trigger(reason)``); triggers that arrive while a
  prediction is in flight are kept and start the next one.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import List, Optional, Tuple


@dataclass
class PredictionScheduler:
    period_s: float = 300.0
    """s of sensor time between periodic predictions."""
    publish_delay_s: float = 10.0
    """s of sensor time from a prediction's snapshot to its publication (synced runs)."""
    _reasons: List[str] = field(default_factory=list)
    _last_start_s: float = -math.inf
    _in_flight: Optional[Tuple[float, str]] = None

    def __post_init__(self) -> None:
        for name in ('period_s', 'publish_delay_s'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f'{name} must be a finite number >= 0, got {value!r}')
        if self.period_s <= 0:
            raise ValueError(f'period_s must be > 0, got {self.period_s}')

    def trigger(self, reason: str) -> None:
        """Ask for a prediction at the next block end (e.g. 'diagnosis', 'plan')."""
        if reason not in self._reasons:
            self._reasons.append(reason)

    @property
    def in_flight(self) -> Optional[Tuple[float, str]]:
        """(snapshot time s, reason) of the prediction being computed, or None."""
        return self._in_flight

    def start_due(self, t_s: float) -> Optional[str]:
        """The reason to start a prediction from the estimate at t_s, or None."""
        if self._in_flight is not None:
            return None
        if self._reasons:
            return '+'.join(self._reasons)
        if t_s - self._last_start_s >= self.period_s - 1e-9:
            return 'period'
        return None

    def started(self, t_s: float, reason: str) -> None:
        if self._in_flight is not None:
            raise RuntimeError('a prediction is already in flight')
        self._in_flight = (float(t_s), reason)
        self._last_start_s = float(t_s)
        self._reasons = []

    def publish_due(self, t_s: float) -> bool:
        """True when the in-flight prediction must be published while handling the
        block ending at t_s (synced runs: wait for it if needed)."""
        return (self._in_flight is not None
                and t_s >= self._in_flight[0] + self.publish_delay_s - 1e-9)

    def finished(self) -> None:
        self._in_flight = None
