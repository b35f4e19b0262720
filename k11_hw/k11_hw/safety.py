"""Command safety for the bridge: validation, speed and acceleration limits, watchdog.

ROS-free and clock-free: every call takes the time ``now_s`` (s, any monotonic
base). Nothing here mutates its inputs.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from k11_core.types import N_WHEELS, validate_wheel_command


@dataclass(frozen=True)
class SafetyLimits:
    """max_speed_rad_s: |set-point| limit; max_accel_rad_s2: |d set-point / dt| limit
    (inf = none); watchdog_timeout_s: no accepted command for this long -> all zero;
    max_step_dt_s: the longest time step the acceleration limit credits at once."""

    max_speed_rad_s: float = 8.0
    max_accel_rad_s2: float = 4.0
    watchdog_timeout_s: float = 0.5
    max_step_dt_s: float = 0.1

    def __post_init__(self) -> None:
        for name in ('max_speed_rad_s', 'max_accel_rad_s2', 'watchdog_timeout_s', 'max_step_dt_s'):
            value = getattr(self, name)
            if math.isnan(value) or value <= 0.0:
                raise ValueError(f'SafetyLimits.{name} must be > 0, got {value}')


@dataclass(frozen=True)
class CommandDecision:
    """What became of a wheel command: ``accepted`` False = refused (target unchanged)."""

    accepted: bool
    target_rad_s: np.ndarray
    reason: str


class CommandSafety:
    """Holds the target and the limited output set-points (rad/s, WHEELS order)."""

    def __init__(self, limits: SafetyLimits) -> None:
        self.limits = limits
        self._target = np.zeros(N_WHEELS)
        self._output = np.zeros(N_WHEELS)
        self._last_accept_s: Optional[float] = None
        self._last_output_s: Optional[float] = None
        self.watchdog_tripped = False
        self.watchdog_trips = 0
        self.refused = 0
        self.clamped = 0
        self.accel_limited = 0

    @property
    def target_rad_s(self) -> np.ndarray:
        return self._target.copy()

    @property
    def output_rad_s(self) -> np.ndarray:
        return self._output.copy()

    def command(self, speeds_rad_s, now_s: float) -> CommandDecision:
        """Accept (possibly clamped) or refuse a wheel command.

        A non-finite or wrongly sized command is refused: the target stays as
        it was and the watchdog is not fed, so a stream of bad commands stops
        the rover. A finite command beyond the speed limit is clamped.
        """
        raw = np.asarray(speeds_rad_s, dtype=float).reshape(-1)
        safe, reason = validate_wheel_command(raw, self.limits.max_speed_rad_s)
        if reason and (raw.size != N_WHEELS or not np.all(np.isfinite(raw))):
            self.refused += 1
            return CommandDecision(False, self._target.copy(), 'refused: ' + reason)
        if reason:
            self.clamped += 1
        self._target = safe
        self._last_accept_s = float(now_s)
        if self.watchdog_tripped:
            self.watchdog_tripped = False
        return CommandDecision(True, safe.copy(), reason)

    def check_watchdog(self, now_s: float) -> bool:
        """True when the watchdog is (now) tripped; tripping zeroes target and output."""
        silent = (self._last_accept_s is None
                  or now_s - self._last_accept_s > self.limits.watchdog_timeout_s)
        if silent and not self.watchdog_tripped:
            self.watchdog_tripped = True
            if self._last_accept_s is not None:
                self.watchdog_trips += 1
        if self.watchdog_tripped:
            # Deliberately not rate limited: a lost commander means stop now.
            self._target = np.zeros(N_WHEELS)
            self._output = np.zeros(N_WHEELS)
        return self.watchdog_tripped

    def step(self, now_s: float) -> np.ndarray:
        """Advance the acceleration-limited output to ``now_s`` and return it."""
        if self.check_watchdog(now_s):
            self._last_output_s = float(now_s)
            return self._output.copy()
        dt = 0.0 if self._last_output_s is None else now_s - self._last_output_s
        dt = min(max(dt, 0.0), self.limits.max_step_dt_s)
        max_delta = self.limits.max_accel_rad_s2 * dt
        delta = self._target - self._output
        if math.isinf(max_delta):
            limited = delta
        else:
            limited = np.clip(delta, -max_delta, max_delta)
        if np.any(limited != delta):
            self.accel_limited += 1
        self._output = self._output + limited
        self._last_output_s = float(now_s)
        return self._output.copy()

    def counters(self) -> Tuple[Tuple[str, int], ...]:
        return (('commands_refused', self.refused), ('commands_clamped', self.clamped),
                ('accel_limited_steps', self.accel_limited),
                ('watchdog_trips', self.watchdog_trips))
