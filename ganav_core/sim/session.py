"""One simulated robot in one world: motion, odometry, camera and LiDAR together.

The bag maker and the ROS sim node drive this: `step(v, w, dt)` moves the robot, and
`camera_frame()`, `lidar_scan()`, `odometry()` read the sensors at the current state. `pose` is
base_link's (the profile's `robot.base_height` above the ground); the sensors hang from it by their mounts.
"""
from __future__ import annotations

import numpy as np

from ..robots import CameraSpec, RobotProfile
from .camera import CameraIntrinsics, CameraRenderer, camera_pose
from .lidar import Lidar, lidar_pose
from .robot import Odometry, OdometryNoise, RobotSimulator, SimEvent
from .transforms import Pose3D
from .world import World, groups_from_classes


class SimSession:
    def __init__(self, world: World, profile: RobotProfile, seed: int = 0,
                 odometry_noise: OdometryNoise = OdometryNoise(), camera: CameraSpec | None = None,
                 lidar_noise: bool = True):
        self.world = world
        self.profile = profile
        self.robot = RobotSimulator(world, profile, odometry_noise=odometry_noise, seed=seed)
        self.camera = CameraRenderer(world, camera or profile.camera, profile.camera_mount)
        self.lidar = Lidar(world, profile.lidar, profile.lidar_mount, seed=seed, noise=lidar_noise)

    @property
    def time(self) -> float:
        return self.robot.time

    @property
    def pose(self) -> Pose3D:
        return self.robot.pose

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return self.camera.intrinsics

    def step(self, v: float, w: float, dt: float) -> list[SimEvent]:
        return self.robot.step(v, w, dt)

    def odometry(self) -> Odometry:
        return self.robot.odometry()

    def camera_frame(self) -> tuple[np.ndarray, np.ndarray]:
        """(rgb, RUGD class ids) seen from the current pose."""
        return self.camera.render(self.robot.pose)

    def camera_groups(self, class_ids: np.ndarray) -> np.ndarray:
        return groups_from_classes(class_ids)

    def lidar_scan(self) -> np.ndarray:
        return self.lidar.scan(self.robot.pose)

    def camera_pose(self) -> np.ndarray:
        return camera_pose(self.robot.pose, self.profile.camera_mount)

    def lidar_pose(self) -> np.ndarray:
        return lidar_pose(self.robot.pose, self.profile.lidar_mount)
