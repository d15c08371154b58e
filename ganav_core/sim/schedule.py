"""Which sensor fires on which physics tick: shared by the bag maker and the sim node."""
from __future__ import annotations

from dataclasses import dataclass

from ..robots import CameraSpec, RobotProfile

PHYSICS_RATE_HZ = 50


@dataclass(frozen=True)
class SensorSchedule:
    """Odometry every tick; camera and LiDAR at their rates (LiDAR 40 ms after the camera); goal at 1 Hz."""

    physics_rate: int
    camera_every: int
    lidar_every: int
    lidar_phase: int

    @classmethod
    def for_robot(cls, profile: RobotProfile, camera: CameraSpec | None = None,
                  physics_rate: int = PHYSICS_RATE_HZ) -> SensorSchedule:
        camera = camera or profile.camera
        lidar_every = max(1, int(round(physics_rate / profile.lidar.rate_hz)))
        return cls(physics_rate, max(1, int(round(physics_rate / camera.rate_hz))), lidar_every,
                   min(lidar_every - 1, 2))

    @property
    def dt(self) -> float:
        return 1.0 / self.physics_rate

    @property
    def tick_ns(self) -> int:
        return 1_000_000_000 // self.physics_rate

    def goal_due(self, tick: int) -> bool:
        return tick % self.physics_rate == 0

    def camera_due(self, tick: int) -> bool:
        return tick % self.camera_every == 0

    def lidar_due(self, tick: int) -> bool:
        return tick % self.lidar_every == self.lidar_phase
