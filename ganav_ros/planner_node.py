"""planner_node: /ganav/costmap + /odom + /goal_pose -> /ganav/path and /cmd_vel.

Thin: parameters -> PlannerNodeConfig, messages -> core types, ganav_core.planner.Navigator decides.
/cmd_vel goes out at the control rate (Twist, or TwistStamped by parameter), zero whenever the
costmap or odometry is older than `input_timeout` (a 50 Hz watchdog stops a moving robot at once),
when no path exists and once the goal is reached; /ganav/path on every replan (at least 1 Hz);
/diagnostics at its rate and on every state change.
Every time is the node's ROS clock, so `use_sim_time` runs it on /clock.

The planner's tuning comes from the robot file's `planner:` section; a `planner.*` parameter given
explicitly (a parameter file or -p) overrides that one value.
"""
from __future__ import annotations

import dataclasses
import math
import sys
from dataclasses import dataclass, field
from typing import Any, Mapping

from ganav_core.config import config_to_dict, load_config
from ganav_core.monitor import StreamHealth
from ganav_core.planner import Navigator, PlannerConfig, load_planner_config

PLANNER_PREFIX = "planner."


@dataclass(frozen=True)
class PlannerNodeConfig:
    robot: str = "jackal"  # a robot name (params/robots/<name>.yaml) or a robot file path
    global_frame: str = "odom"  # costmap, odometry and goals must be in it (an empty goal frame is taken as it)
    base_frame: str = "base_link"  # frame of TwistStamped commands
    costmap_topic: str = "/ganav/costmap"
    odom_topic: str = "/odom"
    goal_topic: str = "/goal_pose"
    path_topic: str = "/ganav/path"
    cmd_vel_topic: str = "/cmd_vel"
    stamped_cmd_vel: bool = False  # geometry_msgs/TwistStamped instead of Twist (Nav2's enable_stamped_cmd_vel)
    control_rate: float = field(default=10.0, metadata={"min": 1.0, "max": 100.0})  # Hz
    replan_rate: float = field(default=2.0, metadata={"min": 1.0, "max": 50.0})  # Hz, at least 1
    input_timeout: float = field(default=0.5, metadata={"min": 0.01, "max": 60.0})  # s: older inputs stop the robot
    diagnostics_rate: float = field(default=1.0, metadata={"min": 0.1, "max": 50.0})  # Hz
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


def main(args=None) -> int:
    from .node_runtime import run_node

    return run_node("planner_node", PlannerNode, args)


def _build_node_class():
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
    from nav_msgs.msg import OccupancyGrid, Odometry, Path
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from ganav_core.planner.navigator import GOAL_REACHED, MOVING, NO_PATH, STALE_COSTMAP, STALE_ODOMETRY, WAITING
    from ganav_core.robots import load_robot

    from .conversions import BadMessage
    from .diagnostics import ERROR, OK, STALE, WARN, make_diagnostics
    from .nav_conversions import (occupancy_grid_to_cost_grid, odometry_to_state, pose_stamped_to_pose,
                                  quaternion_from_yaw)
    from .params import declare_config, read_config

    levels = {WAITING: OK, GOAL_REACHED: OK, STALE_COSTMAP: STALE, STALE_ODOMETRY: STALE, NO_PATH: WARN}

    class _PlannerNode(Node):
        def __init__(self) -> None:
            super().__init__("planner_node")
            declare_config(self, PlannerNodeConfig)
            self.cfg = cfg = read_config(self, PlannerNodeConfig, "planner_node")
            overrides = {name: self.get_parameter(name).value for name in (self._parameter_overrides or {})
                         if name.startswith(PLANNER_PREFIX)}
            planner = effective_planner_config(cfg.robot, overrides)
            planner = dataclasses.replace(
                planner, controller=dataclasses.replace(planner.controller, control_period=1.0 / cfg.control_rate))
            self.profile = load_robot(cfg.robot)
            self.nav = Navigator(self.profile, planner, cfg.input_timeout)
            self.inputs = StreamHealth()
            self.commands = StreamHealth()
            self._state, self._detail = WAITING, "no goal"
            self._last_cmd = (0.0, 0.0)
            self._path_length = 0.0
            self._replans = 0
            self._bad_reported = 0

            reliable = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
            sensor = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST)
            latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
            self.create_subscription(OccupancyGrid, cfg.costmap_topic, self._on_costmap, reliable)
            self.create_subscription(Odometry, cfg.odom_topic, self._on_odometry, sensor)
            self.create_subscription(PoseStamped, cfg.goal_topic, self._on_goal, QoSProfile(depth=5))
            self._twist_type = TwistStamped if cfg.stamped_cmd_vel else Twist
            self._cmd_pub = self.create_publisher(self._twist_type, cfg.cmd_vel_topic, QoSProfile(depth=5))
            self._path_pub = self.create_publisher(Path, cfg.path_topic, latched)
            self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
            self.create_timer(1.0 / cfg.control_rate, self._control)
            # Stale inputs stop the robot at once, not at the next control tick.
            self.create_timer(0.02, self._watchdog)
            self.create_timer(1.0 / cfg.replan_rate, self._replan)
            self.create_timer(1.0 / cfg.diagnostics_rate, self._publish_diagnostics)
            c = planner.controller
            self.get_logger().info(
                f"planning for {self.profile.name} on {cfg.costmap_topic} -> {cfg.path_topic}, "
                f"{cfg.cmd_vel_topic} ({self._twist_type.__name__}) at {cfg.control_rate:g} Hz; cruise "
                f"{self.nav.controller.v_max:g} m/s, turn {self.nav.controller.w_max:g} rad/s, goal tolerance "
                f"{c.goal_tolerance:g} m, input timeout {cfg.input_timeout:g} s")

        # -- helpers --------------------------------------------------------------------------
        def _now(self) -> float:
            return self.get_clock().now().nanoseconds * 1e-9

        def _bad(self, kind: str, detail: str) -> None:
            if self.inputs.on_bad(kind, detail):
                self.get_logger().warning(f"dropping bad input ({kind}: {detail}); further ones are counted "
                                          "on /diagnostics")

        def _in_global_frame(self, frame: str, what: str, empty_ok: bool = False) -> bool:
            if frame == self.cfg.global_frame or (empty_ok and frame == ""):
                return True
            self._bad(f"{what}_frame", f"{what} in frame {frame!r}, expected {self.cfg.global_frame!r} (no tf here)")
            return False

        # -- inputs ---------------------------------------------------------------------------
        def _on_costmap(self, msg) -> None:
            self.inputs.on_input()
            try:
                grid = occupancy_grid_to_cost_grid(msg)
            except BadMessage as exc:
                self._bad(f"costmap_{exc.kind}", exc.detail)
                return
            if self._in_global_frame(grid.frame, "costmap"):
                self.nav.set_costmap(grid, self._now())

        def _on_odometry(self, msg) -> None:
            self.inputs.on_input()
            try:
                state = odometry_to_state(msg)
            except BadMessage as exc:
                self._bad(f"odometry_{exc.kind}", exc.detail)
                return
            if self._in_global_frame(state.pose.frame, "odometry"):
                p = state.pose
                self.nav.set_odometry(p.x, p.y, p.yaw, state.linear, state.angular, self._now())

        def _on_goal(self, msg) -> None:
            try:
                goal = pose_stamped_to_pose(msg)
            except BadMessage as exc:
                self._bad(f"goal_{exc.kind}", exc.detail)
                return
            if not self._in_global_frame(goal.frame, "goal", empty_ok=True):
                return
            if self.nav.set_goal(goal.x, goal.y, self._now()):
                self.get_logger().info(f"new goal ({goal.x:.2f}, {goal.y:.2f}) in {self.cfg.global_frame}")
                self._replan()

        # -- timers ---------------------------------------------------------------------------
        def _replan(self) -> None:
            try:
                plan = self.nav.replan(self._now())
            except Exception as exc:  # never let one costmap kill the node; the robot stops (no plan)
                self._bad("planning", f"{type(exc).__name__}: {exc}")
                self.nav.plan = None
                return
            if plan is None:
                return
            self._replans += 1
            self._path_length = plan.length
            self._path_pub.publish(self._path_message(plan.path))

        def _path_message(self, points):
            msg = Path()
            msg.header.frame_id = self.cfg.global_frame
            msg.header.stamp = self.get_clock().now().to_msg()
            if len(points) == 0:
                return msg
            yaw = [math.atan2(b[1] - a[1], b[0] - a[0]) for a, b in zip(points[:-1], points[1:])]
            yaw.append(yaw[-1] if yaw else 0.0)
            poses = []
            for (x, y), heading in zip(points.tolist(), yaw):
                pose = PoseStamped()
                pose.header = msg.header
                pose.pose.position.x, pose.pose.position.y = x, y
                o = pose.pose.orientation
                o.x, o.y, o.z, o.w = quaternion_from_yaw(heading)
                poses.append(pose)
            msg.poses = poses
            return msg

        def _control(self) -> None:
            try:
                cmd = self.nav.control(self._now())
                v, w, state, detail = cmd.v, cmd.w, cmd.state, cmd.detail
            except Exception as exc:  # stop, report, keep running
                self._bad("control", f"{type(exc).__name__}: {exc}")
                v, w, state, detail = 0.0, 0.0, "error", f"{type(exc).__name__}: {exc}"
            self._publish_cmd(v, w)
            changed = state != self._state and not (state in MOVING and self._state in MOVING)
            self._state, self._detail = state, detail
            if changed:
                text = f"{state}: {detail}" if detail else state
                # rclpy fixes a severity per call site: one call for each.
                if state in MOVING or levels.get(state, WARN) == OK:
                    self.get_logger().info(text)
                else:
                    self.get_logger().warning(text)
                self._publish_diagnostics()

        def _watchdog(self) -> None:
            if self._state in MOVING and self.nav.input_problem(self._now()) is not None:
                self._control()

        def _publish_cmd(self, v: float, w: float) -> None:
            msg = self._twist_type()
            twist = msg.twist if self.cfg.stamped_cmd_vel else msg
            if self.cfg.stamped_cmd_vel:
                msg.header.stamp = self.get_clock().now().to_msg()
                msg.header.frame_id = self.cfg.base_frame
            twist.linear.x, twist.angular.z = float(v), float(w)
            self._cmd_pub.publish(msg)
            self._last_cmd = (float(v), float(w))
            self.commands.on_output()

        def _publish_diagnostics(self) -> None:
            now = self._now()
            nav = self.nav
            snap = self.inputs.snapshot()
            level = ERROR if self._state == "error" else levels.get(self._state, OK if self._state in MOVING else WARN)
            bad = snap["bad_messages"]
            if bad > self._bad_reported and level == OK:
                level = WARN
            self._bad_reported = bad
            values = {"state": self._state, "linear_cmd": self._last_cmd[0], "angular_cmd": self._last_cmd[1],
                      "cmd_rate_hz": self.commands.rate_hz(), "replans": self._replans,
                      "replan_ms": nav.last_replan_s * 1e3, "path_length_m": self._path_length,
                      "bad_messages": bad}
            if nav.costmap_time is not None:
                values["costmap_age_s"] = now - nav.costmap_time
            if nav.odometry_time is not None:
                values["odometry_age_s"] = now - nav.odometry_time
            distance = nav.goal_distance()
            if distance is not None:
                values["goal_distance_m"] = distance
            for key, count in snap.items():
                if key.startswith("bad."):
                    values[key] = count
            message = f"{self._state}: {self._detail}" if self._detail else self._state
            self._diag_pub.publish(make_diagnostics(self.get_clock().now().to_msg(), "ganav/planner_node",
                                                    "planner", level, message, values))

        def destroy_node(self) -> None:
            try:  # leave the robot stopped
                self._publish_cmd(0.0, 0.0)
            except Exception:  # noqa: BLE001 - shutting down anyway
                pass
            super().destroy_node()

    return _PlannerNode


def PlannerNode():  # noqa: N802 - a factory so importing this module does not need rclpy
    return _build_node_class()()


if __name__ == "__main__":
    sys.exit(main())
