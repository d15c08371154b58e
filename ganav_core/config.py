"""Typed configuration dataclasses loaded from YAML/dicts, validated with messages that name the key.

Every component has one frozen dataclass. `load_config(Cls, mapping, where=...)` checks unknown keys,
types, `typing.Literal` choices and per-field bounds given in field metadata:

    speed: float = field(default=0.5, metadata={"min": 0.0, "max": 2.0})
"""
from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal, TypeVar, get_args, get_origin, get_type_hints

import yaml

from .errors import ConfigError, GanavError

T = TypeVar("T")


def _describe(tp: Any) -> str:
    origin = get_origin(tp)
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in get_args(tp))
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_describe(a) for a in get_args(tp))
    if origin in (tuple, list):
        args = get_args(tp)
        inner = _describe(args[0]) if args else "any"
        return f"a list of {inner}"
    if tp is type(None):
        return "null"
    return getattr(tp, "__name__", str(tp))


def _coerce(value: Any, tp: Any, key: str) -> Any:
    origin = get_origin(tp)
    if tp is Any:
        return value
    if origin is Literal:
        if value not in get_args(tp):
            raise ConfigError(f"{key}: {value!r} is not allowed; use {_describe(tp)}")
        return value
    if origin in (typing.Union, types.UnionType):
        errors = []
        for arg in get_args(tp):
            try:
                return _coerce(value, arg, key)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(f"{key}: {value!r} is not {_describe(tp)}")
    if tp is type(None):
        if value is not None:
            raise ConfigError(f"{key}: expected null, got {value!r}")
        return None
    if origin in (tuple, list):
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{key}: expected {_describe(tp)}, got {value!r}")
        args = get_args(tp)
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(value) != len(args):
                raise ConfigError(f"{key}: expected {len(args)} values, got {len(value)}")
            items = [_coerce(v, a, f"{key}[{i}]") for i, (v, a) in enumerate(zip(value, args))]
        else:
            inner = args[0] if args else Any
            items = [_coerce(v, inner, f"{key}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin is dict:
        if not isinstance(value, Mapping):
            raise ConfigError(f"{key}: expected a mapping, got {value!r}")
        kt, vt = get_args(tp) or (Any, Any)
        return {_coerce(k, kt, key): _coerce(v, vt, f"{key}.{k}") for k, v in value.items()}
    if dataclasses.is_dataclass(tp):
        if isinstance(value, tp):
            return value
        return load_config(tp, value, where=key)
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key}: expected true or false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key}: expected an integer, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key}: expected a number, got {value!r}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}: expected a string, got {value!r}")
        return value
    if tp is Path:
        if not isinstance(value, (str, Path)):
            raise ConfigError(f"{key}: expected a path, got {value!r}")
        return Path(value)
    return value


def _check_bounds(value: Any, meta: Mapping[str, Any], key: str) -> None:
    if value is None:
        return
    low, high = meta.get("min"), meta.get("max")
    values = value if isinstance(value, (tuple, list)) else (value,)
    for v in values:
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            if low is not None and v < low:
                raise ConfigError(f"{key}: {v!r} is below the minimum {low}")
            if high is not None and v > high:
                raise ConfigError(f"{key}: {v!r} is above the maximum {high}")
    choices = meta.get("choices")
    if choices is not None and value not in choices:
        raise ConfigError(f"{key}: {value!r} is not allowed; use one of {', '.join(map(repr, choices))}")


def load_config(cls: type[T], data: Mapping[str, Any] | None, where: str = "") -> T:
    """Build `cls` from `data`, rejecting unknown keys and bad values with a message naming the key."""
    prefix = f"{where}." if where else ""
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where or cls.__name__}: expected a mapping of keys, got {data!r}")
    hints = get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(
            f"{prefix}{unknown[0]}: unknown key; allowed keys are {', '.join(sorted(fields))}"
        )
    kwargs = {}
    for name, f in fields.items():
        key = f"{prefix}{name}"
        if name in data:
            value = _coerce(data[name], hints[name], key)
            _check_bounds(value, f.metadata, key)
            kwargs[name] = value
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError(f"{key}: required key is missing")
    try:
        return cls(**kwargs)
    except ConfigError:
        raise
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{where or cls.__name__}: {exc}") from exc


def read_yaml(path: str | Path) -> Any:
    """Read a YAML file; a missing or malformed file is a GanavError naming it."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise GanavError(f"{path}: cannot read ({exc.strerror or exc})") from exc
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark is not None else ""
        raise GanavError(f"{path}: not valid YAML{at}") from exc


def ros_parameters(document: Any, node_name: str | None = None) -> Mapping[str, Any]:
    """The parameters of a ROS parameter file (`node: {ros__parameters: {...}}`), or the mapping itself.

    Nested parameter names (`a.b`) come back as nested mappings, as the YAML writes them.
    """
    if isinstance(document, Mapping):
        keys = [node_name, f"/**/{node_name}", f"/{node_name}"] if node_name else []
        named = next((k for k in keys if k in document), None)
        if named is not None:
            document = document[named]
        elif "/**" in document:
            document = document["/**"]
        elif len(document) == 1:
            only = next(iter(document.values()))
            if isinstance(only, Mapping) and "ros__parameters" in only:
                document = only
        if isinstance(document, Mapping) and "ros__parameters" in document:
            return document["ros__parameters"] or {}
    return document or {}


def load_config_file(cls: type[T], path: str | Path, node_name: str | None = None, section: str | None = None) -> T:
    """Load `cls` from a YAML file (plain or ROS parameter-file form); errors name the file and the key."""
    params = ros_parameters(read_yaml(path), node_name)
    if section is not None:
        params = params.get(section, {}) if isinstance(params, Mapping) else params
    try:
        return load_config(cls, params, where=section or "")
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from exc


def config_to_dict(cfg: Any) -> dict[str, Any]:
    """A plain dict (tuples as lists, paths as strings) that `load_config` reads back."""
    def plain(v: Any) -> Any:
        if dataclasses.is_dataclass(v):
            return {f.name: plain(getattr(v, f.name)) for f in dataclasses.fields(v)}
        if isinstance(v, (list, tuple)):
            return [plain(x) for x in v]
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        if isinstance(v, Path):
            return str(v)
        return v

    return plain(cfg)
