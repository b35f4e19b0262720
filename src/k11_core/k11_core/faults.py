"""The K11 fault catalogue: one canonical list of fault modes with stable ids.

Covers the paper's Table 2, section 3.3 and section 4.2. The simulator, every
diagnoser, the bridge's software fault injection and the scoring tools use it;
the ``fault_id`` fields of k11_msgs refer to it.

A fault id is ``mode`` for a whole-system fault (``parasitic_load``) or
``mode:target`` for a fault on one component or sensor channel
(``motor_friction:BL``, ``sensor_bias:cell_voltage_01``). Ids are stable: add
new ones, never rename.

Magnitude semantics (the unit is in each mode's ``unit``):

* component faults: the value of the changed parameter, e.g. the friction
  factor m (axle torque at the reference speed = m x healthy), the parasitic
  current in A, the fraction of capacity lost;
* ``sensor_bias``: offset added to the true value, in the channel's own unit;
* ``sensor_drift``: offset growth rate, channel unit per second;
* ``sensor_scale``: gain multiplying the true value (1 = healthy);
* ``sensor_stuck`` / ``sensor_dropout`` / ``motor_controller_*``: no magnitude
  (pass 0; it is ignored).

Progression: ``ABRUPT`` applies the magnitude at onset. ``PROGRESSIVE`` starts
at the healthy value and moves towards the magnitude at ``growth_rate_per_s``
(magnitude units per second), so a fault can grow slowly from onset.

Several injections of one fault id stack once in force, as the simulator
applies them (``combined_magnitude``: friction, driver and scale factors
multiply, currents, biases and drifts add, capacity losses compound,
rheostats are in parallel). An injection whose combined magnitude with those
already held would leave the mode's allowed range is refused
(``check_stacking``); clear the others first to replace one.

Times: a scenario's durations and onsets, and any onset the simulator holds,
are at most ``MAX_TIME_S`` (1e7 s, about 116 days of simulated time); an
InjectFault onset at most ``MAX_TIME_S`` after now.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Dict, Iterator, List, Optional, Tuple

WHEELS: Tuple[str, ...] = ('FL', 'FR', 'BL', 'BR')
"""Wheel order used everywhere in the project (arrays of 4 follow it)."""

N_CELLS = 24
N_STRINGS = 2
CELLS_PER_STRING = 12


def cell_name(index0: int) -> str:
    """1-based, zero-padded cell label of a 0-based cell index (0 -> '01')."""
    return f'{index0 + 1:02d}'


def _sensor_channels() -> Dict[str, str]:
    """Every scalar sensor channel of the Sensors stream with its SI unit."""
    channels: Dict[str, str] = {
        'gps_latitude': 'deg',
        'gps_longitude': 'deg',
        'gps_altitude': 'm',
        'bus_current': 'A',
    }
    for axis in 'xyz':
        channels[f'gyro_{axis}'] = 'rad/s'
        channels[f'accel_{axis}'] = 'm/s^2'
        channels[f'mag_{axis}'] = 'uT'
    for w in WHEELS:
        channels[f'motor_current_{w}'] = 'A'
        channels[f'motor_temperature_{w}'] = 'degC'
        channels[f'wheel_speed_{w}'] = 'rad/s'
        channels[f'encoder_{w}'] = 'counts'
    for k in range(N_CELLS):
        channels[f'cell_voltage_{cell_name(k)}'] = 'V'
        channels[f'cell_temperature_{cell_name(k)}'] = 'degC'
    return channels


SENSOR_CHANNELS: Dict[str, str] = _sensor_channels()
"""Sensor channel name -> unit. The names match the fields of k11_msgs/Sensors
(``cell_voltage_07`` is element 6 of ``cell_voltage_v``)."""


class Progression(enum.IntEnum):
    """How a fault's magnitude evolves after onset (matches InjectFault.srv)."""

    ABRUPT = 0
    PROGRESSIVE = 1


class FaultKind(enum.Enum):
    COMPONENT = 'component'
    SENSOR = 'sensor'


class TargetKind(enum.Enum):
    NONE = 'none'
    WHEEL = 'wheel'
    CELL = 'cell'
    CHANNEL = 'channel'


@dataclass(frozen=True)
class FaultMode:
    """One fault mode of the catalogue (a family of fault ids)."""

    mode: str
    kind: FaultKind
    target: TargetKind
    unit: str
    healthy_value: float
    typical_range: Tuple[float, float]
    allowed_range: Tuple[float, float]
    subsystem: str
    injection: str
    description: str
    has_magnitude: bool = True

    def targets(self) -> List[str]:
        if self.target is TargetKind.NONE:
            return ['']
        if self.target is TargetKind.WHEEL:
            return list(WHEELS)
        if self.target is TargetKind.CELL:
            return [f'cell_{cell_name(k)}' for k in range(N_CELLS)]
        return list(SENSOR_CHANNELS)

    def fault_ids(self) -> List[str]:
        return [self.mode if not t else f'{self.mode}:{t}' for t in self.targets()]


_INF = math.inf

MAX_TIME_S = 1.0e7
"""Longest time, s, a scenario or fault request may name: a duration, an onset (in
simulated time), or how far ahead of now an InjectFault onset lies (~116 days)."""

FAULT_MODES: Dict[str, FaultMode] = {m.mode: m for m in (
    FaultMode('capacity_fade', FaultKind.COMPONENT, TargetKind.CELL, 'fraction', 0.0,
              (0.05, 0.3), (0.0, 0.9), 'power', 'accelerated aging (Table 2)',
              'Cell capacity loss: qmax and Cmax scale by (1 - m); Rs and Rcp0 scale by (1 + m).'),
    FaultMode('pack_capacity_fade', FaultKind.COMPONENT, TargetKind.NONE, 'fraction', 0.0,
              (0.05, 0.3), (0.0, 0.9), 'power', 'aged pack (Table 2)',
              'capacity_fade applied to all 24 cells at once.'),
    FaultMode('charge_depletion', FaultKind.COMPONENT, TargetKind.NONE, 'fraction', 1.0,
              (0.2, 0.9), (0.0, 1.0), 'power', 'discharging (Table 2)',
              'Pack starts at state of charge m (fraction) instead of the scenario value; '
              'only meaningful at onset 0.'),
    FaultMode('parasitic_load', FaultKind.COMPONENT, TargetKind.NONE, 'A', 0.0,
              (0.05, 1.0), (0.0, 12.0), 'power distribution', 'programmable rheostat (3.3.3)',
              'Extra current i_pl drawn from the bus (paper 8.1: 0.1 A).'),
    FaultMode('parasitic_resistance', FaultKind.COMPONENT, TargetKind.NONE, 'ohm', _INF,
              (10.0, 100.0), (4.0, _INF), 'power distribution', 'programmable rheostat (3.3.3)',
              'Rheostat of m ohms across the bus (0-100 ohm set-point, at most 600 W).'),
    FaultMode('motor_driver_degradation', FaultKind.COMPONENT, TargetKind.WHEEL, 'fraction', 1.0,
              (0.6, 0.95), (0.1, 1.0), 'power distribution',
              'aged electronic components (Table 2)',
              'Motor controller efficiency multiplier: eta becomes m * eta_nominal, '
              'so the battery-side current i_bw = V_w i_w / (eta V_B) rises.'),
    FaultMode('motor_controller_disabled', FaultKind.COMPONENT, TargetKind.WHEEL, '', 0.0,
              (0.0, 0.0), (0.0, 0.0), 'electro-mechanical', 'software (3.3.4)',
              'Controller off: wheel unpowered (open circuit, i_w = 0) but free to rotate.',
              has_magnitude=False),
    FaultMode('motor_controller_zero_command', FaultKind.COMPONENT, TargetKind.WHEEL, '', 0.0,
              (0.0, 0.0), (0.0, 0.0), 'electro-mechanical', 'software (3.3.4)',
              'Controller commanded to 0 rad/s: the wheel drags, limited by the controller.',
              has_magnitude=False),
    FaultMode('motor_friction', FaultKind.COMPONENT, TargetKind.WHEEL, 'factor', 1.0,
              (2.0, 10.0), (1.0, 50.0), 'electro-mechanical', 'mechanical brake (3.3.5)',
              'Axle friction torque at the reference speed multiplied by m, the added part '
              'partly Coulomb, partly viscous (paper 8.2: x10 on BL).'),
    FaultMode('sensor_bias', FaultKind.SENSOR, TargetKind.CHANNEL, 'channel unit', 0.0,
              (-1.0, 1.0), (-_INF, _INF), 'sensors', 'software substitution (3.3.6)',
              'Constant offset m added to the true value (paper 8.3: +0.5 V on cell 1).'),
    FaultMode('sensor_drift', FaultKind.SENSOR, TargetKind.CHANNEL, 'channel unit/s', 0.0,
              (-0.01, 0.01), (-_INF, _INF), 'sensors', 'software substitution (3.3.6)',
              'Offset growing at m per second from onset.'),
    FaultMode('sensor_scale', FaultKind.SENSOR, TargetKind.CHANNEL, 'gain', 1.0,
              (0.8, 1.2), (-_INF, _INF), 'sensors', 'software substitution (3.3.6)',
              'Reading multiplied by m.'),
    FaultMode('sensor_stuck', FaultKind.SENSOR, TargetKind.CHANNEL, '', 0.0,
              (0.0, 0.0), (0.0, 0.0), 'sensors', 'software substitution (3.3.6)',
              'Reading frozen at its value at onset.', has_magnitude=False),
    FaultMode('sensor_dropout', FaultKind.SENSOR, TargetKind.CHANNEL, '', 0.0,
              (0.0, 0.0), (0.0, 0.0), 'sensors', 'software substitution (3.3.6)',
              'Channel reports NaN (no reading).', has_magnitude=False),
)}


class UnknownFaultError(ValueError):
    """A fault id that the catalogue does not contain."""


class FaultMagnitudeError(ValueError):
    """A magnitude outside the fault mode's allowed range (or not finite)."""


@dataclass(frozen=True)
class FaultId:
    """A parsed fault id."""

    mode: FaultMode
    target: str

    @property
    def text(self) -> str:
        return self.mode.mode if not self.target else f'{self.mode.mode}:{self.target}'

    @property
    def wheel_index(self) -> Optional[int]:
        return WHEELS.index(self.target) if self.mode.target is TargetKind.WHEEL else None

    @property
    def cell_index(self) -> Optional[int]:
        if self.mode.target is not TargetKind.CELL:
            return None
        return int(self.target.split('_')[1]) - 1

    @property
    def channel(self) -> Optional[str]:
        return self.target if self.mode.target is TargetKind.CHANNEL else None


def parse_fault_id(fault_id: str) -> FaultId:
    """Parse and validate a fault id; raises UnknownFaultError with the reason."""
    if not isinstance(fault_id, str) or not fault_id:
        raise UnknownFaultError('empty fault id')
    mode_name, _, target = fault_id.partition(':')
    mode = FAULT_MODES.get(mode_name)
    if mode is None:
        raise UnknownFaultError(
            f"unknown fault mode '{mode_name}' in '{fault_id}'; known modes: "
            + ', '.join(sorted(FAULT_MODES)))
    targets = mode.targets()
    if target not in targets:
        if mode.target is TargetKind.NONE:
            raise UnknownFaultError(f"fault mode '{mode_name}' takes no target, got '{target}'")
        shown = ', '.join(targets[:6]) + (', ...' if len(targets) > 6 else '')
        raise UnknownFaultError(
            f"unknown target '{target}' for fault mode '{mode_name}'; expected one of {shown}")
    return FaultId(mode, target)


def validate_magnitude(fault: FaultId, magnitude: float) -> float:
    """Return the magnitude as float, or raise FaultMagnitudeError saying why."""
    if not fault.mode.has_magnitude:
        return 0.0
    if isinstance(magnitude, (str, bytes, bool)):
        raise FaultMagnitudeError(f'{fault.text}: magnitude {magnitude!r} is not a number')
    try:
        value = float(magnitude)
    except (TypeError, ValueError) as exc:
        raise FaultMagnitudeError(f'{fault.text}: magnitude {magnitude!r} '
                                  'is not a number') from exc
    if math.isnan(value):
        raise FaultMagnitudeError(f'{fault.text}: magnitude is NaN')
    lo, hi = fault.mode.allowed_range
    if math.isinf(value) and not (value == hi == _INF):
        raise FaultMagnitudeError(f'{fault.text}: magnitude {value} is not finite')
    if not lo <= value <= hi:
        raise FaultMagnitudeError(
            f'{fault.text}: magnitude {value} {fault.mode.unit} outside the allowed range '
            f'[{lo}, {hi}]')
    return value


def all_fault_ids() -> Iterator[str]:
    """Every concrete fault id of the catalogue, in a stable order."""
    for mode in FAULT_MODES.values():
        yield from mode.fault_ids()


@dataclass(frozen=True)
class FaultInjection:
    """A fault to apply: what, how big, from when, how it grows.

    ``onset_time_s`` is simulation time in s. With ``Progression.PROGRESSIVE``
    the magnitude ramps from the healthy value at ``growth_rate_per_s`` (in
    magnitude units per second, sign ignored) until it reaches ``magnitude``.
    """

    fault_id: str
    magnitude: float = 0.0
    onset_time_s: float = 0.0
    progression: Progression = Progression.ABRUPT
    growth_rate_per_s: float = 0.0

    @classmethod
    def checked(cls, fault_id: str, magnitude: float = 0.0, onset_time_s: float = 0.0,
                progression: int = Progression.ABRUPT,
                growth_rate_per_s: float = 0.0) -> 'FaultInjection':
        """Build an injection after validating every field (raises ValueError)."""
        parsed = parse_fault_id(fault_id)
        value = validate_magnitude(parsed, magnitude)
        onset = _real(fault_id, 'onset_time_s', onset_time_s)
        if not math.isfinite(onset) or onset < 0.0:
            raise ValueError(f'{fault_id}: onset_time_s must be finite and >= 0, '
                             f'got {onset_time_s}')
        try:
            if isinstance(progression, (str, bytes)) or int(progression) != progression:
                raise ValueError('not an integer')
            prog = Progression(int(progression))
        except (TypeError, ValueError) as exc:
            raise ValueError(f'{fault_id}: progression must be 0 (abrupt) or 1 (progressive), '
                             f'got {progression!r}') from exc
        rate = _real(fault_id, 'growth_rate_per_s', growth_rate_per_s)
        if prog is Progression.PROGRESSIVE and (not math.isfinite(rate) or rate == 0.0):
            raise ValueError(f'{fault_id}: a progressive fault needs a finite non-zero '
                             f'growth_rate_per_s, got {growth_rate_per_s}')
        return cls(parsed.text, value, onset, prog, rate)

    @property
    def parsed(self) -> FaultId:
        return parse_fault_id(self.fault_id)

    def value_at(self, t_s: float) -> Optional[float]:
        """Magnitude in force at time t_s, or None before onset."""
        if t_s < self.onset_time_s:
            return None
        if self.progression is Progression.ABRUPT or not self.parsed.mode.has_magnitude:
            return self.magnitude
        healthy = self.parsed.mode.healthy_value
        if not math.isfinite(healthy):
            # Rheostat: "healthy" is an open circuit; ramp down from the range's top.
            healthy = self.parsed.mode.typical_range[1] * 10.0
        span = self.magnitude - healthy
        grown = abs(self.growth_rate_per_s) * (t_s - self.onset_time_s)
        if grown >= abs(span):
            return self.magnitude
        return healthy + math.copysign(grown, span)


def _real(fault_id: str, name: str, value) -> float:
    """A real number (int, float, numpy number); ValueError for strings, bools, None."""
    if isinstance(value, (str, bytes, bool)) or value is None:
        raise ValueError(f'{fault_id}: {name} {value!r} is not a number')
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f'{fault_id}: {name} {value!r} is not a number') from None


def combined_magnitude(mode: FaultMode, magnitudes) -> Optional[float]:
    """The magnitude in force when injections of one fault id with these (final)
    magnitudes are all in force, as the simulator combines them; None for modes
    that do not stack (no magnitude, or charge_depletion: each sets the SOC)."""
    values = [float(m) for m in magnitudes]
    name = mode.mode
    if not mode.has_magnitude or name == 'charge_depletion' or not values:
        return None
    if name in ('capacity_fade', 'pack_capacity_fade'):
        return 1.0 - math.prod(1.0 - v for v in values)
    if name in ('parasitic_load', 'sensor_bias', 'sensor_drift'):
        return math.fsum(values)
    if name == 'parasitic_resistance':
        conductance = math.fsum(1.0 / v for v in values if v > 0.0 and not math.isinf(v))
        return _INF if conductance == 0.0 else 1.0 / conductance
    # motor_friction, motor_driver_degradation, sensor_scale: factors multiply
    return math.prod(values)


def check_stacking(new: 'FaultInjection', held) -> None:
    """Refuse (FaultMagnitudeError) ``new`` when, with the injections of the same
    fault id already ``held``, the combined magnitude would leave the allowed range."""
    same = [f for f in held if f.fault_id == new.fault_id]
    if not same:
        return
    mode = new.parsed.mode
    combined = combined_magnitude(mode, [f.magnitude for f in same] + [new.magnitude])
    if combined is None:
        return
    lo, hi = mode.allowed_range
    if lo <= combined <= hi and (math.isfinite(combined) or combined == hi == _INF):
        return
    held_text = ', '.join(f'{f.magnitude:g}' for f in same)
    raise FaultMagnitudeError(
        f'{new.fault_id}: magnitude {new.magnitude:g} stacks with the {len(same)} other '
        f'injection(s) of this id ({held_text}) to {combined:g} {mode.unit}, outside the '
        f'allowed range [{lo}, {hi}]')
