"""Map a core configuration dataclass onto ROS parameters and back, with the core's validation.

Every field becomes a parameter (nested dataclasses as `section.field`), declared with its default;
None is declared as an empty string (ROS parameters have no null) and read back as None. Overrides
(from `--ros-args --params-file`) that name no field stop the node, as do invalid values: one line.
"""
from __future__ import annotations

import dataclasses
from typing import Any, get_type_hints

from ganav_core.config import load_config
from ganav_core.errors import ConfigError


def _flatten(cls, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    defaults = cls()
    hints = get_type_hints(cls)
    for f in dataclasses.fields(cls):
        value = getattr(defaults, f.name)
        if dataclasses.is_dataclass(hints[f.name]):
            out.update(_flatten(type(value), f"{prefix}{f.name}."))
        else:
            out[f"{prefix}{f.name}"] = value
    return out


def _ros_value(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, tuple):
        return list(value)
    return value


def declare_config(node, cls) -> None:
    """Declare every field of `cls` (defaults from the dataclass) on `node`."""
    from rcl_interfaces.msg import ParameterDescriptor

    for name, value in _flatten(cls).items():
        descriptor = ParameterDescriptor(dynamic_typing=True)
        node.declare_parameter(name, _ros_value(value), descriptor)


def read_config(node, cls, where: str):
    """The validated dataclass from the node's parameters; ConfigError naming the bad key otherwise."""
    overrides = getattr(node, "_parameter_overrides", {}) or {}
    known = _flatten(cls)
    unknown = sorted(k for k in overrides if k not in known and not k.startswith(("use_sim_time", "qos_overrides")))
    if unknown:
        raise ConfigError(f"{where}: unknown parameter {unknown[0]!r}; allowed: {', '.join(sorted(known))}")
    nested: dict[str, Any] = {}
    for name, default in known.items():
        value = node.get_parameter(name).value
        if default is None and value == "":
            value = None
        if isinstance(default, tuple) and isinstance(value, (list, tuple)):
            value = list(value)
        target = nested
        *sections, leaf = name.split(".")
        for section in sections:
            target = target.setdefault(section, {})
        target[leaf] = value
    return load_config(cls, nested, where=where)
