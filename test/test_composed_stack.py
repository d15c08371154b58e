"""ganav_stack: the segmentation, costmap and planner nodes in one process (`ganav-ros launch --composed`).

What it must keep from one process per node: the node names, the topics under a namespace, each
node's own parameters (a `-p` would reach all three, so they travel in a node parameter file), a
bad parameter as one line; and the closed loop must drive.
"""
from __future__ import annotations

import subprocess
import sys
import tempfile
import time

import pytest
import yaml

from ganav_core.errors import GanavError
from ganav_core.inference import FAST_INPUT_SIZE
from ganav_ros.stack import CORE_NODES, ComposedDescription, compose, read_node_params, stack_nodes


def test_compose_keeps_every_file_once_in_order_and_each_nodes_parameters_apart(tmp_path):
    extra = tmp_path / "mine.yaml"
    extra.write_text("/**:\n  ros__parameters: {}\n")
    nodes = stack_nodes(robot="husky", namespace="robot1", sim="trail", seed=3, params_files=[extra],
                        overrides={"segmentation_node": {"input_size": [240, 320], "checkpoint": None}})
    composed, sim = compose(nodes, tmp_path)
    assert isinstance(composed, ComposedDescription) and sim.name == "sim_node" and sim == nodes[3]
    assert [n.name for n in composed.nodes] == list(CORE_NODES)
    shipped = [n.params_files[0] for n in nodes[:3]]
    assert composed.params_files == (*shipped, extra.resolve())  # the shared file once, after the shipped ones
    assert read_node_params(composed.node_params_file) == {
        "segmentation_node": {"input_size": [240, 320], "checkpoint": "", "use_sim_time": True},
        "costmap_node": {"costmap.robot": "husky", "use_sim_time": True},
        "planner_node": {"robot": "husky", "use_sim_time": True}}
    words = composed.command()
    assert words[1:4] == ["-u", "-m", "ganav_ros.composed"]
    assert words[4:6] == ["--node-params", str(composed.node_params_file)]
    ros = words[words.index("--ros-args"):]
    assert "-p" not in ros and "__node:=" not in " ".join(ros)  # either would reach all three nodes
    assert ros[1:3] == ["-r", "__ns:=/robot1"]


def test_a_node_parameter_file_for_an_unknown_node_is_one_line(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text(yaml.safe_dump({"segmentation_node": {}, "costmap": {"x": 1}}))
    with pytest.raises(GanavError, match="unknown node 'costmap'"):
        read_node_params(path)
    path.write_text("[1, 2]")
    with pytest.raises(GanavError, match="expected"):
        read_node_params(path)


def test_a_bad_parameter_stops_the_composed_stack_with_one_line(tmp_path):
    pytest.importorskip("rclpy")
    from ros_helpers import ros_env, unique_domain

    composed, = compose(stack_nodes(overrides={"segmentation_node": {"backend": "tensorrt"}}), tmp_path)
    done = subprocess.run(composed.command(sys.executable), env=ros_env(unique_domain()), capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 2, done.stdout + done.stderr
    assert done.stderr.strip().splitlines()[-1] == (
        "ganav_stack: error: segmentation_node: segmentation_node.backend: 'tensorrt' is not allowed; "
        "use one of 'torch', 'onnxruntime'")


def test_the_composed_stack_drives_with_each_node_on_its_own_parameters():
    pytest.importorskip("rclpy")
    from geometry_msgs.msg import TwistStamped
    from nav_msgs.msg import OccupancyGrid
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from ros_helpers import Peer, unique_domain, wait_for

    from ganav_ros.launcher import Stack, stack_spec

    domain = unique_domain()
    height, width = FAST_INPUT_SIZE
    overrides = {"sim_node": {"camera_width": width, "camera_height": height, "compressed": True,
                              "lidar_azimuth_step": 1.0, "goal_route_fraction": 0.2},
                 "segmentation_node": {"compressed": True, "input_size": list(FAST_INPUT_SIZE)},
                 "planner_node": {"diagnostics_rate": 4.0}}
    lines: list[str] = []
    with Peer(domain) as peer, tempfile.TemporaryDirectory() as folder:
        specs = compose(stack_spec("husky", "walkway", 1, namespace="robot1", overrides=overrides), folder)
        assert [s.name for s in specs] == ["ganav_stack", "sim_node"]
        stack = Stack(specs, echo=lines.append, domain_id=domain)
        cmds, grids = [], []
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        peer.node.create_subscription(TwistStamped, "/robot1/cmd_vel", cmds.append, 10)
        peer.node.create_subscription(OccupancyGrid, "/robot1/ganav/costmap", grids.append, latched)
        stack.start()
        try:
            moving = lambda: any(abs(m.twist.linear.x) > 0.05 for m in cmds)  # noqa: E731
            deadline = time.monotonic() + 150
            while time.monotonic() < deadline and not moving():
                dead, _ = stack.run(until=moving, timeout=1.0)
                assert dead is None, "\n".join(lines[-30:])
            assert moving(), "no motion command on /robot1/cmd_vel:\n" + "\n".join(lines[-30:])
            assert wait_for(lambda: grids, 10)
            names = set(peer.node.get_node_names_and_namespaces())
        finally:
            stack.stop()
    assert {(name, "/robot1") for name in CORE_NODES} <= names
    ready = [line for line in lines if line.startswith("[ganav_stack]") and "ready:" in line]
    assert len(ready) == 3, "\n".join(lines)
    by_node = {node: next(line for line in ready if f"[robot1.{node}]" in line) for node in CORE_NODES}
    assert f"at {height}x{width}" in by_node["segmentation_node"]  # its own input_size, not the file's default
    assert "husky" in by_node["costmap_node"] and "husky" in by_node["planner_node"]
    assert not [line for line in lines if "unknown parameter" in line], "\n".join(lines)


CRASHING = '''
import sys
from rclpy.node import Node
import ganav_ros.composed as composed


class Quiet(Node):
    def __init__(self, parameter_overrides=None):
        super().__init__("quiet", parameter_overrides=parameter_overrides)


class Crashing(Node):
    def __init__(self, parameter_overrides=None):
        super().__init__("crashing", parameter_overrides=parameter_overrides)
        self.create_timer(0.2, self.fail)

    def fail(self):
        raise RuntimeError("raised in a callback")


nodes = {"quiet": Quiet, "crashing": Crashing}
composed._node_classes = lambda: tuple((name, nodes[name]) for name in sys.argv[1:3])
sys.exit(composed.main(["ganav_stack"]))
'''


@pytest.mark.parametrize("order", [("quiet", "crashing"), ("crashing", "quiet")])
def test_a_callback_that_raises_stops_every_node_with_status_1(order):
    """As one process per node would die: the traceback, one line naming the node, status 1 (the
    first node spins in the main thread, the others in threads of their own; either may fail)."""
    pytest.importorskip("rclpy")
    from ros_helpers import ros_env, unique_domain

    done = subprocess.run([sys.executable, "-c", CRASHING, *order], env=ros_env(unique_domain()),
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 1, done.stdout + done.stderr
    assert "RuntimeError: raised in a callback" in done.stderr
    last = done.stderr.strip().splitlines()[-1]
    assert last == "ganav_stack: error: crashing failed (traceback above); the stack stopped"
