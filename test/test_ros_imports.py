"""rclpy and every message type the stack uses import and serialise (the ROS wheels work)."""
import pytest

rclpy = pytest.importorskip("rclpy")

from ganav_ros.check import MESSAGE_TYPES, check_ros  # noqa: E402


def test_every_stack_message_type_round_trips_and_a_node_starts():
    dds, *lines = check_ros("ganav_test_check")
    assert dds.startswith("DDS: domain ") and "discovery range LOCALHOST" in dds
    assert len(lines) == len(MESSAGE_TYPES) + 1
    assert all(line.startswith("ok ") for line in lines)
    assert {"Image", "CompressedImage", "CameraInfo", "PointCloud2", "OccupancyGrid", "Path", "Odometry",
            "PoseStamped", "Twist", "TwistStamped", "DiagnosticArray", "Empty"} <= {t for _, t in MESSAGE_TYPES}


def test_dds_is_localhost_only():
    import os

    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert os.environ["ROS_DOMAIN_ID"]
