"""sim_node over real DDS: the bag's topics on simulated time, driven by /cmd_vel (TwistStamped, as the
jackal profile says), stopping without it."""
import math
import time

import numpy as np
import pytest

pytest.importorskip("rclpy")

from ros_helpers import Peer, node_process, unique_domain, wait_for

from ganav_core.robots import load_robot
from ganav_core.sim.camera import camera_intrinsics


def test_sim_node_publishes_on_sim_time_and_follows_cmd_vel():
    domain = unique_domain()
    params = {"time_mode": "sim", "sync_topic": "", "camera_width": 160, "camera_height": 120,
              "lidar_azimuth_step": 2.0, "cmd_timeout": 0.3}
    with node_process("ganav_ros.sim_node", params, domain) as proc, Peer(domain) as peer:
        from geometry_msgs.msg import TwistStamped
        from nav_msgs.msg import Odometry
        from rclpy.qos import qos_profile_sensor_data
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import CameraInfo, Image, PointCloud2

        got = {"image": [], "info": [], "points": [], "odom": [], "clock": [], "gt": []}
        sub = peer.node.create_subscription
        sub(Image, "/camera/image_raw", got["image"].append, qos_profile_sensor_data)
        sub(CameraInfo, "/camera/camera_info", got["info"].append, qos_profile_sensor_data)
        sub(PointCloud2, "/lidar/points", got["points"].append, qos_profile_sensor_data)
        sub(Odometry, "/odom", got["odom"].append, 100)
        sub(Clock, "/clock", got["clock"].append, 100)
        sub(Image, "/ganav/groups_gt", got["gt"].append, 10)
        pub = peer.node.create_publisher(TwistStamped, "/cmd_vel", 10)  # as a Clearpath Jazzy base takes it
        assert wait_for(lambda: len(got["odom"]) > 5, 30), proc.poll()
        clock = lambda: got["clock"][-1].clock.sec + got["clock"][-1].clock.nanosec * 1e-9  # noqa: E731
        t_start = clock()
        cmd = TwistStamped()
        cmd.header.frame_id = "base_link"
        cmd.twist.linear.x = 0.5
        while clock() - t_start < 2.0:  # drive 2 s of simulated time
            pub.publish(cmd)
            time.sleep(0.02)
        moving = got["odom"][-1].twist.twist.linear.x
        x_moved = got["odom"][-1].pose.pose.position
        t_stop = clock()
        assert wait_for(lambda: clock() - t_stop > 1.5, 30)  # no more commands
        stopped = got["odom"][-1].twist.twist.linear.x
    assert moving == pytest.approx(0.5, abs=0.05) and abs(stopped) < 1e-6
    first = got["odom"][0].pose.pose.position
    travelled = math.hypot(x_moved.x - first.x, x_moved.y - first.y)
    assert 0.6 < travelled < 1.2  # ~0.5 m/s for ~2 s of sim time
    image, info = got["image"][-1], got["info"][-1]
    assert (image.width, image.height, image.encoding) == (160, 120, "rgb8")
    expected_k = camera_intrinsics(load_robot("jackal").camera.__class__(width=160, height=120)).K
    assert np.allclose(np.asarray(info.k).reshape(3, 3), expected_k)
    assert got["points"] and got["points"][-1].width > 100 and got["gt"][-1].encoding == "mono8"
    stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in got["image"]])
    steps = np.diff(stamps)  # 10 Hz in simulated time (best effort may lose a frame under load)
    assert np.all(steps % 100_000_000 == 0) and np.median(steps) == 100_000_000
