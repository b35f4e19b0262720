"""The bridge's diagnostics (part of ``k11_hw.bridge``): one :class:`HealthStatus` per
source, the CAN bus, commands and fault injection (-> /diagnostics).

Pure functions of the bridge's parts; :meth:`k11_hw.bridge.BridgeCore.health` calls
them under its lock, in this order.
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Dict, List, Sequence

import numpy as np

from k11_core.command_safety import CommandSafety

from .bridge_config import BridgeConfig
from .bus import BusLink
from .freshness import FreshnessStore
from .protocol import SOURCES

# diagnostic_msgs/DiagnosticStatus levels
OK, WARN, ERROR, STALE = 0, 1, 2, 3


@dataclass
class HealthStatus:
    """One diagnostic entry (maps 1:1 onto diagnostic_msgs/DiagnosticStatus)."""

    name: str
    level: int
    message: str
    values: Dict[str, str] = field(default_factory=dict)


def source_health(config: BridgeConfig, store: FreshnessStore,
                  now_s: float) -> List[HealthStatus]:
    """One entry per source (the phone only when enabled): OK, or WARN when silent."""
    out: List[HealthStatus] = []
    for source in SOURCES:
        if source == 'phone' and not config.phone_enabled:
            continue
        age = store.source_age_s(source, now_s)
        timeout = config.timeout_of(source)
        values = {'age_s': f'{age:.3f}', 'timeout_s': f'{timeout:.3f}',
                  'messages': str(store.source_frames[source])}
        if source.startswith('mc_'):
            values.update({k: f'{v:g}' for k, v in
                           store.controller_status[source[3:]].items()})
        if math.isinf(age):
            out.append(HealthStatus(f'k11_hw: {source}', WARN, 'no data received', values))
        elif age > timeout:
            out.append(HealthStatus(f'k11_hw: {source}', WARN,
                                    f'stale: silent for {age:.2f} s (> {timeout} s); '
                                    'its fields are NaN', values))
        else:
            out.append(HealthStatus(f'k11_hw: {source}', OK, 'ok', values))
    return out


def bus_health(config: BridgeConfig, link: BusLink, counters: Counter,
               now_s: float) -> HealthStatus:
    """The CAN bus: every counter, the state and the back-off."""
    bus_values = {k: str(v) for k, v in sorted(counters.items())}
    bus_values.update({'interface': config.interface, 'channel': config.channel,
                       'state': link.state,
                       'reconnect_backoff_s': f'{link.backoff_s:.3f}'})
    malformed = sum(v for k, v in counters.items() if k.startswith('malformed_'))
    if link.state == 'open':
        level, text = (WARN, f'{malformed} malformed frames dropped') if malformed else \
            (OK, 'open')
    elif link.state == 'recovering':
        level, text = ERROR, (f'recovering from: {link.failure_reason}; next try in '
                              f'{max(0.0, link.next_reopen_s - now_s):.2f} s')
    else:
        level, text = ERROR, 'closed'
    return HealthStatus('k11_hw: can bus', level, text, bus_values)


def command_health(config: BridgeConfig, safety: CommandSafety, setpoints: np.ndarray,
                   modes: List[int]) -> HealthStatus:
    """Wheel commands: following, idle, or WARN when the watchdog stopped the rover."""
    cmd_values = {k: str(v) for k, v in safety.counters()}
    cmd_values.update({'setpoints_rad_s': str(np.round(setpoints, 4).tolist()),
                       'modes': str(modes),
                       'watchdog_tripped': str(safety.watchdog_tripped)})
    tripped = safety.watchdog_tripped
    if tripped and safety.watchdog_trips:
        # Commands had been flowing and stopped: the commander is lost.
        cmd_level, cmd_text = WARN, (f'watchdog: no wheel command for > '
                                     f'{config.watchdog_timeout_s} s; zero speed')
    elif tripped:
        cmd_level, cmd_text = OK, 'idle: no wheel command yet; zero speed'
    else:
        cmd_level, cmd_text = OK, 'following commands'
    return HealthStatus('k11_hw: commands', cmd_level, cmd_text, cmd_values)


def fault_health(config: BridgeConfig, fault_ids: Sequence[str],
                 rheostat_status: Dict[str, float]) -> HealthStatus:
    """Fault injection: allowed or not, the active faults, the rheostat's status."""
    faults = list(fault_ids)
    fi_values = {'allow_fault_injection': str(config.allow_fault_injection),
                 'active': ', '.join(faults)}
    if rheostat_status:
        fi_values.update({f'rheostat_{k}': f'{v:g}'
                          for k, v in rheostat_status.items()
                          if k != 'stamp_s'})
    return HealthStatus('k11_hw: fault injection', WARN if faults else OK,
                        f'{len(faults)} injected fault(s)' if faults else 'none',
                        fi_values)
