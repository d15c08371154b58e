"""Robot profiles: kinematic limits, footprint and sensor mounts, one YAML file per robot.

A robot file (`params/robots/<name>.yaml`) has one section per concern; this module reads
`robot`, `camera`, `camera_mount`, `lidar` and `lidar_mount` and ignores the others, so later
components add their own sections (step limits, group costs...) and read them with
`load_robot_section(name, Cls, "section")`; `command` (the velocity command the base takes) is one.

Frames (REP-103/105): `robot.base_frame` (base_link) is the robot's body frame, x forward, y left,
z up, `robot.base_height` metres above flat ground (0 where base_link sits on the ground; Clearpath's
sits higher). Mounts give each sensor's position (`x`, `y`, `z` in base_link) and rotation (roll,
pitch, yaw in degrees over the full circle, applied as Rz(yaw) Ry(pitch) Rx(roll), or a
`quaternion` [x, y, z, w] instead), and `frame`: the frame id the sensor's messages carry. The
camera mount describes the camera body (x forward); its messages are in the optical frame
(z forward, x right, y down) at the same place.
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
    base_frame: str = "base_link"  # the body frame odometry, mounts and commands refer to
    # base_frame's height above flat ground (Clearpath J100: 0.0655, the base_footprint offset).
    base_height: float = field(default=0.0, metadata={"min": 0.0, "max": 3.0})


# CameraInfo distortion models (sensor_msgs/distortion_models.hpp) and their number of coefficients.
LENS_MODELS = {"none": 0, "plumb_bob": 5, "rational_polynomial": 8, "equidistant": 4}

_ANGLE = {"min": -360.0, "max": 360.0}


@dataclass(frozen=True)
class CameraSpec:
    """The `camera:` section: size, field of view (fx = fy, principal point at the centre) and lens.

    `distortion_model` and `distortion` (CameraInfo's `distortion_model` and D) describe the lens; the
    simulator renders through it and the costmap uses it when no CameraInfo arrives."""

    width: int = field(default=640, metadata={"min": 8, "max": 8192})
    height: int = field(default=480, metadata={"min": 8, "max": 8192})
    horizontal_fov_deg: float = field(default=70.0, metadata={"min": 5.0, "max": 170.0})
    rate_hz: float = field(default=10.0, metadata={"min": 0.1, "max": 200.0})
    distortion_model: Literal["none", "plumb_bob", "rational_polynomial", "equidistant"] = "none"
    distortion: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        check_lens(self.distortion_model, self.distortion)


def check_lens(model: str, coefficients) -> None:
    """A known model with its number of coefficients; extra coefficients must be zero (drivers pad D)."""
    if model not in LENS_MODELS:
        raise ConfigError(f"distortion_model {model!r} is not supported; use one of {', '.join(LENS_MODELS)}")
    need = LENS_MODELS[model]
    coefficients = tuple(coefficients)
    if len(coefficients) < need or any(coefficients[need:]):
        raise ConfigError(f"distortion: the {model} model takes {need} coefficients, got {len(coefficients)}")


@dataclass(frozen=True)
class CameraMount:
    """The `camera_mount:` section: the camera body (x forward) in base_link; a positive
    `pitch_down_deg` (REP-103 pitch) looks down. `frame` is the optical frame its images carry."""

    x: float = 0.0
    y: float = 0.0
    z: float = field(default=0.5, metadata={"min": -5.0, "max": 5.0})
    pitch_down_deg: float = field(default=10.0, metadata=_ANGLE)
    yaw_deg: float = field(default=0.0, metadata=_ANGLE)
    roll_deg: float = field(default=0.0, metadata=_ANGLE)
    quaternion: tuple[float, float, float, float] | None = None  # x, y, z, w; replaces the angles
    frame: str = "camera_optical"

    def __post_init__(self) -> None:
        _check_mount(self.quaternion, self.frame)

    @property
    def rotation(self) -> tuple[tuple[float, ...], ...]:
        """The body's 3x3 rotation in base_link, row by row."""
        return _mount_rotation(self.quaternion, self.roll_deg, self.pitch_down_deg, self.yaw_deg)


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
    """The `lidar_mount:` section: the LiDAR's frame (`frame`, the one its clouds carry) in base_link."""

    x: float = 0.0
    y: float = 0.0
    z: float = field(default=0.6, metadata={"min": -5.0, "max": 5.0})
    roll_deg: float = field(default=0.0, metadata=_ANGLE)
    pitch_deg: float = field(default=0.0, metadata=_ANGLE)
    yaw_deg: float = field(default=0.0, metadata=_ANGLE)
    quaternion: tuple[float, float, float, float] | None = None  # x, y, z, w; replaces the angles
    frame: str = "lidar"

    def __post_init__(self) -> None:
        _check_mount(self.quaternion, self.frame)

    @property
    def rotation(self) -> tuple[tuple[float, ...], ...]:
        """The LiDAR frame's 3x3 rotation in base_link, row by row."""
        return _mount_rotation(self.quaternion, self.roll_deg, self.pitch_deg, self.yaw_deg)


def _check_mount(quaternion, frame: str) -> None:
    if quaternion is not None:
        norm = math.sqrt(sum(q * q for q in quaternion))
        if not math.isfinite(norm) or norm < 1e-6:
            raise ConfigError(f"quaternion {list(quaternion)} has no usable norm")
    if not frame.strip():
        raise ConfigError("frame must name the frame the sensor's messages carry")


def _mount_rotation(quaternion, roll_deg: float, pitch_deg: float, yaw_deg: float):
    """Rz(yaw) Ry(pitch) Rx(roll), or the (normalised) quaternion's rotation; plain tuples so this
    module stays free of numpy (ganav_core.geometry turns them into arrays)."""
    if quaternion is not None:
        x, y, z, w = quaternion
        n = math.sqrt(x * x + y * y + z * z + w * w)
        x, y, z, w = x / n, y / n, z / n, w / n
        return ((1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)),
                (2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)),
                (2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)))
    cr, sr = math.cos(math.radians(roll_deg)), math.sin(math.radians(roll_deg))
    cp, sp = math.cos(math.radians(pitch_deg)), math.sin(math.radians(pitch_deg))
    cy, sy = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    return ((cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
            (sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
            (-sp, cp * sr, cp * cr))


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
    def base_frame(self) -> str:
        return self.limits.base_frame

    @property
    def base_height(self) -> float:
        return self.limits.base_height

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
