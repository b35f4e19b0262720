"""The wheel-command mux (ROS-free): several command sources, one command out, the way
``twist_mux`` chooses.

Each input has a name, a priority and a timeout: the command out is the newest command of
the highest-priority input whose last command is younger than its timeout; an input
whose commands stopped is passed over until it speaks again. The locomotion controller
is the low-priority input that never times out (it answers every sample); manual drive
from the ground station (``k11_gs``) is the high-priority one with a short timeout, so it
takes over while the operator holds the deadman and hands back by itself once the
commands stop. The mux chooses only: the command safety (``k11_core.command_safety``:
refusal, clamp, ramp, watchdog) applies after it, to whatever it chose.

Clock-free: every call takes ``now_s`` (any monotonic base; the caller keeps one).
With only the default input ever offered, :meth:`CommandMux.select` hands back the very
object offered, so a run where no other source speaks is unchanged bit for bit.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Dict, Optional, Sequence, Tuple

from .lc.controllers import side_speeds_to_wheels


@dataclass(frozen=True)
class MuxInput:
    """``priority``: higher wins; ``timeout_s``: a command older than this is not
    chosen (``inf``: never too old)."""

    name: str
    priority: int
    timeout_s: float = math.inf

    def __post_init__(self) -> None:
        if not self.name:
            raise ValueError('MuxInput: empty name')
        if math.isnan(self.timeout_s) or self.timeout_s <= 0.0:
            raise ValueError(f'MuxInput {self.name}: timeout_s must be > 0, got '
                             f'{self.timeout_s}')


class CommandMux:
    """Inputs of distinct names and priorities; :meth:`offer` a command,
    :meth:`select` the one in force."""

    def __init__(self, inputs: Sequence[MuxInput]) -> None:
        names = [i.name for i in inputs]
        priorities = [i.priority for i in inputs]
        if not inputs or len(set(names)) != len(names) or len(set(priorities)) != len(names):
            raise ValueError(f'CommandMux: expected inputs of distinct names and priorities, '
                             f'got {list(inputs)}')
        self.inputs = tuple(sorted(inputs, key=lambda i: -i.priority))
        self._latest: Dict[str, Tuple[float, Any]] = {}
        self.selected: Optional[str] = None
        """The input chosen by the last :meth:`select` (None: none)."""

    def offer(self, name: str, command: Any, now_s: float) -> None:
        if name not in {i.name for i in self.inputs}:
            raise KeyError(f'CommandMux: unknown input {name!r}')
        self._latest[name] = (float(now_s), command)

    def withdraw(self, name: str) -> None:
        """Forget ``name``'s command (it is passed over until it offers again)."""
        self._latest.pop(name, None)

    def select(self, now_s: float) -> Tuple[Optional[str], Any]:
        """(input name, command) in force at ``now_s``, or (None, None)."""
        for inp in self.inputs:
            got = self._latest.get(inp.name)
            if got is not None and now_s - got[0] <= inp.timeout_s:
                self.selected = inp.name
                return inp.name, got[1]
        self.selected = None
        return None, None


def twist_to_wheel_speeds(v_m_s: float, omega_rad_s: float, track_m: float,
                          wheel_radius_m: float):
    """A body twist (forward speed, yaw rate counter-clockwise) as skid-steer wheel speeds,
    rad/s in WHEELS order: each side at v -/+ omega * track / 2 (eqs. 48-51's sides)."""
    half = 0.5 * float(track_m) * float(omega_rad_s)
    return side_speeds_to_wheels(float(v_m_s) - half, float(v_m_s) + half, wheel_radius_m)
