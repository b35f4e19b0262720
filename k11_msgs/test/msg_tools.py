"""Generic helpers for the k11_msgs round-trip test: fill any message with
seeded values from its rosidl introspection, and turn it into plain data."""
import importlib
import math
import random

import numpy as np

MESSAGE_TYPES = (
    'Sensors', 'WheelCommand', 'VehicleState', 'Waypoint', 'WaypointList',
    'FaultCandidate', 'Diagnosis', 'EolPrediction', 'Prognosis', 'ActiveFault',
    'EolEvent', 'GroundTruth', 'MissionProgress',
)
SERVICE_TYPES = ('InjectFault', 'ClearFaults')

_INT_RANGES = {
    'uint8': (0, 255), 'int8': (-128, 127), 'uint16': (0, 65535), 'int16': (-32768, 32767),
    'uint32': (0, 2**32 - 1), 'int32': (-2**31, 2**31 - 1),
    'uint64': (0, 2**63), 'int64': (-2**62, 2**62),
}


def message_class(name):
    return getattr(importlib.import_module('k11_msgs.msg'), name)


def service_class(name):
    return getattr(importlib.import_module('k11_msgs.srv'), name)


def _resolve(type_name):
    pkg, _, cls = type_name.partition('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), cls)


def _value(base, rng):
    if base in ('double', 'float'):
        return rng.uniform(-1e3, 1e3)
    if base in _INT_RANGES:
        lo, hi = _INT_RANGES[base]
        return rng.randint(lo, hi)
    if base == 'boolean':
        return rng.random() < 0.5
    if base == 'string':
        return ''.join(rng.choice('abcXYZ_:019 ') for _ in range(rng.randint(0, 12)))
    if base == 'octet':
        return bytes([rng.randint(0, 255)])
    return fill(_resolve(base)(), rng)


def fill(msg, rng):
    """Set every field of msg (recursively) to seeded values; returns msg."""
    for field, type_name in msg.get_fields_and_field_types().items():
        if type_name.startswith('sequence<'):
            base = type_name[len('sequence<'):-1].split(',')[0]
            setattr(msg, field, [_value(base, rng) for _ in range(rng.randint(1, 4))])
        elif type_name.endswith(']'):
            base, _, size = type_name[:-1].partition('[')
            setattr(msg, field, [_value(base, rng) for _ in range(int(size))])
        else:
            setattr(msg, field, _value(type_name, rng))
    return msg


def to_plain(value):
    """Message -> nested dict/list of Python scalars (NaN-safe comparison)."""
    if hasattr(value, 'get_fields_and_field_types'):
        return {f: to_plain(getattr(value, f)) for f in value.get_fields_and_field_types()}
    if isinstance(value, (list, tuple, np.ndarray)) or type(value).__name__ == 'array':
        return [to_plain(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return float(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    return value


def seeded(name, seed=0):
    return random.Random(f'{name}-{seed}')


def isclose_tree(a, b):
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(isclose_tree(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(isclose_tree(x, y) for x, y in zip(a, b))
    if isinstance(a, float):
        return math.isclose(a, b, rel_tol=0, abs_tol=0) or (math.isnan(a) and math.isnan(b))
    return a == b
