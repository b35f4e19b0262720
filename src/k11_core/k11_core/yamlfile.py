"""Strict, one-line-error reading of the project's YAML files (scenarios,
missions, rover parameters, graph files).

``load_mapping`` refuses, each with one line naming the file (and the key or
line): a missing or unreadable file, bytes that are not UTF-8, bad YAML, a
duplicate key at any depth (YAML would silently keep the last), an empty file,
and a top level that is not a mapping.

Numbers: PyYAML reads YAML 1.1, where a plain ``1e4`` or ``1.0e300`` (an
exponent without a sign) is a *string*. This loader also reads such plain
scalars as floats (YAML 1.2's float notation), so ``duration_s: 1e4`` is the
number 10000.0. Only unquoted scalars are affected: a quoted ``"0.1"`` stays a
string, and the loaders refuse a string where they expect a number.
"""
from __future__ import annotations

import re
from typing import Any, Dict

import yaml


class YamlFileError(ValueError):
    """A YAML file the project cannot use; the message is one line naming it."""


class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that refuses a key given twice in one mapping."""


def _construct_unique_mapping(loader, node, deep=False):
    seen = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        try:
            hash(key)
        except TypeError:
            raise yaml.constructor.ConstructorError(
                None, None, f'unhashable key {key!r}', key_node.start_mark) from None
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key '{key}' (first at line {seen[key] + 1})",
                key_node.start_mark)
        seen[key] = key_node.start_mark.line
    return loader.construct_mapping(node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG,
                                 _construct_unique_mapping)

# YAML 1.2 float notation that YAML 1.1 reads as a string: an exponent without a
# sign, or without a fractional dot (1e4, 1.0e300, 2E-3, .5e1). Plain scalars only.
_FLOAT_EXPONENT = re.compile(r'^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$')
_UniqueKeyLoader.add_implicit_resolver('tag:yaml.org,2002:float', _FLOAT_EXPONENT,
                                       list('-+0123456789.'))


def one_line(text: str) -> str:
    """Collapse a (multi-line) message to one line."""
    return ' '.join(str(text).split())


def parse_yaml(text: str, where: str) -> Any:
    """Parse YAML text strictly (duplicate keys refused); YamlFileError on any problem."""
    try:
        return yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        problem = getattr(exc, 'problem', None) or str(exc)
        at = f' (line {mark.line + 1}, column {mark.column + 1})' if mark is not None else ''
        raise YamlFileError(one_line(f'{where}: not valid YAML: {problem}{at}')) from None


def load_mapping(path: str, what: str = 'file') -> Dict[str, Any]:
    """The top-level mapping of a YAML file; YamlFileError (one line) otherwise."""
    where = f"{what} '{path}'"
    try:
        with open(path, 'rb') as handle:
            raw = handle.read()
    except OSError as exc:
        raise YamlFileError(f'{where}: cannot read: {exc.strerror or exc}') from None
    try:
        text = raw.decode('utf-8')
    except UnicodeDecodeError as exc:
        raise YamlFileError(f'{where}: not a text file (byte {exc.start} is not UTF-8)') \
            from None
    data = parse_yaml(text, where)
    if data is None:
        raise YamlFileError(f'{where}: the file is empty')
    if not isinstance(data, dict):
        raise YamlFileError(f'{where}: expected a mapping at the top level, got '
                            f'{type(data).__name__}')
    return data
