"""Which sensor fires on which physics tick: shared by the bag maker, the sim node and the nav benchmark."""
from __future__ import annotations

from dataclasses import dataclass

from ..errors import GanavError
from ..robots import CameraSpec, RobotProfile

PHYSICS_RATE_HZ = 50
LIDAR_DELAY_TICKS = 2  # the LiDAR fires 40 ms after the camera (at 50 Hz), when its period allows


def ticks_between(rate_hz: float, what: str, physics_rate: int = PHYSICS_RATE_HZ) -> int:
    """Physics ticks from one event at `rate_hz` to the next; the rate must divide the physics rate."""
    ticks = physics_rate / rate_hz
    if abs(ticks - round(ticks)) > 1e-6:
        raise GanavError(f"the {what} rate {rate_hz} Hz must divide the {physics_rate} Hz physics rate")
    return int(round(ticks))


@dataclass(frozen=True)
class SensorSchedule:
    """Odometry every tick; camera and LiDAR at their rates (LiDAR 40 ms after the camera); goal at 1 Hz."""

    physics_rate: int
    camera_every: int
    lidar_every: int
    lidar_phase: int

    @classmethod
    def from_ticks(cls, camera_every: int, lidar_every: int, physics_rate: int = PHYSICS_RATE_HZ) -> SensorSchedule:
        return cls(physics_rate, camera_every, lidar_every, min(lidar_every - 1, LIDAR_DELAY_TICKS))

    @classmethod
    def for_robot(cls, profile: RobotProfile, camera: CameraSpec | None = None,
                  physics_rate: int = PHYSICS_RATE_HZ) -> SensorSchedule:
        """The robot's sensor rates, each rounded to a whole number of ticks."""
        camera = camera or profile.camera
        return cls.from_ticks(max(1, int(round(physics_rate / camera.rate_hz))),
                              max(1, int(round(physics_rate / profile.lidar.rate_hz))), physics_rate)

    @classmethod
    def exact(cls, camera_rate: float, lidar_rate: float, physics_rate: int = PHYSICS_RATE_HZ) -> SensorSchedule:
        """These sensor rates exactly: a GanavError names a rate that does not divide the physics rate."""
        return cls.from_ticks(ticks_between(camera_rate, "camera", physics_rate),
                              ticks_between(lidar_rate, "LiDAR", physics_rate), physics_rate)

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
