"""The shipped parameter files leave room for the user's: a later file can set every parameter.

ROS merges parameter files in order, but a later file's value of another type than an earlier one's
is dropped (rcl keeps the first). So a shipped `input_size: ""` would silently swallow a user's
`input_size: [240, 320]`. The shipped files give `""` only to string parameters and leave the
others commented out; both halves are checked here, the second against rcl itself.
"""
from __future__ import annotations

import typing
from pathlib import Path

import pytest
import yaml
from ros_helpers import pinned, unique_domain

from ganav_core.paths import params_dir
from ganav_ros.dds import apply
from ganav_ros.node_configs import CostmapNodeConfig, PlannerNodeConfig, SegmentationNodeConfig
from ganav_ros.params import NODE_OPTIONS, flatten

NODE_FILES = {"segmentation_node": ("segmentation.yaml", SegmentationNodeConfig),
              "costmap_node": ("costmap.yaml", CostmapNodeConfig),
              "planner_node": ("planner.yaml", PlannerNodeConfig)}


def _field_type(cls, dotted: str):
    *sections, leaf = dotted.split(".")
    for section in sections:
        cls = typing.get_type_hints(cls)[section]
    return typing.get_type_hints(cls)[leaf]


@pytest.mark.parametrize("node", list(NODE_FILES))
def test_only_string_parameters_are_shipped_as_empty_strings(node):
    file_name, cls = NODE_FILES[node]
    values = yaml.safe_load((params_dir() / file_name).read_text())[f"/**/{node}"]["ros__parameters"]
    known = flatten(cls)
    empty = [name for name, value in values.items() if value == "" and name in known]
    for name in empty:
        hint = _field_type(cls, name)
        allowed = typing.get_args(hint) or (hint,)
        assert str in allowed, f"{file_name}: {name} is {hint}, so a shipped \"\" would block a user's value"


@pytest.fixture
def context():
    import rclpy

    domain = unique_domain()
    apply(pinned(domain))
    ctx = rclpy.Context()
    yield ctx, domain
    if ctx.ok():
        rclpy.shutdown(context=ctx)


def _parameters(ctx_domain, node_name: str, files: list[Path], names: list[str]) -> dict:
    import rclpy
    from rclpy.node import Node

    ctx, domain = ctx_domain
    args = ["test", "--ros-args"]
    for path in files:
        args += ["--params-file", str(path)]
    rclpy.init(context=ctx, args=args, domain_id=domain)
    node = Node(node_name, context=ctx, **NODE_OPTIONS)
    try:
        return {name: node.get_parameter(name).value for name in names if node.has_parameter(name)}
    finally:
        node.destroy_node()


def test_rcl_drops_a_later_files_value_of_another_type(context, tmp_path):
    """The rule the shipped files work around (if ROS ever changes it, this says so)."""
    first, second = tmp_path / "first.yaml", tmp_path / "second.yaml"
    first.write_text('/**/segmentation_node:\n  ros__parameters:\n    input_size: ""\n    threads: 2\n')
    second.write_text("/**/segmentation_node:\n  ros__parameters:\n    input_size: [240, 320]\n    threads: 1\n")
    got = _parameters(context, "segmentation_node", [first, second], ["input_size", "threads"])
    assert got == {"input_size": "", "threads": 1}


def test_a_users_file_after_the_shipped_one_sets_typed_parameters(context, tmp_path):
    user = tmp_path / "user.yaml"
    user.write_text("/**/segmentation_node:\n  ros__parameters:\n    input_size: [240, 320]\n    threads: 1\n")
    got = _parameters(context, "segmentation_node", [params_dir() / "segmentation.yaml", user],
                      ["input_size", "threads", "backend"])
    assert got == {"input_size": [240, 320], "threads": 1, "backend": "onnxruntime"}


def test_a_users_file_sets_the_planners_command_type(context, tmp_path):
    user = tmp_path / "user.yaml"
    user.write_text("/**/planner_node:\n  ros__parameters:\n    stamped_cmd_vel: false\n")
    got = _parameters(context, "planner_node", [params_dir() / "planner.yaml", user], ["stamped_cmd_vel", "robot"])
    assert got == {"stamped_cmd_vel": False, "robot": "jackal"}
