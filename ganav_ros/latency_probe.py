"""The stack latency benchmark's probe: the robot side of `ganav_ros.latency_bench`.

It publishes pre-serialised camera frames (raw rgb8 or JPEG), CameraInfo, a LiDAR scan, odometry
and the goal, each restamped with the wall clock as it goes out, and records when the group masks,
costmaps and commands come back (when its DDS reader received them, `arrival_ns`) and what the
nodes say on /diagnostics.
"""
from __future__ import annotations

import struct
import threading
import time
from dataclasses import dataclass, replace

from ganav_core.bench.latency_figures import COUNTERS
from ganav_core.errors import GanavError

from .tool_node import BackgroundSpin

STAMP = struct.Struct("<iI")  # builtin_interfaces/Time right after the 4-byte CDR encapsulation header
SEGMENTATION_STATUS = "ganav/segmentation_node"
PLANNER_STATUS = "ganav/planner_node"
COSTMAP_STATUS = "ganav/costmap_node"
COMMAND_TYPES = ("geometry_msgs/msg/TwistStamped", "geometry_msgs/msg/Twist")


@dataclass(frozen=True)
class Camera:
    """One camera configuration of the probe."""

    encoding: str  # "rgb8" (sensor_msgs/Image) or "jpeg" (CompressedImage, quality 90)
    width: int
    height: int

    @property
    def label(self) -> str:
        return f"{self.encoding} {self.width}x{self.height}"


CAMERAS = {"rgb8": Camera("rgb8", 640, 480), "rgb8_1280x720": Camera("rgb8", 1280, 720),
           "jpeg": Camera("jpeg", 640, 480)}


def restamp(template: bytes, stamp_ns: int) -> bytes:
    buf = bytearray(template)
    STAMP.pack_into(buf, 4, *divmod(stamp_ns, 1_000_000_000))
    return bytes(buf)


def arrival_ns(info) -> int:
    """When this process's DDS reader received a message: the RMW's `received_timestamp`, on the
    system clock like the stamps the probe sends. Not the time the Python callback ran: on a busy
    CPU the probe's executor reaches a command a median 15 ms after it arrived (a mask or a costmap
    4 ms), with a long tail, and a benchmark of the stack must not count the probe's own delay.
    The callback's clock where the RMW gives no timestamp or one off the system clock."""
    now = time.time_ns()
    received = info.get("received_timestamp", 0) if isinstance(info, dict) else 0
    return int(received) if received and abs(now - int(received)) < 1_000_000_000 else now


def stamp_of(data: bytes) -> int:
    sec, nsec = STAMP.unpack_from(data, 4)
    return sec * 1_000_000_000 + nsec


def message_templates(robot: str, camera: Camera) -> dict[str, bytes]:
    """CDR bytes of one camera frame, its CameraInfo, a scan, odometry and the goal (stamps patched later)."""
    from ganav_core.bags import messages as m
    from ganav_core.robots import load_robot
    from ganav_core.sim.camera import CAMERA_FRAME
    from ganav_core.sim.lidar import LIDAR_FRAME
    from ganav_core.sim.scenarios import make_world
    from ganav_core.sim.session import SimSession

    profile = load_robot(robot)
    world = make_world("trail", 1)
    lens = replace(profile.camera, width=camera.width, height=camera.height)  # same field of view
    session = SimSession(world, profile, seed=1, camera=lens)
    rgb, _ = session.camera_frame()
    goal = world.goal
    store = m.typestore()
    image = (store.serialize_cdr(m.compressed_image_msg(rgb, 0, CAMERA_FRAME, quality=90), m.COMPRESSED_IMAGE)
             if camera.encoding == "jpeg" else store.serialize_cdr(m.image_msg(rgb, 0, CAMERA_FRAME), m.IMAGE))
    out = {
        "image": image,
        "info": store.serialize_cdr(m.camera_info_msg(session.intrinsics, 0, CAMERA_FRAME), m.CAMERA_INFO),
        "points": store.serialize_cdr(m.pointcloud_msg(session.lidar_scan(), 0, LIDAR_FRAME), m.POINT_CLOUD2),
        "odom": store.serialize_cdr(m.odometry_msg(session.odometry(), 0), m.ODOMETRY),
        "goal": store.serialize_cdr(m.pose_stamped_msg(goal.x, goal.y, 0.0, goal.yaw, 0), m.POSE_STAMPED),
    }
    for name, data in out.items():
        if bytes(data[:2]) != b"\x00\x01":
            raise GanavError(f"{name}: expected little-endian CDR, got encapsulation {bytes(data[:4])!r}")
    return {k: bytes(v) for k, v in out.items()}


def _counters(values: dict[str, str]) -> dict[str, int]:
    out = {}
    for key in COUNTERS:
        try:
            out[key] = int(float(values[key]))
        except (KeyError, ValueError):
            raise GanavError(f"segmentation_node's /diagnostics has no number {key!r}: {values}") from None
    return out


class Probe:
    """The robot side: publishes sensors on a schedule and timestamps what comes back."""

    def __init__(self, templates: dict[str, bytes], camera: Camera) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PoseStamped
        from nav_msgs.msg import OccupancyGrid, Odometry
        from rclpy.executors import MultiThreadedExecutor
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import CameraInfo, CompressedImage, Image, PointCloud2

        self.templates = templates
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("ganav_latency_probe", context=self.context)
        sensor = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST)
        self.reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        n = self.node
        image = (CompressedImage, "/camera/image_raw/compressed") if camera.encoding == "jpeg" else \
            (Image, "/camera/image_raw")
        self.pubs = {"image": n.create_publisher(*image, sensor),
                     "info": n.create_publisher(CameraInfo, "/camera/camera_info", sensor),
                     "points": n.create_publisher(PointCloud2, "/lidar/points", sensor),
                     "odom": n.create_publisher(Odometry, "/odom", self.reliable),
                     "goal": n.create_publisher(PoseStamped, "/goal_pose", latched)}
        self.frames: list[int] = []  # camera stamps published
        self.groups: list[tuple[int, int]] = []  # (arrival ns, stamp ns)
        self.costmaps: list[tuple[int, int]] = []
        self.commands: list[int] = []  # arrival ns
        self.command_type = ""
        self.planner_state = ""
        self._lock = threading.Lock()
        self.segmentation: list[tuple[int, dict[str, str]]] = []  # (stamp ns, values) of its /diagnostics
        self.node_values: dict[str, dict[str, str]] = {}  # the costmap's and planner's latest /diagnostics
        n.create_subscription(Image, "/ganav/groups",
                              lambda d, info: self.groups.append((arrival_ns(info), stamp_of(d))), sensor, raw=True)
        n.create_subscription(OccupancyGrid, "/ganav/costmap",
                              lambda d, info: self.costmaps.append((arrival_ns(info), stamp_of(d))), latched, raw=True)
        n.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 50)
        self.executor = MultiThreadedExecutor(num_threads=2, context=self.context)
        self.executor.add_node(n)
        self._spinner = BackgroundSpin(self.executor)

    def _on_diagnostics(self, msg) -> None:
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        for status in msg.status:
            if status.name == SEGMENTATION_STATUS:
                with self._lock:
                    self.segmentation.append((stamp, {kv.key: kv.value for kv in status.values}))
            elif status.name == PLANNER_STATUS:
                self.planner_state = next((kv.value for kv in status.values if kv.key == "state"), "")
            if status.name in (COSTMAP_STATUS, PLANNER_STATUS):
                with self._lock:
                    self.node_values[status.name] = {kv.key: kv.value for kv in status.values}

    def listen_to_commands(self) -> bool:
        """Subscribe /cmd_vel as the type the planner publishes it (TwistStamped or Twist), once the
        graph shows it; True when subscribed."""
        if self.command_type:
            return True
        from geometry_msgs.msg import Twist, TwistStamped

        infos = self.node.get_publishers_info_by_topic("/cmd_vel")
        types = [i.topic_type for i in infos if i.node_name == "planner_node"] or [i.topic_type for i in infos]
        if not types:
            return False
        if types[0] not in COMMAND_TYPES:
            raise GanavError(f"/cmd_vel is published as {types[0]}; the probe takes {' or '.join(COMMAND_TYPES)}")
        self.command_type = types[0]
        msg_type = TwistStamped if types[0].endswith("TwistStamped") else Twist
        self.node.create_subscription(msg_type, "/cmd_vel", lambda d, info: self.commands.append(arrival_ns(info)),
                                      self.reliable, raw=True)
        return True

    def counters_after(self, stamp_ns: int, timeout_s: float, keep_alive) -> dict[str, int]:
        """segmentation_node's counters from its first /diagnostics stamped after `stamp_ns`;
        `keep_alive(seconds)` runs while waiting (it keeps odometry and scans going)."""
        deadline = time.monotonic() + timeout_s
        while True:
            with self._lock:
                later = [values for stamp, values in self.segmentation if stamp >= stamp_ns]
            if later:
                return _counters(later[0])
            if time.monotonic() > deadline:
                raise GanavError(f"no /diagnostics from segmentation_node within {timeout_s:.0f} s")
            keep_alive(0.05)

    def latest_segmentation(self) -> dict[str, str]:
        with self._lock:
            return dict(self.segmentation[-1][1]) if self.segmentation else {}

    def latest_node_values(self) -> dict[str, dict[str, str]]:
        """The costmap's and planner's latest /diagnostics values ({} for one not heard yet)."""
        with self._lock:
            return {"costmap": dict(self.node_values.get(COSTMAP_STATUS, {})),
                    "planner": dict(self.node_values.get(PLANNER_STATUS, {}))}

    def publish(self, key: str, stamp_ns: int) -> None:
        self.pubs[key].publish(restamp(self.templates[key], stamp_ns))

    def drive(self, camera_hz: float, seconds: float, camera: bool = True) -> tuple[int | None, int | None]:
        """Publish on schedule for `seconds` (`camera` False: odometry and scans only); returns the
        (first, last) camera stamps of the span."""
        period = {"odom": 1 / 50, "points": 1 / 10, "goal": 1.0}  # the goal re-sent, as bags repeat it
        if camera:
            period["image"] = 1 / camera_hz
        start = time.monotonic()
        due = dict.fromkeys(period, start)
        first = last = None
        while time.monotonic() - start < seconds:
            key = min(due, key=due.get)
            delay = due[key] - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            stamp = time.time_ns()
            if key == "image":
                self.publish("image", stamp)
                self.publish("info", stamp)
                self.frames.append(stamp)
                first = stamp if first is None else first
                last = stamp
            else:
                self.publish(key, stamp)
            due[key] += period[key]
        return first, last

    def close(self) -> None:
        import rclpy

        self._spinner.stop()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)
