"""The robot's fixed frames, as robot_state_publisher puts them on /tf_static: base_footprint, the
camera body and its optical frame, and the LiDAR, each in its parent.

    base_link -> base_footprint                z = -robot.base_height (the ground under the centre)
    base_link -> <camera body>                 camera_mount's position and rotation (x forward)
    <camera body> -> camera_mount.frame        the optical rotation (z forward, x right, y down)
    base_link -> lidar_mount.frame             lidar_mount's position and rotation

base_link is the parent of base_footprint, as in Clearpath's descriptions (clearpathrobotics/
clearpath_common, clearpath_platform_description/urdf/a200/a200.urdf.xacro: base_footprint_joint,
parent base_link), so that the tree has one root under odom (the odometry's child is base_link). The
camera body's name comes from the optical frame's, as RealSense names them (IntelRealSense/
realsense-ros, realsense2_description/urdf/_d435.urdf.xacro: camera_color_frame ->
camera_color_optical_frame).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import GanavError
from ..geometry import BODY_FROM_OPTICAL, base_from_lidar, rigid
from ..robots import RobotProfile

BASE_FOOTPRINT = "base_footprint"


@dataclass(frozen=True)
class StaticTransform:
    """`child` in `parent`: a 4x4 transform taking child-frame points into the parent frame."""

    parent: str
    child: str
    matrix: np.ndarray


def camera_body_frame(optical_frame: str) -> str:
    """The camera body's frame for an optical frame: `camera_color_optical_frame` -> `camera_color_frame`,
    `camera_optical` -> `camera_link`, anything else gets `_body` appended."""
    if optical_frame.endswith("_optical_frame"):
        return optical_frame[: -len("_optical_frame")] + "_frame"
    if optical_frame.endswith("_optical"):
        return optical_frame[: -len("_optical")] + "_link"
    return optical_frame + "_body"


def static_transforms(profile: RobotProfile) -> list[StaticTransform]:
    """The robot's fixed transforms (see the module docstring), parents before children."""
    base = profile.base_frame
    camera, lidar = profile.camera_mount, profile.lidar_mount
    body = camera_body_frame(camera.frame)
    footprint_z = -profile.base_height if profile.base_height else 0.0
    transforms = [
        StaticTransform(base, BASE_FOOTPRINT, rigid(np.eye(3), [0.0, 0.0, footprint_z])),
        StaticTransform(base, body, rigid(np.asarray(camera.rotation, np.float64), [camera.x, camera.y, camera.z])),
        StaticTransform(body, camera.frame, rigid(BODY_FROM_OPTICAL, [0.0, 0.0, 0.0])),
        StaticTransform(base, lidar.frame, base_from_lidar(lidar)),
    ]
    if base == BASE_FOOTPRINT:  # base_link is base_footprint: nothing to put between them
        transforms = transforms[1:]
    children = [t.child for t in transforms]
    clash = sorted({c for c in children if children.count(c) > 1 or c == base})
    if clash:
        raise GanavError(f"robot {profile.name}: frame {clash[0]!r} is named twice among {base}, "
                         f"{', '.join(children)}; give the mounts distinct frames")
    return transforms
