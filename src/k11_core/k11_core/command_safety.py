"""Wheel-command safety, shared by the hardware bridge and the simulator node.

One implementation of the safety stops of the real K11, used by
``k11_hw.bridge.BridgeCore`` (before the MC_Command set-point frames) and by the
simulator node (before ``Simulator.step``), so both react to a bad or lost
commander the same way:

* **validation** -- a non-finite (NaN/inf), non-numeric or wrongly sized command
  is refused: the target stays as it was and the watchdog is *not* fed, so a
  stream of bad commands stops the rover like no commands at all;
* **clamp** -- a finite speed beyond ``max_speed_rad_s`` is clamped (accepted);
* **acceleration limit** -- the output set-point moves at most
  ``max_accel_rad_s2 * dt`` per :meth:`CommandSafety.step` (``dt`` capped at
  ``max_step_dt_s``);
* **watchdog** -- no accepted command for more than ``watchdog_timeout_s``
  zeroes target and output at once (deliberately not rate limited: a lost
  commander means stop now). The default 0.5 s is the K11 CAN protocol's
  motor-controller timeout (``k11_hw/dbc/k11.dbc``, MC_Command_{FL,FR,BL,BR}:
  "the controller zeroes its set-point after 0.5 s without one"; the virtual
  K11's ``controller_timeout_s``), so the software watchdog and the
  controllers' own one agree;
* **stop** -- :meth:`CommandSafety.stop` zeroes target and output at once
  (shutdown, deactivation).

ROS-free and clock-free: every call takes the time ``now_s`` (s, any monotonic
base: the bridge's monotonic clock, or the simulator's simulated time). Nothing
here mutates its inputs, and every array handed out is a copy.

Use, once per control step (e.g. the simulator at dt = 0.05 s)::

    safety = CommandSafety(SafetyLimits(max_speed_rad_s=8.0))
    decision = safety.command(speeds, now_s)     # when a command arrives
    out = safety.step(now_s)                     # every step: the set-points to apply
    if safety.pop_watchdog_trip():               # True once per trip
        log('watchdog: no wheel command for > 0.5 s; zero speed')
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Optional, Tuple

import numpy as np

from .types import N_WHEELS, validate_wheel_command

# Tolerance on the watchdog's time comparison, so that the float rounding of a
# simulated clock summed in steps of dt (0.1 + 0.05 = 0.15000000000000002) does not
# trip the watchdog one step early when a step lands exactly on the timeout.
_TIME_EPS_S = 1e-9


@dataclass(frozen=True)
class SafetyLimits:
    """max_speed_rad_s: |set-point| limit; max_accel_rad_s2: |d set-point / dt| limit
    (inf = none); watchdog_timeout_s: no accepted command for this long -> all zero
    (0.5 s: the K11 motor controllers' own command timeout, dbc/k11.dbc);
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
    """What became of a wheel command: ``accepted`` False = refused (target unchanged).

    ``target_rad_s`` is the target after the call (a copy); ``reason`` is empty for a
    command accepted unchanged, says 'clamped' for a clamped one and starts with
    'refused: ' for a refused one.
    """

    accepted: bool
    target_rad_s: np.ndarray
    reason: str


def _check_time(now_s: float) -> float:
    t = float(now_s)
    if not math.isfinite(t):
        raise ValueError(f'CommandSafety: time must be finite, got {now_s!r}')
    return t


class CommandSafety:
    """Holds the target and the limited output set-points (rad/s, WHEELS order).

    State: ``watchdog_tripped`` (True while stopped by the watchdog, also before
    the first command: idle), ``watchdog_trips`` (how many times accepted commands
    stopped coming), and the counters of :meth:`counters`.

    Internally the four set-points are plain floats (a simulator calls
    :meth:`step` every few ms of wall time; numpy on 4 numbers costs more than
    the work); everything handed out is a fresh ``np.ndarray``.
    """

    def __init__(self, limits: Optional[SafetyLimits] = None) -> None:
        self.limits = limits if limits is not None else SafetyLimits()
        self.reset()

    def reset(self) -> None:
        """Back to the initial state: zero, no command yet (idle), counters zero."""
        self._target: List[float] = [0.0] * N_WHEELS
        self._output: List[float] = [0.0] * N_WHEELS
        self._last_accept_s: Optional[float] = None
        self._last_output_s: Optional[float] = None
        self._trip_pending = False
        self.watchdog_tripped = False
        self.watchdog_trips = 0
        self.refused = 0
        self.clamped = 0
        self.accel_limited = 0

    @property
    def target_rad_s(self) -> np.ndarray:
        return np.array(self._target)

    @property
    def output_rad_s(self) -> np.ndarray:
        return np.array(self._output)

    @property
    def last_command_s(self) -> Optional[float]:
        """Time of the last accepted command (None: none yet)."""
        return self._last_accept_s

    def command(self, speeds_rad_s, now_s: float) -> CommandDecision:
        """Accept (possibly clamped) or refuse a wheel command (4 speeds, rad/s).

        A non-finite, non-numeric or wrongly sized command is refused: the target
        stays as it was and the watchdog is not fed, so a stream of bad commands
        stops the rover. A finite command beyond the speed limit is clamped. An
        accepted command ends a watchdog stop (the output then ramps up from zero
        under the acceleration limit). ``speeds_rad_s`` is never modified.
        """
        t = _check_time(now_s)
        try:
            raw = np.array(speeds_rad_s, dtype=float).reshape(-1)
        except (TypeError, ValueError) as exc:
            self.refused += 1
            return CommandDecision(False, np.array(self._target),
                                   f'refused: not a numeric wheel command ({exc})')
        safe, reason = validate_wheel_command(raw, self.limits.max_speed_rad_s)
        if reason and (raw.size != N_WHEELS or not np.all(np.isfinite(raw))):
            self.refused += 1
            return CommandDecision(False, np.array(self._target), 'refused: ' + reason)
        if reason:
            self.clamped += 1
        self._target = safe.tolist()
        self._last_accept_s = t
        self.watchdog_tripped = False
        return CommandDecision(True, np.array(self._target), reason)

    def check_watchdog(self, now_s: float) -> bool:
        """True when the watchdog is (now) tripped; tripping zeroes target and output.

        It trips when more than ``watchdog_timeout_s`` has passed since the last
        accepted command (or while none has come yet: idle, not counted as a trip).
        """
        t = _check_time(now_s)
        silent = (self._last_accept_s is None
                  or t - self._last_accept_s > self.limits.watchdog_timeout_s + _TIME_EPS_S)
        if silent and not self.watchdog_tripped:
            self.watchdog_tripped = True
            if self._last_accept_s is not None:
                self.watchdog_trips += 1
                self._trip_pending = True
        if self.watchdog_tripped:
            # Deliberately not rate limited: a lost commander means stop now.
            self._target = [0.0] * N_WHEELS
            self._output = [0.0] * N_WHEELS
        return self.watchdog_tripped

    def pop_watchdog_trip(self) -> bool:
        """True once per watchdog trip (accepted commands had been flowing and stopped
        for longer than the timeout), then False until the watchdog trips again: for
        a log line per trip. The trip itself happens in :meth:`step` /
        :meth:`check_watchdog`; call this after them. The idle state before the
        first command is not a trip."""
        pending, self._trip_pending = self._trip_pending, False
        return pending

    def step(self, now_s: float) -> np.ndarray:
        """Advance the acceleration-limited output to ``now_s`` and return it (a copy).

        Checks the watchdog first (a trip returns zeros at once). The output moves
        towards the target by at most ``max_accel_rad_s2 * dt``, dt = time since the
        previous step, clipped to [0, ``max_step_dt_s``] (0 at the first step).
        """
        t = _check_time(now_s)
        if self.check_watchdog(t):
            self._last_output_s = t
            return np.array(self._output)
        dt = 0.0 if self._last_output_s is None else t - self._last_output_s
        dt = min(max(dt, 0.0), self.limits.max_step_dt_s)
        accel = self.limits.max_accel_rad_s2
        if math.isinf(accel):          # no limit (and no inf * 0 = NaN at dt = 0)
            out, limited = list(self._target), False
        else:
            max_delta = accel * dt
            out, limited = [], False
            for target, current in zip(self._target, self._output):
                delta = target - current
                if delta > max_delta:
                    delta, limited = max_delta, True
                elif delta < -max_delta:
                    delta, limited = -max_delta, True
                out.append(current + delta)
        if limited:
            self.accel_limited += 1
        self._output = out
        self._last_output_s = t
        return np.array(out)

    def stop(self, now_s: float) -> np.ndarray:
        """Zero target and output at once (not rate limited; shutdown, deactivation).

        Does not feed the watchdog; a later accepted command ramps up from zero.
        Returns the (zero) output.
        """
        t = _check_time(now_s)
        self._target = [0.0] * N_WHEELS
        self._output = [0.0] * N_WHEELS
        self._last_output_s = t
        return np.array(self._output)

    def counters(self) -> Tuple[Tuple[str, int], ...]:
        return (('commands_refused', self.refused), ('commands_clamped', self.clamped),
                ('accel_limited_steps', self.accel_limited),
                ('watchdog_trips', self.watchdog_trips))
