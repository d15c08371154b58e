"""nav_msgs / geometry_msgs <-> the core's types (CostGrid, poses), for rclpy and rosbags messages."""
from __future__ import annotations

import array
import math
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
    data = msg.data.astype(np.int8) if isinstance(msg.data, np.ndarray) else np.frombuffer(memoryview(msg.data), np.int8)
    if data.size != rows * cols:
        raise BadMessage("truncated", f"{data.size} cells of data for a {cols}x{rows} grid")
    q = info.origin.orientation
    if abs(q.x) > 1e-6 or abs(q.y) > 1e-6 or abs(q.z) > 1e-6:
        raise BadMessage("rotated", "grid origins with a rotation are not supported")
    stamp = msg.header.stamp
    return CostGrid(data.reshape(rows, cols).copy(), float(info.resolution), float(info.origin.position.x),
                    float(info.origin.position.y), msg.header.frame_id,
                    int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec))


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
