"""The whole stack under a namespace: every topic moves with it, /diagnostics and /clock stay global.

`ganav-ros launch --namespace robot1 --sim walkway` as the demo runs it (small JPEG frames so a
2-core machine keeps up), with a test peer in the root namespace that listens under /robot1.
"""
import time

import pytest

pytest.importorskip("rclpy")

from ros_helpers import Peer, unique_domain, wait_for

from ganav_core.inference import FAST_INPUT_SIZE
from ganav_ros.launcher import Stack, stack_spec

GLOBAL_TOPICS = {"/diagnostics", "/clock", "/rosout", "/parameter_events"}


def test_the_stack_under_a_namespace_drives_on_namespaced_topics_only():
    from geometry_msgs.msg import TwistStamped
    from nav_msgs.msg import OccupancyGrid
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Image

    domain = unique_domain()
    height, width = FAST_INPUT_SIZE
    overrides = {"sim_node": {"camera_width": width, "camera_height": height, "compressed": True,
                              "lidar_azimuth_step": 1.0, "goal_route_fraction": 0.2},
                 "segmentation_node": {"compressed": True, "input_size": list(FAST_INPUT_SIZE)}}
    lines = []
    stack = Stack(stack_spec("jackal", "walkway", 1, namespace="robot1", overrides=overrides),
                  echo=lines.append, domain_id=domain)
    got = {"cmd": [], "costmap": [], "groups": []}
    with Peer(domain) as peer:
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        peer.node.create_subscription(TwistStamped, "/robot1/cmd_vel", got["cmd"].append, 10)
        peer.node.create_subscription(OccupancyGrid, "/robot1/ganav/costmap", got["costmap"].append, latched)
        peer.node.create_subscription(Image, "/robot1/ganav/groups", got["groups"].append, 10)
        stack.start()
        try:
            moving = lambda: any(abs(m.twist.linear.x) > 0.05 for m in got["cmd"])  # noqa: E731
            ok = False
            deadline = time.monotonic() + 150
            while time.monotonic() < deadline and not ok:
                dead, _ = stack.run(until=moving, timeout=1.0)
                assert dead is None, "\n".join(lines[-30:])
                ok = moving()
            assert ok, "no motion command on /robot1/cmd_vel:\n" + "\n".join(lines[-30:])
            assert wait_for(lambda: got["costmap"] and got["groups"], 10)
            topics = {name for name, _ in peer.node.get_topic_names_and_types()}
        finally:
            stack.stop()
    outside = sorted(t for t in topics - GLOBAL_TOPICS if not t.startswith("/robot1/"))
    assert outside == [], outside
    assert {"/robot1/camera/image_raw/compressed", "/robot1/lidar/points", "/robot1/odom", "/robot1/goal_pose",
            "/robot1/ganav/groups", "/robot1/ganav/costmap", "/robot1/ganav/path", "/robot1/cmd_vel"} <= topics
    assert {m.header.frame_id for m in got["cmd"]} == {"base_link"}  # TwistStamped as a Clearpath base takes it
    assert got["costmap"][-1].header.frame_id == "odom"
