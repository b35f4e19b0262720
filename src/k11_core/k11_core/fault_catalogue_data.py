"""The fault catalogue as a data file, for diagnosers that cannot import Python.

``k11_core.faults`` is the catalogue; this module turns it into a plain YAML
document (``data/fault_catalogue.yaml``, installed as
``share/k11_core/fault_catalogue.yaml``) with everything a node in any
language needs to publish a correct ``FaultCandidate.fault_id`` and
``magnitude``: every fault mode (kind, unit, healthy value, typical and
allowed range, what the magnitude means, progressions, targets), every stable
fault id with its mode, target and unit, and the sensor channels.

``catalogue_document()`` is a pure function of ``k11_core.faults`` (plus the
texts below that say how the simulator applies each magnitude, where
faults.py does not); ``catalogue_yaml()`` renders it, deterministically. The
committed file is written by ``python src/k11_core/tools/write_fault_catalogue.py``
and checked against this module by ``test/test_fault_catalogue_file.py``.

The document holds only JSON-compatible types (string keys; str, int, float,
bool, list, dict values) and no YAML tags. The only non-finite numbers are the
unbounded ends of ranges and the healthy value of ``parasitic_resistance``
(an open circuit), written as YAML's ``.inf`` / ``-.inf``.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import re
import textwrap
from typing import Any, Dict, List, Optional

from . import faults
from .faults import FAULT_MODES, SENSOR_CHANNELS, WHEELS, FaultKind, FaultMode, Progression
from .types import CHANNEL_MAP

SCHEMA_VERSION = 1
"""Version of the file's layout (not of the catalogue): bumped when keys change meaning."""

FILE_NAME = 'fault_catalogue.yaml'
SOURCE_FILE = 'src/k11_core/k11_core/data/' + FILE_NAME
INSTALLED_FILE = 'share/k11_core/' + FILE_NAME
WRITE_COMMAND = 'python src/k11_core/tools/write_fault_catalogue.py'
CHECK_COMMAND = WRITE_COMMAND + ' --check'

# ---------------------------------------------------------------- meanings
# What a magnitude of each mode means. faults.py states some of it (module
# docstring, each mode's description); the rest is how the simulator applies
# it: rover/kernels.py eval_faults / apply_slow_faults (component faults) and
# sensor_faults.py SensorFaultInjector.apply (sensor faults).

_KERNELS = 'rover/kernels.py eval_faults'
_SENSOR = 'sensor_faults.py SensorFaultInjector.apply'

MAGNITUDE_MEANING: Dict[str, Dict[str, str]] = {
    'capacity_fade': {
        'meaning': (
            "Fraction m of the cell's capacity lost (0 = healthy). The cell's q_max and C_max "
            '(and C_b, so the open-circuit-voltage-vs-SOC curve is kept) scale by (1 - m), its '
            "R_s and R_cp0 by (1 + m). At onset the cell's SOC and voltage stay continuous: its "
            'remaining charge drops by the fraction m. Several fades on one cell (and '
            'pack_capacity_fade) compound: the capacity factor is the product of the (1 - m).'),
        'source': 'faults.py; ' + _KERNELS + ', apply_slow_faults',
    },
    'pack_capacity_fade': {
        'meaning': (
            'Fraction m of the capacity lost by each of the 24 cells: capacity_fade of '
            'magnitude m on every cell (compounds with per-cell capacity_fade).'),
        'source': 'faults.py; ' + _KERNELS,
    },
    'charge_depletion': {
        'meaning': (
            'State of charge m (fraction: 0 empty, 1 full = healthy) that every cell is set to '
            "at onset, in place of the scenario's initial SOC. A one-time change of the "
            'battery state, not a lasting parameter change: from onset the pack discharges '
            'normally from SOC m. faults.py calls it meaningful only at onset 0; the simulator '
            'applies it at any onset.'),
        'source': ('faults.py; rover/kernels.py apply_slow_faults, rover/model.py initial_state, '
                   'rover/simulator.py Simulator.inject'),
    },
    'parasitic_load': {
        'meaning': (
            "Extra current m, in A, drawn from the power bus on top of the rover's own load "
            '(a current source: the programmable rheostat, paper 3.3.3). Several add up.'),
        'source': 'faults.py; ' + _KERNELS,
    },
    'parasitic_resistance': {
        'meaning': (
            'Resistance m, in ohm, of a rheostat across the bus: it draws V_B / m. Healthy is '
            '.inf (open circuit, no current). Several act in parallel (their conductances '
            '1/m add).'),
        'source': 'faults.py; ' + _KERNELS,
    },
    'motor_driver_degradation': {
        'meaning': (
            "Multiplier m of the wheel's motor-controller efficiency (1 = healthy): eta becomes "
            'm * eta_nominal (parameter controller_efficiency), so the battery-side current '
            'rises: i_bw V_B = V_w i_w / eta while motoring, eta V_w i_w while regenerating. '
            'Several on one wheel multiply.'),
        'source': 'faults.py; ' + _KERNELS,
    },
    'motor_controller_disabled': {
        'meaning': (
            "No magnitude (pass 0; it is ignored). The wheel's controller is off: open circuit "
            '(i_w = 0, V_w = 0), the wheel is unpowered but free to rotate (friction and the '
            'ground still act). Takes precedence over motor_controller_zero_command on the '
            'same wheel.'),
        'source': 'faults.py; ' + _KERNELS,
    },
    'motor_controller_zero_command': {
        'meaning': (
            "No magnitude (pass 0; it is ignored). The wheel's controller holds 0 rad/s "
            'whatever the command, limited by the bus voltage and its current limit: the '
            'wheel drags.'),
        'source': 'faults.py; ' + _KERNELS,
    },
    'motor_friction': {
        'meaning': (
            "Friction factor m of the wheel's axle (1 = healthy; paper 8.2: x10 on BL): at the "
            'reference speed omega_ref (friction_fault_reference_speed_rad_s, 2.5 rad/s = '
            '0.5 m/s) the axle friction torque is m x the healthy tau_f0 + mu_f omega_ref. The '
            'added torque (m - 1) tau_h(omega_ref) is split: the share s '
            '(friction_fault_coulomb_share) is speed-independent (Coulomb: tau_f0 grows by '
            's (m - 1) tau_h(omega_ref)), the rest viscous (mu_f grows by (1 - s) (m - 1) '
            'tau_h(omega_ref) / omega_ref), as a brake (3.3.5) adds dry friction and some drag. '
            'At a wheel speed omega the fault adds (m - 1) tau_h(omega_ref) (s + (1 - s) '
            'omega / omega_ref); a diagnoser identifies m from that added torque '
            '(rover.AxleFriction.factor_from_added_torque). Several on one wheel multiply. The '
            'locomotion controller reads m from IDENTIFIED motor_friction:<wheel> candidates.'),
        'source': 'faults.py; rover/friction.py; ' + _KERNELS,
    },
    'sensor_bias': {
        'meaning': (
            "Offset m, in the channel's own unit (the id's unit), added to the reading: "
            'reading = measured + m (paper 8.3: +0.5 V on cell_voltage_01).'),
        'source': 'faults.py; ' + _SENSOR,
    },
    'sensor_drift': {
        'meaning': (
            "Offset growth rate m, in the channel's unit per second (the id's unit): reading = "
            'measured + m * (t - onset), from 0 at onset and growing without bound.'),
        'source': 'faults.py; ' + _SENSOR,
    },
    'sensor_scale': {
        'meaning': (
            'Gain m multiplying the reading: reading = m * measured (1 = healthy; dimensionless '
            'whatever the channel).'),
        'source': 'faults.py; ' + _SENSOR,
    },
    'sensor_stuck': {
        'meaning': (
            'No magnitude (pass 0; it is ignored). The reading holds the first value the '
            'channel reports at or after onset.'),
        'source': 'faults.py; ' + _SENSOR,
    },
    'sensor_dropout': {
        'meaning': (
            'No magnitude (pass 0; it is ignored). The channel reports NaN (no reading) from '
            'onset.'),
        'source': 'faults.py; ' + _SENSOR,
    },
}

_RAMP = ('Starts at the healthy value at onset and moves towards the magnitude at '
         '|growth_rate_per_s| (magnitude units per second), then holds the magnitude.')
PROGRESSIVE_BEHAVIOUR: Dict[str, str] = {
    'parasitic_resistance': (
        'Healthy is .inf (open circuit), so the ramp starts at 10 x the top of the typical '
        'range (1000 ohm) and moves down towards the magnitude at |growth_rate_per_s| ohm/s, '
        'then holds it.'),
    'charge_depletion': (
        'Accepted, but the battery is set to SOC m at onset all the same (the ramp is not '
        "applied to the pack; GroundTruth's value in force ramps from 1)."),
    'sensor_drift': (
        'Accepted, but the reading is measured + m * (t - onset) whatever growth_rate_per_s '
        "(the drift is itself the growth; GroundTruth's value in force ramps from 0)."),
}
"""Modes whose PROGRESSIVE injection does not follow the generic ramp."""

_NO_RAMP = 'Accepted; nothing to ramp: the fault is in force, unchanged, from onset.'

_SENSOR_NOTE = ('Several sensor faults on one channel apply in injection order, each to the '
                "previous one's output. 'measured' is the reading with noise, resolution and "
                'rate hold, before the fault.')

# ---------------------------------------------------------------- document


def _progressive(mode: FaultMode) -> Dict[str, Any]:
    if mode.mode in PROGRESSIVE_BEHAVIOUR:
        ramps = mode.mode == 'parasitic_resistance'
        return {'progressive_ramps': ramps,
                'progressive_behaviour': PROGRESSIVE_BEHAVIOUR[mode.mode]}
    if not mode.has_magnitude:
        return {'progressive_ramps': False, 'progressive_behaviour': _NO_RAMP}
    return {'progressive_ramps': True, 'progressive_behaviour': _RAMP}


def _id_form(mode: FaultMode) -> str:
    if mode.target is faults.TargetKind.NONE:
        return mode.mode
    return f'{mode.mode}:<{mode.target.value}>'


def fault_id_unit(mode: FaultMode, target: str) -> str:
    """Unit of a concrete fault id's magnitude: the mode's unit, resolved for sensor modes.

    ``sensor_bias`` takes the channel's unit, ``sensor_drift`` that unit per second;
    the other modes keep the mode's unit ('' for modes without a magnitude).
    """
    if mode.kind is FaultKind.SENSOR and mode.has_magnitude:
        channel_unit = SENSOR_CHANNELS[target]
        if mode.unit == 'channel unit':
            return channel_unit
        if mode.unit == 'channel unit/s':
            return f'({channel_unit})/s' if '/' in channel_unit else f'{channel_unit}/s'
    return mode.unit


def _mode_entry(mode: FaultMode) -> Dict[str, Any]:
    try:
        meaning = MAGNITUDE_MEANING[mode.mode]
    except KeyError:
        raise KeyError(f"fault mode '{mode.mode}' has no MAGNITUDE_MEANING in "
                       f'k11_core/fault_catalogue_data.py: add one') from None
    entry: Dict[str, Any] = {
        'name': mode.mode,
        'kind': mode.kind.value,
        'subsystem': mode.subsystem,
        'injection': mode.injection,
        'description': mode.description,
        'fault_id_form': _id_form(mode),
        'target_kind': mode.target.value,
        'has_magnitude': mode.has_magnitude,
        'unit': mode.unit,
        'healthy_value': float(mode.healthy_value),
        'typical_range': [float(v) for v in mode.typical_range],
        'allowed_range': [float(v) for v in mode.allowed_range],
        'magnitude_meaning': meaning['meaning'],
        'meaning_from': meaning['source'],
        'progressions_allowed': [p.name.lower() for p in Progression],
    }
    entry.update(_progressive(mode))
    if mode.kind is FaultKind.SENSOR:
        entry['note'] = _SENSOR_NOTE
    entry['n_fault_ids'] = len(mode.fault_ids())
    entry['targets'] = [t for t in mode.targets() if t]
    return entry


def _channel_entry(name: str) -> Dict[str, Any]:
    field, index = CHANNEL_MAP[name]
    entry: Dict[str, Any] = {'name': name, 'unit': SENSOR_CHANNELS[name], 'sensors_field': field}
    if index is not None:
        entry['index'] = index
    return entry


def _fault_id_entries() -> List[Dict[str, Any]]:
    out = []
    for fault_id in faults.all_fault_ids():
        parsed = faults.parse_fault_id(fault_id)
        out.append({'id': parsed.text, 'mode': parsed.mode.mode, 'target': parsed.target,
                    'unit': fault_id_unit(parsed.mode, parsed.target)})
    return out


def _digest(content: Any) -> str:
    text = json.dumps(content, sort_keys=True, separators=(',', ':'), allow_nan=True)
    return 'sha256:' + hashlib.sha256(text.encode('utf-8')).hexdigest()


def catalogue_document() -> Dict[str, Any]:
    """The catalogue as plain data (a new dict each call; deterministic order)."""
    modes = [_mode_entry(m) for m in FAULT_MODES.values()]
    fault_ids = _fault_id_entries()
    channels = [_channel_entry(name) for name in SENSOR_CHANNELS]
    # The catalogue's identity: what a consumer relies on (ids, units, ranges), not prose.
    facts = {
        'modes': [{k: e[k] for k in ('name', 'kind', 'target_kind', 'has_magnitude', 'unit',
                                     'healthy_value', 'typical_range', 'allowed_range')}
                  for e in modes],
        'fault_ids': fault_ids,
        'sensor_channels': channels,
    }
    return {
        'schema_version': SCHEMA_VERSION,
        'generated_from': 'k11_core.faults (src/k11_core/k11_core/faults.py)',
        'generated_by': WRITE_COMMAND,
        'catalogue': {
            'content_digest': _digest(facts),
            'n_modes': len(modes),
            'n_component_modes': sum(e['kind'] == 'component' for e in modes),
            'n_sensor_modes': sum(e['kind'] == 'sensor' for e in modes),
            'n_fault_ids': len(fault_ids),
            'n_sensor_channels': len(channels),
            'n_wheels': len(WHEELS),
            'n_cells': faults.N_CELLS,
        },
        'conventions': {
            'fault_id': (
                "'mode' for a whole-system fault (parasitic_load), 'mode:target' for a fault "
                'on one wheel, cell or sensor channel (motor_friction:BL, capacity_fade:cell_07, '
                'sensor_bias:cell_voltage_01). Use the id strings of fault_ids exactly.'),
            'stability': 'Ids are stable: new ones may be added, none is renamed.',
            'magnitude': (
                "FaultCandidate.magnitude, magnitude_std and InjectFault.magnitude are in the "
                "unit of the fault id (fault_ids[].unit: the mode's unit, resolved to the "
                "channel for sensor modes) and mean what the mode's magnitude_meaning says. "
                'FaultCandidate.magnitude NaN = not identified. Modes with has_magnitude false '
                'have no magnitude: pass 0, it is ignored.'),
            'ranges': (
                '[low, high], both inclusive. allowed_range is what InjectFault accepts (a '
                'magnitude outside it is refused); typical_range is the size the paper and the '
                'scenarios use. .inf / -.inf mean unbounded.'),
            'healthy_value': (
                'The magnitude that means no fault; a progressive fault starts there.'),
            'targets': (
                'wheels FL, FR, BL, BR (arrays of 4 in this order); cells cell_01..cell_24 '
                '(array index = number - 1; string A = 01-12, string B = 13-24); sensor '
                'channels as in sensor_channels (sensors_field[index] of k11_msgs/Sensors).'),
        },
        'progressions': [
            {'name': 'abrupt', 'value': int(Progression.ABRUPT),
             'meaning': 'The magnitude applies from onset.'},
            {'name': 'progressive', 'value': int(Progression.PROGRESSIVE),
             'meaning': ('The value in force starts at the healthy value and moves towards the '
                         'magnitude at growth_rate_per_s (magnitude units per second, sign '
                         "ignored; must be finite and non-zero). See each mode's "
                         'progressive_behaviour.')},
        ],
        'wheels': list(WHEELS),
        'sensor_channels': channels,
        'modes': modes,
        'fault_ids': fault_ids,
    }


# ---------------------------------------------------------------- YAML text

_WIDTH = 99
_FLOW_WIDTH = 120   # one line per fault id / channel even for the longest ids
_PLAIN = re.compile(r'[A-Za-z_][A-Za-z0-9_./^()+\- ]*')
_RESERVED = {'y', 'n', 'yes', 'no', 'on', 'off', 'true', 'false', 'null', '~'}

HEADER = f"""\
# K11 fault catalogue: fault modes, units, ranges, magnitude meanings and every stable
# fault id, for diagnosers and tools that cannot import k11_core.faults.
#
# GENERATED from src/k11_core/k11_core/faults.py by k11_core.fault_catalogue_data;
# do not edit by hand. Regenerate (from the workspace root, in its venv) with
#     {WRITE_COMMAND}
# Check with `{CHECK_COMMAND}`
# (exit 1 when stale); src/k11_core/test/test_fault_catalogue_file.py fails then too.
# Installed as {INSTALLED_FILE}
# (source: {SOURCE_FILE}).
#
# Plain YAML, no tags; only strings, numbers, booleans, lists and mappings.
# .inf / -.inf are IEEE infinities (unbounded range ends).
"""

_SECTION_COMMENTS = {
    'catalogue': ('Size of the catalogue; content_digest changes whenever an id, a unit or a '
                  'range does.'),
    'progressions': 'InjectFault.progression values.',
    'wheels': 'Wheel targets, in array order.',
    'sensor_channels': ('Targets of the sensor modes: channel, unit, and where it is in '
                        'k11_msgs/Sensors (field, and index for arrays).'),
    'modes': 'One entry per fault mode.',
    'fault_ids': ('Every fault id (fault_id fields of k11_msgs), with its mode, target '
                  "('' = none) and the unit of its magnitude."),
}


def _is_scalar(value: Any) -> bool:
    return isinstance(value, (str, int, float, bool))


def _scalar(value: Any) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            raise ValueError('NaN has no place in the catalogue file')
        if math.isinf(value):
            return '.inf' if value > 0 else '-.inf'
        text = repr(value)
        mantissa, e, exponent = text.partition('e')
        if e and '.' not in mantissa:
            text = f'{mantissa}.0e{exponent}'   # YAML 1.1 floats need the dot
        return text
    if isinstance(value, str):
        if (_PLAIN.fullmatch(value) and value == value.strip()
                and value.lower() not in _RESERVED):
            return value
        return json.dumps(value, ensure_ascii=False)
    raise TypeError(f'not a catalogue scalar: {value!r}')


def _flow_sequence(items: List[Any], prefix: str, indent: int) -> List[str]:
    """'prefix[a, b, ...]', wrapped at _WIDTH with continuation lines at indent."""
    if not items:
        return [prefix + '[]']
    parts = [_scalar(v) for v in items]
    lines: List[str] = []
    line = prefix + '['
    for n, part in enumerate(parts):
        token = part + (']' if n == len(parts) - 1 else ',')
        if line.endswith(('[', ',')) and len(line) + 1 + len(token) > _WIDTH and n:
            lines.append(line)
            line = ' ' * indent + token
        else:
            line += ('' if line.endswith('[') else ' ') + token
    lines.append(line)
    return lines


def _folded(text: str, prefix: str, indent: int) -> List[str]:
    """A long string as a folded block scalar ('>-'), wrapped at _WIDTH.

    Folding turns each line break back into one space, so the text must be single-spaced
    words without leading or trailing blanks; other strings stay one quoted line.
    """
    lines = textwrap.wrap(text, _WIDTH - indent, break_long_words=False,
                          break_on_hyphens=False)
    if not lines or ' '.join(lines) != text or any(c in text for c in '\n\t\r'):
        return [prefix + _scalar(text)]
    return [prefix + '>-'] + [' ' * indent + line for line in lines]


def _flow_mapping(mapping: Dict[str, Any]) -> str:
    return '{' + ', '.join(f'{_scalar(k)}: {_scalar(v)}' for k, v in mapping.items()) + '}'


def _emit_value(key: str, value: Any, indent: int, out: List[str]) -> None:
    pad = ' ' * indent
    if isinstance(value, str) and len(f'{pad}{key}: {_scalar(value)}') > _WIDTH:
        out.extend(_folded(value, f'{pad}{key}: ', indent + 2))
    elif _is_scalar(value):
        out.append(f'{pad}{key}: {_scalar(value)}')
    elif isinstance(value, list) and all(_is_scalar(v) for v in value):
        out.extend(_flow_sequence(value, f'{pad}{key}: ', indent + 2))
    elif isinstance(value, dict):
        if not value:
            out.append(f'{pad}{key}: {{}}')
        else:
            out.append(f'{pad}{key}:')
            _emit_mapping(value, indent + 2, out)
    elif isinstance(value, list):
        out.append(f'{pad}{key}:')
        _emit_sequence(value, indent + 2, out)
    else:
        raise TypeError(f'{key}: not a catalogue value: {value!r}')


def _emit_mapping(mapping: Dict[str, Any], indent: int, out: List[str]) -> None:
    for key, value in mapping.items():
        if not isinstance(key, str):
            raise TypeError(f'catalogue keys are strings, got {key!r}')
        _emit_value(_scalar(key), value, indent, out)


def _emit_sequence(items: List[Any], indent: int, out: List[str]) -> None:
    pad = ' ' * indent
    for item in items:
        if _is_scalar(item):
            out.append(f'{pad}- {_scalar(item)}')
        elif isinstance(item, dict) and item:
            # One line for small records (ids, channels); prose goes to block style.
            flow = (_flow_mapping(item) if all(_is_scalar(v) and ' ' not in str(v)
                                               for v in item.values()) else '')
            if flow and len(pad) + 2 + len(flow) <= _FLOW_WIDTH:
                out.append(f'{pad}- {flow}')
                continue
            sub: List[str] = []
            _emit_mapping(item, indent + 2, sub)
            sub[0] = f'{pad}- {sub[0][indent + 2:]}'
            out.extend(sub)
            if not flow:
                out.append('')   # a blank line between the big entries (modes)
        else:
            raise TypeError(f'not a catalogue list item: {item!r}')
    while out and out[-1] == '':
        out.pop()


def catalogue_yaml(document: Optional[Dict[str, Any]] = None) -> str:
    """The YAML text of the catalogue file (``document`` defaults to catalogue_document())."""
    doc = catalogue_document() if document is None else document
    out: List[str] = [HEADER.rstrip('\n')]
    for key, value in doc.items():
        comment = _SECTION_COMMENTS.get(key)
        if comment is not None:
            out.append('')
            out.extend('# ' + line for line in textwrap.wrap(comment, _WIDTH - 2))
        _emit_value(_scalar(key), value, 0, out)
    return '\n'.join(out) + '\n'


# ---------------------------------------------------------------- locating the file


def source_catalogue_path() -> str:
    """Where the file lives next to this module (the source tree, or an installed package)."""
    return os.path.join(os.path.dirname(os.path.abspath(__file__)), 'data', FILE_NAME)


def catalogue_path() -> str:
    """Path of the catalogue file: next to the module, else an install's share/k11_core/.

    Looks in order at ``k11_core/data/fault_catalogue.yaml`` beside this module (source
    tree; installed package data), ``<prefix>/share/k11_core/fault_catalogue.yaml`` of
    the install prefix this module lives in, and the same under every entry of
    AMENT_PREFIX_PATH. FileNotFoundError naming the places looked at otherwise.
    """
    here = os.path.dirname(os.path.abspath(__file__))
    candidates = [source_catalogue_path()]
    # <prefix>/lib/pythonX.Y/site-packages/k11_core -> <prefix>
    prefix = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(here))))
    candidates.append(os.path.join(prefix, INSTALLED_FILE))
    for entry in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if entry:
            candidates.append(os.path.join(entry, INSTALLED_FILE))
    for path in candidates:
        if os.path.isfile(path):
            return path
    raise FileNotFoundError('fault catalogue file not found; looked at ' + ', '.join(candidates))


__all__ = ['SCHEMA_VERSION', 'MAGNITUDE_MEANING', 'PROGRESSIVE_BEHAVIOUR', 'catalogue_document',
           'catalogue_yaml', 'catalogue_path', 'source_catalogue_path', 'fault_id_unit',
           'WRITE_COMMAND', 'CHECK_COMMAND', 'SOURCE_FILE', 'INSTALLED_FILE']
