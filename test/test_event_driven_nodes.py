"""The event-driven pipeline over localhost DDS: costmap_node publishes right after a mask (its
timer set to 0.2 Hz), and planner_node replans at once when a costmap blocks its path (its replan
period 1 s), so neither waits for a timer."""
import time

import numpy as np
import pytest

pytest.importorskip("rclpy")

from ros_helpers import Peer, node_process, unique_domain, wait_for, wait_for_line
from test_costmap_node import _cloud, _ground_ring, _listen, _mask, _odom
from test_planner_node import FIELD_ORIGIN, RES, Harness, NodeProcess, field


def test_a_mask_is_published_at_once_not_at_the_costmap_timer():
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import Image, PointCloud2

    domain = unique_domain()
    params = {"camera_info_topic": "", "diagnostics_rate": 5.0, "publish_rate": 0.2}  # a timer every 5 s
    with node_process("ganav_ros.costmap_node", params, domain) as proc, Peer(domain) as peer:
        wait_for_line(proc, "ready:")
        grids, _ = _listen(peer)
        odom = peer.node.create_publisher(Odometry, "/odom", 50)
        cloud = peer.node.create_publisher(PointCloud2, "/lidar/points", 10)
        mask = peer.node.create_publisher(Image, "/ganav/groups", 10)
        assert wait_for(lambda: min(p.get_subscription_count() for p in (odom, cloud, mask)) > 0, 10)
        time.sleep(6.0)  # past the first timer tick: the timer's phase no longer helps
        t = 100.0
        for i in range(6):
            odom.publish(_odom(t + 0.02 * i, 0.0))
            time.sleep(0.02)
        cloud.publish(_cloud(t + 0.03, _ground_ring()))  # a scan alone waits for the timer
        time.sleep(0.3)
        count = len(grids)
        sent = time.monotonic()
        mask.publish(_mask(t + 0.04))
        assert wait_for(lambda: len(grids) > count, 2.0), "no costmap within 2 s of the mask"
        delay = time.monotonic() - sent
        assert delay < 1.0, f"the costmap came {delay:.2f} s after the mask: it waited for the timer"
        known = (np.frombuffer(bytes(grids[-1].data), np.int8) >= 0).sum()
        assert known > 500  # the mask's ground went in
        assert proc.poll() is None


def test_a_costmap_that_blocks_the_path_is_replanned_at_once():
    domain = unique_domain()
    h = Harness(domain)
    h.truth = np.zeros_like(field())  # open ground: the first path runs straight to the goal
    node = NodeProcess(domain, "replan_rate:=1.0", "stamped_cmd_vel:=false", "planner.controller.cruise_speed:=0.2")
    try:
        assert h.run(30.0, until=lambda: node.saw("ready:")), node.output()
        for _ in range(20):  # until the node's goal subscription is matched (a re-sent goal is ignored)
            h.send_goal(6.0, 0.0)
            if h.run(0.5, until=lambda: len(h.paths) >= 2):
                break
        assert len(h.paths) >= 2, node.output()
        first = np.asarray([(p.pose.position.x, p.pose.position.y) for p in h.paths[-1][1].poses])
        assert np.abs(first[:, 1]).max() < 0.3  # straight
        # Just after a periodic replan, a wall appears across the path (the field's 2.5 m wall at x = 3).
        count = len(h.paths)
        assert h.run(3.0, until=lambda: len(h.paths) > count)
        periodic = h.paths[-1][0]
        h.truth = field()
        count = len(h.paths)
        assert h.run(2.0, until=lambda: len(h.paths) > count)
        arrival, msg = h.paths[-1]
        around = np.asarray([(p.pose.position.x, p.pose.position.y) for p in msg.poses])
        assert arrival - periodic < 0.7, f"the new path came {arrival - periodic:.2f} s after the last " \
                                         "periodic one: it waited for the 1 s replan period"
        assert np.abs(around[:, 1]).max() > 1.2  # around the wall (it spans y = -1.25..1.25 m)
        cols = ((around[:, 0] - FIELD_ORIGIN) / RES).astype(int)
        rows = ((around[:, 1] - FIELD_ORIGIN) / RES).astype(int)
        assert (h.truth[rows, cols] < 100).all()
    finally:
        h.close()
        output = node.stop()
    assert node.returncode == 0, output
