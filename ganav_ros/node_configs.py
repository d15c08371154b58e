"""The nodes' configuration dataclasses, one per node, free of rclpy so core tests and tools import them.

Each node maps its ROS parameters onto its dataclass (`ganav_ros.params`); the same dataclass
loads the node's file in `params/`. Topic names are relative, so a namespace
(`--ros-args -r __ns:=/robot1`, `ganav-ros launch --namespace robot1`) moves the whole stack;
`/diagnostics` stays absolute, as ROS's own tools expect.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from ganav_core.config import config_to_dict, load_config
from ganav_core.costmap import CostmapConfig
from ganav_core.planner import PlannerConfig, load_planner_config

PLANNER_PREFIX = "planner."


@dataclass(frozen=True)
class SegmentationNodeConfig:
    checkpoint: str | None = None  # None: the shipped checkpoint
    backend: Literal["torch", "onnxruntime"] = "onnxruntime"
    device: Literal["cpu", "cuda"] = "cpu"
    input_size: tuple[int, int] | None = None  # (H, W); None: the checkpoint's
    threads: int = field(default=2, metadata={"min": 1, "max": 256})
    # onnxruntime's idle threads busy-wait for work: off, so they leave the shared cores to the
    # costmap and planner (on for a machine with cores to spare for the segmenter alone)
    spin_wait: bool = False
    # int8: onnxruntime with the convolutions quantized, built once on first use (about half a minute)
    precision: Literal["fp32", "int8"] = "fp32"
    calibration: str | None = None  # int8 ranges from this folder of camera images; None: synthetic frames
    image_topic: str = "camera/image_raw"
    compressed: bool = False  # subscribe <image_topic>/compressed (CompressedImage, JPEG or PNG)
    groups_topic: str = "ganav/groups"
    overlay_topic: str = "ganav/overlay"
    overlay_rate: float = field(default=2.0, metadata={"min": 0.0})  # Hz; 0 disables the overlay
    overlay_alpha: float = field(default=0.5, metadata={"min": 0.0, "max": 1.0})
    queue_depth: int = field(default=1, metadata={"min": 1, "max": 100})
    diagnostics_rate: float = field(default=1.0, metadata={"min": 0.1})
    stale_after: float = field(default=2.0, metadata={"min": 0.0})  # s without input -> STALE
    # samples behind each /diagnostics latency figure and rate (the last N); small for a benchmark's short phases
    stats_window: int = field(default=200, metadata={"min": 10, "max": 100000})


@dataclass(frozen=True)
class CostmapNodeConfig:
    costmap: CostmapConfig = CostmapConfig()
    groups_topic: str = "ganav/groups"
    camera_info_topic: str = "camera/camera_info"  # "": intrinsics from the robot profile's camera
    # CameraInfo's K with its lens (distortion_model, D), or P's left 3x3 with no lens: the
    # intrinsics of a rectified image (image_proc's image_rect) feeding the segmentation node.
    camera_info_matrix: Literal["K", "P"] = "K"
    points_topic: str = "lidar/points"
    odom_topic: str = "odom"
    costmap_topic: str = "ganav/costmap"
    # std_msgs/Float32 r: forget everything further than r m from the robot (the planner's recovery)
    clear_topic: str = "ganav/clear_costmap"
    publish_layers: bool = False  # also the semantic and elevation layers on the two topics below
    semantic_topic: str = "ganav/semantic_cost"
    elevation_topic: str = "ganav/elevation_cost"
    # Hz: the timer that publishes what LiDAR scans added; a new mask is published at once instead
    publish_rate: float = field(default=5.0, metadata={"min": 0.1, "max": 100.0})
    # Hz cap on publishing (masks included), and never more than half the time spent publishing
    max_publish_rate: float = field(default=15.0, metadata={"min": 0.1, "max": 100.0})
    queue_depth: int = field(default=5, metadata={"min": 1, "max": 100})
    pose_buffer: float = field(default=2.0, metadata={"min": 0.1, "max": 60.0})  # s of odometry kept
    max_pose_gap: float = field(default=0.1, metadata={"min": 0.0, "max": 5.0})  # s from a stamp to its pose
    # s: a mask or scan stamped this far from every odometry stamp comes from another clock
    clock_skew_limit: float = field(default=5.0, metadata={"min": 0.1, "max": 1e6})
    jump_tolerance: float = field(default=0.5, metadata={"min": 0.0})  # m beyond the robot's top speed
    # At start, the camera and LiDAR mounts (and base_height from base_footprint) from TF:
    # robot.base_frame -> camera_mount.frame / lidar_mount.frame, waiting up to tf_timeout;
    # what does not arrive keeps the robot profile's value. Needs tf2_ros (apt's ROS).
    mounts_from_tf: bool = False
    tf_timeout: float = field(default=3.0, metadata={"min": 0.1, "max": 60.0})  # s for those lookups together
    diagnostics_rate: float = field(default=1.0, metadata={"min": 0.1})
    stale_after: float = field(default=2.0, metadata={"min": 0.0})  # s without input -> STALE
    # samples behind each /diagnostics latency figure and rate (the last N); small for a benchmark's short phases
    stats_window: int = field(default=200, metadata={"min": 10, "max": 100000})


@dataclass(frozen=True)
class PlannerNodeConfig:
    robot: str = "jackal"  # a robot name (params/robots/<name>.yaml) or a robot file path
    global_frame: str = "odom"  # costmap, odometry and goals must be in it (an empty goal frame is taken as it)
    base_frame: str | None = None  # frame of TwistStamped commands; None: the robot profile's
    costmap_topic: str = "ganav/costmap"
    odom_topic: str = "odom"
    goal_topic: str = "goal_pose"
    cancel_topic: str = "ganav/cancel"  # std_msgs/Empty: drop the goal, stop, go idle
    # std_msgs/Float32 r: the recovery's "clear the costmap beyond r m from the robot", to costmap_node
    clear_topic: str = "ganav/clear_costmap"
    path_topic: str = "ganav/path"
    cmd_vel_topic: str = "cmd_vel"
    # geometry_msgs/TwistStamped instead of Twist (Nav2's enable_stamped_cmd_vel); None: the robot profile's
    stamped_cmd_vel: bool | None = None
    control_rate: float = field(default=10.0, metadata={"min": 1.0, "max": 100.0})  # Hz
    replan_rate: float = field(default=2.0, metadata={"min": 1.0, "max": 50.0})  # Hz, at least 1
    # Hz cap on the replans a new costmap that blocks the current path triggers at once
    max_replan_rate: float = field(default=5.0, metadata={"min": 1.0, "max": 50.0})
    input_timeout: float = field(default=0.5, metadata={"min": 0.01, "max": 60.0})  # s: older inputs stop the robot
    idle_zero_commands: int = field(default=5, metadata={"min": 1, "max": 100})  # zeros sent on going idle
    diagnostics_rate: float = field(default=1.0, metadata={"min": 0.1, "max": 50.0})  # Hz
    # samples behind each /diagnostics latency figure and rate (the last N); small for a benchmark's short phases
    stats_window: int = field(default=200, metadata={"min": 10, "max": 100000})
    planner: PlannerConfig = field(default_factory=PlannerConfig)  # overrides of the robot file's section


def effective_planner_config(robot: str, overrides: Mapping[str, Any]) -> PlannerConfig:
    """The robot file's planner section with the explicitly given `planner.*` values on top."""
    merged = config_to_dict(load_planner_config(robot))
    for name, value in overrides.items():
        *sections, leaf = name[len(PLANNER_PREFIX):].split(".")
        target = merged
        for section in sections:
            target = target.setdefault(section, {})
        target[leaf] = None if value == "" else value
    return load_config(PlannerConfig, merged, where="planner")


@dataclass(frozen=True)
class SimNodeConfig:
    scenario: Literal["walkway", "trail", "dirt_road", "off_road"] = "trail"
    seed: int = field(default=1, metadata={"min": 0})
    robot: str = "jackal"
    time_mode: Literal["real", "sim"] = "sim"
    real_time_factor: float = field(default=1.0, metadata={"min": 0.0})  # sim mode ceiling; 0 = no ceiling
    sync_topic: str = "ganav/groups"  # sim mode: wait for the answer to each camera frame ("" = never)
    sync_timeout: float = field(default=3.0, metadata={"min": 0.0})  # wall seconds
    start_time: float = field(default=1000.0, metadata={"min": 0.0})  # sim seconds at tick 0
    camera_width: int = field(default=0, metadata={"min": 0})  # 0 = the robot profile's camera
    camera_height: int = field(default=0, metadata={"min": 0})
    compressed: bool = False
    jpeg_quality: int = field(default=90, metadata={"min": 1, "max": 100})
    lidar_azimuth_step: float = field(default=0.0, metadata={"min": 0.0, "max": 10.0})  # 0 = the profile's
    cmd_vel_topic: str = "cmd_vel"
    stamped_cmd_vel: bool | None = None  # None: the robot profile's command type, as the robot's base takes it
    cmd_timeout: float = field(default=0.5, metadata={"min": 0.0})  # stop when commands stop (sim time)
    ground_truth: bool = True  # ganav/groups_gt, ganav/classes_gt, ganav/sim/pose
    duration: float = field(default=0.0, metadata={"min": 0.0})  # sim seconds, 0 = run until stopped
    # Goal at this fraction of the expert route (1 = the world's goal): shorter runs for demos and tests.
    goal_route_fraction: float = field(default=1.0, metadata={"min": 0.05, "max": 1.0})
