"""ganav_stack: segmentation_node, costmap_node and planner_node composed in one process.

The same three nodes, names, topics, parameters and diagnostics as one process per node, in one
interpreter and one DDS participant: about 30 % less memory than three processes (docs/robot.md);
masks and costmaps pass inside the process, though on a busy CPU a frame reaches /cmd_vel no
sooner. Python nodes cannot be ROS 2 components, so this is their counterpart of a component
container. Each node keeps an executor and a thread of its own, so its callbacks run one at a time
as in a process of its own, and a slow inference holds neither the costmap nor the planner back.

Parameters come as for separate processes: parameter files keyed by node name (the shipped
params/*.yaml are), `-r __ns:=/robot1` for a namespace, and each node's own parameters in the file
`--node-params FILE` names ({node: {parameter: value}}, written by `ganav_ros.stack.compose`),
since a bare `-p` would reach all three.
"""
from __future__ import annotations

import sys
import threading
import traceback

from ganav_core.errors import GanavError

from .dds import prepare_node_environment
from .stack import COMPOSED_NAME, read_node_params


def _node_classes():
    from .costmap_node import CostmapNode
    from .planner_node import PlannerNode
    from .segmentation_node import SegmentationNode

    # Downstream first: the planner and the costmap listen before the first mask is published.
    return (("planner_node", PlannerNode), ("costmap_node", CostmapNode), ("segmentation_node", SegmentationNode))


def _overrides(name: str, values: dict):
    """rclpy Parameters of one node's entry in the node parameter file; GanavError for a value ROS cannot hold."""
    from rclpy.parameter import Parameter

    out = []
    for key, value in values.items():
        try:
            out.append(Parameter(key, value=value))
        except (TypeError, ValueError, AttributeError) as exc:
            raise GanavError(f"{name}.{key}: {value!r} is not a ROS parameter value ({exc})") from None
    return out


def main(args=None) -> int:
    """rclpy.init, build the three nodes (a GanavError stops all with one line, exit 2), spin until
    shutdown; a node whose callback raises stops the whole process (exit 1), as its own process would."""
    settings = prepare_node_environment()
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    argv = list(args if args is not None else sys.argv)
    try:
        rclpy.init(args=argv)
    except Exception as exc:  # unparsable --ros-args: one line, not a traceback
        print(f"{COMPOSED_NAME}: error: bad command line ({str(exc).splitlines()[0][:200]})", file=sys.stderr)
        return 2
    nodes = []
    threads = []
    failed: list[str] = []

    def spin(node) -> None:
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        try:
            executor.spin()
        except ExternalShutdownException:
            pass
        except Exception:  # the node's own process would die here: so does the stack, loudly
            failed.append(node.get_name())
            traceback.print_exc()
            if rclpy.ok():
                rclpy.shutdown()
        finally:
            executor.shutdown(timeout_sec=1.0)

    try:
        own = rclpy.utilities.remove_ros_args(argv)[1:]
        if "--node-params" in own and own.index("--node-params") + 1 >= len(own):
            raise GanavError("--node-params needs a file")
        node_params = read_node_params(own[own.index("--node-params") + 1]) if "--node-params" in own else {}
        rclpy.logging.get_logger(COMPOSED_NAME).info(settings.describe())
        for name, node_class in _node_classes():
            try:
                nodes.append(node_class(parameter_overrides=_overrides(name, node_params.get(name, {}))))
            except GanavError as exc:
                raise GanavError(f"{name}: {exc}") from None
        # One executor (and thread) per node; the first node's spins here, in the main thread.
        for node in nodes[1:]:
            thread = threading.Thread(target=spin, args=(node,), name=node.get_name(), daemon=True)
            thread.start()
            threads.append(thread)
        spin(nodes[0])
    except GanavError as exc:
        print(f"{COMPOSED_NAME}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        pass
    finally:
        if rclpy.ok():
            rclpy.shutdown()
        for thread in threads:
            thread.join(timeout=5.0)
        for node in reversed(nodes):
            node.destroy_node()
    if failed:
        print(f"{COMPOSED_NAME}: error: {failed[0]} failed (traceback above); the stack stopped", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
