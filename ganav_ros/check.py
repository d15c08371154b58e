"""`python -m ganav_ros.check`: rclpy and every message type the stack uses import and work.

Each type is built, serialised and deserialised through its C type support (what publishing needs),
and a node is created and destroyed in its own context, with the user's DDS settings (LOCALHOST
discovery where the range is unset).
"""
from __future__ import annotations

import importlib
import sys

from .dds import prepare_node_environment

# (module, type) for every message the stack publishes or subscribes.
MESSAGE_TYPES = [
    ("sensor_msgs.msg", "Image"),
    ("sensor_msgs.msg", "CompressedImage"),
    ("sensor_msgs.msg", "CameraInfo"),
    ("sensor_msgs.msg", "PointCloud2"),
    ("nav_msgs.msg", "OccupancyGrid"),
    ("nav_msgs.msg", "Path"),
    ("nav_msgs.msg", "Odometry"),
    ("geometry_msgs.msg", "PoseStamped"),
    ("geometry_msgs.msg", "Twist"),
    ("geometry_msgs.msg", "TwistStamped"),
    ("diagnostic_msgs.msg", "DiagnosticArray"),
    ("rosgraph_msgs.msg", "Clock"),
    ("std_msgs.msg", "Empty"),
]


def check_ros(node_name: str = "ganav_ros_check") -> list[str]:
    """The DDS settings line, then one line per checked item; raises on the first failure."""
    settings = prepare_node_environment()
    import rclpy
    from rclpy.serialization import deserialize_message, serialize_message

    lines = [settings.describe()]
    for module_name, type_name in MESSAGE_TYPES:
        msg_type = getattr(importlib.import_module(module_name), type_name)
        msg = msg_type()
        if hasattr(msg, "header"):
            msg.header.frame_id = "ganav_check"
        data = serialize_message(msg)
        back = deserialize_message(data, msg_type)
        if back != msg:
            raise RuntimeError(f"{module_name}/{type_name}: serialisation round trip changed the message")
        lines.append(f"ok {module_name.split('.')[0]}/{type_name} ({len(data)} bytes serialised)")
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node(node_name, context=context)
        lines.append(f"ok rclpy node {node.get_fully_qualified_name()} on ROS_DOMAIN_ID "
                     f"{context.get_domain_id()}")
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
    return lines


def main() -> int:
    try:
        for line in check_ros():
            print(line)
    except ImportError as exc:
        print(f"ganav_ros check: error: {exc} (install the ROS wheels: pip install -e '.[ros]')", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
