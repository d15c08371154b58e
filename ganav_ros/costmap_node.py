"""costmap_node: group masks + CameraInfo + LiDAR + odometry -> ganav/costmap (OccupancyGrid in odom).

Thin: parameters -> CostmapNodeConfig (the core's CostmapConfig under `costmap.`), messages ->
numpy, each message's frame checked against the robot profile (ganav_core.frames.SensorFrames:
clouds in the LiDAR's frame or base_link, masks and CameraInfo in the camera's optical frame;
anything else is dropped and counted as bad.<kind>.frame), ganav_core.costmap.SensorAssociator
pairs each mask and scan with the odometry pose at its own stamp (waiting, replacing, dropping:
see ganav_core/costmap/poses.py), Costmap integrates, the grid is published. An odometry jump
clears the map (it was built in the old frame). The grid is published at `publish_rate` when
something new went in, stamped with the newest input's stamp, so an old map never looks new;
reliable, transient-local, keep-last 1 (Nav2's costmap QoS). With `mounts_from_tf` the mounts
come from TF once at start (ganav_ros.tf_lookup).
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image, PointCloud2
from std_msgs.msg import Float32

from ganav_core.costmap import (
    CLOCK,
    DROPPED_OUTCOMES,
    INTEGRATE,
    NO_POSE,
    Costmap,
    InputRejected,
    PoseBuffer,
    SensorAssociator,
)
from ganav_core.frames import SensorFrames
from ganav_core.geometry import pose_matrix
from ganav_core.monitor import DiagnosticLevel, StreamHealth
from ganav_core.planner.schedule import PublishGate
from ganav_core.robots import LENS_MODELS, RobotProfile, load_robot

from . import conversions
from .cloud_conversions import camera_info_to_model, pointcloud2_to_array
from .diagnostics import make_diagnostics, status_level
from .nav_conversions import cost_grid_to_occupancy_grid, odometry_to_state
from .node_configs import CostmapNodeConfig
from .node_runtime import run_node
from .params import NODE_OPTIONS, configure

__all__ = ["CostmapNode", "CostmapNodeConfig", "main"]

# Who stamps each input, for the clock report.
STAMP_SOURCES = {"scan": "the LiDAR driver", "mask": "the camera driver (a mask carries its image's stamp)"}
# The subscription each message kind of the frame checks arrives on.
FRAME_TOPICS = {"cloud": "scan", "mask": "mask", "camera_info": "camera_info"}


class CostmapNode(Node):
    def __init__(self, parameter_overrides=None) -> None:
        """`parameter_overrides` (rclpy Parameters) win over files and `-p`: how ganav_stack gives each node its own."""
        super().__init__("costmap_node", parameter_overrides=parameter_overrides, **NODE_OPTIONS)
        params = configure(self, CostmapNodeConfig, "costmap_node")
        self.cfg = cfg = params.config
        robot = load_robot(cfg.costmap.robot)
        if cfg.mounts_from_tf:
            robot = self._mounts_from_tf(robot)
        self.costmap = Costmap(cfg.costmap, robot=robot)
        self.frames = SensorFrames.from_profile(robot)
        self._lens_reported = False
        poses = PoseBuffer(cfg.pose_buffer, cfg.max_pose_gap, 1.5 * robot.max_linear_velocity, cfg.jump_tolerance)
        self.associator = SensorAssociator(poses, cfg.clock_skew_limit, camera_ready=not cfg.camera_info_topic)
        self.health = StreamHealth(cfg.stats_window)
        self.last_done = {"mask": None, "scan": None}  # monotonic time of the last integration
        self.dirty = False
        self.non_finite_points = 0
        self.jumps = 0
        self.clears = 0
        self._bad_reported = 0
        sensor_qos = QoSProfile(depth=cfg.queue_depth, reliability=ReliabilityPolicy.BEST_EFFORT,
                                history=HistoryPolicy.KEEP_LAST)
        map_qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._topics = {
            "mask": self.create_subscription(Image, cfg.groups_topic, self._on_mask, sensor_qos).topic_name,
            "scan": self.create_subscription(PointCloud2, cfg.points_topic, self._on_points, sensor_qos).topic_name,
            "odom": self.create_subscription(Odometry, cfg.odom_topic, self._on_odom, QoSProfile(
                depth=50, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST)).topic_name,
        }
        self._topics["clear"] = self.create_subscription(Float32, cfg.clear_topic, self._on_clear,
                                                         QoSProfile(depth=5)).topic_name
        if cfg.camera_info_topic:
            self._topics["camera_info"] = self.create_subscription(
                CameraInfo, cfg.camera_info_topic, self._on_camera_info, sensor_qos).topic_name
        self._map_pub = self.create_publisher(OccupancyGrid, cfg.costmap_topic, map_qos)
        self._layer_pubs = {}
        if cfg.publish_layers:
            self._layer_pubs = {"semantic": self.create_publisher(OccupancyGrid, cfg.semantic_topic, map_qos),
                                "elevation": self.create_publisher(OccupancyGrid, cfg.elevation_topic, map_qos)}
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        # A new mask goes out at once (within max_publish_rate); the timer publishes what scans added.
        self.publish_gate = PublishGate(cfg.max_publish_rate)
        self.create_timer(1.0 / cfg.publish_rate, self._publish)
        self.create_timer(1.0 / cfg.diagnostics_rate, self._publish_diagnostics)
        c, t = cfg.costmap, self._topics
        camera = t.get("camera_info", f"the {robot.name} profile's camera")
        self.get_logger().info(
            f"ready: {robot.name}: {t['mask']} + {t['scan']} + {t['odom']} -> {self._map_pub.topic_name} "
            f"({c.cells}x{c.cells} cells of {c.resolution} m in {c.frame}, {c.projection} projection; "
            f"intrinsics from {camera}; clouds in {self.frames.expected('cloud')}, masks in "
            f"{self.frames.camera_frame!r})")

    def _mounts_from_tf(self, robot: RobotProfile) -> RobotProfile:
        """The profile with the mounts TF gives at start; the profile's own where it gives none (one log line)."""
        from .tf_lookup import mounts_from_buffer, open_tf_buffer

        source = str(robot.path) if robot.path else "robot file"
        buffer, close, why = open_tf_buffer(self)
        if buffer is None:
            self.get_logger().warning(f"mounts_from_tf: {why}; using the {robot.name} profile's mounts ({source})")
            return robot
        try:
            found = mounts_from_buffer(buffer, robot, self.cfg.tf_timeout)
        finally:
            close()
        log = self.get_logger().warning if found.problems else self.get_logger().info
        log(found.summary(source))
        return found.profile

    # -- inputs -------------------------------------------------------------------------------------
    def _bad(self, kind: str, detail: str) -> None:
        if self.health.on_bad(kind, detail):
            self.get_logger().warning(f"dropping input: {kind}: {detail} "
                                      "(further ones are counted on /diagnostics)")

    def _on_odom(self, msg) -> None:
        try:
            state = odometry_to_state(msg)
        except conversions.BadMessage as exc:
            self._bad(f"odom.{exc.kind}", exc.detail)
            return
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        pose = pose_matrix((p.x, p.y, p.z), (q.x, q.y, q.z, q.w))
        problem, decisions = self.associator.add_pose(state.pose.stamp, pose)
        if problem == "out_of_order":
            self._bad("odom.out_of_order", f"odometry stamp {state.pose.stamp:.3f} s is not after the last")
        elif problem == "jump":
            self.jumps += 1
            self._bad("odom.jump", f"odometry jumped to ({p.x:.2f}, {p.y:.2f}); the map was cleared")
            self.costmap.reset(int(round(state.pose.stamp * 1e9)))
            self.dirty = True
        self._act(decisions)

    def _on_clear(self, msg) -> None:
        radius = float(msg.data)
        if not math.isfinite(radius) or radius < 0.0:
            self._bad("clear.radius", f"clear radius {radius!r} is not a distance in metres (0 or more)")
            return
        cleared = self.costmap.clear_outside(radius)
        self.clears += 1
        self.dirty = True
        kept = self.costmap.kept_radius(radius)
        self.get_logger().info(f"cleared the costmap beyond {kept:g} m from the robot ({cleared} cells forgotten)")

    def _bad_frame(self, kind: str, frame_id: str) -> None:
        """Drop a message whose frame the profile does not name; report it once, naming the fix."""
        detail = self.frames.mismatch(kind, frame_id)
        if self.health.on_bad(f"{kind}.frame", detail):
            self.get_logger().warning(f"{self._topics[FRAME_TOPICS[kind]]}: dropping {detail} (further ones are "
                                      f"counted on /diagnostics as bad.{kind}.frame)")

    def _unknown_lens(self, model: str) -> None:
        if self._lens_reported:
            return
        self._lens_reported = True
        known = ", ".join(m for m in LENS_MODELS if m != "none")
        self.get_logger().warning(
            f"{self._topics['camera_info']}: distortion_model {model} is not one of {known}; the image is taken "
            "as undistorted. Rectify it (image_proc) and set camera_info_matrix: P for its intrinsics")

    def _on_camera_info(self, msg) -> None:
        if not self.frames.is_camera_frame(msg.header.frame_id):
            self._bad_frame("camera_info", msg.header.frame_id)
            return
        try:
            camera = camera_info_to_model(msg, self.cfg.camera_info_matrix, self._unknown_lens)
        except conversions.BadMessage as exc:
            if exc.kind == "uncalibrated":
                self._uncalibrated(exc.detail)
            else:
                self._bad(f"camera_info.{exc.kind}", exc.detail)
            return
        self.costmap.set_camera(camera)
        if not self.associator.camera_ready:
            self._act(self.associator.set_camera_ready())

    def _uncalibrated(self, detail: str) -> None:
        if not self.health.on_bad("camera_info.uncalibrated", detail):
            return
        spec = self.costmap.robot.camera
        meanwhile = ("masks keep the last calibrated intrinsics" if self.associator.camera_ready else
                     "masks wait for a calibrated one")
        self.get_logger().warning(
            f"{self._topics['camera_info']}: {detail}; {meanwhile}. Calibrate the camera, or set "
            f"camera_info_topic: \"\" (-p camera_info_topic:='') to use the {self.costmap.robot.name} profile's "
            f"camera ({spec.width}x{spec.height}, {spec.horizontal_fov_deg} deg wide) "
            "(further ones are counted on /diagnostics as bad.camera_info.uncalibrated)")

    def _on_mask(self, msg) -> None:
        self.health.on_input()
        if not self.frames.is_camera_frame(msg.header.frame_id):
            self._bad_frame("mask", msg.header.frame_id)
            return
        try:
            mask = conversions.image_to_mask(msg)
        except conversions.BadMessage as exc:
            self._bad(f"mask.{exc.kind}", exc.detail)
            return
        self._act(self.associator.offer("mask", conversions.stamp_to_seconds(msg.header.stamp), mask))

    def _on_points(self, msg) -> None:
        self.health.on_input()
        cloud_frame = self.frames.cloud_frame(msg.header.frame_id)
        if cloud_frame is None:
            self._bad_frame("cloud", msg.header.frame_id)
            return
        try:
            points = pointcloud2_to_array(msg)
        except conversions.BadMessage as exc:
            self._bad(f"cloud.{exc.kind}", exc.detail)
            return
        finite = np.isfinite(points).all(axis=1)
        if not finite.any():
            self._bad("cloud.empty", f"cloud of {len(points)} points has no finite point")
            return
        self.non_finite_points += int(finite.size - np.count_nonzero(finite))
        # None: the costmap's LiDAR mount; a cloud already in base_link goes in as it is.
        base_T_sensor = np.eye(4) if cloud_frame == "base" else None
        self._act(self.associator.offer("scan", conversions.stamp_to_seconds(msg.header.stamp),
                                        (points, base_T_sensor)))

    def _act(self, decisions) -> None:
        """Carry out the associator's decisions, in their order."""
        for d in decisions:
            if d.outcome == INTEGRATE:
                self._integrate(d.kind, d.stamp, d.data, d.pose)
            elif d.outcome in DROPPED_OUTCOMES:
                self.health.on_drop()  # never integrated: replaced by a newer one, or cleared by a jump
            elif d.outcome == NO_POSE:
                self._bad(f"{d.kind}.no_pose", f"no odometry within {self.cfg.max_pose_gap} s of {d.stamp:.3f} s")
            elif d.outcome == CLOCK:
                self._report_clock(d)

    def _report_clock(self, d) -> None:
        detail = f"stamp {d.stamp:.1f} s is {abs(d.skew):.1f} s from odometry ({d.reference:.1f} s)"
        if not self.health.on_bad(f"{d.kind}.clock", detail):
            return
        side = "ahead of" if d.skew > 0 else "behind"
        self.get_logger().warning(
            f"{self._topics[d.kind]} stamp {d.stamp:.1f} s is {abs(d.skew):.1f} s {side} odometry "
            f"({self._topics['odom']} at {d.reference:.1f} s, more than clock_skew_limit "
            f"{self.cfg.clock_skew_limit} s): {STAMP_SOURCES[d.kind]} runs on its own clock (not the system "
            f"clock / use_sim_time mismatch); dropping these (counted on /diagnostics as bad.{d.kind}.clock)")

    def _integrate(self, kind: str, stamp: float, data, pose) -> None:
        start = time.perf_counter()
        stamp_ns = int(round(stamp * 1e9))
        try:
            if kind == "scan":
                points, base_T_sensor = data
                if base_T_sensor is None:
                    self.costmap.update_scan(points, stamp_ns, pose)
                else:
                    self.costmap.update_scan(points, stamp_ns, pose, base_T_sensor=base_T_sensor)
            else:
                self.costmap.update_mask(data, stamp_ns, pose)
        except InputRejected as exc:
            self._bad(f"{kind}.{exc.kind}", exc.detail)
            return
        except Exception as exc:  # never let one input kill the node
            self._bad(f"{kind}.processing", f"{type(exc).__name__}: {exc}")
            return
        self.dirty = True
        self.last_done[kind] = time.monotonic()
        self.health.on_output(**{f"{kind}_update": time.perf_counter() - start})
        if kind == "mask":
            self._publish()

    # -- outputs ------------------------------------------------------------------------------------
    def _publish(self) -> None:
        """After each mask and on the timer: the fused grid, if something new went in and the gate
        lets it out."""
        now = time.monotonic()
        if not self.dirty or not self.publish_gate.ready(now):
            return
        self.dirty = False
        start = time.perf_counter()
        self._map_pub.publish(cost_grid_to_occupancy_grid(self.costmap.grid("fused")))
        for name, pub in self._layer_pubs.items():
            pub.publish(cost_grid_to_occupancy_grid(self.costmap.grid(name)))
        took = time.perf_counter() - start
        self.publish_gate.published(now, took)
        self.health.add_latency("publish", took)

    def _publish_diagnostics(self) -> None:
        snap = self.health.snapshot()
        now = time.monotonic()
        for kind, done in self.last_done.items():
            if done is not None:
                snap[f"{kind}_age_s"] = now - done
        snap["non_finite_points"] = self.non_finite_points
        snap["odom_jumps"] = self.jumps
        snap["clears"] = self.clears
        snap["map_stamp_s"] = self.costmap.stamp_ns * 1e-9
        bad = snap["bad_messages"]
        level, message = status_level(snap, self.cfg.stale_after, bad - self._bad_reported)
        self._bad_reported = bad
        if level < DiagnosticLevel.WARN:
            for kind in ("mask", "scan"):
                age = snap.get(f"{kind}_age_s")
                if age is None or age > self.cfg.stale_after:
                    level = DiagnosticLevel.WARN
                    message = f"no {kind} integrated yet" if age is None else f"no {kind} integrated for {age:.1f} s"
                    break
        self._diag_pub.publish(make_diagnostics(self.get_clock().now().to_msg(), "ganav/costmap_node",
                                                "costmap", level, message, snap))


def main(args=None) -> int:
    return run_node("costmap_node", CostmapNode, args)


if __name__ == "__main__":
    sys.exit(main())
