"""OccupancyGrid, Odometry and PoseStamped conversions, with rclpy messages and hand-made cases."""
import math

import numpy as np
import pytest

pytest.importorskip("rclpy")
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid, Odometry, Path
from rclpy.serialization import deserialize_message, serialize_message

from ganav_core.grid import CostGrid
from ganav_ros.conversions import BadMessage
from ganav_ros.nav_conversions import (
    cost_grid_to_occupancy_grid,
    occupancy_grid_to_cost_grid,
    odometry_to_state,
    path_to_msg,
    path_yaws,
    pose_stamped_to_pose,
    quaternion_from_yaw,
    yaw_from_quaternion,
)


def test_cost_grid_round_trips_through_a_serialised_occupancy_grid():
    data = np.arange(-1, 101, dtype=np.int8)[np.random.default_rng(0).integers(0, 102, (5, 7))]
    grid = CostGrid(data, 0.1, -3.5, 2.25, "odom", 1_700_000_000_123_456_789)
    msg = deserialize_message(serialize_message(cost_grid_to_occupancy_grid(grid)), OccupancyGrid)
    assert (msg.info.width, msg.info.height) == (7, 5)
    assert list(msg.data[:7]) == data[0].tolist()  # row-major from the origin cell
    back = occupancy_grid_to_cost_grid(msg)
    assert np.array_equal(back.data, data) and back.stamp_ns == grid.stamp_ns
    assert back.resolution == pytest.approx(0.1)  # float32 in the message
    assert (back.origin_x, back.origin_y, back.frame) == (-3.5, 2.25, "odom")


def test_bad_grids_are_named():
    msg = cost_grid_to_occupancy_grid(CostGrid(np.zeros((2, 2), np.int8), 0.5, 0, 0))
    msg.info.width = 3
    with pytest.raises(BadMessage, match="truncated"):
        occupancy_grid_to_cost_grid(msg)
    msg.info.width, msg.info.origin.orientation.z = 2, 0.3
    with pytest.raises(BadMessage, match="rotated"):
        occupancy_grid_to_cost_grid(msg)


def test_odometry_and_goal_poses():
    odom = Odometry()
    odom.header.frame_id = "odom"
    odom.header.stamp.sec, odom.header.stamp.nanosec = 12, 500_000_000
    odom.pose.pose.position.x, odom.pose.pose.position.y = 1.0, -2.0
    qx, qy, qz, qw = quaternion_from_yaw(2.5)
    o = odom.pose.pose.orientation
    o.x, o.y, o.z, o.w = qx, qy, qz, qw
    odom.twist.twist.linear.x, odom.twist.twist.angular.z = 0.4, -0.2
    state = odometry_to_state(odom)
    assert math.isclose(state.pose.yaw, 2.5) and state.pose.stamp == 12.5
    assert (state.linear, state.angular, state.pose.x, state.pose.y) == (0.4, -0.2, 1.0, -2.0)
    odom.pose.pose.position.x = float("nan")
    with pytest.raises(BadMessage, match="nan"):
        odometry_to_state(odom)
    goal = PoseStamped()
    goal.pose.orientation.w = 1.0
    goal.pose.position.x = 3.0
    assert pose_stamped_to_pose(goal).x == 3.0 and pose_stamped_to_pose(goal).yaw == 0.0


def test_path_poses_face_along_the_path_with_hand_computed_quaternions():
    # East, then north-east, then west: yaw 0, pi/4, pi; the last point keeps the heading it arrived with.
    points = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 1.0], [0.0, 1.0]])
    stamp = Time(sec=12, nanosec=345)
    msg = deserialize_message(serialize_message(path_to_msg(points, "odom", stamp)), Path)
    assert msg.header.frame_id == "odom" and (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 345)
    assert len(msg.poses) == 4
    s8, c8 = math.sin(math.pi / 8), math.cos(math.pi / 8)  # half of 45 degrees
    expected = [(0.0, 0.0, 0.0, 1.0), (0.0, 0.0, s8, c8), (0.0, 0.0, 1.0, 0.0), (0.0, 0.0, 1.0, 0.0)]
    for pose, (x, y), q in zip(msg.poses, points, expected):
        o = pose.pose.orientation
        assert (o.x, o.y, o.z, o.w) == pytest.approx(q, abs=1e-12)
        assert (pose.pose.position.x, pose.pose.position.y, pose.pose.position.z) == (x, y, 0.0)
        assert pose.header.frame_id == "odom" and pose.header.stamp.sec == 12
    assert yaw_from_quaternion(msg.poses[2].pose.orientation) == pytest.approx(math.pi)


def test_path_yaws_match_quaternion_from_yaw_and_short_paths():
    points = np.array([[0.0, 0.0], [0.0, -2.0], [-1.0, -3.0]])  # south, then south-west
    assert path_yaws(points) == pytest.approx([-math.pi / 2, -3 * math.pi / 4, -3 * math.pi / 4])
    msg = path_to_msg(points, "map", Time())
    for pose, yaw in zip(msg.poses, path_yaws(points)):
        o = pose.pose.orientation
        assert (o.x, o.y, o.z, o.w) == pytest.approx(quaternion_from_yaw(yaw))
    single = path_to_msg(np.array([[1.5, -2.5]]), "odom", Time())
    assert len(single.poses) == 1 and single.poses[0].pose.orientation.w == 1.0  # one point faces +x
    empty = path_to_msg(np.zeros((0, 2)), "odom", Time(sec=3))
    assert empty.poses == [] and empty.header.frame_id == "odom" and empty.header.stamp.sec == 3
