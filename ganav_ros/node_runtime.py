"""Starting and stopping a node: the user's DDS settings (logged), one-line errors, clean Ctrl-C."""
from __future__ import annotations

import sys

from ganav_core.errors import GanavError

from .dds import prepare_node_environment


def run_node(name: str, node_class, args=None) -> int:
    """rclpy.init, build the node (a GanavError stops it with one line, exit 2), spin until shutdown."""
    settings = prepare_node_environment()
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    try:
        rclpy.init(args=args if args is not None else sys.argv)
    except Exception as exc:  # unparsable --ros-args: one line, not a traceback
        print(f"{name}: error: bad command line ({str(exc).splitlines()[0][:200]})", file=sys.stderr)
        return 2
    node = None
    try:
        rclpy.logging.get_logger(name).info(settings.describe())  # before the node's own start-up lines
        try:
            node = node_class()
        except GanavError as exc:
            print(f"{name}: error: {exc}", file=sys.stderr)
            return 2
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0
