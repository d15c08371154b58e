"""costmap_node: group masks + CameraInfo + LiDAR + odometry -> /ganav/costmap (OccupancyGrid in odom).

Thin: parameters -> CostmapNodeConfig (the core's CostmapConfig under `costmap.`), messages ->
numpy, ganav_core.costmap does the rest. Each mask and scan takes the odometry pose nearest its
own stamp from a short buffer; one that arrives before the odometry covering its stamp (or a
mask before the first CameraInfo) waits, only the newest of each kind: a replaced one counts as
dropped. An odometry jump clears the
map (it was built in the old frame). The grid is published at `publish_rate` when something
new went in, stamped with the newest input's stamp, so an old map never looks new; reliable,
transient-local, keep-last 1 (Nav2's costmap QoS).
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field

from ganav_core.costmap import CostmapConfig
from ganav_core.monitor import LatencyWindow, StreamHealth


@dataclass(frozen=True)
class CostmapNodeConfig:
    costmap: CostmapConfig = CostmapConfig()
    groups_topic: str = "/ganav/groups"
    camera_info_topic: str = "/camera/camera_info"  # "": intrinsics from the robot profile's camera
    points_topic: str = "/lidar/points"
    odom_topic: str = "/odom"
    costmap_topic: str = "/ganav/costmap"
    publish_layers: bool = False  # also the semantic and elevation layers on the two topics below
    semantic_topic: str = "/ganav/semantic_cost"
    elevation_topic: str = "/ganav/elevation_cost"
    publish_rate: float = field(default=5.0, metadata={"min": 0.1, "max": 100.0})  # Hz
    queue_depth: int = field(default=5, metadata={"min": 1, "max": 100})
    pose_buffer: float = field(default=2.0, metadata={"min": 0.1, "max": 60.0})  # s of odometry kept
    max_pose_gap: float = field(default=0.1, metadata={"min": 0.0, "max": 5.0})  # s from a stamp to its pose
    jump_tolerance: float = field(default=0.5, metadata={"min": 0.0})  # m beyond the robot's top speed
    diagnostics_rate: float = field(default=1.0, metadata={"min": 0.1})
    stale_after: float = field(default=2.0, metadata={"min": 0.0})  # s without input -> STALE


def main(args=None) -> int:
    from .node_runtime import run_node

    return run_node("costmap_node", CostmapNode, args)


def _build_node_class():
    import numpy as np
    from diagnostic_msgs.msg import DiagnosticArray
    from nav_msgs.msg import OccupancyGrid, Odometry
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import CameraInfo, Image, PointCloud2

    from ganav_core.costmap import Costmap, InputRejected, PoseBuffer
    from ganav_core.geometry import pose_matrix

    from . import conversions
    from .cloud_conversions import camera_info_to_model, pointcloud2_to_array
    from .diagnostics import WARN, make_diagnostics, status_level
    from .nav_conversions import cost_grid_to_occupancy_grid, odometry_to_state
    from .params import declare_config, read_config

    class _CostmapNode(Node):
        def __init__(self) -> None:
            super().__init__("costmap_node")
            declare_config(self, CostmapNodeConfig)
            self.cfg = cfg = read_config(self, CostmapNodeConfig, "costmap_node")
            self.costmap = Costmap(cfg.costmap)
            robot = self.costmap.robot
            self.poses = PoseBuffer(cfg.pose_buffer, cfg.max_pose_gap, 1.5 * robot.max_linear_velocity,
                                    cfg.jump_tolerance)
            self.health = StreamHealth()
            self.camera_ready = not cfg.camera_info_topic
            self.pending: dict[str, tuple[float, object]] = {}  # kind -> (stamp s, decoded input)
            self.last_done = {"mask": None, "scan": None}  # monotonic time of the last integration
            self.dirty = False
            self.non_finite_points = 0
            self.jumps = 0
            self._bad_reported = 0
            sensor_qos = QoSProfile(depth=cfg.queue_depth, reliability=ReliabilityPolicy.BEST_EFFORT,
                                    history=HistoryPolicy.KEEP_LAST)
            map_qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
            self.create_subscription(Image, cfg.groups_topic, self._on_mask, sensor_qos)
            self.create_subscription(PointCloud2, cfg.points_topic, self._on_points, sensor_qos)
            self.create_subscription(Odometry, cfg.odom_topic, self._on_odom, QoSProfile(
                depth=50, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST))
            if cfg.camera_info_topic:
                self.create_subscription(CameraInfo, cfg.camera_info_topic, self._on_camera_info, sensor_qos)
            self._map_pub = self.create_publisher(OccupancyGrid, cfg.costmap_topic, map_qos)
            self._layer_pubs = {}
            if cfg.publish_layers:
                self._layer_pubs = {"semantic": self.create_publisher(OccupancyGrid, cfg.semantic_topic, map_qos),
                                    "elevation": self.create_publisher(OccupancyGrid, cfg.elevation_topic, map_qos)}
            self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
            self.create_timer(1.0 / cfg.publish_rate, self._publish)
            self.create_timer(1.0 / cfg.diagnostics_rate, self._publish_diagnostics)
            c = cfg.costmap
            self.get_logger().info(
                f"{robot.name}: {cfg.groups_topic} + {cfg.points_topic} + {cfg.odom_topic} -> {cfg.costmap_topic} "
                f"({c.cells}x{c.cells} cells of {c.resolution} m in {c.frame}, {c.projection} projection)")

        # -- inputs ---------------------------------------------------------------------------------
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
            problem = self.poses.add(state.pose.stamp, pose)
            if problem == "out_of_order":
                self._bad("odom.out_of_order", f"odometry stamp {state.pose.stamp:.3f} s is not after the last")
                return
            if problem == "jump":
                self.jumps += 1
                self._bad("odom.jump", f"odometry jumped to ({p.x:.2f}, {p.y:.2f}); the map was cleared")
                self.costmap.reset(int(round(state.pose.stamp * 1e9)))
                self.pending.clear()
                self.dirty = True
            self._drain()

        def _on_camera_info(self, msg) -> None:
            try:
                self.costmap.set_camera(camera_info_to_model(msg))
            except conversions.BadMessage as exc:
                self._bad(exc.kind, exc.detail)
                return
            if not self.camera_ready:
                self.camera_ready = True
                self._drain()

        def _on_mask(self, msg) -> None:
            self.health.on_input()
            try:
                mask = conversions.image_to_mask(msg)
            except conversions.BadMessage as exc:
                self._bad(f"mask.{exc.kind}", exc.detail)
                return
            self._queue("mask", conversions.stamp_to_seconds(msg.header.stamp), mask)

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
            self._queue("scan", conversions.stamp_to_seconds(msg.header.stamp), points)

        def _queue(self, kind: str, stamp: float, data) -> None:
            if kind in self.pending:
                self.health.on_drop()  # never integrated: a newer one replaces it
            self.pending[kind] = (stamp, data)
            self._drain()

        def _drain(self) -> None:
            """Integrate the waiting inputs whose odometry has arrived, oldest first."""
            for kind, (stamp, data) in sorted(self.pending.items(), key=lambda item: item[1][0]):
                if kind == "mask" and not self.camera_ready:
                    continue  # its intrinsics come with the first CameraInfo
                if not self.poses.covers(stamp):
                    continue  # the odometry at its stamp has not arrived yet
                del self.pending[kind]
                hit = self.poses.nearest(stamp)
                if hit is None:
                    self._bad(f"{kind}.no_pose", f"no odometry within {self.cfg.max_pose_gap} s of {stamp:.3f} s")
                    continue
                self._integrate(kind, stamp, data, hit.pose)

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

        # -- outputs --------------------------------------------------------------------------------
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
            if level < WARN:
                for kind in ("mask", "scan"):
                    age = snap.get(f"{kind}_age_s")
                    if age is None or age > self.cfg.stale_after:
                        level, message = WARN, (f"no {kind} integrated yet" if age is None else
                                                f"no {kind} integrated for {age:.1f} s")
                        break
            self._diag_pub.publish(make_diagnostics(self.get_clock().now().to_msg(), "ganav/costmap_node",
                                                    "costmap", level, message, snap))

    return _CostmapNode


def CostmapNode():  # noqa: N802 - a factory so importing this module does not need rclpy
    return _build_node_class()()


if __name__ == "__main__":
    sys.exit(main())
