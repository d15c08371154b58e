"""Robot motion on the terrain: unicycle kinematics under the profile's limits, attitude from the
ground under the footprint, collisions with obstacles, water entry, and odometry.

The robot's state (x, y, yaw and the attitude z, roll, pitch) is its base_footprint: the ground
under the footprint's centre, on the plane fitted to the ground under the footprint. base_link sits
the profile's `robot.base_height` up that plane's normal; `pose` and the odometry are base_link's,
and the sensors hang from it by their mounts.

Odometry follows nav_msgs/Odometry: pose in `odom`, twist in `base_link`. `odom` coincides with
the world frame at t = 0; without noise the odometry pose is the true pose, with noise the
planar pose integrates noisy wheel speeds and drifts (z, roll, pitch stay true, as from an IMU).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from ..robots import RobotProfile
from .transforms import Pose2D, Pose3D, raised, wrap_angle
from .world import KIND_ID, WATER, World


@dataclass(frozen=True)
class OdometryNoise:
    """Wheel-odometry noise: per-step relative (scale) and absolute speed noise, standard deviations."""

    linear_scale_std: float = field(default=0.0, metadata={"min": 0.0, "max": 1.0})
    angular_scale_std: float = field(default=0.0, metadata={"min": 0.0, "max": 1.0})
    linear_std: float = field(default=0.0, metadata={"min": 0.0, "max": 5.0})  # m/s
    angular_std: float = field(default=0.0, metadata={"min": 0.0, "max": 5.0})  # rad/s

    @property
    def enabled(self) -> bool:
        return any(v > 0 for v in (self.linear_scale_std, self.angular_scale_std, self.linear_std, self.angular_std))


class SimEventKind(StrEnum):
    COLLISION = "collision"  # the detail names the obstacle's kind and index
    WATER = "water"  # the robot drove into water


@dataclass(frozen=True)
class SimEvent:
    """Something the run reports: a collision or driving into water."""

    time: float
    kind: SimEventKind
    x: float
    y: float
    detail: str = ""


@dataclass(frozen=True)
class Odometry:
    """nav_msgs/Odometry content: pose in odom, twist in base_link, 6x6 covariances (row-major)."""

    stamp: float
    pose: Pose3D
    linear: tuple[float, float, float]
    angular: tuple[float, float, float]
    pose_covariance: tuple[float, ...]
    twist_covariance: tuple[float, ...]


def _diag(values) -> tuple[float, ...]:
    m = np.zeros((6, 6))
    m[np.diag_indices(6)] = values
    return tuple(float(v) for v in m.ravel())


def footprint_samples(half_x: float, half_y: float) -> np.ndarray:
    """(9, 2) footprint points in base_link: corners, edge midpoints and centre."""
    gx, gy = np.meshgrid([-half_x, 0.0, half_x], [-half_y, 0.0, half_y])
    return np.stack([gx.ravel(), gy.ravel()], 1)


def terrain_attitude(world: World, x: float, y: float, yaw: float, foot: np.ndarray) -> tuple[float, float, float]:
    """z, roll, pitch of the plane fitted (least squares) to the ground under footprint points.

    `foot` must be symmetric about both body axes (as `footprint_samples` is)."""
    c, s = math.cos(yaw), math.sin(yaw)
    lx, ly = foot[:, 0], foot[:, 1]
    h = world.height_at(x + c * lx - s * ly, y + s * lx + c * ly).astype(np.float64)
    # Least-squares plane h = z0 + sx*lx + sy*ly; the symmetric footprint grid decouples it.
    z0 = float(h.mean())
    slope_x = float((lx * (h - z0)).sum() / max((lx * lx).sum(), 1e-12))
    slope_y = float((ly * (h - z0)).sum() / max((ly * ly).sum(), 1e-12))
    # Body z along the plane normal (-sx, -sy, 1): positive pitch (nose down) where the ground
    # falls ahead, positive roll (left side up) where it rises to the left.
    pitch = math.atan(-slope_x)
    roll = math.asin(slope_y / math.sqrt(1.0 + slope_x**2 + slope_y**2))
    return z0, roll, pitch


def solid_circles(world: World, ground_clearance: float) -> np.ndarray:
    """(M, 4) footprint circles the chassis cannot pass over: low rocks, and the stretches of a log
    sunk into a slope, standing no more than `ground_clearance` above the ground, pass under it."""
    circles = world.obstacles.footprint_circles()
    if not len(circles):
        return circles
    kinds = world.obstacles.kind[circles[:, 3].astype(int)]
    above = world.obstacles.protrusion(circles, world.height_at(circles[:, 0], circles[:, 1]))
    low = np.isin(kinds, (KIND_ID["rock"], KIND_ID["log"])) & (above <= ground_clearance)
    return circles[~low]


class RobotSimulator:
    """Unicycle robot driven by (v, w) commands, one physics step at a time."""

    def __init__(self, world: World, profile: RobotProfile, start: Pose2D | None = None,
                 odometry_noise: OdometryNoise = OdometryNoise(), seed: int = 0):
        self.world = world
        self.profile = profile
        self.base_height = float(profile.base_height)
        start = start or world.start
        self.x, self.y, self.yaw = float(start.x), float(start.y), float(start.yaw)
        self.v = 0.0
        self.w = 0.0
        self.time = 0.0
        self.events: list[SimEvent] = []
        self.in_water = False
        self._touching: set[int] = set()
        self.noise = odometry_noise
        self.rng = np.random.default_rng([int(seed), 9001])
        self.odom_x, self.odom_y, self.odom_yaw = self.x, self.y, self.yaw
        self._measured = (0.0, 0.0)
        self._foot = footprint_samples(profile.footprint_half_x, profile.footprint_half_y)
        self._circles = solid_circles(world, profile.limits.ground_clearance)
        self.z, self.roll, self.pitch = self._attitude(self.x, self.y, self.yaw)

    # -- state ----------------------------------------------------------------------------------
    @property
    def footprint_pose(self) -> Pose3D:
        """True pose of base_footprint (on the ground under the robot's centre) in the world."""
        return Pose3D(self.x, self.y, self.z, self.roll, self.pitch, self.yaw)

    @property
    def pose(self) -> Pose3D:
        """True pose of base_link in the world: base_height above base_footprint."""
        return raised(self.footprint_pose, self.base_height)

    @property
    def collided(self) -> bool:
        return any(e.kind == SimEventKind.COLLISION for e in self.events)

    @property
    def entered_water(self) -> bool:
        return any(e.kind == SimEventKind.WATER for e in self.events)

    def _attitude(self, x: float, y: float, yaw: float) -> tuple[float, float, float]:
        return terrain_attitude(self.world, x, y, yaw, self._foot)

    def _contacts(self, x: float, y: float, yaw: float, margin: float = 0.0) -> set[int]:
        """Obstacles whose footprint circles come within `margin` of the footprint rectangle."""
        if not len(self._circles):
            return set()
        hx, hy = self.profile.footprint_half_x, self.profile.footprint_half_y
        dx = self._circles[:, 0] - x
        dy = self._circles[:, 1] - y
        c, s = math.cos(yaw), math.sin(yaw)
        ex = np.maximum(np.abs(c * dx + s * dy) - hx, 0.0)
        ey = np.maximum(np.abs(-s * dx + c * dy) - hy, 0.0)
        reach = self._circles[:, 2] + margin
        return {int(i) for i in self._circles[ex * ex + ey * ey < reach * reach, 3]}

    def _on_water(self, x: float, y: float, yaw: float) -> bool:
        c, s = math.cos(yaw), math.sin(yaw)
        lx, ly = self._foot[:, 0], self._foot[:, 1]
        classes = self.world.class_at(x + c * lx - s * ly, y + s * lx + c * ly)
        return bool(np.any(classes == WATER))

    # -- motion ---------------------------------------------------------------------------------
    def step(self, v_cmd: float, w_cmd: float, dt: float) -> list[SimEvent]:
        """Advance by dt under command (v, w); returns the events this step raised."""
        if dt <= 0:
            raise ValueError("dt must be positive")
        lim = self.profile.limits
        v_cmd = float(np.clip(v_cmd, -lim.max_linear_velocity, lim.max_linear_velocity))
        w_cmd = float(np.clip(w_cmd, -lim.max_angular_velocity, lim.max_angular_velocity))
        self.v += float(np.clip(v_cmd - self.v, -lim.linear_acceleration * dt, lim.linear_acceleration * dt))
        self.w += float(np.clip(w_cmd - self.w, -lim.angular_acceleration * dt, lim.angular_acceleration * dt))
        mid_yaw = self.yaw + 0.5 * self.w * dt
        ground_speed = self.v * math.cos(self.pitch)  # motion along the slope, projected
        x = self.x + ground_speed * math.cos(mid_yaw) * dt
        y = self.y + ground_speed * math.sin(mid_yaw) * dt
        yaw = float(wrap_angle(self.yaw + self.w * dt))
        self.time += dt
        new_events: list[SimEvent] = []
        hits = self._contacts(x, y, yaw)
        if hits:
            # Blocked: stay put and stop. One event per contact, until the robot backs off 10 cm.
            for index in sorted(hits - self._touching):
                kind = self.world.obstacles.kind_name(index)
                new_events.append(SimEvent(self.time, SimEventKind.COLLISION, x, y, f"{kind} {index}"))
            self._touching |= hits
            self.v = self.w = 0.0
        else:
            self.x, self.y, self.yaw = x, y, yaw
            self.z, self.roll, self.pitch = self._attitude(x, y, yaw)
        if self._touching:
            self._touching &= self._contacts(self.x, self.y, self.yaw, margin=0.1)
        wet = self._on_water(self.x, self.y, self.yaw)
        if wet and not self.in_water:
            new_events.append(SimEvent(self.time, SimEventKind.WATER, self.x, self.y))
        self.in_water = wet
        self._integrate_odometry(dt)
        self.events.extend(new_events)
        return new_events

    def _integrate_odometry(self, dt: float) -> None:
        if not self.noise.enabled:
            self.odom_x, self.odom_y, self.odom_yaw = self.x, self.y, self.yaw
            self._measured = (self.v, self.w)
            return
        n = self.noise
        e = self.rng.standard_normal(4)
        v = self.v * (1.0 + n.linear_scale_std * e[0]) + n.linear_std * e[1]
        w = self.w * (1.0 + n.angular_scale_std * e[2]) + n.angular_std * e[3]
        mid = self.odom_yaw + 0.5 * w * dt
        ground = v * math.cos(self.pitch)
        self.odom_x += ground * math.cos(mid) * dt
        self.odom_y += ground * math.sin(mid) * dt
        self.odom_yaw = float(wrap_angle(self.odom_yaw + w * dt))
        self._measured = (v, w)

    def odometry(self) -> Odometry:
        """The odometry message content for the current state."""
        v, w = self._measured
        n = self.noise
        pose_var = 1e-6 if not n.enabled else max(1e-6, (n.linear_std + n.linear_scale_std) ** 2)
        twist_var = 1e-6 if not n.enabled else max(1e-6, n.linear_std**2 + (n.linear_scale_std * abs(v)) ** 2)
        pose = raised(Pose3D(self.odom_x, self.odom_y, self.z, self.roll, self.pitch, self.odom_yaw), self.base_height)
        return Odometry(
            stamp=self.time, pose=pose, linear=(v, 0.0, 0.0), angular=(0.0, 0.0, w),
            pose_covariance=_diag([pose_var, pose_var, 1e-4, 1e-4, 1e-4, pose_var]),
            twist_covariance=_diag([twist_var, 1e-6, 1e-6, 1e-4, 1e-4, max(1e-6, n.angular_std**2)]),
        )
