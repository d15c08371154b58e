"""Which of a bag's topics the stack can use, and the `ganav-ros replay` flags that wire them (no ROS).

The stack's inputs (relative to its namespace): `camera/image_raw` (sensor_msgs/Image) or
`camera/image_raw/compressed` (CompressedImage, with segmentation_node's `compressed: true`),
`camera/camera_info`, `lidar/points` (PointCloud2 with x, y, z) and `odom` (nav_msgs/Odometry), plus
`/tf_static` and `/tf` for `mounts_from_tf` and `ganav-ros robot-profile`.

Clearpath's ROS 2 Jazzy robots publish under `/<namespace>/` (e.g. `/j100_0000/`); their names, from
clearpathrobotics/clearpath_config (sensors/types/sensor.py: `<namespace>/sensors/<type>_<index>/
<topic>`; sensors/types/cameras.py: `color/image`, `color/camera_info`, the compress republisher's
default output `compressed`, RealSense `depth/image`, `depth/camera_info`, `points`;
sensors/types/lidars_3d.py: `points`, frame `lidar3d_<index>_laser`) and clearpath_common
(clearpath_control/launch/localization.launch.py: robot_localization's ekf_node, its
`odometry/filtered` remapped to `platform/odom/filtered`, its `/tf`, `/tf_static` and `/diagnostics`
into the namespace; config/j100/localization.yaml: wheel odometry fused with the IMU's yaw rate, in
`odom` -> `base_link`, 50 Hz): `sensors/camera_0/color/image`,
`sensors/camera_0/color/compressed`, `sensors/camera_0/color/camera_info`, `sensors/lidar3d_0/points`,
`platform/odom/filtered`, and TF on `/<namespace>/tf` and `/<namespace>/tf_static`.

Choices, best first: a colour camera (by encoding, then by name: depth, infrared and mono streams
and the stack's own outputs last), raw before compressed of the same camera (lossless, no JPEG
decode); the CameraInfo with the camera's frame id and most of its namespace; a cloud with x, y, z
(float32 preferred) named like a LiDAR, not a depth camera's; an EKF-filtered odometry in `odom`
before wheel odometry and before odometry in a global frame (`map`, `utm`: it jumps).
"""
from __future__ import annotations

import re
import shlex
from dataclasses import dataclass, field
from pathlib import Path

from .messages import CAMERA_INFO, COMPRESSED_IMAGE, IMAGE, ODOMETRY, POINT_CLOUD2, TF_MESSAGE

STACK_TOPICS = {"camera": "/camera/image_raw", "camera_compressed": "/camera/image_raw/compressed",
                "camera_info": "/camera/camera_info", "lidar": "/lidar/points", "odom": "/odom",
                "tf_static": "/tf_static", "tf": "/tf"}
COLOUR_ENCODINGS = {"rgb8", "bgr8", "rgba8", "bgra8", "rgb16", "bgr16", "rgba16", "bgra16", "8UC3", "8UC4",
                    "yuv422", "uyvy", "yuv422_yuy2", "yuyv", "bayer_rggb8", "bayer_bggr8", "bayer_gbrg8",
                    "bayer_grbg8", "bayer_rggb16", "bayer_bggr16", "bayer_gbrg16", "bayer_grbg16"}
DEPTH_ENCODINGS = {"16UC1", "32FC1"}
MONO_ENCODINGS = {"mono8", "mono16", "8UC1"}
LIDAR_WORDS = ("lidar", "velodyne", "ouster", "os_cloud", "hesai", "pandar", "livox", "rslidar", "laser")
CAMERA_WORDS = ("camera", "depth", "realsense", "stereo", "zed", "oak")


@dataclass
class Suggestion:
    role: str  # camera, camera_info, lidar, odom, tf_static, tf
    topic: str  # the bag's topic
    target: str  # the stack's topic
    reason: str
    others: list[str] = field(default_factory=list)  # other candidates, best first

    def to_dict(self) -> dict:
        return {"topic": self.topic, "target": self.target, "reason": self.reason, "others": list(self.others)}


@dataclass
class Wiring:
    suggestions: dict[str, Suggestion] = field(default_factory=dict)
    parameters: dict[str, dict[str, object]] = field(default_factory=dict)  # node -> {parameter: value}
    notes: list[str] = field(default_factory=list)

    @property
    def remaps(self) -> list[str]:
        """FROM:=TO for each chosen topic whose name is not already the stack's."""
        return [f"{s.topic}:={s.target}" for s in self.suggestions.values() if s.topic != s.target]

    def replay_args(self) -> list[str]:
        """The `ganav-ros replay` arguments after BAG: the chosen topics only, renamed for the stack."""
        args = ["--topics", *(s.topic for s in self.suggestions.values())] if self.suggestions else []
        return args + (["--remap", *self.remaps] if self.remaps else [])

    def command(self, bag) -> str:
        return shlex.join(["ganav-ros", "replay", str(bag), *self.replay_args()])

    def to_dict(self, bag) -> dict:
        return {"suggestions": {role: s.to_dict() for role, s in self.suggestions.items()},
                "remaps": self.remaps, "parameters": self.parameters, "notes": list(self.notes),
                "replay_args": self.replay_args(), "command": self.command(bag)}

    def describe(self, bag) -> list[str]:
        lines = ["Wiring into the stack:"]
        width = max([len(s.topic) for s in self.suggestions.values()] + [0])
        for role, s in self.suggestions.items():
            lines.append(f"  {role:<11}  {s.topic:<{width}}  -> {s.target}  ({s.reason})")
            if s.others:
                lines.append(f"  {'':<11}  also: {', '.join(s.others)}")
        for node, params in self.parameters.items():
            lines.append(f"  {node}: " + ", ".join(f"{k}: {_yaml(v)}" for k, v in params.items()))
        lines += [f"  note: {note}" for note in self.notes]
        if self.suggestions:
            args, topics = self.replay_args(), len(self.suggestions) + 1
            parts = [shlex.join(["ganav-ros", "replay", str(bag)]), shlex.join(args[:topics])]
            if self.remaps:
                parts.append(shlex.join(args[topics:]))
            lines += ["", "Replay it into the stack (add --clock, and --use-sim-time to `ganav-ros launch`, "
                          "for the planner):", "  " + " \\\n    ".join(parts)]
        return lines


def _yaml(value) -> str:
    return str(value).lower() if isinstance(value, bool) else repr(value) if isinstance(value, str) else str(value)


def _words(topic: str) -> set[str]:
    return set(re.split(r"[/_]+", topic.lower())) - {""}


def _has(topic: str, words) -> bool:
    name = topic.lower()
    return any(w in name for w in words)


def _camera_score(info, frames_with_info: set[str]) -> tuple[float, str]:
    encoding = str(info.detail.get("encoding", ""))
    fmt = str(info.detail.get("format", "")).lower()
    words = _words(info.topic)
    score, why = 0.0, []
    if "ganav" in words:
        return -1000.0, "the stack's own output"
    if words & {"depth", "disparity", "confidence"} or encoding in DEPTH_ENCODINGS or "compresseddepth" in fmt:
        return -100.0, "a depth stream"
    if words & {"ir", "infra", "infra1", "infra2", "infrared", "thermal"}:
        score, why = score - 50, ["infrared"]
    if encoding in COLOUR_ENCODINGS:
        score, why = score + 20, [*why, f"colour ({encoding})"]
    elif encoding in MONO_ENCODINGS:
        score, why = score - 30, [*why, f"mono ({encoding})"]
    if words & {"color", "colour", "rgb"}:
        score, why = score + 10, why or ["colour by name"]
    if "rect" in info.topic.lower():
        score -= 2
    if info.frame_ids and info.frame_ids[0] in frames_with_info:
        score += 5
    if info.msgtype == IMAGE:
        score, why = score + 1, [*why, "raw"]
    else:
        why.append("JPEG" if "jpeg" in fmt else (fmt.split(";")[-1].strip() or "compressed"))
    return score, ", ".join(why) or "the only image stream"


def _common_prefix(a: str, b: str) -> int:
    n = 0
    for x, y in zip(a.strip("/").split("/"), b.strip("/").split("/"), strict=False):
        if x != y:
            break
        n += 1
    return n


def _lidar_score(info) -> tuple[float, str]:
    d = info.detail
    if not d.get("xyz", False):
        return -1000.0, "no x, y, z fields"
    score, why = 0.0, []
    if _has(info.topic, LIDAR_WORDS):
        score, why = score + 10, ["named like a LiDAR"]
    if _has(info.topic, CAMERA_WORDS) and not _has(info.topic, LIDAR_WORDS):
        score, why = score - 20, ["a camera's cloud"]
    if d.get("xyz_float32"):
        score, why = score + 5, [*why, "float32 x, y, z"]
    else:
        why.append("x, y, z not float32 (read as float32)")
    fields = sorted(d.get("fields", {}))
    return score + min(d.get("points", 0), 10**6) * 1e-7, ", ".join(why + [f"fields {', '.join(fields)}"])


def _odom_score(info) -> tuple[float, str]:
    words = _words(info.topic)
    if "ganav" in words:
        return -1000.0, "the stack's own output"
    frame = info.frame_ids[0] if info.frame_ids else ""
    score, why = 0.0, []
    if words & {"filtered", "ekf", "fused"} or "odometry/filtered" in info.topic:
        score, why = score + 10, ["EKF-filtered (wheels fused with the IMU): less heading drift than wheel "
                                  "odometry alone"]
    elif words & {"wheel", "wheels"} or info.topic.endswith("platform/odom"):
        why = ["wheel odometry"]
    if frame in ("map", "utm", "world", "earth"):
        score, why = score - 20, [*why, f"in the global frame {frame!r}, which jumps"]
    elif frame:
        score, why = score + (5 if frame == "odom" else 0), [*why, f"in {frame!r}"]
    return score, ", ".join(why) or "odometry"


def _best(candidates: list[tuple[float, str, object]]):
    """Highest score first (ties: the higher rate, then the name); None when none scores above -100."""
    ranked = sorted(candidates, key=lambda c: (-c[0], -(c[2].rate_hz or 0.0), c[2].topic))
    usable = [c for c in ranked if c[0] > -100]
    return (usable[0], [c[2].topic for c in usable[1:]]) if usable else (None, [])


def suggest_wiring(inspection) -> Wiring:
    """The wiring for a BagInspection; see the module docstring."""
    topics = [t for t in inspection.topics.values() if t.count > 0]
    by_type = {kind: [t for t in topics if t.msgtype == kind] for kind in
               (IMAGE, COMPRESSED_IMAGE, CAMERA_INFO, POINT_CLOUD2, ODOMETRY, TF_MESSAGE)}
    wiring = Wiring()
    info_frames = {f for t in by_type[CAMERA_INFO] for f in t.frame_ids}
    best, others = _best([(*_camera_score(t, info_frames), t) for t in by_type[IMAGE] + by_type[COMPRESSED_IMAGE]])
    camera = None
    if best:
        _, reason, camera = best
        compressed = camera.msgtype == COMPRESSED_IMAGE
        target = STACK_TOPICS["camera_compressed" if compressed else "camera"]
        wiring.suggestions["camera"] = Suggestion("camera", camera.topic, target, reason, others)
        if compressed:
            wiring.parameters.setdefault("segmentation_node", {})["compressed"] = True
        if "rect" in camera.topic.lower():
            wiring.parameters.setdefault("costmap_node", {})["camera_info_matrix"] = "P"
            wiring.notes.append(f"{camera.topic} looks rectified: costmap_node takes its intrinsics from P")
    else:
        wiring.notes.append("no colour camera stream (sensor_msgs/Image or CompressedImage): the costmap gets "
                            "no terrain groups, only LiDAR elevation")
    if camera is not None and by_type[CAMERA_INFO]:
        frame = camera.frame_ids[0] if camera.frame_ids else None
        scored = [((100 if frame and frame in t.frame_ids else 0) + _common_prefix(t.topic, camera.topic),
                   "the camera's frame" if frame and frame in t.frame_ids else "the camera's namespace", t)
                  for t in by_type[CAMERA_INFO]]
        (_, reason, info), others = _best(scored)
        wiring.suggestions["camera_info"] = Suggestion("camera_info", info.topic, STACK_TOPICS["camera_info"],
                                                       reason, others)
        if info.detail.get("calibrated") is False:
            wiring.notes.append(f"{info.topic} has K all zero (an uncalibrated camera): calibrate it, or set "
                                "camera_info_topic: '' on costmap_node to use the robot profile's camera")
    elif camera is not None:
        wiring.notes.append("no CameraInfo: set camera_info_topic: '' on costmap_node to use the robot "
                            "profile's camera")
    best, others = _best([(*_lidar_score(t), t) for t in by_type[POINT_CLOUD2]])
    lidar = None
    if best:
        _, reason, lidar = best
        wiring.suggestions["lidar"] = Suggestion("lidar", lidar.topic, STACK_TOPICS["lidar"], reason, others)
    else:
        wiring.notes.append("no point cloud with x, y, z fields: the costmap has no elevation layer")
    best, others = _best([(*_odom_score(t), t) for t in by_type[ODOMETRY]])
    if best:
        _, reason, odom = best
        wiring.suggestions["odom"] = Suggestion("odom", odom.topic, STACK_TOPICS["odom"], reason, others)
    else:
        wiring.notes.append("no nav_msgs/Odometry: the costmap and the planner cannot run without odometry")
    tf_topics = {t.topic for t in by_type[TF_MESSAGE]}
    for role in ("tf_static", "tf"):
        target = STACK_TOPICS[role]
        namespaced = sorted(t for t in tf_topics if t.endswith("/" + role) and t != target)
        if namespaced and target not in tf_topics:
            reason = f"TF under the robot's namespace; costmap_node's mounts_from_tf listens on {target}"
            wiring.suggestions[role] = Suggestion(role, namespaced[0], target, reason, namespaced[1:])
    _frame_note(wiring, camera, lidar, inspection.path, bool(tf_topics))
    return wiring


def _frame_note(wiring: Wiring, camera, lidar, bag: Path, has_tf: bool) -> None:
    keys = []
    if camera is not None and camera.frame_ids:
        keys.append(("camera_mount.frame", camera.frame_ids[0], "--camera-frame"))
    if lidar is not None and lidar.frame_ids:
        keys.append(("lidar_mount.frame", lidar.frame_ids[0], "--lidar-frame"))
    if not keys:
        return
    note = ("the robot file must name these frames: " + ", ".join(f"{k}: {v}" for k, v, _ in keys)
            + " (the costmap drops messages in other frames)")
    if has_tf:
        flags = " ".join(f"{flag} {shlex.quote(v)}" for _, v, flag in keys)
        note += f"; `ganav-ros robot-profile --from-bag {shlex.quote(str(bag))} {flags} --out FILE` writes one"
    wiring.notes.append(note)
