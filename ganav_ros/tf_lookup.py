"""Sensor mounts from TF at node start: base_frame -> the camera's and the LiDAR's frames.

`mounts_from_buffer` takes any tf2 Buffer-like object (`lookup_transform(target, source, time,
timeout)` returning a TransformStamped-like object), so it runs against a real tf2_ros Buffer or a
stand-in. `open_tf_buffer` makes the real one where tf2_ros is importable (apt's ros-jazzy-tf2-ros;
the PyPI wheels do not ship it). A sensor whose transform does not arrive within the timeout keeps
the robot profile's mount; the outcome is one log line.
"""
from __future__ import annotations

import contextlib
import dataclasses
import time
from collections.abc import Callable

from ganav_core.robots import RobotProfile
from ganav_core.tf_tree import (
    DEFAULT_FOOTPRINT,
    base_height_from_transform,
    camera_mount_from_transform,
    lidar_mount_from_transform,
    transform_matrix,
)

MIN_WAIT_S = 0.05  # each lookup waits at least this, even when the shared timeout is spent


@dataclasses.dataclass(frozen=True)
class TfMounts:
    """The profile with what TF gave, and what came from where."""

    profile: RobotProfile
    from_tf: tuple[str, ...]  # "camera_mount", "lidar_mount", "base_height"
    problems: tuple[str, ...]  # one per sensor that kept the profile's mount

    def summary(self, source: str) -> str:
        """One log line."""
        p = self.profile
        parts = []
        if "camera_mount" in self.from_tf:
            parts.append(f"camera {p.base_frame} -> {p.camera_mount.frame}")
        if "lidar_mount" in self.from_tf:
            parts.append(f"LiDAR {p.base_frame} -> {p.lidar_mount.frame}")
        if "base_height" in self.from_tf:
            parts.append(f"base_height {p.base_height:.4f} m from {DEFAULT_FOOTPRINT}")
        taken = f"mounts_from_tf: from TF: {', '.join(parts)}" if parts else "mounts_from_tf: nothing from TF"
        kept = f"; the {p.name} profile's ({source}) for the rest: {'; '.join(self.problems)}" if self.problems else ""
        return taken + kept


def _lookup(buffer, target: str, source: str, timeout_s: float):
    from rclpy.duration import Duration
    from rclpy.time import Time

    return transform_matrix(buffer.lookup_transform(target, source, Time(), Duration(seconds=timeout_s)).transform)


def mounts_from_buffer(buffer, robot: RobotProfile, timeout_s: float,
                       clock: Callable[[], float] = time.monotonic) -> TfMounts:
    """Look up base_frame -> camera_mount.frame and -> lidar_mount.frame (sharing `timeout_s`), and
    base_frame -> base_footprint for the base height once TF answered; a lookup that fails keeps
    the profile's value, and says why."""
    deadline = clock() + timeout_s
    base = robot.base_frame
    profile, taken, problems = robot, [], []

    def remaining() -> float:
        return max(deadline - clock(), MIN_WAIT_S)

    for name, frame, build in (("camera_mount", robot.camera_mount.frame, camera_mount_from_transform),
                               ("lidar_mount", robot.lidar_mount.frame, lidar_mount_from_transform)):
        try:
            mount = build(_lookup(buffer, base, frame, remaining()), frame)
        except Exception as exc:  # tf2's Lookup/Connectivity/Extrapolation/Timeout exceptions, or a bad transform
            problems.append(f"{name}: no {base} -> {frame} ({type(exc).__name__}: {exc})")
            continue
        profile = dataclasses.replace(profile, **{name: mount})
        taken.append(name)
    if taken:  # TF answers: base_footprint is optional (the profile's base_height stays without it)
        try:
            height = base_height_from_transform(_lookup(buffer, base, DEFAULT_FOOTPRINT, MIN_WAIT_S), base)
        except Exception:  # many robots have no base_footprint
            height = None
        if height is not None:
            profile = dataclasses.replace(profile, limits=dataclasses.replace(profile.limits, base_height=height))
            taken.append("base_height")
    return TfMounts(profile, tuple(taken), tuple(problems))


def open_tf_buffer(node) -> tuple[object | None, Callable[[], None], str]:
    """(a tf2_ros Buffer fed by a TransformListener on `node`, spun in the listener's own thread, a
    function that stops the listener, "") or (None, a no-op, why) where tf2_ros is not importable.

    Call it before the node is spun by anyone else: the listener's thread spins it while the node
    waits for its transforms (Jazzy's TransformListener needs a node; the node's own one keeps its
    namespace and remappings, e.g. `-r /tf:=tf -r /tf_static:=tf_static` for a namespaced TF)."""
    try:
        from tf2_ros.buffer import Buffer
        from tf2_ros.transform_listener import TransformListener
    except ImportError as exc:
        return None, lambda: None, (f"tf2_ros is not importable ({exc}); it comes with apt's ROS "
                                    "(ros-jazzy-tf2-ros), not the PyPI wheels")
    buffer = Buffer()
    listener = TransformListener(buffer, node, spin_thread=True)

    def close() -> None:
        """Stop the listener's thread (which hands the node back) and drop its subscriptions."""
        executor = getattr(listener, "executor", None)
        if executor is not None:
            executor.shutdown()
        thread = getattr(listener, "dedicated_listener_thread", None)
        if thread is not None:
            thread.join(timeout=5.0)
        with contextlib.suppress(Exception):  # the subscriptions are gone already: nothing to report
            listener.unregister()

    return buffer, close, ""
