"""segmentation_node: camera images -> ganav/groups (mono8 group ids) and a throttled overlay.

Thin: parameters -> SegmentationNodeConfig, message <-> numpy, one Segmenter call, publish. The
subscription callback only stores the newest frame; a worker thread segments it, so a slow network
never builds a queue: a frame replaced before its turn is counted as dropped.
"""
from __future__ import annotations

import sys
import threading
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CompressedImage, Image

from ganav_core.groups.grouping import overlay
from ganav_core.inference import Segmenter
from ganav_core.monitor import StreamHealth

from . import conversions
from .diagnostics import make_diagnostics, status_level
from .node_configs import SegmentationNodeConfig
from .node_runtime import run_node
from .params import NODE_OPTIONS, configure

__all__ = ["SegmentationNode", "SegmentationNodeConfig", "main"]


class SegmentationNode(Node):
    def __init__(self, parameter_overrides=None) -> None:
        """`parameter_overrides` (rclpy Parameters) win over files and `-p`: how ganav_stack gives each node its own."""
        super().__init__("segmentation_node", parameter_overrides=parameter_overrides, **NODE_OPTIONS)
        self.cfg = cfg = configure(self, SegmentationNodeConfig, "segmentation_node").config
        if cfg.precision == "int8":
            self.get_logger().info("precision int8: using the cached int8 graph, or building it (once, about half "
                                   "a minute)")
        self.segmenter = Segmenter(cfg.checkpoint, cfg.backend, cfg.device, cfg.input_size, cfg.threads,
                                   precision=cfg.precision, calibration=cfg.calibration,
                                   spin_wait=cfg.spin_wait)
        self.segmenter(np.zeros((*self.segmenter.input_size, 3), np.uint8))  # warm up before frames arrive
        self.health = StreamHealth(cfg.stats_window)
        self._pending = None
        self._lock = threading.Condition()
        self._running = True
        self._bad_reported = 0
        self._mono_reported = False
        self._last_overlay = -1e9
        sensor_qos = QoSProfile(depth=cfg.queue_depth, reliability=ReliabilityPolicy.BEST_EFFORT,
                                history=HistoryPolicy.KEEP_LAST)
        out_qos = QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
        topic = cfg.image_topic + "/compressed" if cfg.compressed else cfg.image_topic
        self._convert = conversions.compressed_to_rgb if cfg.compressed else self._raw_to_rgb
        self.create_subscription(CompressedImage if cfg.compressed else Image, topic, self._on_image, sensor_qos)
        self._groups_pub = self.create_publisher(Image, cfg.groups_topic, out_qos)
        self._overlay_pub = self.create_publisher(Image, cfg.overlay_topic, out_qos) if cfg.overlay_rate > 0 else None
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.create_timer(1.0 / cfg.diagnostics_rate, self._publish_diagnostics)
        self._worker = threading.Thread(target=self._work, name="segmentation", daemon=True)
        self._worker.start()
        height, width = self.segmenter.input_size
        self.get_logger().info(
            f"ready: segmenting {self.resolve_topic_name(topic)} with {self.segmenter.meta.get('variant', '?')} "
            f"on {cfg.backend}/{cfg.device} ({cfg.precision}) at {height}x{width} -> "
            f"{self.resolve_topic_name(cfg.groups_topic)}")

    def _raw_to_rgb(self, msg) -> np.ndarray:
        rgb = conversions.image_to_rgb(msg)
        if not self._mono_reported and conversions.is_mono_encoding(str(msg.encoding)):
            self._mono_reported = True
            self.get_logger().warning(f"the camera sends {msg.encoding!r} (grey) frames: they are segmented as "
                                      "grey RGB, but the network was trained on colour, so expect poorer masks")
        return rgb

    def _on_image(self, msg, info) -> None:  # two arguments: rclpy then passes the message info
        sequence = info.get("publication_sequence_number")
        self.health.on_input(sequence if isinstance(sequence, int) and sequence > 0 else None)
        with self._lock:
            if self._pending is not None:
                self.health.on_drop()  # the older frame never started: newest frame wins
            self._pending = (msg, time.perf_counter())
            self._lock.notify()

    def _work(self) -> None:
        while True:
            with self._lock:
                while self._pending is None and self._running:
                    self._lock.wait(0.2)
                if not self._running:
                    return
                (msg, received), self._pending = self._pending, None
            try:
                self._process(msg, received)
            except conversions.BadMessage as exc:
                if self.health.on_bad(exc.kind, exc.detail):
                    self.get_logger().warning(f"dropping malformed image ({exc}); further ones are counted "
                                              "on /diagnostics")
            except Exception as exc:  # never let one frame kill the node
                if not self._running or not self.context.ok():
                    return  # shutting down: the publisher went away under us
                if self.health.on_bad("processing", str(exc)):
                    self.get_logger().error(f"frame failed: {type(exc).__name__}: {exc}")

    def _process(self, msg, received: float) -> None:
        begun = time.perf_counter()  # received -> begun: the frame waited for the one before it
        rgb = self._convert(msg)
        start = time.perf_counter()
        mask = self.segmenter(rgb)
        done = time.perf_counter()
        inference = done - start
        self._groups_pub.publish(conversions.mask_to_image(mask, msg.header))
        publish = time.perf_counter() - done
        now = self.get_clock().now()
        if self._overlay_pub is not None and time.monotonic() - self._last_overlay >= 1.0 / self.cfg.overlay_rate:
            self._last_overlay = time.monotonic()
            blend = overlay(rgb, mask, self.segmenter.grouping, self.cfg.overlay_alpha)
            self._overlay_pub.publish(conversions.rgb_to_image(blend, msg.header))
        # end_to_end: from the camera stamp (meaningful on live or /clock time); in_node: from receipt.
        stamp = conversions.stamp_to_seconds(msg.header.stamp)
        self.health.on_output(inference=inference, in_node=time.perf_counter() - received,
                              end_to_end=now.nanoseconds * 1e-9 - stamp, wait=begun - received, decode=start - begun,
                              publish=publish)

    def _publish_diagnostics(self) -> None:
        snap = self.health.snapshot()
        bad = snap["bad_messages"]
        level, message = status_level(snap, self.cfg.stale_after, bad - self._bad_reported)
        self._bad_reported = bad
        self._diag_pub.publish(make_diagnostics(self.get_clock().now().to_msg(), "ganav/segmentation_node",
                                                "camera", level, message, snap))

    def destroy_node(self) -> None:
        with self._lock:
            self._running = False
            self._lock.notify()
        self._worker.join(timeout=5.0)
        super().destroy_node()


def main(args=None) -> int:
    return run_node("segmentation_node", SegmentationNode, args)


if __name__ == "__main__":
    sys.exit(main())
