"""Bridge configuration: :class:`BridgeConfig` and its validation (part of ``k11_hw.bridge``).

Import it from :mod:`k11_hw.bridge`; this module only holds the section.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Dict

from k11_core.command_safety import SafetyLimits


@dataclass
class BridgeConfig:
    """Bridge settings (all SI). See config/bridge.yaml for the documented defaults."""

    interface: str = 'socketcan'
    channel: str = 'can0'
    bitrate: int = 500000
    bus_kwargs: Dict[str, object] = field(default_factory=dict)
    dbc_path: str = ''
    sample_rate_hz: float = 20.0
    command_rate_hz: float = 20.0
    bms_timeout_s: float = 0.25
    daq_timeout_s: float = 0.25
    mc_timeout_s: float = 0.25
    phone_timeout_s: float = 0.5
    phone_enabled: bool = True
    phone_host: str = '127.0.0.1'
    phone_port: int = 47011
    phone_allow_non_loopback: bool = False
    allow_fault_injection: bool = False
    max_speed_rad_s: float = 8.0
    max_accel_rad_s2: float = 4.0
    watchdog_timeout_s: float = 0.5
    reconnect_initial_s: float = 0.1
    reconnect_max_s: float = 5.0
    reconnect_reset_after_s: float = 10.0
    tx_failures_for_bus_off: int = 3
    shed_frames_older_than_s: float = 0.5
    record_path: str = ''

    @classmethod
    def from_dict(cls, values: Dict[str, object]) -> 'BridgeConfig':
        """Build from a mapping (yaml / node parameters); unknown keys are an error."""
        known = {f.name: f for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - set(known))
        if unknown:
            raise KeyError(f'unknown bridge settings: {unknown}; known: {sorted(known)}')
        out = cls()
        for key, value in values.items():
            default = getattr(out, key)
            if isinstance(default, bool):
                ok = isinstance(value, bool)
            elif isinstance(default, int):
                ok = isinstance(value, int) and not isinstance(value, bool)
            elif isinstance(default, float):
                ok = isinstance(value, (int, float)) and not isinstance(value, bool)
                value = float(value) if ok else value
            elif isinstance(default, str):
                ok = isinstance(value, str)
            else:
                ok = isinstance(value, type(default))
            if not ok:
                raise ValueError(f'bridge setting {key} = {value!r}: expected '
                                 f'{type(default).__name__}')
            setattr(out, key, value)
        out.validate()
        return out

    def validate(self) -> None:
        for name in ('sample_rate_hz', 'command_rate_hz', 'bms_timeout_s', 'daq_timeout_s',
                     'mc_timeout_s', 'phone_timeout_s', 'reconnect_initial_s', 'reconnect_max_s',
                     'reconnect_reset_after_s', 'max_speed_rad_s', 'max_accel_rad_s2',
                     'watchdog_timeout_s'):
            value = getattr(self, name)
            if not value > 0.0:
                raise ValueError(f'bridge setting {name} must be > 0, got {value}')
        if self.reconnect_max_s < self.reconnect_initial_s:
            raise ValueError(f'bridge setting reconnect_max_s ({self.reconnect_max_s}) must be '
                             f'>= reconnect_initial_s ({self.reconnect_initial_s})')
        if not math.isfinite(self.reconnect_reset_after_s):
            raise ValueError('bridge setting reconnect_reset_after_s must be finite, got '
                             f'{self.reconnect_reset_after_s}')
        if self.shed_frames_older_than_s < 0.0:
            raise ValueError('shed_frames_older_than_s must be >= 0 (0 = never shed)')

    def limits(self) -> SafetyLimits:
        return SafetyLimits(self.max_speed_rad_s, self.max_accel_rad_s2, self.watchdog_timeout_s)

    def timeout_of(self, source: str) -> float:
        if source.startswith('mc_'):
            return self.mc_timeout_s
        return {'bms': self.bms_timeout_s, 'daq': self.daq_timeout_s,
                'phone': self.phone_timeout_s}[source]
