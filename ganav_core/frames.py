"""Which frame each sensor message may carry, from the robot profile (no ROS).

A point cloud is used in exactly two frames: the LiDAR's (`lidar_mount.frame`, projected with
that mount) and the robot's base frame (`robot.base_frame`, a driver or filter that already
transformed it: used as it is). Group masks and CameraInfo must carry the camera's optical frame
(`camera_mount.frame`, the frame of the images they come from). Anything else, an empty frame id
included, is refused: nothing is projected with a guessed mount.
"""
from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np

from .geometry import base_from_lidar
from .robots import RobotProfile

CloudFrame = Literal["lidar", "base"]
MessageKind = Literal["cloud", "mask", "camera_info"]


def frame_name(frame: str) -> str:
    """A frame id as tf2 compares it: without a leading '/' (ROS 1 style)."""
    return str(frame).strip().lstrip("/")


class SensorFrames:
    """The frames a robot's sensor messages carry, and the mount each one is used with."""

    def __init__(self, base_frame: str, camera_frame: str, lidar_frame: str, base_T_lidar: np.ndarray,
                 profile_file: str = "the robot file", robot_key: str = "costmap.robot") -> None:
        self.base_frame = frame_name(base_frame)
        self.camera_frame = frame_name(camera_frame)
        self.lidar_frame = frame_name(lidar_frame)
        self.base_T_lidar = np.asarray(base_T_lidar, np.float64)
        self.profile_file = profile_file
        self.robot_key = robot_key

    @classmethod
    def from_profile(cls, robot: RobotProfile, robot_key: str = "costmap.robot") -> SensorFrames:
        return cls(robot.base_frame, robot.camera_mount.frame, robot.lidar_mount.frame,
                   base_from_lidar(robot.lidar_mount), _display(robot.path), robot_key)

    def cloud_frame(self, frame_id: str) -> CloudFrame | None:
        """"lidar" (use the LiDAR mount), "base" (already in base_link: identity) or None (refuse)."""
        frame = frame_name(frame_id)
        if frame and frame == self.lidar_frame:
            return "lidar"
        if frame and frame == self.base_frame:
            return "base"
        return None

    def base_T_cloud(self, frame_id: str) -> np.ndarray | None:
        """4x4 of a cloud's frame in base_link: the LiDAR mount, the identity, or None (refused)."""
        kind = self.cloud_frame(frame_id)
        if kind is None:
            return None
        return self.base_T_lidar.copy() if kind == "lidar" else np.eye(4)

    def is_camera_frame(self, frame_id: str) -> bool:
        frame = frame_name(frame_id)
        return bool(frame) and frame == self.camera_frame

    def accepts(self, kind: MessageKind, frame_id: str) -> bool:
        return self.cloud_frame(frame_id) is not None if kind == "cloud" else self.is_camera_frame(frame_id)

    def expected(self, kind: MessageKind) -> str:
        """The frames `kind` may carry and the keys that set them, in words."""
        if kind == "cloud":
            return (f"{self.lidar_frame!r} (lidar_mount.frame) or {self.base_frame!r} (robot.base_frame)")
        return f"{self.camera_frame!r} (camera_mount.frame, the camera images' frame)"

    def mismatch(self, kind: MessageKind, frame_id: str) -> str:
        """One line for a refused message: its frame, the expected ones and where they are configured."""
        frame = frame_name(frame_id)
        got = f"frame {frame!r}" if frame else "no frame id ('')"
        key = "lidar_mount.frame" if kind == "cloud" else "camera_mount.frame"
        what = {"cloud": "cloud", "mask": "mask", "camera_info": "CameraInfo"}[kind]
        return (f"{what} in {got}, expected {self.expected(kind)}; set {key} in {self.profile_file} to the frame "
                f"the driver publishes, or choose another robot file with {self.robot_key}")


def _display(path: Path | None) -> str:
    if path is None:
        return "the robot file"
    try:
        return str(Path(path).resolve().relative_to(Path.cwd()))
    except ValueError:
        return str(path)
