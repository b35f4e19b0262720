"""Declare a node's parameters from one table, with descriptors and checks.

A node lists its parameters once (name, default, description, optional range
or choices); ``declare_parameters`` declares them all with ParameterDescriptors,
reads them back into a dict, and raises ``ParameterError`` naming the parameter
when a value is out of range, not one of the choices, or when the parameter
file sets a key the node does not have (ROS would silently ignore it).
"""
from dataclasses import dataclass
from typing import Any, Dict, Optional, Sequence, Tuple

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

# Parameters every rclpy node has on its own.
_BUILTIN = {'use_sim_time', 'start_type_description_service'}


class ParameterError(ValueError):
    """A parameter the node cannot start with; the message names it."""


@dataclass(frozen=True)
class Param:
    name: str
    default: Any
    description: str
    value_range: Optional[Tuple[float, float]] = None
    choices: Optional[Sequence[str]] = None
    read_only: bool = True


def _descriptor(p: Param) -> ParameterDescriptor:
    text = p.description
    if p.choices:
        text += f" (one of: {', '.join(p.choices)})"
    d = ParameterDescriptor(description=text, read_only=p.read_only)
    if p.value_range is not None:
        lo, hi = p.value_range
        if isinstance(p.default, bool):
            pass
        elif isinstance(p.default, int):
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=0)]
        elif isinstance(p.default, float):
            d.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                         to_value=float(hi), step=0.0)]
    return d


def declare_parameters(node, table: Sequence[Param]) -> Dict[str, Any]:
    """Declare every parameter of ``table`` on ``node``; return name -> value."""
    known = {p.name for p in table} | _BUILTIN
    # rclpy keeps the --ros-args / params-file overrides in _parameter_overrides;
    # an override nobody declares is a typo in the parameter file.
    unknown = sorted(set(getattr(node, '_parameter_overrides', {})) - known)
    if unknown:
        raise ParameterError(f"unknown parameter(s) {', '.join(unknown)} for node "
                             f"'{node.get_name()}'; known: {', '.join(sorted(known - _BUILTIN))}")
    values: Dict[str, Any] = {}
    for p in table:
        try:
            node.declare_parameter(p.name, p.default, _descriptor(p))
        except Exception as exc:  # rclpy raises several types for bad overrides
            raise ParameterError(f"parameter '{p.name}': {exc}") from exc
        value = node.get_parameter(p.name).value
        if p.choices is not None and value not in p.choices:
            raise ParameterError(f"parameter '{p.name}' = {value!r}; expected one of "
                                 f"{', '.join(map(str, p.choices))}")
        if p.value_range is not None and not isinstance(value, (bool, str)):
            lo, hi = p.value_range
            if not lo <= value <= hi:
                raise ParameterError(f"parameter '{p.name}' = {value!r} outside [{lo}, {hi}]")
        values[p.name] = value
    return values


def parameter_table_markdown(table: Sequence[Param]) -> str:
    """The README table of a node's parameters (kept true by a test)."""
    rows = ['| parameter | default | description |', '|---|---|---|']
    for p in table:
        rng = f' Range [{p.value_range[0]}, {p.value_range[1]}].' if p.value_range else ''
        ch = f" One of: {', '.join(p.choices)}." if p.choices else ''
        rows.append(f'| `{p.name}` | `{p.default!r}` | {p.description}.{rng}{ch} |')
    return '\n'.join(rows)

