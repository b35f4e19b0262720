"""The ground station's controls (ROS-free): the session token, the validation of every
control request, and the manual-drive deadman.

Every request from the page is a JSON object; :func:`validate_inject`,
:func:`validate_clear` and :func:`validate_drive` turn one into a plain request or raise
:class:`ControlError` with one line saying why (nothing is then done). Fault ids and
magnitudes are the fault catalogue's (``k11_core.faults``: the same check the simulator
and the hardware bridge make, made here first so a bad request never leaves the page's
server).

The deadman (:class:`Deadman`): manual commands flow only while the operator holds a key
or button; the page repeats a ``hold`` every 100 ms, and the deadman stops (commands
zero, then hands back) on ``release``, on the page's connection closing, and when no
``hold`` has come for ``timeout_s`` (<= 0.5 s).
"""
from __future__ import annotations

import hmac
import math
import secrets
from dataclasses import dataclass
from typing import Any, Dict, List, Mapping, Optional

from k11_core.faults import FAULT_MODES, FaultInjection, Progression, all_fault_ids

MAX_DEADMAN_TIMEOUT_S = 0.5


class ControlError(ValueError):
    """A control request refused: one line, nothing done."""


def new_token() -> str:
    """A session token: 128 random bits, URL-safe."""
    return secrets.token_urlsafe(16)


def token_ok(expected: str, given: Any) -> bool:
    """Constant-time comparison; a missing or non-string token is refused."""
    return isinstance(given, str) and bool(given) and hmac.compare_digest(
        expected.encode(), given.encode())


def catalogue() -> List[Dict[str, Any]]:
    """The fault catalogue as the page lists it: per mode its unit, ranges, description
    and concrete ids (the catalogue's own order)."""
    out = []
    for mode in FAULT_MODES.values():
        out.append({'mode': mode.mode, 'unit': mode.unit, 'has_magnitude': mode.has_magnitude,
                    'typical_range': [_json(v) for v in mode.typical_range],
                    'allowed_range': [_json(v) for v in mode.allowed_range],
                    'description': mode.description, 'ids': mode.fault_ids()})
    return out


def _json(v: float) -> Optional[float]:
    return float(v) if math.isfinite(v) else None


def _field(request: Mapping[str, Any], name: str, kind: type, default: Any = None) -> Any:
    if not isinstance(request, Mapping):
        raise ControlError(f'expected a JSON object, got {type(request).__name__}')
    value = request.get(name, default)
    if value is None:
        raise ControlError(f"missing field '{name}'")
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ControlError(f"field '{name}': expected a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ControlError(f"field '{name}': {value} is not finite")
        return value
    if not isinstance(value, kind):
        raise ControlError(f"field '{name}': expected {kind.__name__}, got {value!r}")
    return value


@dataclass(frozen=True)
class InjectRequest:
    fault_id: str
    magnitude: float
    progression: int = int(Progression.ABRUPT)
    growth_rate_per_s: float = 0.0


def validate_inject(request: Mapping[str, Any]) -> InjectRequest:
    """``{fault_id, magnitude, progressive?: bool, growth_rate_per_s?}`` -> InjectRequest
    (onset: now). The catalogue's checks (``FaultInjection.checked``)."""
    fault_id = _field(request, 'fault_id', str)
    magnitude = _field(request, 'magnitude', float, 0.0)
    progressive = request.get('progressive', False)
    if not isinstance(progressive, bool):
        raise ControlError(f"field 'progressive': expected true or false, got {progressive!r}")
    rate = _field(request, 'growth_rate_per_s', float, 0.0)
    prog = Progression.PROGRESSIVE if progressive else Progression.ABRUPT
    try:
        fault = FaultInjection.checked(fault_id, magnitude, 0.0, int(prog), rate)
    except ValueError as exc:
        raise ControlError(' '.join(str(exc).split())) from None
    return InjectRequest(fault.fault_id, fault.magnitude, int(fault.progression),
                         fault.growth_rate_per_s)


def validate_clear(request: Mapping[str, Any]) -> str:
    """``{fault_id}`` ('' = every fault) -> the fault id."""
    fault_id = _field(request, 'fault_id', str, '')
    if fault_id and fault_id not in set(all_fault_ids()):
        raise ControlError(f"unknown fault id '{fault_id}' (not in the fault catalogue)")
    return fault_id


def validate_pause(request: Mapping[str, Any]) -> bool:
    """``{paused: bool}`` -> bool."""
    paused = _field(request, 'paused', bool)
    return paused


@dataclass(frozen=True)
class DriveLimits:
    """The manual-drive envelope: what the page may ask, checked before anything moves
    (the simulator's or the bridge's command safety still applies after the mux)."""

    max_speed_m_s: float = 0.25
    max_turn_rad_s: float = 0.3

    def __post_init__(self) -> None:
        for name in ('max_speed_m_s', 'max_turn_rad_s'):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f'DriveLimits.{name} must be > 0, got {v}')


@dataclass(frozen=True)
class DriveRequest:
    v_m_s: float
    omega_rad_s: float


def validate_drive(request: Mapping[str, Any], limits: DriveLimits) -> DriveRequest:
    """``{v_m_s, omega_rad_s}`` -> DriveRequest; refused beyond the limits (not clamped:
    a page asking for more than it was offered is a bug to see)."""
    v = _field(request, 'v_m_s', float)
    w = _field(request, 'omega_rad_s', float)
    if abs(v) > limits.max_speed_m_s + 1e-12:
        raise ControlError(f'v_m_s {v:g} outside [-{limits.max_speed_m_s:g}, '
                           f'{limits.max_speed_m_s:g}] m/s')
    if abs(w) > limits.max_turn_rad_s + 1e-12:
        raise ControlError(f'omega_rad_s {w:g} outside [-{limits.max_turn_rad_s:g}, '
                           f'{limits.max_turn_rad_s:g}] rad/s')
    return DriveRequest(v, w)


class Deadman:
    """Manual drive only while held. ``hold`` (re)arms it with a command, ``release``
    and ``disconnect`` end it, and it ends by itself ``timeout_s`` after the last hold.

    :meth:`command` at time ``now_s`` is the Twist to send: the held one, or after an
    end the zero command ``stop_s`` long (the mux then hands back), then None (send
    nothing). Only one client drives at a time: a hold from another is refused while
    the first holds."""

    def __init__(self, timeout_s: float = 0.3, stop_s: float = 0.3) -> None:
        if not (0.0 < timeout_s <= MAX_DEADMAN_TIMEOUT_S):
            raise ValueError(f'Deadman: timeout_s must be in (0, {MAX_DEADMAN_TIMEOUT_S}] s, '
                             f'got {timeout_s}')
        self.timeout_s = float(timeout_s)
        self.stop_s = float(stop_s)
        self._held: Optional[DriveRequest] = None
        self._client = ''
        self._last_hold = -math.inf
        self._stop_until = -math.inf
        self.ended_why = ''

    @property
    def client(self) -> str:
        return self._client

    def hold(self, request: DriveRequest, now_s: float, client: str = '') -> None:
        self._expire(now_s)
        if self._held is not None and client != self._client:
            raise ControlError(f'manual drive is held by another page ({self._client})')
        self._held = request
        self._client = client
        self._last_hold = now_s
        self.ended_why = ''

    def release(self, now_s: float, why: str = 'released', client: Optional[str] = None
                ) -> bool:
        """End the hold (of ``client`` if given); True if it was held."""
        self._expire(now_s)
        if self._held is None or (client is not None and client != self._client):
            return False
        self._end(now_s, why)
        return True

    def disconnect(self, client: str, now_s: float) -> bool:
        return self.release(now_s, 'connection closed', client)

    def _end(self, now_s: float, why: str) -> None:
        self._held = None
        self._client = ''
        self._stop_until = now_s + self.stop_s
        self.ended_why = why

    def _expire(self, now_s: float) -> None:
        if self._held is not None and now_s - self._last_hold > self.timeout_s:
            self._end(self._last_hold + self.timeout_s,
                      f'no hold for {self.timeout_s:g} s (deadman)')

    def active(self, now_s: float) -> bool:
        self._expire(now_s)
        return self._held is not None

    def command(self, now_s: float) -> Optional[DriveRequest]:
        """The command to send now, or None (nothing: the controller drives)."""
        self._expire(now_s)
        if self._held is not None:
            return self._held
        if now_s < self._stop_until:
            return DriveRequest(0.0, 0.0)
        return None
