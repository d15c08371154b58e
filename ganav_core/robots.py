"""Robot profiles: kinematic limits, footprint and sensor mounts, one YAML file per robot.

A robot file (`params/robots/<name>.yaml`) has one section per concern; this module reads
`robot`, `camera`, `camera_mount`, `lidar` and `lidar_mount` and ignores the others, so later
components add their own sections (step limits, group costs...) and read them with
`load_robot_section(name, Cls, "section")`; `command` (the velocity command the base takes) is one.

Frames: `base_link` sits on the ground under the robot's centre (x forward, y left, z up), so a
mount `height`/`z` is the height above flat ground. Mount angles are in degrees in the YAML;
the `*_rad` properties give radians.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, TypeVar

from .config import load_config, read_yaml
from .errors import ConfigError, GanavError
from .paths import params_dir

T = TypeVar("T")

_POSITIVE = {"min": 1e-6}


@dataclass(frozen=True)
class RobotLimits:
    """The `robot:` section: footprint and unicycle limits (Clearpath's ROS 2 platform configuration)."""

    name: str
    footprint_half_x: float = field(metadata=_POSITIVE)
    footprint_half_y: float = field(metadata=_POSITIVE)
    max_linear_velocity: float = field(metadata=_POSITIVE)
    max_angular_velocity: float = field(metadata=_POSITIVE)
    linear_acceleration: float = field(metadata=_POSITIVE)
    angular_acceleration: float = field(metadata=_POSITIVE)
    track: float = field(metadata=_POSITIVE)
    wheel_radius: float = field(metadata=_POSITIVE)
    # Obstacles lower than this (small rocks) pass under the chassis instead of colliding.
    ground_clearance: float = field(default=0.08, metadata={"min": 0.0, "max": 1.0})


@dataclass(frozen=True)
class CameraSpec:
    """The `camera:` section: a pinhole camera without distortion."""

    width: int = field(default=640, metadata={"min": 8, "max": 8192})
    height: int = field(default=480, metadata={"min": 8, "max": 8192})
    horizontal_fov_deg: float = field(default=70.0, metadata={"min": 5.0, "max": 170.0})
    rate_hz: float = field(default=10.0, metadata={"min": 0.1, "max": 200.0})


@dataclass(frozen=True)
class CameraMount:
    """The `camera_mount:` section: the camera body in base_link (pitch_down_deg > 0 looks down)."""

    x: float = 0.0
    y: float = 0.0
    height: float = field(default=0.5, metadata={"min": 0.05, "max": 5.0})
    pitch_down_deg: float = field(default=10.0, metadata={"min": -45.0, "max": 80.0})
    yaw_deg: float = field(default=0.0, metadata={"min": -180.0, "max": 180.0})
    roll_deg: float = field(default=0.0, metadata={"min": -45.0, "max": 45.0})

    @property
    def pitch_down_rad(self) -> float:
        return math.radians(self.pitch_down_deg)

    @property
    def yaw_rad(self) -> float:
        return math.radians(self.yaw_deg)

    @property
    def roll_rad(self) -> float:
        return math.radians(self.roll_deg)


@dataclass(frozen=True)
class LidarSpec:
    """The `lidar:` section: a spinning multi-beam LiDAR (defaults: a 16-beam Velodyne)."""

    beams: int = field(default=16, metadata={"min": 1, "max": 256})
    vertical_min_deg: float = field(default=-15.0, metadata={"min": -90.0, "max": 90.0})
    vertical_max_deg: float = field(default=15.0, metadata={"min": -90.0, "max": 90.0})
    azimuth_step_deg: float = field(default=0.2, metadata={"min": 0.01, "max": 10.0})
    max_range: float = field(default=100.0, metadata={"min": 1.0, "max": 500.0})
    min_range: float = field(default=0.4, metadata={"min": 0.0, "max": 10.0})
    range_noise_std: float = field(default=0.02, metadata={"min": 0.0, "max": 1.0})
    # Water is specular: most beams hitting it return nothing.
    water_return_probability: float = field(default=0.1, metadata={"min": 0.0, "max": 1.0})
    rate_hz: float = field(default=10.0, metadata={"min": 0.1, "max": 100.0})

    def __post_init__(self) -> None:
        if self.vertical_max_deg < self.vertical_min_deg:
            raise ConfigError("vertical_max_deg must not be below vertical_min_deg")


@dataclass(frozen=True)
class LidarMount:
    """The `lidar_mount:` section: the `lidar` frame in base_link (z = height above ground)."""

    x: float = 0.0
    y: float = 0.0
    z: float = field(default=0.6, metadata={"min": 0.05, "max": 5.0})
    roll_deg: float = field(default=0.0, metadata={"min": -45.0, "max": 45.0})
    pitch_deg: float = field(default=0.0, metadata={"min": -45.0, "max": 45.0})
    yaw_deg: float = field(default=0.0, metadata={"min": -180.0, "max": 180.0})


@dataclass(frozen=True)
class CommandSpec:
    """The `command:` section: the velocity command the robot's base takes on its cmd_vel topic."""

    type: Literal["Twist", "TwistStamped"] = "Twist"  # geometry_msgs/msg/<type>
    frame_id: str = "base_link"  # header.frame_id of a TwistStamped command

    def __post_init__(self) -> None:
        if not self.frame_id.strip():
            raise ConfigError("frame_id must name a frame (the base's, usually base_link)")

    @property
    def stamped(self) -> bool:
        return self.type == "TwistStamped"

    @property
    def message_type(self) -> str:
        """The ROS type name, as the graph reports it (`geometry_msgs/msg/TwistStamped`)."""
        return f"geometry_msgs/msg/{self.type}"


@dataclass(frozen=True)
class RobotProfile:
    """One robot: limits, footprint, camera and LiDAR with their mounts, and the file it came from."""

    limits: RobotLimits
    camera: CameraSpec
    camera_mount: CameraMount
    lidar: LidarSpec
    lidar_mount: LidarMount
    path: Path | None = None

    # The flat names other components read most.
    @property
    def name(self) -> str:
        return self.limits.name

    @property
    def footprint_half_x(self) -> float:
        return self.limits.footprint_half_x

    @property
    def footprint_half_y(self) -> float:
        return self.limits.footprint_half_y

    @property
    def max_linear_velocity(self) -> float:
        return self.limits.max_linear_velocity

    @property
    def max_angular_velocity(self) -> float:
        return self.limits.max_angular_velocity

    @property
    def linear_acceleration(self) -> float:
        return self.limits.linear_acceleration

    @property
    def angular_acceleration(self) -> float:
        return self.limits.angular_acceleration

    @property
    def track(self) -> float:
        return self.limits.track

    @property
    def wheel_radius(self) -> float:
        return self.limits.wheel_radius

    @property
    def circumscribed_radius(self) -> float:
        return math.hypot(self.limits.footprint_half_x, self.limits.footprint_half_y)


# section name -> dataclass, in file order
ROBOT_SECTIONS: dict[str, type] = {
    "robot": RobotLimits,
    "camera": CameraSpec,
    "camera_mount": CameraMount,
    "lidar": LidarSpec,
    "lidar_mount": LidarMount,
}


def robots_dir() -> Path:
    return params_dir() / "robots"


def known_robots() -> list[str]:
    """Names of the robot files shipped in params/robots."""
    return sorted(p.stem for p in robots_dir().glob("*.yaml"))


def robot_file(name_or_path: str | Path) -> Path:
    """The YAML file of a robot name (`jackal`) or a path to a robot file."""
    text = str(name_or_path)
    if text.endswith((".yaml", ".yml")) or "/" in text or "\\" in text:
        path = Path(text)
        if not path.is_file():
            raise GanavError(f"robot file {path} does not exist")
        return path
    path = robots_dir() / f"{text}.yaml"
    if not path.is_file():
        known = ", ".join(known_robots()) or "none"
        raise GanavError(f"unknown robot {text!r}; known robots: {known}")
    return path


def _document(path: Path) -> Mapping[str, Any]:
    document = read_yaml(path)
    if not isinstance(document, Mapping):
        raise GanavError(f"{path}: a robot file must be a mapping of sections")
    return document


def load_robot_section(name_or_path: str | Path, cls: type[T], section: str) -> T:
    """Load any section of a robot file (yours included) into `cls`; a missing section gives defaults."""
    path = robot_file(name_or_path)
    try:
        return load_config(cls, _document(path).get(section), where=section)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from exc


def load_robot(name_or_path: str | Path) -> RobotProfile:
    """Load a robot profile by name (params/robots/<name>.yaml) or from a file path."""
    path = robot_file(name_or_path)
    document = _document(path)
    if "robot" not in document:
        raise ConfigError(f"{path}: the robot section is missing")
    parts = {}
    for section, cls in ROBOT_SECTIONS.items():
        try:
            parts[section] = load_config(cls, document.get(section), where=section)
        except ConfigError as exc:
            raise ConfigError(f"{path}: {exc}") from exc
    return RobotProfile(
        limits=parts["robot"],
        camera=parts["camera"],
        camera_mount=parts["camera_mount"],
        lidar=parts["lidar"],
        lidar_mount=parts["lidar_mount"],
        path=path,
    )


def load_command_spec(name_or_path: str | Path) -> CommandSpec:
    """The robot's `command:` section (a file without one gets plain Twist in base_link)."""
    return load_robot_section(name_or_path, CommandSpec, "command")
