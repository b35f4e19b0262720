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

if TYPE_CHECKING:
    from rcl_interfaces.msg import ParameterDescriptor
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
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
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
        values[p.name] = check_value(p, node.get_parameter(p.name).value)
    return values


def check_value(p: Param, value: Any) -> Any:
    """``value`` of parameter ``p`` when it is one of its choices and within its range;
    ParameterError naming the parameter otherwise."""
    if p.choices is not None and value not in p.choices:
        raise ParameterError(f"parameter '{p.name}' = {value!r}; expected one of "
                             f"{', '.join(map(str, p.choices))}")
    if p.value_range is not None and not isinstance(value, (bool, str)):
        lo, hi = p.value_range
        if not lo <= value <= hi:
            raise ParameterError(f"parameter '{p.name}' = {value!r} outside [{lo}, {hi}]")
    return value


# -- the same without a node: what a node started with these arguments would declare --
def _kind(value: Any) -> str:
    if isinstance(value, bool):
        return 'bool'
    if isinstance(value, int):
        return 'integer'
    if isinstance(value, float):
        return 'double'
    if isinstance(value, str):
        return 'string'
    if isinstance(value, (list, tuple)):
        kinds = {_kind(v) for v in value}
        return f"{kinds.pop() if len(kinds) == 1 else 'mixed'} array" if value else 'array'
    return type(value).__name__


def _yaml_value(text: str) -> Any:
    """A ``-p name:=value`` value as rcl reads it (YAML; nothing = the empty string)."""
    import yaml
    value = yaml.safe_load(text) if text.strip() else ''
    return '' if value is None else value


def parameter_overrides(ros_args: Sequence[str], node_name: str) -> Dict[str, Any]:
    """The parameter values the ``--ros-args`` part of a command line (``ros_args``, the
    words after ``--ros-args``) sets for the node named ``node_name``, by rcl's rules: ``-p
    name:=value`` for every node of the process, ``-p node:name:=value`` for that node,
    ``--params-file FILE`` each entry that addresses ``/node_name``; a later one wins.
    ParameterError (one line) for a file that cannot be read."""
    from k11_core.yamlfile import YamlFileError, load_mapping
    out: Dict[str, Any] = {}
    words = list(ros_args)
    fqn = '/' + node_name.strip('/')
    k = 0
    while k < len(words):
        word = words[k]
        if word in ('-p', '--param') and k + 1 < len(words):
            rule = words[k + 1]
            name, sep, text = rule.partition(':=')
            if not sep:
                raise ParameterError(f'-p {rule!r}: expected name:=value')
            target, colon, pname = name.rpartition(':')
            if not colon or target.strip('/') == node_name.strip('/'):
                out[pname if colon else name] = _yaml_value(text)
            k += 2
        elif word == '--params-file' and k + 1 < len(words):
            path = words[k + 1]
            try:
                data = load_mapping(path, 'params file')
            except YamlFileError as exc:
                raise ParameterError(str(exc)) from None
            _file_values(data, '', fqn, out)
            k += 2
        else:
            k += 1
    return out


def _file_values(mapping: Dict[Any, Any], prefix: str, fqn: str, out: Dict[str, Any]) -> None:
    for key, value in mapping.items():
        if key == 'ros__parameters':
            if entry_matches(prefix or '/', fqn) and isinstance(value, dict):
                out.update({str(n): ('' if v is None else v) for n, v in value.items()})
        elif isinstance(value, dict):
            _file_values(value, f"{prefix}/{str(key).strip('/')}", fqn, out)


def resolve_parameters(table: Sequence[Param], overrides: Dict[str, Any],
                       node_name: str) -> Dict[str, Any]:
    """What :func:`declare_parameters` returns for a node named ``node_name`` started with
    ``overrides`` (:func:`parameter_overrides`), without ROS: the table's defaults, the
    overrides of the same type (as rclpy declares them: an integer for a float parameter
    is refused), the choices and ranges checked; ParameterError naming the parameter."""
    known = {p.name for p in table}
    unknown = sorted(set(overrides) - known - _BUILTIN)
    if unknown:
        raise ParameterError(f"unknown parameter(s) {', '.join(unknown)} for node "
                             f"'{node_name}'; known: {', '.join(sorted(known))}")
    values: Dict[str, Any] = {}
    for p in table:
        value = overrides.get(p.name, p.default)
        if isinstance(value, tuple):
            value = list(value)
        if _kind(value) != _kind(p.default) and not (
                isinstance(value, list) and not value and isinstance(p.default, (list, tuple))):
            raise ParameterError(f"parameter '{p.name}': {value!r} is of type {_kind(value)}, "
                                 f'expected {_kind(p.default)}')
        values[p.name] = check_value(p, value)
    return values


def parameter_table_markdown(table: Sequence[Param]) -> str:
    """The README table of a node's parameters (kept true by a test)."""
    rows = ['| parameter | default | description |', '|---|---|---|']
    for p in table:
        rng = f' Range [{p.value_range[0]}, {p.value_range[1]}].' if p.value_range else ''
        ch = f" One of: {', '.join(p.choices)}." if p.choices else ''
        rows.append(f'| `{p.name}` | `{p.default!r}` | {p.description}.{rng}{ch} |')
    return '\n'.join(rows)

