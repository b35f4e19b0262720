"""Declare a node's parameters from one table, with descriptors and checks.

A node lists its parameters once (name, default, description, optional range
or choices); ``declare_parameters`` declares them all with ParameterDescriptors,
reads them back into a dict, and raises ``ParameterError`` naming the parameter
when a value is out of range, not one of the choices, or when the parameter
file sets a key the node does not have (ROS would silently ignore it).

It also refuses a parameter file (``--ros-args --params-file FILE``) none of
whose node entries is this node (``k11_sim``, ``/k11_sim``, a wildcard such as
``/**``): rcl would silently ignore it, e.g. a file keyed by the executable's
name (``sim_node:``) or a typo (``k11_simm:``). In a process that runs several
nodes through ``node_main.run_nodes`` (``k11_sim sim_lc``), a file needs an
entry for one of them (``--params-file sim.yaml --params-file lc.yaml`` is
fine). ``node_main.run_nodes`` checks it once every node of the process exists
(``check_params_files``).
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Dict, List, Optional, Sequence, Tuple

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

if TYPE_CHECKING:
    from rclpy.node import Node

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


def params_files(argv: Sequence[str]) -> List[str]:
    """The ``--params-file`` paths of the ``--ros-args`` sections of ``argv``."""
    files, in_ros, k = [], False, 0
    argv = list(argv)
    while k < len(argv):
        arg = argv[k]
        if arg == '--ros-args':
            in_ros = True
        elif arg == '--':
            in_ros = False
        elif in_ros and arg == '--params-file' and k + 1 < len(argv):
            files.append(argv[k + 1])
            k += 1
        k += 1
    return files


def params_file_nodes(data: Any) -> List[str]:
    """The node names a ROS 2 parameter file addresses: the key paths down to each
    ``ros__parameters`` (``ns: {node: {ros__parameters: ...}}`` -> ``/ns/node``)."""
    found: List[str] = []

    def walk(mapping: Dict[Any, Any], prefix: str) -> None:
        for key, value in mapping.items():
            if key == 'ros__parameters':
                found.append(prefix or '/')
            elif isinstance(value, dict):
                walk(value, f"{prefix}/{str(key).strip('/')}")
    if isinstance(data, dict):
        walk(data, '')
    return found


def _name_pattern(entry: str) -> 're.Pattern':
    """rcl's node-name matching: '/**' any namespaces and name, '*' one token."""
    parts = [t for t in entry.strip('/').split('/') if t]
    regex = ''
    for token in parts:
        if token == '**':
            regex += r'(?:/[^/]+)*'
        else:
            regex += '/' + '[^/]*'.join(re.escape(piece) for piece in token.split('*'))
    return re.compile(f'^{regex or "/"}$')


def entry_matches(entry: str, node_fqn: str) -> bool:
    """Whether a parameter-file node entry (``k11_sim``, ``/ns/*``, ``/**``) addresses
    the node with this fully qualified name."""
    return bool(_name_pattern(entry).match(node_fqn))


def check_params_files(node_fqns: Sequence[str], files: Sequence[str]) -> None:
    """ParameterError naming the file and its keys when a parameter file has no entry
    for any of ``node_fqns`` (the nodes of the process)."""
    from k11_core.yamlfile import YamlFileError, load_mapping
    for path in files:
        try:
            data = load_mapping(path, 'params file')
        except YamlFileError as exc:
            raise ParameterError(str(exc)) from None
        entries = params_file_nodes(data)
        if any(entry_matches(e, fqn) for e in entries for fqn in node_fqns):
            continue
        keys = ', '.join(map(str, data)) or 'none'
        whom = (f"node '{node_fqns[0]}'" if len(node_fqns) == 1
                else 'any node of this process (' + ', '.join(f"'{n}'" for n in node_fqns) + ')')
        expected = ', '.join(f"'{n.rsplit('/', 1)[-1]}'" for n in node_fqns)
        raise ParameterError(f"params file '{path}': no entry for {whom}; its top-level keys: "
                             f"{keys}; expected {expected} (or a wildcard such as '/**') "
                             'above ros__parameters')


def declare_parameters(node: Node, table: Sequence[Param]) -> Dict[str, Any]:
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

