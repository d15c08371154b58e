"""costmap_node: group masks + CameraInfo + LiDAR + odometry -> ganav/costmap (OccupancyGrid in odom).

Thin: parameters -> CostmapNodeConfig (the core's CostmapConfig under `costmap.`), messages ->
numpy, ganav_core.costmap.SensorAssociator pairs each mask and scan with the odometry pose at its
own stamp (waiting, replacing, dropping: see ganav_core/costmap/poses.py), Costmap integrates,
the grid is published. An odometry jump clears the map (it was built in the old frame). The grid
is published at `publish_rate` when something new went in, stamped with the newest input's
stamp, so an old map never looks new; reliable, transient-local, keep-last 1 (Nav2's costmap QoS).
"""
from __future__ import annotations

import sys
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image, PointCloud2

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
from ganav_core.geometry import pose_matrix
from ganav_core.monitor import DiagnosticLevel, LatencyWindow, StreamHealth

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


class CostmapNode(Node):
    def __init__(self) -> None:
        super().__init__("costmap_node", **NODE_OPTIONS)
        params = configure(self, CostmapNodeConfig, "costmap_node")
        self.cfg = cfg = params.config
        self.costmap = Costmap(cfg.costmap)
        robot = self.costmap.robot
        poses = PoseBuffer(cfg.pose_buffer, cfg.max_pose_gap, 1.5 * robot.max_linear_velocity, cfg.jump_tolerance)
        self.associator = SensorAssociator(poses, cfg.clock_skew_limit, camera_ready=not cfg.camera_info_topic)
        self.health = StreamHealth()
        self.last_done = {"mask": None, "scan": None}  # monotonic time of the last integration
        self.dirty = False
        self.non_finite_points = 0
        self.jumps = 0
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
        if cfg.camera_info_topic:
            self._topics["camera_info"] = self.create_subscription(
                CameraInfo, cfg.camera_info_topic, self._on_camera_info, sensor_qos).topic_name
        self._map_pub = self.create_publisher(OccupancyGrid, cfg.costmap_topic, map_qos)
        self._layer_pubs = {}
        if cfg.publish_layers:
            self._layer_pubs = {"semantic": self.create_publisher(OccupancyGrid, cfg.semantic_topic, map_qos),
                                "elevation": self.create_publisher(OccupancyGrid, cfg.elevation_topic, map_qos)}
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.create_timer(1.0 / cfg.publish_rate, self._publish)
        self.create_timer(1.0 / cfg.diagnostics_rate, self._publish_diagnostics)
        c, t = cfg.costmap, self._topics
        camera = t.get("camera_info", f"the {robot.name} profile's camera")
        self.get_logger().info(
            f"ready: {robot.name}: {t['mask']} + {t['scan']} + {t['odom']} -> {self._map_pub.topic_name} "
            f"({c.cells}x{c.cells} cells of {c.resolution} m in {c.frame}, {c.projection} projection; "
            f"intrinsics from {camera})")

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

    def _on_camera_info(self, msg) -> None:
        try:
            camera = camera_info_to_model(msg)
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
        try:
            mask = conversions.image_to_mask(msg)
        except conversions.BadMessage as exc:
            self._bad(f"mask.{exc.kind}", exc.detail)
            return
        self._act(self.associator.offer("mask", conversions.stamp_to_seconds(msg.header.stamp), mask))

    def _on_points(self, msg) -> None:
        self.health.on_input()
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
        self._act(self.associator.offer("scan", conversions.stamp_to_seconds(msg.header.stamp), points))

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
                self.costmap.update_scan(data, stamp_ns, pose)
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

    # -- outputs ------------------------------------------------------------------------------------
    def _publish(self) -> None:
        if not self.dirty:
            return
        self.dirty = False
        start = time.perf_counter()
        self._map_pub.publish(cost_grid_to_occupancy_grid(self.costmap.grid("fused")))
        for name, pub in self._layer_pubs.items():
            pub.publish(cost_grid_to_occupancy_grid(self.costmap.grid(name)))
        self.health.latencies.setdefault("publish", LatencyWindow()).add(time.perf_counter() - start)

    def _publish_diagnostics(self) -> None:
        snap = self.health.snapshot()
        now = time.monotonic()
        for kind, done in self.last_done.items():
            if done is not None:
                snap[f"{kind}_age_s"] = now - done
        snap["non_finite_points"] = self.non_finite_points
        snap["odom_jumps"] = self.jumps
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
