"""Map a node's configuration dataclass onto ROS parameters and back, with the core's validation.

Every field is a parameter (nested dataclasses as `section.field`). A node is created with
`NODE_OPTIONS`, so rclpy declares every override it was given (parameter files, `-p`); a field
with no override is then declared with the dataclass default (None as an empty string: ROS
parameters have no null). An override that names no field (a shared bringup file's `/**:`
section, a typo) is warned about, naming the closest known name, and ignored, as ROS nodes do;
a bad value of a known parameter stops the node with one line (ConfigError).
"""
from __future__ import annotations

import dataclasses
import difflib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, get_type_hints

from ganav_core.config import load_config

# rclpy's own parameters, declared on every node.
ROS_PARAMETERS = ("use_sim_time", "start_type_description_service")
ROS_PARAMETER_PREFIXES = ("qos_overrides.",)
NODE_OPTIONS = {"automatically_declare_parameters_from_overrides": True}


def flatten(cls, prefix: str = "") -> dict[str, Any]:
    """{"a": default, "section.b": default, ...} for every field of `cls`, nested ones dotted."""
    out: dict[str, Any] = {}
    defaults = cls()
    hints = get_type_hints(cls)
    for f in dataclasses.fields(cls):
        value = getattr(defaults, f.name)
        if dataclasses.is_dataclass(hints[f.name]):
            out.update(flatten(type(value), f"{prefix}{f.name}."))
        else:
            out[f"{prefix}{f.name}"] = value
    return out


def _ros_value(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, tuple):
        return list(value)
    return value


def closest_name(name: str, known: list[str]) -> str | None:
    """The known parameter a user most likely meant: same last part first (`robot` -> `costmap.robot`),
    then the most similar spelling."""
    leaf = name.rsplit(".", 1)[-1]
    same_leaf = [k for k in known if k.rsplit(".", 1)[-1] == leaf]
    if same_leaf:
        return difflib.get_close_matches(name, same_leaf, n=1, cutoff=0.0)[0]
    match = difflib.get_close_matches(name, known, n=1, cutoff=0.6)
    if match:
        return match[0]
    leaves = {k.rsplit(".", 1)[-1]: k for k in known}
    match = difflib.get_close_matches(leaf, list(leaves), n=1, cutoff=0.6)
    return leaves[match[0]] if match else None


def unknown_parameter_warning(name: str, known: list[str], where: str) -> str:
    closest = closest_name(name, known)
    hint = f"; did you mean {closest!r}?" if closest else ""
    return f"{where}: unknown parameter {name!r} ignored{hint}"


def unknown_names(given: list[str], cls) -> list[str]:
    """The given parameter names that are neither a field of `cls` nor one of rclpy's own."""
    known = flatten(cls)
    return sorted(n for n in given if n not in known and n not in ROS_PARAMETERS
                  and not n.startswith(ROS_PARAMETER_PREFIXES))


@dataclass(frozen=True)
class NodeParameters:
    config: Any  # the validated dataclass
    explicit: frozenset[str]  # fields given by an override (file or -p), not left at their default
    unknown: tuple[str, ...]  # overrides that name no field (warned about, ignored)


def configure(node, cls, where: str, warn: Callable[[str], None] | None = None) -> NodeParameters:
    """Declare the fields of `cls` the overrides did not, warn about unknown overrides, and return
    the validated dataclass; ConfigError (one line naming the key) for a bad value."""
    from rcl_interfaces.msg import ParameterDescriptor

    given = list(node.get_parameters_by_prefix(""))
    known = flatten(cls)
    explicit = frozenset(name for name in known if node.has_parameter(name))
    for name, value in known.items():
        if name not in explicit:
            node.declare_parameter(name, _ros_value(value), ParameterDescriptor(dynamic_typing=True))
    unknown = unknown_names(given, cls)
    warn = warn or node.get_logger().warning
    for name in unknown:
        warn(unknown_parameter_warning(name, list(known), where))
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
    return NodeParameters(load_config(cls, nested, where=where), explicit, tuple(unknown))
