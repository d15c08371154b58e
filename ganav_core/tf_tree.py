"""A TF transform tree (no ROS): chaining, and the robot profile's mounts from a transform.

Edges are tf2's: `parent -> child` with the child frame's pose in the parent (`parent_T_child`,
from a geometry_msgs/TransformStamped: header.frame_id, child_frame_id, translation and rotation
quaternion). `lookup(target, source)` follows the path between the two frames through parents and
children alike and returns `target_T_source`, the transform taking points in `source` into
`target` (tf2's `lookup_transform(target, source)`).

The mount helpers turn a chained transform into the robot profile's `camera_mount` (from base ->
the camera's optical frame; the mount stores the camera body, x forward), `lidar_mount` and
`robot.base_height` (from base_footprint, REP-120); ganav_core.robot_file builds and writes whole
profiles from a tree.
"""
from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable

import numpy as np

from .errors import GanavError
from .frames import frame_name
from .geometry import BODY_FROM_OPTICAL, invert_rigid, rigid, rotation_from_quaternion
from .robots import CameraMount, LidarMount

DEFAULT_FOOTPRINT = "base_footprint"
# Below this cos(pitch) (pitch within ~1e-6 rad of +-90 deg) yaw and roll are not separable: the mount
# is written as a quaternion instead of angles.
_GIMBAL_COS = 1e-6


class TransformError(GanavError):
    """A frame the tree does not have, or two frames no chain of transforms connects."""


def transform_matrix(transform) -> np.ndarray:
    """4x4 of a geometry_msgs/Transform-like object (translation x y z, rotation quaternion x y z w)."""
    t, q = transform.translation, transform.rotation
    values = [float(v) for v in (t.x, t.y, t.z, q.x, q.y, q.z, q.w)]
    if not all(math.isfinite(v) for v in values):
        raise TransformError(f"transform {values} is not finite")
    return rigid(rotation_from_quaternion(*values[3:]), values[:3])


def quaternion_from_rotation(rotation) -> tuple[float, float, float, float]:
    """(x, y, z, w) with w >= 0 of a 3x3 rotation (Shepperd's method: the largest of the four first)."""
    r = np.asarray(rotation, np.float64)
    trace = r[0, 0] + r[1, 1] + r[2, 2]
    candidates = [trace, r[0, 0], r[1, 1], r[2, 2]]
    k = int(np.argmax(candidates))
    if k == 0:
        s = 2.0 * math.sqrt(max(1.0 + trace, 0.0))
        q = ((r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, 0.25 * s)
    elif k == 1:
        s = 2.0 * math.sqrt(max(1.0 + r[0, 0] - r[1, 1] - r[2, 2], 0.0))
        q = (0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s, (r[2, 1] - r[1, 2]) / s)
    elif k == 2:
        s = 2.0 * math.sqrt(max(1.0 + r[1, 1] - r[0, 0] - r[2, 2], 0.0))
        q = ((r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s, (r[0, 2] - r[2, 0]) / s)
    else:
        s = 2.0 * math.sqrt(max(1.0 + r[2, 2] - r[0, 0] - r[1, 1], 0.0))
        q = ((r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s, (r[1, 0] - r[0, 1]) / s)
    x, y, z, w = q
    if w < 0:
        x, y, z, w = -x, -y, -z, -w
    n = math.sqrt(x * x + y * y + z * z + w * w)
    return x / n, y / n, z / n, w / n


def rpy_from_rotation(rotation) -> tuple[float, float, float] | None:
    """(roll, pitch, yaw) in radians with rotation = Rz(yaw) Ry(pitch) Rx(roll), pitch in [-pi/2, pi/2];
    None within ~1e-6 rad of pitch +-90 deg, where yaw and roll are not separable."""
    r = np.asarray(rotation, np.float64)
    cos_pitch = math.hypot(r[0, 0], r[1, 0])
    if cos_pitch < _GIMBAL_COS:
        return None
    return math.atan2(r[2, 1], r[2, 2]), math.atan2(-r[2, 0], cos_pitch), math.atan2(r[1, 0], r[0, 0])


class TransformTree:
    """Frames joined by rigid transforms, each child with one parent (a newer edge for a child replaces
    the older one, as in tf2). `lookup` chains along the path between two frames."""

    def __init__(self, edges: Iterable[tuple[str, str, np.ndarray]] = ()) -> None:
        self._parent: dict[str, tuple[str, np.ndarray]] = {}  # child -> (parent, parent_T_child)
        for parent, child, matrix in edges:
            self.add(parent, child, matrix)

    @classmethod
    def from_messages(cls, transforms: Iterable) -> TransformTree:
        """From geometry_msgs/TransformStamped-like objects (rclpy or rosbags messages), in order."""
        tree = cls()
        for msg in transforms:
            tree.add_message(msg)
        return tree

    def add(self, parent: str, child: str, parent_T_child) -> None:
        parent, child = frame_name(parent), frame_name(child)
        if not parent or not child:
            raise TransformError(f"transform {parent or '(no frame)'!s} -> {child or '(no frame)'!s} "
                                 "needs both frame ids")
        if parent == child:
            raise TransformError(f"transform {parent} -> {child} joins a frame to itself")
        m = np.asarray(parent_T_child, np.float64)
        if m.shape != (4, 4) or not np.all(np.isfinite(m)):
            raise TransformError(f"transform {parent} -> {child} must be a finite 4x4 matrix")
        r = m[:3, :3]
        if np.abs(r @ r.T - np.eye(3)).max() > 1e-6 or np.linalg.det(r) < 0:
            raise TransformError(f"transform {parent} -> {child} is not a rotation and a translation")
        if self._reaches(parent, child):  # the child is already above the parent: a loop
            raise TransformError(f"transform {parent} -> {child} makes a loop ({child} is above {parent})")
        self._parent[child] = (parent, m.copy())

    def add_message(self, msg) -> None:
        """One geometry_msgs/TransformStamped-like object."""
        self.add(msg.header.frame_id, msg.child_frame_id, transform_matrix(msg.transform))

    def _reaches(self, frame: str, ancestor: str) -> bool:
        while frame in self._parent:
            frame = self._parent[frame][0]
            if frame == ancestor:
                return True
        return False

    @property
    def frames(self) -> set[str]:
        return set(self._parent) | {parent for parent, _ in self._parent.values()}

    def __contains__(self, frame: str) -> bool:
        return frame_name(frame) in self.frames

    def __len__(self) -> int:
        return len(self._parent)

    def parent(self, frame: str) -> str | None:
        edge = self._parent.get(frame_name(frame))
        return edge[0] if edge else None

    def root(self, frame: str) -> str:
        """The top of the frame's part of the tree (a frame with no parent)."""
        frame = frame_name(frame)
        while frame in self._parent:
            frame = self._parent[frame][0]
        return frame

    def edges(self) -> list[tuple[str, str, np.ndarray]]:
        return [(parent, child, m.copy()) for child, (parent, m) in self._parent.items()]

    def lookup(self, target: str, source: str) -> np.ndarray:
        """4x4 `target_T_source` along the path between the two frames (up to parents and down to
        children, inverting where the path runs against an edge); TransformError naming the missing
        frame or link."""
        target, source = frame_name(target), frame_name(source)
        frames = self.frames
        for name in (target, source):
            if name not in frames:
                raise TransformError(f"frame {name!r} is not in the transform tree ({self._describe(frames)})")
        if target == source:
            return np.eye(4)
        neighbours: dict[str, list[tuple[str, np.ndarray]]] = {}
        for child, (parent, m) in self._parent.items():
            neighbours.setdefault(child, []).append((parent, m))  # parent_T_child
            neighbours.setdefault(parent, []).append((child, None))  # child_T_parent: inverted when used
        # Breadth-first from the source, keeping each reached frame's `frame_T_source`.
        reached = {source: np.eye(4)}
        queue = deque([source])
        while queue:
            frame = queue.popleft()
            for other, up in neighbours.get(frame, ()):
                if other in reached:
                    continue
                other_T_frame = up if up is not None else invert_rigid(self._parent[other][1])
                reached[other] = other_T_frame @ reached[frame]
                if other == target:
                    return reached[other]
                queue.append(other)
        top_target, top_source = self.root(target), self.root(source)
        raise TransformError(
            f"no transform chain from {source!r} to {target!r}: {source!r} hangs under {top_source!r} and "
            f"{target!r} under {top_target!r}, and no transform joins the two; the missing link is one that "
            f"gives {top_source!r} a parent in {target!r}'s tree (or {top_target!r} one in {source!r}'s)")

    def _describe(self, frames: set[str]) -> str:
        if not frames:
            return "the tree is empty"
        names = sorted(frames)
        shown = ", ".join(names[:30]) + (f", ... ({len(names)} in all)" if len(names) > 30 else "")
        return f"it has {shown}"

    def optical_frames(self) -> list[str]:
        """Frames named like camera optical frames (REP-103's `_optical` suffix), for hints."""
        return sorted(f for f in self.frames if "optical" in f)


# -- mounts ----------------------------------------------------------------------------------------

def _angles_or_quaternion(rotation) -> tuple[tuple[float, float, float], tuple[float, ...] | None]:
    """((roll, pitch, yaw) in degrees, None), or ((0, 0, 0), quaternion) at pitch +-90 deg."""
    rpy = rpy_from_rotation(rotation)
    if rpy is None:
        return (0.0, 0.0, 0.0), quaternion_from_rotation(rotation)
    return tuple(math.degrees(a) for a in rpy), None


def camera_mount_from_transform(base_T_optical, frame: str) -> CameraMount:
    """The camera mount (the body, x forward) of the optical frame's pose in base_link:
    R_body = R_optical @ BODY_FROM_OPTICAL.T, the position unchanged."""
    m = np.asarray(base_T_optical, np.float64)
    body = m[:3, :3] @ BODY_FROM_OPTICAL.T
    (roll, pitch, yaw), quaternion = _angles_or_quaternion(body)
    x, y, z = (float(v) for v in m[:3, 3])
    return CameraMount(x=x, y=y, z=z, pitch_down_deg=pitch, yaw_deg=yaw, roll_deg=roll, quaternion=quaternion,
                       frame=frame_name(frame))


def lidar_mount_from_transform(base_T_lidar, frame: str) -> LidarMount:
    """The LiDAR mount of its frame's pose in base_link."""
    m = np.asarray(base_T_lidar, np.float64)
    (roll, pitch, yaw), quaternion = _angles_or_quaternion(m[:3, :3])
    x, y, z = (float(v) for v in m[:3, 3])
    return LidarMount(x=x, y=y, z=z, roll_deg=roll, pitch_deg=pitch, yaw_deg=yaw, quaternion=quaternion,
                      frame=frame_name(frame))


def base_height_from_transform(base_T_footprint, base: str = "base_link",
                               footprint: str = DEFAULT_FOOTPRINT) -> float:
    """base_link's height above the ground: minus the z of base_footprint in base_link."""
    height = -float(np.asarray(base_T_footprint, np.float64)[2, 3])
    if height < -1e-9:
        raise TransformError(f"{footprint!r} is {-height:.4f} m above {base!r}; base_footprint is the ground "
                             "under the robot and lies at or below base_link")
    return max(height, 0.0)
