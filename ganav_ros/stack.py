"""The stack's one definition: which nodes run, and each node's parameter files and parameters.

Both front ends read it: `launch/ganav.launch.py` (`ros2 launch`, on robots with a full ROS 2)
turns each `NodeDescription` into a `launch_ros` Node action, and `ganav-ros launch`
(`ganav_ros.launcher`) into a `python -m ganav_ros.<node> --ros-args ...` process, so the two
cannot drift apart. Free of rclpy and of `launch`, so it is checked without either.

Each node gets the shipped params/<file>.yaml first, then the extra files in the order given
(a later file wins, as in ROS), then its parameter dict (robot, simulation and overrides), which
wins over every file.
"""
from __future__ import annotations

import re
import shlex
import sys
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ganav_core.errors import GanavError
from ganav_core.paths import params_dir as default_params_dir
from ganav_core.sim.world import SCENARIOS

PACKAGE = "ganav_ros"
CORE_NODES = ("segmentation_node", "costmap_node", "planner_node")
SIM_NODE = "sim_node"
COMPOSED_NAME = "ganav_stack"  # the core nodes in one process (ganav_ros.composed)
ALL_NODES = (*CORE_NODES, SIM_NODE)
# The parameter file each node ships in params/ (sim_node has none: its defaults suit the demo).
NODE_PARAMS_FILES: dict[str, str | None] = {"segmentation_node": "segmentation.yaml",
                                            "costmap_node": "costmap.yaml",
                                            "planner_node": "planner.yaml",
                                            SIM_NODE: None}
# Where each node reads the robot profile; segmentation does not depend on the robot.
ROBOT_PARAMETER: dict[str, str] = {"costmap_node": "costmap.robot", "planner_node": "robot", SIM_NODE: "robot"}

# The launch file's arguments: (name, default, description). Values arrive as strings.
LAUNCH_ARGUMENTS = (
    ("robot", "jackal", "robot profile: a name in params/robots (jackal, husky) or a robot file path"),
    ("namespace", "", "namespace for every node, e.g. robot1 ('' = none)"),
    ("sim", "", f"also run sim_node on this scenario ({', '.join(SCENARIOS)}; '' = a real robot)"),
    ("seed", "1", "world seed for sim"),
    ("use_sim_time", "", "true/false; '' = true exactly when sim is set"),
    ("params_file", "", "extra ROS parameter files for every node, comma-separated, applied in order "
                        "after the shipped ones"),
    ("composed", "false", "true: segmentation, costmap and planner nodes in one process (ganav_stack), "
                          "less memory than three"),
)

_NAME_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_TRUE, _FALSE = ("true", "1", "yes", "on"), ("false", "0", "no", "off")


@dataclass(frozen=True)
class NodeDescription:
    """One node of the stack, as either front end starts it."""

    name: str  # node name; also the console script (setup.py) and the module ganav_ros.<name>
    namespace: str = ""  # absolute ("/robot1") or "" for none
    params_files: tuple[Path, ...] = ()
    params: dict[str, Any] = field(default_factory=dict)

    @property
    def executable(self) -> str:
        return self.name

    @property
    def module(self) -> str:
        return f"{PACKAGE}.{self.name}"

    def ros_arguments(self) -> list[str]:
        """`--ros-args` and what follows: the node's name and namespace, its files, its parameters."""
        args = ["--ros-args", "-r", f"__node:={self.name}"]
        if self.namespace:
            args += ["-r", f"__ns:={self.namespace}"]
        for path in self.params_files:
            args += ["--params-file", str(path)]
        for key, value in self.params.items():
            args += ["-p", f"{key}:={ros_literal(value)}"]
        return args

    def command(self, python: str | None = None) -> list[str]:
        """The process that runs the node, unbuffered so its output arrives line by line."""
        return [python or sys.executable, "-u", "-m", self.module, *self.ros_arguments()]

    def command_line(self) -> str:
        return shlex.join(self.command())


@dataclass(frozen=True)
class ComposedDescription:
    """The core nodes as one process (`ganav_ros.composed`): every node's parameter files in order,
    and each node's own parameters in `node_params_file` ({node: {parameter: value}}, written by
    `compose`), which the process hands to that node alone: a `-p` would reach all three, and a
    value in a later parameter file does not replace an earlier one of another type."""

    nodes: tuple[NodeDescription, ...]
    node_params_file: Path
    name: str = COMPOSED_NAME
    module: str = f"{PACKAGE}.composed"

    @property
    def executable(self) -> str:
        return self.name

    @property
    def namespace(self) -> str:
        return self.nodes[0].namespace

    @property
    def params_files(self) -> tuple[Path, ...]:
        """Each node's own (shipped) file, then the files every node gets, in their order: as for
        separate processes, a user's file comes after every shipped one and wins over it."""
        shared = [p for p in self.nodes[0].params_files if all(p in node.params_files for node in self.nodes)]
        own = [p for node in self.nodes for p in node.params_files if p not in shared]
        return tuple(dict.fromkeys([*own, *shared]))

    def node_params(self) -> dict[str, dict[str, Any]]:
        return {node.name: {k: "" if v is None else v for k, v in node.params.items()} for node in self.nodes}

    def ros_arguments(self) -> list[str]:
        args = ["--ros-args"]
        if self.namespace:
            args += ["-r", f"__ns:={self.namespace}"]
        for path in self.params_files:
            args += ["--params-file", str(path)]
        return args

    def command(self, python: str | None = None) -> list[str]:
        return [python or sys.executable, "-u", "-m", self.module, "--node-params", str(self.node_params_file),
                *self.ros_arguments()]

    def command_line(self) -> str:
        return shlex.join(self.command())


def compose(nodes: Iterable[NodeDescription], folder: str | Path) -> list[NodeDescription | ComposedDescription]:
    """The core nodes of `nodes` as one ComposedDescription (its node parameters written into
    `folder`), followed by the others (sim_node) unchanged."""
    nodes = list(nodes)
    core = tuple(node for node in nodes if node.name in CORE_NODES)
    if len(core) != len(CORE_NODES):
        raise GanavError(f"composing needs the nodes {', '.join(CORE_NODES)}")
    composed = ComposedDescription(core, Path(folder) / f"{COMPOSED_NAME}_node_params.yaml")
    composed.node_params_file.write_text(yaml.safe_dump(composed.node_params(), sort_keys=False))
    return [composed, *(node for node in nodes if node.name not in CORE_NODES)]


def read_node_params(path: str | Path) -> dict[str, dict[str, Any]]:
    """`compose`'s node parameter file back: {node: {parameter: value}}; GanavError naming what is wrong."""
    try:
        doc = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise GanavError(f"node parameter file {path}: {exc}") from None
    doc = doc or {}
    if not isinstance(doc, dict) or not all(isinstance(v, dict) for v in doc.values()):
        raise GanavError(f"node parameter file {path}: expected {{node: {{parameter: value}}}}")
    unknown = sorted(set(doc) - set(CORE_NODES))
    if unknown:
        raise GanavError(f"node parameter file {path}: unknown node {unknown[0]!r}; nodes: {', '.join(CORE_NODES)}")
    return doc


def ros_literal(value: Any) -> str:
    """`value` as the YAML text a `-p name:=value` override is parsed from (strings that would
    read back as another type or not at all are quoted; None, which ROS lacks, is '')."""
    if value is None:
        return "''"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(ros_literal(v) for v in value) + "]"
    text = str(value)
    try:
        plain = text != "" and "," not in text and yaml.safe_load(text) == text
    except yaml.YAMLError:
        plain = False
    return text if plain else "'" + text.replace("'", "''") + "'"


def normalize_namespace(namespace: str | None) -> str:
    """'' or an absolute ROS namespace ('robot1' and '/robot1/' give '/robot1')."""
    text = (namespace or "").strip()
    if text in ("", "/"):
        return ""
    tokens = text.strip("/").split("/")
    if any(not _NAME_TOKEN.fullmatch(token) for token in tokens):
        raise GanavError(f"namespace {namespace!r} is not a ROS namespace (letters, digits and _ in "
                         "'/'-separated parts, none starting with a digit)")
    return "/" + "/".join(tokens)


def resolve_robot(robot: str, params_dir: Path) -> str:
    """The robot parameter value: a name with a file in params/robots, or an existing file (made absolute)."""
    text = str(robot).strip()
    if text.endswith((".yaml", ".yml")) or "/" in text or "\\" in text:
        path = Path(text).expanduser()
        if not path.is_file():
            raise GanavError(f"robot file {path} not found")
        return str(path.resolve())
    if not text or not (params_dir / "robots" / f"{text}.yaml").is_file():
        known = ", ".join(sorted(p.stem for p in (params_dir / "robots").glob("*.yaml"))) or "none"
        raise GanavError(f"unknown robot {text!r} (no {params_dir / 'robots' / (text or '?')}.yaml); "
                         f"known robots: {known}, or give a robot file path")
    return text


def _seed(seed: int | str) -> int:
    try:
        value = int(str(seed).strip())
    except ValueError:
        raise GanavError(f"seed {seed!r} is not a whole number") from None
    if value < 0:
        raise GanavError(f"seed {value} is negative")
    return value


def stack_nodes(robot: str = "jackal", namespace: str = "", sim: str | None = "", seed: int | str = 1,
                use_sim_time: bool | None = None, params_files: Iterable[str | Path] = (),
                params_dir: str | Path | None = None,
                overrides: Mapping[str, Mapping[str, Any]] | None = None) -> list[NodeDescription]:
    """segmentation_node, costmap_node and planner_node, plus sim_node when `sim` names a scenario.

    `use_sim_time` None means on exactly when `sim` is set (sim_node then publishes /clock); off
    and not given, it is left to the files (ROS's default: off). `overrides` {node: {param: value}}
    are merged last. Bad input (robot, scenario, seed, namespace, a missing file) is a GanavError.
    """
    folder = Path(params_dir) if params_dir is not None else default_params_dir()
    if not folder.is_dir():
        raise GanavError(f"parameter folder {folder} not found")
    robot_value = resolve_robot(robot, folder)
    scenario = (sim or "").strip()
    if scenario and scenario not in SCENARIOS:
        raise GanavError(f"unknown scenario {scenario!r}; choose one of {', '.join(SCENARIOS)}")
    seed_value = _seed(seed)
    ns = normalize_namespace(namespace)
    extra = []
    for given in params_files:
        path = Path(given).expanduser()
        if not path.is_file():
            raise GanavError(f"parameter file {path} not found")
        extra.append(path.resolve())
    overrides = dict(overrides or {})
    unknown = sorted(set(overrides) - set(ALL_NODES))
    if unknown:
        raise GanavError(f"overrides for unknown node {unknown[0]!r}; nodes: {', '.join(ALL_NODES)}")
    sim_time = bool(scenario) if use_sim_time is None else bool(use_sim_time)

    nodes = []
    for name in (*CORE_NODES, *((SIM_NODE,) if scenario else ())):
        files = []
        shipped = NODE_PARAMS_FILES[name]
        if shipped is not None:
            path = folder / shipped
            if not path.is_file():
                raise GanavError(f"parameter file {path} of {name} not found")
            files.append(path)
        params: dict[str, Any] = {}
        if name in ROBOT_PARAMETER:
            params[ROBOT_PARAMETER[name]] = robot_value
        if name == SIM_NODE:
            params.update(scenario=scenario, seed=seed_value)
        if sim_time or use_sim_time is not None:
            params["use_sim_time"] = sim_time
        params.update(overrides.get(name, {}))
        nodes.append(NodeDescription(name, ns, tuple(files + extra), params))
    return nodes


def parse_switch(text: str, what: str) -> bool | None:
    """A launch argument's true/false ('' = unset)."""
    value = str(text).strip().lower()
    if value == "":
        return None
    if value in _TRUE:
        return True
    if value in _FALSE:
        return False
    raise GanavError(f"{what} {text!r} is neither true nor false")


def split_params_files(text: str) -> list[str]:
    """The launch file's `params_file`: comma-separated paths (spaces round each are dropped)."""
    return [part.strip() for part in str(text).split(",") if part.strip()]


def nodes_from_launch_arguments(values: Mapping[str, str], params_dir: str | Path | None = None,
                                ) -> list[NodeDescription]:
    """`stack_nodes` from the launch file's string arguments (LAUNCH_ARGUMENTS; missing ones take their default)."""
    given = {name: values.get(name, default) for name, default, _ in LAUNCH_ARGUMENTS}
    return stack_nodes(robot=given["robot"], namespace=given["namespace"], sim=given["sim"], seed=given["seed"],
                       use_sim_time=parse_switch(given["use_sim_time"], "use_sim_time"),
                       params_files=split_params_files(given["params_file"]), params_dir=params_dir)


def launch_processes(values: Mapping[str, str], folder: str | Path, params_dir: str | Path | None = None,
                     ) -> list[NodeDescription | ComposedDescription]:
    """What the launch file starts: `nodes_from_launch_arguments`, the core nodes composed into one
    process where `composed` is true (its node parameter file written into `folder`)."""
    nodes = nodes_from_launch_arguments(values, params_dir=params_dir)
    if parse_switch(values.get("composed", "false"), "composed"):
        return compose(nodes, folder)
    return list(nodes)
