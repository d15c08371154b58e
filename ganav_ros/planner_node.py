"""planner_node: ganav/costmap + odom + goal_pose -> ganav/path and cmd_vel.

Thin: parameters -> PlannerNodeConfig, messages -> core types, ganav_core.planner.Navigator decides.
While a goal is active, cmd_vel goes out at the control rate in the type the robot's base takes
(the robot profile's `command:` section, Twist or TwistStamped; `stamped_cmd_vel` overrides it):
zero whenever the costmap or odometry is older than `input_timeout` (a 50 Hz watchdog stops a
moving robot at once) and when no path exists. Without a goal (none yet, reached, or dropped by
an empty message on `cancel_topic`) the node sends `idle_zero_commands` zeros and then nothing,
so teleop and twist_mux inputs drive the robot. ganav/path goes out on every replan (at least
1 Hz), /diagnostics at its rate and on every state change. A subscriber of cmd_vel that takes
the other command type is warned about once, naming both types.
Every time is the node's ROS clock, so `use_sim_time` runs it on /clock.

The planner's tuning comes from the robot file's `planner:` section; a `planner.*` parameter given
explicitly (a parameter file or -p) overrides that one value.
"""
from __future__ import annotations

import contextlib
import dataclasses
import sys
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
from nav_msgs.msg import OccupancyGrid, Odometry, Path
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Empty, Float32

from ganav_core.monitor import DiagnosticLevel, StreamHealth
from ganav_core.planner import Navigator, NavigatorState
from ganav_core.planner.navigator import IDLE, MOVING, IdleCommands
from ganav_core.planner.schedule import CommandSchedule
from ganav_core.robots import load_command_spec, load_robot

from .conversions import BadMessage
from .diagnostics import make_diagnostics
from .nav_conversions import (
    command_type_name,
    command_type_warnings,
    occupancy_grid_to_cost_grid,
    odometry_to_state,
    path_to_msg,
    pose_stamped_to_pose,
)
from .node_configs import PLANNER_PREFIX, PlannerNodeConfig, effective_planner_config
from .node_runtime import run_node
from .params import NODE_OPTIONS, configure

__all__ = ["PLANNER_PREFIX", "PlannerNode", "PlannerNodeConfig", "effective_planner_config", "main"]

# The diagnostics level of each state; moving states are OK, the others WARN.
LEVELS = {NavigatorState.WAITING: DiagnosticLevel.OK, NavigatorState.GOAL_REACHED: DiagnosticLevel.OK,
          NavigatorState.CANCELLED: DiagnosticLevel.OK, NavigatorState.STALE_COSTMAP: DiagnosticLevel.STALE,
          NavigatorState.STALE_ODOMETRY: DiagnosticLevel.STALE, NavigatorState.NO_PATH: DiagnosticLevel.WARN,
          NavigatorState.CONTROL_ERROR: DiagnosticLevel.ERROR, NavigatorState.RECOVERING: DiagnosticLevel.WARN,
          NavigatorState.RECOVERY_FAILED: DiagnosticLevel.ERROR}
# Switching between these is not worth a log line or an extra /diagnostics message.
DRIVING = (NavigatorState.DRIVING, NavigatorState.ROTATING)
GRAPH_CHECK_PERIOD = 1.0  # s of wall time between looks at who subscribes to cmd_vel


def endpoint_node_name(info) -> str:
    """The fully qualified node name of a rclpy TopicEndpointInfo (`/j100/twist_mux`)."""
    namespace = info.node_namespace.rstrip("/")
    return f"{namespace}/{info.node_name}"


class PlannerNode(Node):
    def __init__(self, parameter_overrides=None) -> None:
        """`parameter_overrides` (rclpy Parameters) win over files and `-p`: how ganav_stack gives each node its own."""
        super().__init__("planner_node", parameter_overrides=parameter_overrides, **NODE_OPTIONS)
        params = configure(self, PlannerNodeConfig, "planner_node")
        self.cfg = cfg = params.config
        overrides = {name: self.get_parameter(name).value for name in params.explicit
                     if name.startswith(PLANNER_PREFIX)}
        planner = effective_planner_config(cfg.robot, overrides)
        planner = dataclasses.replace(
            planner, controller=dataclasses.replace(planner.controller, control_period=1.0 / cfg.control_rate))
        self.profile = load_robot(cfg.robot)
        command = load_command_spec(cfg.robot)
        self.stamped = command.stamped if cfg.stamped_cmd_vel is None else cfg.stamped_cmd_vel
        self.base_frame = command.frame_id if cfg.base_frame is None else cfg.base_frame
        self.nav = Navigator(self.profile, planner, cfg.input_timeout)
        self.idle_commands = IdleCommands(cfg.idle_zero_commands)
        self.inputs = StreamHealth(cfg.stats_window)
        self.commands = StreamHealth(cfg.stats_window)
        self._state, self._detail = NavigatorState.WAITING, "no goal"
        self._recovery_logged = ""
        self._last_cmd = (0.0, 0.0)
        self._path_length = 0.0
        self._replans = 0
        self._bad_reported = 0
        self._resend_reported = False
        self._subscribers_seen: frozenset[tuple[str, str]] = frozenset()
        self._subscribers_checked: set[tuple[str, str]] = set()
        self._wrong_type_subscribers = 0

        reliable = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
        sensor = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.create_subscription(OccupancyGrid, cfg.costmap_topic, self._on_costmap, reliable)
        self.create_subscription(Odometry, cfg.odom_topic, self._on_odometry, sensor)
        self.create_subscription(PoseStamped, cfg.goal_topic, self._on_goal, QoSProfile(depth=5))
        self.create_subscription(Empty, cfg.cancel_topic, self._on_cancel, QoSProfile(depth=5))
        self._twist_type = TwistStamped if self.stamped else Twist
        self.command_type = command_type_name(self.stamped)
        self._cmd_pub = self.create_publisher(self._twist_type, cfg.cmd_vel_topic, QoSProfile(depth=5))
        self.command_topic = self._cmd_pub.topic_name  # resolved: namespace and remaps applied
        self._path_pub = self.create_publisher(Path, cfg.path_topic, latched)
        self._clear_pub = self.create_publisher(Float32, cfg.clear_topic, QoSProfile(depth=5))
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        # Event-driven: a new costmap gets a command at once (and a replan when it blocks the path),
        # new odometry one at most control_rate; this timer keeps both going without inputs.
        self.schedule = CommandSchedule(cfg.control_rate, cfg.replan_rate, cfg.max_replan_rate)
        self.create_timer(1.0 / cfg.control_rate, self._step)
        # Stale inputs stop the robot at once, not at the next control tick.
        self.create_timer(0.02, self._watchdog)
        self.create_timer(1.0 / cfg.diagnostics_rate, self._publish_diagnostics)
        # The graph changes in wall time, also while a simulated clock is paused.
        self.create_timer(GRAPH_CHECK_PERIOD, self._check_command_subscribers,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._check_command_subscribers()
        c = planner.controller
        frame = f" in {self.base_frame}" if self.stamped else ""
        self.get_logger().info(
            f"ready: planning for {self.profile.name}, commands {self.command_type}{frame} on {self.command_topic} "
            f"at {cfg.control_rate:g} Hz; costmap {self.resolve_topic_name(cfg.costmap_topic)}, goals "
            f"{self.resolve_topic_name(cfg.goal_topic)}, cancel {self.resolve_topic_name(cfg.cancel_topic)}, "
            f"path {self.resolve_topic_name(cfg.path_topic)}; cruise {self.nav.controller.v_max:g} m/s, turn "
            f"{self.nav.controller.w_max:g} rad/s, goal tolerance {c.goal_tolerance:g} m, input timeout "
            f"{cfg.input_timeout:g} s; idle: {cfg.idle_zero_commands} zero commands, then silent")

    # -- helpers ------------------------------------------------------------------------------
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

    # -- inputs -------------------------------------------------------------------------------
    def _on_costmap(self, msg) -> None:
        self.inputs.on_input()
        try:
            grid = occupancy_grid_to_cost_grid(msg)
        except BadMessage as exc:
            self._bad(f"costmap_{exc.kind}", exc.detail)
            return
        if self._in_global_frame(grid.frame, "costmap"):
            self.nav.set_costmap(grid, self._now())
            try:
                blocked = self.nav.path_blocked()
            except Exception as exc:  # never let one costmap kill the node: the period replans
                self._bad("planning", f"{type(exc).__name__}: {exc}")
                blocked = False
            self.schedule.costmap_arrived(path_blocked=blocked)
            self._step()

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
            self._step()

    def _on_goal(self, msg) -> None:
        try:
            goal = pose_stamped_to_pose(msg)
        except BadMessage as exc:
            self._bad(f"goal_{exc.kind}", exc.detail)
            return
        if not self._in_global_frame(goal.frame, "goal", empty_ok=True):
            return
        if self.nav.set_goal(goal.x, goal.y, self._now()):
            self._resend_reported = False
            self.get_logger().info(f"new goal ({goal.x:.2f}, {goal.y:.2f}) in {self.cfg.global_frame}")
            self._replan()
        elif self.nav.goal is None and not self._resend_reported:
            self._resend_reported = True
            self.get_logger().info(f"goal ({goal.x:.2f}, {goal.y:.2f}) is the one cancelled: ignored; "
                                   "send another goal to drive")

    def _on_cancel(self, _msg) -> None:
        if not self.nav.cancel_goal():
            return
        self._path_length = 0.0
        self._path_pub.publish(path_to_msg(np.zeros((0, 2)), self.cfg.global_frame,
                                           self.get_clock().now().to_msg()))
        self._control()  # the first zero goes out now, not at the next tick

    # -- acting -------------------------------------------------------------------------------
    def _step(self) -> None:
        """On every input and the timer: replan and command when the schedule says so."""
        now = self._now()
        if self.schedule.replan_due(now):
            self._replan()
        if self.schedule.control_due(now):
            self._control()

    def _replan(self) -> None:
        self.schedule.replanned(self._now())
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
        self._path_pub.publish(path_to_msg(plan.path, self.cfg.global_frame, self.get_clock().now().to_msg()))

    def _control(self) -> None:
        self.schedule.controlled(self._now())
        start = time.perf_counter()
        try:
            cmd = self.nav.control(self._now())
            self.inputs.add_latency("control", time.perf_counter() - start)
            v, w, state, detail, clear = cmd.v, cmd.w, cmd.state, cmd.detail, cmd.clear_radius
        except Exception as exc:  # stop, report, keep running
            self._bad("control", f"{type(exc).__name__}: {exc}")
            v, w, state, detail, clear = 0.0, 0.0, NavigatorState.CONTROL_ERROR, f"{type(exc).__name__}: {exc}", 0.0
        if self.idle_commands.publish(state in IDLE, delivered=self._cmd_pub.get_subscription_count() > 0):
            self._publish_cmd(v, w)
        if clear > 0:  # the recovery's "clear the costmap": costmap_node does it
            self._clear_pub.publish(Float32(data=float(clear)))
        changed = state != self._state and not (state in DRIVING and self._state in DRIVING)
        behaviour = detail.split(":")[0] if state == NavigatorState.RECOVERING else ""  # "recovery 2/6"
        new_behaviour = behaviour != self._recovery_logged
        self._recovery_logged = behaviour
        self._state, self._detail = state, detail
        if changed or (behaviour and new_behaviour):  # one line per recovery behaviour, not per tick
            text = f"{state}: {detail}" if detail else str(state)
            # rclpy fixes a severity per call site: one call for each.
            if LEVELS.get(state, DiagnosticLevel.OK if state in MOVING else DiagnosticLevel.WARN) == DiagnosticLevel.OK:
                self.get_logger().info(text)
            else:
                self.get_logger().warning(text)
            self._publish_diagnostics()

    def _watchdog(self) -> None:
        if self._state in MOVING and self.nav.input_problem(self._now()) is not None:
            self._control()

    def _check_command_subscribers(self) -> None:
        """Warn once per subscriber of the command topic that takes the other command type."""
        endpoints = frozenset((endpoint_node_name(info), info.topic_type)
                              for info in self.get_subscriptions_info_by_topic(self.command_topic))
        if endpoints == self._subscribers_seen:
            return
        self._subscribers_seen = endpoints
        self._wrong_type_subscribers = sum(kind != self.command_type for _, kind in endpoints)
        new = sorted(endpoints - self._subscribers_checked)
        self._subscribers_checked.update(new)
        for line in command_type_warnings(self.command_topic, self.command_type, new):
            self.get_logger().warning(line)

    def _publish_cmd(self, v: float, w: float) -> None:
        msg = self._twist_type()
        twist = msg.twist if self.stamped else msg
        if self.stamped:
            msg.header.stamp = self.get_clock().now().to_msg()
            msg.header.frame_id = self.base_frame
        twist.linear.x, twist.angular.z = float(v), float(w)
        self._cmd_pub.publish(msg)
        self._last_cmd = (float(v), float(w))
        self.commands.on_output()

    def _publish_diagnostics(self) -> None:
        now = self._now()
        nav = self.nav
        snap = self.inputs.snapshot()
        level = LEVELS.get(self._state, DiagnosticLevel.OK if self._state in MOVING else DiagnosticLevel.WARN)
        bad = snap["bad_messages"]
        if (bad > self._bad_reported or self._wrong_type_subscribers) and level == DiagnosticLevel.OK:
            level = DiagnosticLevel.WARN
        self._bad_reported = bad
        values = {"state": self._state, "cmd_vel_silent": self.idle_commands.silent,
                  "linear_cmd": self._last_cmd[0], "angular_cmd": self._last_cmd[1],
                  "cmd_rate_hz": self.commands.rate_hz(), "cmd_type": self.command_type,
                  "cmd_vel_wrong_type_subscribers": self._wrong_type_subscribers, "replans": self._replans,
                  "replan_ms": nav.last_replan_s * 1e3, "path_length_m": self._path_length, "bad_messages": bad,
                  **{f"replans_{why}": n for why, n in self.schedule.reasons.items()},
                  **{key: value for key, value in snap.items() if key.startswith("control.")}}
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
        message = f"{self._state}: {self._detail}" if self._detail else str(self._state)
        if self._wrong_type_subscribers:
            message += f" ({self._wrong_type_subscribers} cmd_vel subscriber(s) take another type)"
        self._diag_pub.publish(make_diagnostics(self.get_clock().now().to_msg(), "ganav/planner_node",
                                                "planner", level, message, values))

    def destroy_node(self) -> None:
        if not self.idle_commands.silent:
            # leave the robot stopped; an idle, silent node leaves cmd_vel to the others
            with contextlib.suppress(Exception):
                self._publish_cmd(0.0, 0.0)
        super().destroy_node()


def main(args=None) -> int:
    return run_node("planner_node", PlannerNode, args)


if __name__ == "__main__":
    sys.exit(main())
