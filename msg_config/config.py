"""Typed, validated YAML configuration shared by every package (no ROS import).

Every configuration section of the project is a frozen dataclass whose fields
carry their constraints in ``metadata`` (see :func:`setting`).  Loading turns a
YAML mapping into that dataclass and fails *at load* with a :class:`ConfigError`
that names the file, the key and what was expected, so a typo never becomes a
silently ignored setting halfway through a 3-hour evolution.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from pathlib import Path
from typing import Any, Mapping

import yaml

from msg_config.files import FileTooLarge, read_text_capped

_MISSING = dataclasses.MISSING


class ConfigError(ValueError):
    """A configuration value is missing, unknown, of the wrong type or impossible."""

    def __init__(self, source: str, key: str, expected: str, got: Any = _MISSING):
        self.source = str(source)
        self.key = key
        self.expected = expected
        message = f"{_shorten(self.source)}: key '{_shorten(key)}': expected {expected}"
        if got is not _MISSING:
            message += f", got {_shorten(repr(got))}"
        super().__init__(message)


def setting(default: Any = _MISSING, *, doc: str = "", minimum: float | None = None,
            maximum: float | None = None, exclusive_minimum: float | None = None,
            choices: tuple | None = None, length: int | None = None,
            default_factory: Any = _MISSING) -> Any:
    """Declare a dataclass field with documentation and validation metadata.

    ``minimum``/``maximum`` are inclusive bounds, ``exclusive_minimum`` is a strict
    lower bound (e.g. a mass must be > 0); for sequences they apply to every
    element.  ``choices`` restricts the value to a fixed set and ``length``
    fixes the length of a sequence.
    """
    metadata = {"doc": doc, "minimum": minimum, "maximum": maximum,
                "exclusive_minimum": exclusive_minimum, "choices": choices, "length": length}
    if default_factory is not _MISSING:
        return dataclasses.field(default_factory=default_factory, metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


# Limits of a configuration file (docs/DESIGN.md, "Crash safety and hostile files"): the
# largest preset is a few kB, three levels deep and about 300 values.
MAX_YAML_BYTES = 1 << 20
MAX_YAML_DEPTH = 32
MAX_YAML_VALUES = 100_000   # scalars, lists and mappings, each alias counted as its copy
MAX_VALUE_CHARS = 80   # values quoted in error messages are cut to this


def load_yaml_file(path: str | Path) -> dict:
    """Read a YAML file that must hold a mapping; errors name the file.

    Every YAML file the project reads comes through here.  Refused, each with a
    :class:`ConfigError`: a file over ``MAX_YAML_BYTES``, bytes that are not
    UTF-8, invalid YAML, a duplicate key (with its line), nesting deeper than
    ``MAX_YAML_DEPTH`` and more than ``MAX_YAML_VALUES`` values, both counted
    with every alias (``*name``) expanded ("billion laughs" bombs), an empty
    file and a root that is not a mapping.
    """
    path = Path(path)
    try:
        text = read_text_capped(path, MAX_YAML_BYTES)
    except FileTooLarge:
        raise ConfigError(path, "<file>", f"a YAML file of at most {MAX_YAML_BYTES} bytes",
                          _Shown(f"{path.stat().st_size} bytes")) from None
    except UnicodeDecodeError as exc:
        raise ConfigError(path, "<file>", "UTF-8 text",
                          _Shown(f"a byte that is not UTF-8 at offset {exc.start}")) from None
    except OSError as exc:
        raise ConfigError(path, "<file>", "a readable YAML file",
                          _Shown(exc.strerror or str(exc))) from None
    data = _parse_yaml(text, path)
    if data is None:
        raise ConfigError(path, "<file>", "a mapping of keys to values",
                          _Shown("an empty file (write {} for all defaults)"))
    if not isinstance(data, dict):
        raise ConfigError(path, "<root>", "a mapping of keys to values", type(data).__name__)
    return data


def _parse_yaml(text: str, path: Path) -> Any:
    loader = _StrictLoader(text)
    loader.source = path
    try:
        return loader.get_single_data()
    except yaml.YAMLError as exc:
        raise ConfigError(path, "<file>", "valid YAML",
                          _problem_line(exc)) from None
    finally:
        loader.dispose()


def _problem_line(exc: yaml.YAMLError) -> str:
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
    return _Shown(f"{problem}{where}")


class _Shown(str):
    """An error detail shown as it is, not quoted by ``repr``."""

    def __repr__(self) -> str:
        return str(self)


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader without duplicate keys, deep nesting or alias bombs."""

    source: Path = Path("<yaml>")
    _depth = 0

    def compose_node(self, parent, index):
        self._depth += 1
        try:
            if self._depth > MAX_YAML_DEPTH:
                line = self.peek_event().start_mark.line + 1
                raise ConfigError(self.source, "<file>",
                                  f"at most {MAX_YAML_DEPTH} levels of nesting",
                                  _Shown(f"deeper at line {line}"))
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def get_single_node(self):
        node = super().get_single_node()
        if node is not None:
            _ExpandedSize(self.source).visit(node, 1)
        return node

    def construct_mapping(self, node, deep=False):
        seen: dict = {}
        for key_node, _value in node.value:
            key = self.construct_object(key_node, deep=True)
            line = key_node.start_mark.line + 1
            try:
                first = seen.get(key)
            except TypeError:
                continue    # an unhashable key: SafeLoader's own error follows
            if first is not None:
                raise ConfigError(self.source, _shorten(str(key)),
                                  f"each key once per mapping (first at line {first})",
                                  _Shown(f"a duplicate at line {line}"))
            seen[key] = line
        return super().construct_mapping(node, deep=deep)


class _ExpandedSize:
    """Size and depth of a YAML node graph as if every alias were copied out.

    Aliases share nodes, so a 1 kB "billion laughs" file composes into a small
    graph that expands to 10^9 values in anything that walks it (validation, an
    error message).  Each node is measured once (memo), and the walk stops
    ``MAX_YAML_DEPTH`` levels down, so the check itself stays small.
    """

    def __init__(self, source: Path):
        self.source = source
        self.memo: dict[int, tuple[int, int]] = {}    # id(node) -> (values, height)

    def visit(self, node, depth: int) -> tuple[int, int]:
        known = self.memo.get(id(node))
        if known is None:
            if depth > MAX_YAML_DEPTH:
                self._refuse(f"at most {MAX_YAML_DEPTH} levels of nesting once aliases are "
                             f"expanded", node)
            self.memo[id(node)] = (0, MAX_YAML_DEPTH + 1)   # a cycle back here: too deep
            known = self._measure(node, depth)
            self.memo[id(node)] = known
        if depth + known[1] - 1 > MAX_YAML_DEPTH:
            self._refuse(f"at most {MAX_YAML_DEPTH} levels of nesting once aliases are "
                         f"expanded", node)
        return known

    def _measure(self, node, depth: int) -> tuple[int, int]:
        children = []
        if isinstance(node, yaml.SequenceNode):
            children = node.value
        elif isinstance(node, yaml.MappingNode):
            children = [part for pair in node.value for part in pair]
        values, height = 1, 0
        for child in children:
            size, child_height = self.visit(child, depth + 1)
            values += size
            height = max(height, child_height)
            if values > MAX_YAML_VALUES:
                self._refuse(f"at most {MAX_YAML_VALUES} values once aliases (*name) are "
                             f"expanded", node)
        return values, height + 1

    def _refuse(self, expected: str, node) -> None:
        raise ConfigError(self.source, "<file>", expected,
                          _Shown(f"more, from line {node.start_mark.line + 1}"))


def _shorten(text: str) -> str:
    """``text`` cut to ``MAX_VALUE_CHARS`` characters, with '...' when it was longer."""
    return text if len(text) <= MAX_VALUE_CHARS else text[:MAX_VALUE_CHARS] + "..."


def from_mapping(cls: type, data: Any, *, source: str | Path = "<config>", prefix: str = ""):
    """Build dataclass ``cls`` from a plain mapping, validating every key.

    Unknown keys, missing required keys, wrong types and out-of-range values
    raise :class:`ConfigError`.  After construction, a ``validate(source, prefix)``
    method on the class (if any) runs the cross-field checks.
    """
    source = str(source)
    if not isinstance(data, Mapping):
        raise ConfigError(source, prefix or "<root>", f"a mapping for section {cls.__name__}",
                          type(data).__name__)
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    for key in data:
        if key not in fields:
            known = ", ".join(sorted(fields))
            raise ConfigError(source, _join(prefix, str(key)), f"one of the known keys ({known})",
                              "an unknown key")
    values = {}
    for name, field in fields.items():
        key = _join(prefix, name)
        if name in data:
            values[name] = _convert(hints[name], data[name], source, key)
            _check_metadata(field.metadata, values[name], source, key)
        elif field.default is _MISSING and field.default_factory is _MISSING:
            raise ConfigError(source, key, f"a value ({field.metadata.get('doc') or 'required'})",
                              "nothing (the key is missing)")
    obj = cls(**values)
    validate = getattr(obj, "validate", None)
    if callable(validate):
        validate(source, prefix)
    return obj


def load_section(cls: type, path: str | Path, section: str | None = None):
    """Load ``cls`` from a YAML file, optionally from one top-level section."""
    data = load_yaml_file(path)
    if section is not None:
        data = data.get(section, {})
    return from_mapping(cls, data, source=path, prefix=section or "")


def to_mapping(obj: Any) -> Any:
    """Dataclass (possibly nested) to plain YAML/JSON-able data; tuples become lists."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_mapping(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [to_mapping(v) for v in obj]
    if isinstance(obj, dict):
        return {str(k): to_mapping(v) for k, v in obj.items()}
    return obj


def describe(cls: type, prefix: str = "") -> list[tuple[str, str, Any, str]]:
    """(key, type, default, doc) rows for every leaf setting, for docs and ROS parameters."""
    rows = []
    hints = typing.get_type_hints(cls)
    for field in dataclasses.fields(cls):
        key = _join(prefix, field.name)
        hint = hints[field.name]
        if dataclasses.is_dataclass(hint):
            rows.extend(describe(hint, key))
            continue
        default = field.default
        if default is _MISSING and field.default_factory is not _MISSING:
            default = field.default_factory()
        rows.append((key, _type_name(hint), to_mapping(default), field.metadata.get("doc", "")))
    return rows


def flatten(data: Mapping, prefix: str = "") -> dict[str, Any]:
    """{'sim': {'control_hz': 60}} -> {'sim.control_hz': 60}: dotted keys for nested sections.

    The one home of dotted keys: ROS parameter names, params files, the launch
    file and command-line overrides all use it and :func:`unflatten`.  An empty
    section has no leaves, so it leaves no key.
    """
    flat: dict[str, Any] = {}
    for key, value in data.items():
        name = _join(prefix, str(key))
        if isinstance(value, dict):
            flat.update(flatten(value, name))
        else:
            flat[name] = value
    return flat


def unflatten(flat: Mapping[str, Any]) -> dict:
    """{'sim.control_hz': 60} -> {'sim': {'control_hz': 60}}: the inverse of :func:`flatten`."""
    nested: dict = {}
    for name, value in flat.items():
        node = nested
        *parents, leaf = name.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    return nested


# ---------------------------------------------------------------------------- internals

def _join(prefix: str, name: str) -> str:
    return f"{prefix}.{name}" if prefix else name


def _type_name(hint: Any) -> str:
    return getattr(hint, "__name__", None) or str(hint).replace("typing.", "")


def _convert(hint: Any, value: Any, source: str, key: str) -> Any:
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        return _convert_union(args, value, source, key)
    if dataclasses.is_dataclass(hint):
        return from_mapping(hint, value, source=source, prefix=key)
    for scalar, convert in _SCALARS:
        if hint is scalar:
            return convert(value, source, key)
    if origin in (list, tuple):
        return _convert_sequence(hint, origin, args, value, source, key)
    if origin is dict:
        return _convert_dict(args, value, source, key)
    raise TypeError(f"unsupported config type {hint!r} for {key}")


def _convert_union(args: tuple, value: Any, source: str, key: str) -> Any:
    if value is None and type(None) in args:
        return None
    inner = [a for a in args if a is not type(None)]
    if len(inner) == 1:
        return _convert(inner[0], value, source, key)
    for candidate in inner:
        try:
            return _convert(candidate, value, source, key)
        except ConfigError:
            continue
    raise ConfigError(source, key, " or ".join(_type_name(a) for a in inner), value)


def _convert_bool(value: Any, source: str, key: str) -> bool:
    if not isinstance(value, bool):
        raise ConfigError(source, key, "true or false", value)
    return value


def _convert_int(value: Any, source: str, key: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(source, key, "an integer", value)
    return value


def _convert_float(value: Any, source: str, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(source, key, "a number", value)
    value = float(value)
    if not math.isfinite(value):
        raise ConfigError(source, key, "a finite number", value)
    return value


def _convert_str(value: Any, source: str, key: str) -> str:
    if not isinstance(value, str):
        raise ConfigError(source, key, "a string", value)
    return value


def _convert_any(value: Any, source: str, key: str) -> Any:
    return value


# Checked in this order, by identity (``hint is bool``), as the original chain of ifs did.
_SCALARS = ((bool, _convert_bool), (int, _convert_int), (float, _convert_float),
            (str, _convert_str), (Any, _convert_any))


def _convert_sequence(hint: Any, origin: Any, args: tuple, value: Any, source: str,
                      key: str) -> list | tuple:
    if not isinstance(value, (list, tuple)):
        raise ConfigError(source, key, f"a list ({_type_name(hint)})", value)
    if origin is tuple and args and args[-1] is not Ellipsis:
        if len(value) != len(args):
            raise ConfigError(source, key, f"a list of {len(args)} items", value)
        items = [_convert(a, v, source, f"{key}[{i}]")
                 for i, (a, v) in enumerate(zip(args, value))]
    else:
        item_hint = args[0] if args else Any
        items = [_convert(item_hint, v, source, f"{key}[{i}]") for i, v in enumerate(value)]
    return tuple(items) if origin is tuple else items


def _convert_dict(args: tuple, value: Any, source: str, key: str) -> dict:
    if not isinstance(value, Mapping):
        raise ConfigError(source, key, "a mapping", value)
    value_hint = args[1] if len(args) == 2 else Any
    return {str(k): _convert(value_hint, v, source, f"{key}.{k}") for k, v in value.items()}


def _check_metadata(meta: Mapping, value: Any, source: str, key: str) -> None:
    if value is None:
        return
    if meta.get("length") is not None and len(value) != meta["length"]:
        raise ConfigError(source, key, f"a list of exactly {meta['length']} items", value)
    choices = meta.get("choices")
    if choices is not None and value not in choices:
        raise ConfigError(source, key, f"one of {list(choices)}", value)
    items = value if isinstance(value, (list, tuple)) else [value]
    for item in items:
        if not isinstance(item, (int, float)) or isinstance(item, bool):
            continue
        if meta.get("minimum") is not None and item < meta["minimum"]:
            raise ConfigError(source, key, f"a value >= {meta['minimum']}", value)
        if meta.get("maximum") is not None and item > meta["maximum"]:
            raise ConfigError(source, key, f"a value <= {meta['maximum']}", value)
        if meta.get("exclusive_minimum") is not None and item <= meta["exclusive_minimum"]:
            raise ConfigError(source, key, f"a value > {meta['exclusive_minimum']}", value)
