"""nav_msgs / geometry_msgs <-> the core's types (CostGrid, poses, paths), for rclpy and rosbags messages,
and the velocity-command type check (which command type each cmd_vel subscriber takes)."""
from __future__ import annotations

import array
import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from ganav_core.grid import CostGrid

from .conversions import BadMessage, stamp_to_seconds


def yaw_from_quaternion(q) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def quaternion_from_yaw(yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation about z."""
    return 0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)


@dataclass(frozen=True)
class PlanarPose:
    """A pose in the plane plus its stamp, as the navigation core uses it."""

    x: float
    y: float
    yaw: float
    stamp: float  # seconds
    frame: str = "odom"


@dataclass(frozen=True)
class OdometryState:
    pose: PlanarPose
    z: float
    linear: float  # m/s forward, base_link
    angular: float  # rad/s about z


def odometry_to_state(msg) -> OdometryState:
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    values = (p.x, p.y, p.z, q.x, q.y, q.z, q.w, msg.twist.twist.linear.x, msg.twist.twist.angular.z)
    if not all(math.isfinite(v) for v in values):
        raise BadMessage("nan", "odometry with a non-finite pose or twist")
    if abs(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w - 1.0) > 1e-3:
        raise BadMessage("quaternion", "odometry orientation is not a unit quaternion")
    pose = PlanarPose(p.x, p.y, yaw_from_quaternion(q), stamp_to_seconds(msg.header.stamp), msg.header.frame_id)
    return OdometryState(pose, p.z, msg.twist.twist.linear.x, msg.twist.twist.angular.z)


def pose_stamped_to_pose(msg) -> PlanarPose:
    p, q = msg.pose.position, msg.pose.orientation
    if not all(math.isfinite(v) for v in (p.x, p.y, q.x, q.y, q.z, q.w)):
        raise BadMessage("nan", "pose with non-finite values")
    return PlanarPose(p.x, p.y, yaw_from_quaternion(q), stamp_to_seconds(msg.header.stamp), msg.header.frame_id)


def occupancy_grid_to_cost_grid(msg) -> CostGrid:
    """nav_msgs/OccupancyGrid -> CostGrid (an axis-aligned origin is required)."""
    info = msg.info
    rows, cols = int(info.height), int(info.width)
    if rows <= 0 or cols <= 0 or not info.resolution > 0:
        raise BadMessage("size", f"grid {cols}x{rows} at resolution {info.resolution}")
    if isinstance(msg.data, np.ndarray):
        data = msg.data.astype(np.int8)
    else:
        data = np.frombuffer(memoryview(msg.data), np.int8)
    if data.size != rows * cols:
        raise BadMessage("truncated", f"{data.size} cells of data for a {cols}x{rows} grid")
    q = info.origin.orientation
    if abs(q.x) > 1e-6 or abs(q.y) > 1e-6 or abs(q.z) > 1e-6:
        raise BadMessage("rotated", "grid origins with a rotation are not supported")
    stamp = msg.header.stamp
    return CostGrid(data.reshape(rows, cols).copy(), float(info.resolution), float(info.origin.position.x),
                    float(info.origin.position.y), msg.header.frame_id,
                    int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec))


def path_yaws(points: np.ndarray) -> np.ndarray:
    """Heading of each path point: along the segment that leaves it, the last point keeping the
    heading it arrived with (a single point faces +x)."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(points) < 2:
        return np.zeros(len(points))
    step = np.diff(points, axis=0)
    yaw = np.arctan2(step[:, 1], step[:, 0])
    return np.append(yaw, yaw[-1])


def path_to_msg(points, frame: str, stamp, msg=None):
    """(N, 2) path points in `frame` -> nav_msgs/Path, each pose facing along the path; `stamp` is a
    builtin_interfaces/Time (the node's clock) shared by the path and its poses."""
    from geometry_msgs.msg import PoseStamped

    if msg is None:
        from nav_msgs.msg import Path

        msg = Path()
    msg.header.frame_id = frame
    msg.header.stamp = stamp
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    half = path_yaws(points) / 2.0
    qz, qw = np.sin(half), np.cos(half)
    poses = []
    for (x, y), z, w in zip(points.tolist(), qz.tolist(), qw.tolist()):
        pose = PoseStamped()
        pose.header.frame_id, pose.header.stamp = frame, stamp
        pose.pose.position.x, pose.pose.position.y = x, y
        pose.pose.orientation.z, pose.pose.orientation.w = z, w
        poses.append(pose)
    msg.poses = poses
    return msg


TWIST_TYPE = "geometry_msgs/msg/Twist"
TWIST_STAMPED_TYPE = "geometry_msgs/msg/TwistStamped"


def command_type_name(stamped: bool) -> str:
    return TWIST_STAMPED_TYPE if stamped else TWIST_TYPE


def command_type_warnings(topic: str, published_type: str, subscribers: Iterable[tuple[str, str]]) -> list[str]:
    """One warning line per (node name, type name) subscriber of the command topic that takes
    another type than `published_type`: DDS never connects the two, so the robot would not move."""
    lines = []
    for node, subscribed_type in subscribers:
        if subscribed_type == published_type:
            continue
        if {subscribed_type, published_type} == {TWIST_TYPE, TWIST_STAMPED_TYPE}:
            fix = f"set stamped_cmd_vel: {'true' if subscribed_type == TWIST_STAMPED_TYPE else 'false'}"
        else:
            fix = "the two are never connected; remap cmd_vel_topic to a topic of this node's type"
        lines.append(f"{topic}: subscriber {node} takes {subscribed_type} but this node publishes "
                     f"{published_type}; {fix}")
    return lines


def cost_grid_to_occupancy_grid(grid: CostGrid, msg=None):
    """CostGrid -> nav_msgs/OccupancyGrid (data row-major from the origin cell)."""
    if msg is None:
        from nav_msgs.msg import OccupancyGrid

        msg = OccupancyGrid()
    msg.header.frame_id = grid.frame
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(grid.stamp_ns), 1_000_000_000)
    msg.info.resolution = float(grid.resolution)
    msg.info.height, msg.info.width = int(grid.shape[0]), int(grid.shape[1])
    msg.info.origin.position.x, msg.info.origin.position.y = float(grid.origin_x), float(grid.origin_y)
    msg.info.origin.orientation.w = 1.0
    msg.info.map_load_time = msg.header.stamp
    msg.data = array.array("b", np.ascontiguousarray(grid.data, dtype=np.int8).tobytes())
    return msg
