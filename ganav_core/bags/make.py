"""`ganav bag make`: drive a robot along the expert route in a synthetic world and record a bag.

Topics (header stamps equal log times; time starts at BAG_START_NS):
  /camera/image_raw            sensor_msgs/Image rgb8, camera rate (10 Hz)
    or /camera/image_raw/compressed  sensor_msgs/CompressedImage JPEG (--compressed)
  /camera/camera_info          sensor_msgs/CameraInfo, with every image
  /lidar/points                sensor_msgs/PointCloud2, LiDAR rate (10 Hz), 40 ms after the camera
  /odom                        nav_msgs/Odometry, 50 Hz
  /goal_pose                   geometry_msgs/PoseStamped, 1 Hz (so a late listener still gets it)
  /tf_static                   tf2_msgs/TFMessage, once at the start: base_footprint, the camera body and
                               optical frames and the LiDAR frame (ganav_core.sim.frames)
  /ganav/groups_gt             sensor_msgs/Image mono8 group ids (6-group RUGD; 255 = void)
  /ganav/classes_gt            sensor_msgs/Image mono8 RUGD class ids (for other groupings)

Images, CameraInfo (with the camera's lens) and masks carry camera_mount.frame, clouds
lidar_mount.frame, odometry the profile's base_frame (base_link, base_height above the ground).
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from ..errors import GanavError
from ..robots import load_robot
from ..sim.expert import PathFollower, expert_route, path_length
from ..sim.frames import static_transforms
from ..sim.robot import OdometryNoise
from ..sim.scenarios import SCENARIOS, make_world
from ..sim.schedule import SensorSchedule
from ..sim.session import SimSession
from . import messages as m
from .io import GANAV_KEY, BagWriter, bag_origin

BAG_START_NS = 1_700_000_000 * 1_000_000_000
MAX_DURATION_S = 3600.0

TOPIC_IMAGE = "/camera/image_raw"
TOPIC_IMAGE_COMPRESSED = "/camera/image_raw/compressed"
TOPIC_CAMERA_INFO = "/camera/camera_info"
TOPIC_POINTS = "/lidar/points"
TOPIC_ODOM = "/odom"
TOPIC_GOAL = "/goal_pose"
TOPIC_GROUPS_GT = "/ganav/groups_gt"
TOPIC_CLASSES_GT = "/ganav/classes_gt"
TOPIC_TF_STATIC = "/tf_static"


@dataclass(frozen=True)
class MakeBagConfig:
    scenario: str
    seed: int
    duration: float
    robot: str = "jackal"
    compressed: bool = False
    jpeg_quality: int = 90
    width: int | None = None  # camera size override (default: the robot's camera)
    height: int | None = None
    odometry_noise: bool = False
    lidar_noise: bool = True
    lidar_azimuth_step: float | None = None  # degrees (default: the robot's LiDAR)

    def validate(self) -> None:
        if self.scenario not in SCENARIOS:
            raise GanavError(f"unknown scenario {self.scenario!r}; choose one of {', '.join(SCENARIOS)}")
        if not isinstance(self.seed, int) or self.seed < 0:
            raise GanavError(f"--seed must be a non-negative integer, got {self.seed!r}")
        if not (isinstance(self.duration, (int, float)) and math.isfinite(self.duration)) or self.duration <= 0:
            raise GanavError(f"--duration must be a positive number of seconds, got {self.duration!r}")
        if self.duration > MAX_DURATION_S:
            raise GanavError(f"--duration {self.duration} is above the limit of {MAX_DURATION_S:.0f} s")
        if not 1 <= self.jpeg_quality <= 100:
            raise GanavError(f"--jpeg-quality must be 1..100, got {self.jpeg_quality}")
        step = self.lidar_azimuth_step
        if step is not None and not 0.05 <= step <= 10.0:
            raise GanavError(f"--lidar-azimuth-step must be 0.05..10 degrees, got {step}")
        for name in ("width", "height"):
            value = getattr(self, name)
            if value is not None and not 16 <= value <= 4096:
                raise GanavError(f"--{name} must be 16..4096, got {value}")


@dataclass
class BagReport:
    path: Path
    counts: dict[str, int] = field(default_factory=dict)
    points_per_scan: list[int] = field(default_factory=list)
    image_size: tuple[int, int] = (0, 0)  # width, height
    events: list[str] = field(default_factory=list)
    distance_m: float = 0.0
    route_length_m: float = 0.0
    reached_goal: bool = False
    skipped: bool = False  # the folder already held this very bag
    seconds: float = 0.0


def check_output(out: Path, config: MakeBagConfig) -> bool:
    """True when `out` already holds the bag `config` would make; error when it holds anything else."""
    if out.exists() and not out.is_dir():
        raise GanavError(f"--out {out} is a file, not a folder")
    if not out.exists() or not any(out.iterdir()):
        return False
    origin = bag_origin(out)
    if origin is None:
        raise GanavError(f"--out {out} is not empty and holds no bag; choose a new folder")
    if origin != asdict(config):
        raise GanavError(f"--out {out} already holds a different bag; choose a new folder or remove it")
    return True


def make_bag(out: str | Path, config: MakeBagConfig, progress=None) -> BagReport:
    """Drive the expert route for config.duration seconds and write the bag to `out`."""
    config.validate()
    out = Path(out)
    profile = load_robot(config.robot)
    if check_output(out, config):
        return BagReport(path=out, skipped=True)
    started = time.perf_counter()
    world = make_world(config.scenario, config.seed)
    camera = profile.camera
    if config.width or config.height:
        camera = replace(camera, width=config.width or camera.width, height=config.height or camera.height)
    if config.lidar_azimuth_step is not None:
        profile = replace(profile, lidar=replace(profile.lidar, azimuth_step_deg=config.lidar_azimuth_step))
    noise = OdometryNoise(0.02, 0.02, 0.01, 0.01) if config.odometry_noise else OdometryNoise()
    session = SimSession(world, profile, seed=config.seed, odometry_noise=noise, camera=camera,
                         lidar_noise=config.lidar_noise)
    route = expert_route(world, profile)
    follower = PathFollower(route, profile)
    report = BagReport(path=out, route_length_m=path_length(route), image_size=(camera.width, camera.height))
    schedule = SensorSchedule.for_robot(profile, camera)
    ticks = int(round(config.duration * schedule.physics_rate))
    dt = schedule.dt
    goal = world.goal
    goal_z = float(world.height_at(goal.x, goal.y))
    custom = {GANAV_KEY: json.dumps(asdict(config), sort_keys=True)}
    image_topic = TOPIC_IMAGE_COMPRESSED if config.compressed else TOPIC_IMAGE
    camera_frame, lidar_frame = profile.camera_mount.frame, profile.lidar_mount.frame
    done = False
    with BagWriter(out, custom_data=custom) as bag:
        bag.write(TOPIC_TF_STATIC, m.TF_MESSAGE, m.tf_message(static_transforms(profile), BAG_START_NS), BAG_START_NS,
                  latched=True)
        for tick in range(ticks):
            stamp = BAG_START_NS + tick * schedule.tick_ns
            if schedule.goal_due(tick):
                goal_msg = m.pose_stamped_msg(goal.x, goal.y, goal_z, goal.yaw, stamp)
                bag.write(TOPIC_GOAL, m.POSE_STAMPED, goal_msg, stamp)
            odom = m.odometry_msg(session.odometry(), stamp, child_frame_id=profile.base_frame)
            bag.write(TOPIC_ODOM, m.ODOMETRY, odom, stamp)
            if schedule.camera_due(tick):
                rgb, classes = session.camera_frame()
                if config.compressed:
                    msg = m.compressed_image_msg(rgb, stamp, camera_frame, config.jpeg_quality)
                    bag.write(image_topic, m.COMPRESSED_IMAGE, msg, stamp)
                else:
                    bag.write(image_topic, m.IMAGE, m.image_msg(rgb, stamp, camera_frame), stamp)
                info = m.camera_info_msg(session.intrinsics, stamp, camera_frame)
                bag.write(TOPIC_CAMERA_INFO, m.CAMERA_INFO, info, stamp)
                groups = session.camera_groups(classes)
                bag.write(TOPIC_GROUPS_GT, m.IMAGE, m.image_msg(groups, stamp, camera_frame, "mono8"), stamp)
                bag.write(TOPIC_CLASSES_GT, m.IMAGE, m.image_msg(classes, stamp, camera_frame, "mono8"), stamp)
            if schedule.lidar_due(tick):
                points = session.lidar_scan()
                report.points_per_scan.append(len(points))
                bag.write(TOPIC_POINTS, m.POINT_CLOUD2, m.pointcloud_msg(points, stamp, lidar_frame), stamp)
            x0, y0 = session.robot.x, session.robot.y
            if not done:
                v, w, done = follower.command(session.robot.x, session.robot.y, session.robot.yaw)
            if done:
                v = w = 0.0
            session.step(v, w, dt)
            report.distance_m += math.hypot(session.robot.x - x0, session.robot.y - y0)
            if progress is not None and schedule.goal_due(tick):
                progress(tick * schedule.dt)
        report.counts = dict(bag.counts)
    report.events = [f"{e.time:.2f}s {e.kind} {e.detail}".strip() for e in session.robot.events]
    report.reached_goal = done
    report.seconds = time.perf_counter() - started
    return report

