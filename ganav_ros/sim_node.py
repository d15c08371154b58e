"""sim_node: a synthetic world driven by /cmd_vel, publishing the topics a recorded bag has.

Thin: the world, robot and sensors are `ganav_core.sim.SimSession`; messages are built by
`ganav_core.bags.messages` and published as serialised CDR. Time: `real` stamps with the wall clock;
`sim` publishes /clock (other nodes run with use_sim_time) and may pause at each camera frame until
the stack has answered on `sync_topic`, so a slow machine slows the world instead of the robot
driving blind. The robot's fixed frames go out once on /tf_static (transient local, as
robot_state_publisher sends them) where tf2_msgs is installed; messages carry the profile's frames.
"""
from __future__ import annotations

import math
import sys
import threading
import time
from dataclasses import replace

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, CompressedImage, Image, PointCloud2

from ganav_core.bags import messages as m
from ganav_core.monitor import DiagnosticLevel
from ganav_core.robots import load_robot
from ganav_core.sim.expert import expert_route, route_point
from ganav_core.sim.frames import static_transforms
from ganav_core.sim.robot import Odometry as SimOdometry
from ganav_core.sim.scenarios import make_world
from ganav_core.sim.schedule import SensorSchedule
from ganav_core.sim.session import SimSession
from ganav_core.sim.transforms import Pose2D

from .diagnostics import make_diagnostics
from .node_configs import SimNodeConfig
from .node_runtime import run_node
from .params import NODE_OPTIONS, configure

__all__ = ["SimNode", "SimNodeConfig", "main"]


class SimNode(Node):
    def __init__(self) -> None:
        super().__init__("sim_node", **NODE_OPTIONS)
        self.cfg = cfg = configure(self, SimNodeConfig, "sim_node").config
        profile = load_robot(cfg.robot)
        camera = profile.camera
        if cfg.camera_width or cfg.camera_height:
            camera = replace(camera, width=cfg.camera_width or camera.width,
                             height=cfg.camera_height or camera.height)
        if cfg.lidar_azimuth_step:
            profile = replace(profile, lidar=replace(profile.lidar, azimuth_step_deg=cfg.lidar_azimuth_step))
        self.profile = profile
        self.camera_frame, self.lidar_frame = profile.camera_mount.frame, profile.lidar_mount.frame
        self.world = make_world(cfg.scenario, cfg.seed)
        self.goal = self.world.goal
        if cfg.goal_route_fraction < 1.0:
            x, y, yaw = route_point(expert_route(self.world, profile), cfg.goal_route_fraction)
            self.goal = Pose2D(x, y, yaw)
        self.session = SimSession(self.world, profile, seed=cfg.seed, camera=camera)
        self.schedule = SensorSchedule.for_robot(profile, camera)
        sensor = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST)
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
        image_type = CompressedImage if cfg.compressed else Image
        self.pubs = {
            "image": self.create_publisher(image_type, "camera/image_raw/compressed" if cfg.compressed
                                           else "camera/image_raw", sensor),
            "info": self.create_publisher(CameraInfo, "camera/camera_info", sensor),
            "points": self.create_publisher(PointCloud2, "lidar/points", sensor),
            "odom": self.create_publisher(Odometry, "odom", reliable),
            "goal": self.create_publisher(PoseStamped, "goal_pose", latched),
        }
        self._static = static_transforms(profile)
        tf_message = _tf_message_class()
        if tf_message is not None:
            self.pubs["tf_static"] = self.create_publisher(tf_message, "/tf_static", latched)
        else:
            self.get_logger().info("tf2_msgs is not installed: /tf_static is not published (the robot profile "
                                   "holds the mounts)")
        if cfg.ground_truth:
            self.pubs["groups_gt"] = self.create_publisher(Image, "ganav/groups_gt", reliable)
            self.pubs["classes_gt"] = self.create_publisher(Image, "ganav/classes_gt", reliable)
            self.pubs["pose_gt"] = self.create_publisher(Odometry, "ganav/sim/pose", reliable)
        self._clock_pub = self.create_publisher(Clock, "/clock", 10) if cfg.time_mode == "sim" else None
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        stamped = cfg.stamped_cmd_vel if cfg.stamped_cmd_vel is not None else profile_takes_stamped(cfg.robot)
        cmd_type = TwistStamped if stamped else Twist
        self.create_subscription(cmd_type, cfg.cmd_vel_topic, self._on_cmd, reliable)
        self._answered = threading.Event()
        self._waiting_for = None
        if cfg.time_mode == "sim" and cfg.sync_topic:
            self.create_subscription(Image, cfg.sync_topic, self._on_sync, reliable)
        self._cmd = (0.0, 0.0)
        self._cmd_time = -math.inf
        self._sim_time = cfg.start_time
        self.events: list[str] = []
        self._running = True
        self._thread = threading.Thread(target=self._run, name="sim", daemon=True)
        self._thread.start()
        g = self.goal
        self.get_logger().info(f"ready: simulating {cfg.scenario} seed {cfg.seed} with a {cfg.robot} "
                               f"({cfg.time_mode} time), following {self.resolve_topic_name(cfg.cmd_vel_topic)} "
                               f"({cmd_type.__name__}); goal ({g.x:.1f}, {g.y:.1f})")

    # -- inputs ---------------------------------------------------------------------------
    def _on_cmd(self, msg) -> None:
        twist = msg.twist if hasattr(msg, "twist") else msg
        v, w = float(twist.linear.x), float(twist.angular.z)
        if math.isfinite(v) and math.isfinite(w):
            self._cmd = (v, w)
            self._cmd_time = self._sim_time

    def _on_sync(self, msg) -> None:
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if self._waiting_for is not None and stamp >= self._waiting_for:
            self._answered.set()

    # -- the loop -------------------------------------------------------------------------
    def _publish(self, key: str, msg, msgtype: str) -> None:
        self.pubs[key].publish(m.typestore().serialize_cdr(msg, msgtype).tobytes())

    def _run(self) -> None:
        try:
            self._loop()
        except Exception as exc:
            if self._running and rclpy_ok(self.context):  # not a shutdown race: say what broke
                self.get_logger().error(f"simulation stopped: {type(exc).__name__}: {exc}")

    def _loop(self) -> None:
        cfg, sched, session = self.cfg, self.schedule, self.session
        start_ns = int(cfg.start_time * 1e9)
        wall0 = time.monotonic()
        goal = self.goal
        goal_z = float(self.world.height_at(goal.x, goal.y))
        tick = 0
        self._sim_time = cfg.start_time
        if "tf_static" in self.pubs:
            first = start_ns if cfg.time_mode == "sim" else self.get_clock().now().nanoseconds
            self._publish("tf_static", m.tf_message(self._static, first), m.TF_MESSAGE)
        while self._running and rclpy_ok(self.context):
            if cfg.time_mode == "sim":
                stamp = start_ns + tick * sched.tick_ns
                self._clock_pub.publish(_clock(stamp))
            else:
                stamp = self.get_clock().now().nanoseconds
            self._sim_time = stamp * 1e-9
            if sched.goal_due(tick):
                self._publish("goal", m.pose_stamped_msg(goal.x, goal.y, goal_z, goal.yaw, stamp), m.POSE_STAMPED)
                self._publish_diagnostics(stamp)
            base = self.profile.base_frame  # the odometry's child: base_link, base_height above the ground
            self._publish("odom", m.odometry_msg(session.odometry(), stamp, child_frame_id=base), m.ODOMETRY)
            if cfg.ground_truth:
                self._publish("pose_gt", m.odometry_msg(_true_odometry(session), stamp, child_frame_id=base),
                              m.ODOMETRY)
            if sched.camera_due(tick):
                self._camera(stamp)
            if sched.lidar_due(tick):
                self._publish("points", m.pointcloud_msg(session.lidar_scan(), stamp, self.lidar_frame),
                              m.POINT_CLOUD2)
            v, w = self._cmd if self._sim_time - self._cmd_time <= cfg.cmd_timeout else (0.0, 0.0)
            for event in session.step(v, w, sched.dt):
                text = f"{event.kind} at ({event.x:.1f}, {event.y:.1f}) {event.detail}".strip()
                self.events.append(text)
                self.get_logger().warning(text)
            tick += 1
            if cfg.duration and tick * sched.dt >= cfg.duration:
                break
            self._pace(tick, wall0)

    def _camera(self, stamp: int) -> None:
        cfg, session = self.cfg, self.session
        rgb, classes = session.camera_frame()
        wait = self.cfg.time_mode == "sim" and self.cfg.sync_topic
        if wait:
            self._answered.clear()
            self._waiting_for = stamp
        if cfg.compressed:
            self._publish("image", m.compressed_image_msg(rgb, stamp, self.camera_frame, cfg.jpeg_quality),
                          m.COMPRESSED_IMAGE)
        else:
            self._publish("image", m.image_msg(rgb, stamp, self.camera_frame), m.IMAGE)
        self._publish("info", m.camera_info_msg(session.intrinsics, stamp, self.camera_frame), m.CAMERA_INFO)
        if cfg.ground_truth:
            groups = session.camera_groups(classes)
            self._publish("groups_gt", m.image_msg(groups, stamp, self.camera_frame, "mono8"), m.IMAGE)
            self._publish("classes_gt", m.image_msg(classes, stamp, self.camera_frame, "mono8"), m.IMAGE)
        if wait and not self._answered.wait(cfg.sync_timeout):
            self.get_logger().warning(f"no answer on {cfg.sync_topic} within {cfg.sync_timeout:.1f} s; "
                                      "going on", throttle_duration_sec=10.0)
        self._waiting_for = None

    def _pace(self, tick: int, wall0: float) -> None:
        cfg = self.cfg
        factor = 1.0 if cfg.time_mode == "real" else cfg.real_time_factor
        if factor > 0:
            delay = wall0 + tick * self.schedule.dt / factor - time.monotonic()
            if delay > 0:
                time.sleep(delay)

    def _publish_diagnostics(self, stamp: int) -> None:
        r = self.session.robot
        values = {"sim_time_s": self._sim_time, "x": r.x, "y": r.y, "collisions": int(r.collided),
                  "entered_water": int(r.entered_water), "events": len(self.events)}
        level, message = (DiagnosticLevel.WARN, self.events[-1]) if self.events else (DiagnosticLevel.OK, "running")
        msg = make_diagnostics(_time(stamp), "ganav/sim_node", self.cfg.scenario, level, message, values)
        self._diag_pub.publish(msg)

    def destroy_node(self) -> None:
        self._running = False
        self._answered.set()
        self._thread.join(timeout=5.0)
        super().destroy_node()



def _tf_message_class():
    """tf2_msgs/msg/TFMessage, or None where tf2_msgs is not installed (the PyPI ROS wheels lack it)."""
    try:
        from tf2_msgs.msg import TFMessage
    except ImportError:
        return None
    return TFMessage


def profile_takes_stamped(robot: str) -> bool:
    from ganav_core.robots import load_command_spec

    return load_command_spec(robot).type == "TwistStamped"


def rclpy_ok(context) -> bool:
    import rclpy

    return rclpy.ok(context=context)


def _clock(stamp: int):
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = divmod(stamp, 1_000_000_000)
    return msg


def _time(stamp: int):
    sec, nanosec = divmod(stamp, 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def _true_odometry(session):
    odom = session.odometry()
    return SimOdometry(odom.stamp, session.pose, odom.linear, odom.angular, odom.pose_covariance,
                       odom.twist_covariance)


def main(args=None) -> int:
    return run_node("sim_node", SimNode, args)


if __name__ == "__main__":
    sys.exit(main())
