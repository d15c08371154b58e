"""planner_node over real DDS: a subprocess node, synthetic costmap/odometry/goals from the test.

The test closes the loop itself: it integrates the commanded (v, w) of a unicycle, publishes its
odometry at 20 Hz and a robot-centred window of a ground-truth field at 5 Hz. The test's peer sits
in the root namespace, so the node's relative topics are `/cmd_vel`, `/odom`, ... Node processes
run on the run's ROS_DOMAIN_ID and the two after it (localhost-only discovery) and are stopped at
the end; their output is read as it comes.
"""
import math
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from ganav_core.config import load_config, read_yaml, ros_parameters
from ganav_core.errors import ConfigError
from ganav_core.paths import params_dir
from ganav_ros.params import flatten
from ganav_ros.planner_node import PlannerNodeConfig, effective_planner_config

rclpy = pytest.importorskip("rclpy")
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PoseStamped, Twist, TwistStamped  # noqa: E402
from nav_msgs.msg import OccupancyGrid, Odometry, Path  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from ros_helpers import OutputReader, interrupt, ros_env  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import Empty  # noqa: E402

from ganav_core.grid import CostGrid  # noqa: E402
from ganav_core.monitor import DiagnosticLevel  # noqa: E402
from ganav_ros.diagnostics import diagnostics_values  # noqa: E402
from ganav_ros.nav_conversions import cost_grid_to_occupancy_grid, quaternion_from_yaw  # noqa: E402

RES = 0.1
FIELD_ORIGIN = -15.0  # a 30 m x 30 m field, cells of 0.1 m
HALF_WINDOW = 6.0
# Three domains: the module's node, then one for each test that starts its own while it runs.
DOMAIN_BASE = int(os.environ.get("ROS_DOMAIN_ID", "73"))
MOAT_CENTRE = (-8.0, 8.0)
IDLE_ZEROS = 5  # PlannerNodeConfig.idle_zero_commands
PLANNER_YAML = params_dir() / "planner.yaml"


def field() -> np.ndarray:
    n = int(30 / RES)
    data = np.zeros((n, n), np.int8)
    centre = lambda x, y: (int((y - FIELD_ORIGIN) / RES), int((x - FIELD_ORIGIN) / RES))  # noqa: E731
    r, c = centre(3.0, 0.0)
    data[r - 12 : r + 13, c - 1 : c + 2] = 100  # a 2.5 m wall across the straight line (0, 0) -> (6, 0)
    r, c = centre(0.0, -4.0)
    data[r - 10 : r + 10, c - 10 : c + 10] = 30  # a rough patch
    yy, xx = np.mgrid[:n, :n]
    r, c = centre(*MOAT_CENTRE)
    data[np.abs(np.hypot(yy - r, xx - c) - 20) < 2] = 100  # a moat of radius 2 m
    return data


class Harness:
    """The test's side of the graph: a simulated unicycle, its odometry and costmap; records outputs."""

    def __init__(self, domain: int, stamped: bool = False, sim_time: bool = False) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node("planner_node_test", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.costmap_pub = self.node.create_publisher(OccupancyGrid, "/ganav/costmap", latched)
        self.odom_pub = self.node.create_publisher(Odometry, "/odom", 10)
        self.goal_pub = self.node.create_publisher(PoseStamped, "/goal_pose", 5)
        self.cancel_pub = self.node.create_publisher(Empty, "/ganav/cancel", 5)
        self.clock_pub = self.node.create_publisher(Clock, "/clock", 10) if sim_time else None
        self.cmds, self.paths, self.diags = [], [], []  # (wall time, ...)
        self.node.create_subscription(TwistStamped if stamped else Twist, "/cmd_vel", self._on_cmd, 10)
        self.node.create_subscription(Path, "/ganav/path", lambda m: self.paths.append((time.monotonic(), m)), latched)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 10)
        self.stamped = stamped
        self.truth = field()
        self.x, self.y, self.yaw, self.v, self.w = 0.0, 0.0, 0.0, 0.0, 0.0
        self.publish_costmap = self.publish_odometry = True
        self.clock_running = sim_time
        self.sim_now = 1000.0
        self.trajectory = []
        self._last = time.monotonic()
        self._last_costmap = 0.0

    def _on_cmd(self, msg) -> None:
        twist = msg.twist if self.stamped else msg
        self.cmds.append((time.monotonic(), twist.linear.x, twist.angular.z, msg if self.stamped else None))
        self.v, self.w = twist.linear.x, twist.angular.z

    def _on_diag(self, msg) -> None:
        status = msg.status[0]
        if status.name == "ganav/planner_node":
            self.diags.append((time.monotonic(), status.level[0], status.message, diagnostics_values(msg)))

    def window(self) -> CostGrid:
        n = int(2 * HALF_WINDOW / RES)
        c0 = int(math.floor((self.x - HALF_WINDOW - FIELD_ORIGIN) / RES))
        r0 = int(math.floor((self.y - HALF_WINDOW - FIELD_ORIGIN) / RES))
        data = self.truth[r0 : r0 + n, c0 : c0 + n].copy()
        return CostGrid(data, RES, FIELD_ORIGIN + c0 * RES, FIELD_ORIGIN + r0 * RES)

    def stamp(self, msg_header) -> None:
        t = self.sim_now if self.clock_pub is not None else time.time()
        msg_header.stamp.sec, msg_header.stamp.nanosec = int(t), int((t % 1) * 1e9)

    def step(self) -> None:
        now = time.monotonic()
        dt, self._last = now - self._last, now
        if self.clock_pub is not None and self.clock_running:
            self.sim_now += dt
            clock = Clock()
            clock.clock.sec, clock.clock.nanosec = int(self.sim_now), int((self.sim_now % 1) * 1e9)
            self.clock_pub.publish(clock)
        self.yaw += self.w * dt
        self.x += self.v * math.cos(self.yaw) * dt
        self.y += self.v * math.sin(self.yaw) * dt
        self.trajectory.append((self.x, self.y))
        if self.publish_odometry:
            odom = Odometry()
            odom.header.frame_id, odom.child_frame_id = "odom", "base_link"
            self.stamp(odom.header)
            odom.pose.pose.position.x, odom.pose.pose.position.y = self.x, self.y
            o = odom.pose.pose.orientation
            o.x, o.y, o.z, o.w = quaternion_from_yaw(self.yaw)
            odom.twist.twist.linear.x, odom.twist.twist.angular.z = self.v, self.w
            self.odom_pub.publish(odom)
        if self.publish_costmap and now - self._last_costmap >= 0.2:
            self._last_costmap = now
            msg = cost_grid_to_occupancy_grid(self.window())
            self.stamp(msg.header)
            self.costmap_pub.publish(msg)

    def send_goal(self, x: float, y: float) -> None:
        goal = PoseStamped()
        goal.header.frame_id = "odom"
        self.stamp(goal.header)
        goal.pose.position.x, goal.pose.position.y = x, y
        goal.pose.orientation.w = 1.0
        self.goal_pub.publish(goal)

    def run(self, seconds: float, until=None) -> bool:
        """Spin and simulate at ~20 Hz for `seconds`, or until `until()` holds (then True)."""
        end = time.monotonic() + seconds
        next_step = time.monotonic()
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.005)
            if time.monotonic() >= next_step:
                next_step += 0.05
                self.step()
            if until is not None and until():
                return True
        return False

    def blocked_visited(self) -> bool:
        xy = np.asarray(self.trajectory)
        cols = ((xy[:, 0] - FIELD_ORIGIN) / RES).astype(int)
        rows = ((xy[:, 1] - FIELD_ORIGIN) / RES).astype(int)
        return bool((self.truth[rows, cols] >= 100).any())

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


class NodeProcess:
    """`python -m ganav_ros.planner_node --ros-args ...` with its output collected by a thread, so the
    test can look for a line without blocking and the pipe never fills."""

    def __init__(self, domain: int, *params: str, params_file=None) -> None:
        env = ros_env(domain)
        args = [sys.executable, "-m", "ganav_ros.planner_node", "--ros-args"]
        if params_file is not None:
            args += ["--params-file", str(params_file)]
        for p in params:
            args += ["-p", p]
        self.proc = subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self._output = OutputReader(self.proc)

    def output(self) -> str:
        return str(self._output)

    def lines_with(self, text: str) -> list[str]:
        return self._output.matching(text)

    def saw(self, text: str) -> bool:
        return bool(self.lines_with(text))

    @property
    def returncode(self):
        return self.proc.returncode

    def stop(self) -> str:
        """SIGINT (kill after 10 s); everything it printed."""
        interrupt(self.proc)
        self._output.join()
        return self.output()


@pytest.fixture(scope="module")
def jackal_node():
    harness = Harness(DOMAIN_BASE, stamped=True)  # the jackal profile's command type
    # The shipped parameter file (keyed /**/planner_node, "" = the profile's) plus one planner override.
    node = NodeProcess(DOMAIN_BASE, "planner.controller.cruise_speed:=1.0", params_file=PLANNER_YAML)
    try:
        if not harness.run(30.0, until=lambda: node.saw("ready:")):
            pytest.fail(f"planner_node never became ready: {node.stop()}")
        yield harness, node
    finally:
        harness.close()
        output = node.stop()
        assert node.returncode == 0, output


def zero(cmd) -> bool:
    return cmd[1] == 0.0 and cmd[2] == 0.0


def last_state(h) -> str:
    return h.diags[-1][3]["state"] if h.diags else ""


def assert_silent_after_zeros(h, since: float) -> None:
    """At most IDLE_ZEROS commands after `since`, all zero, and then nothing for at least 1.5 s."""
    after = [c for c in h.cmds if c[0] > since]
    assert after and len(after) <= IDLE_ZEROS, [c[1:3] for c in after]
    assert all(zero(c) for c in after)
    assert time.monotonic() - after[-1][0] >= 1.5


def test_without_a_goal_a_few_stamped_zeros_then_silence(jackal_node):
    h, node = jackal_node
    assert "geometry_msgs/msg/TwistStamped in base_link on /cmd_vel" in node.lines_with("ready:")[0]
    assert "jackal" in node.lines_with("ready:")[0]
    assert h.run(10.0, until=lambda: h.cmds), "no zero commands on start-up"
    h.run(2.5)
    assert_silent_after_zeros(h, 0.0)
    assert all(c[3].header.frame_id == "base_link" for c in h.cmds)  # the profile's frame
    assert last_state(h) == "waiting_for_goal" and h.diags[-1][3]["cmd_vel_silent"] == "True"


def test_drives_around_a_wall_to_the_goal_publishing_paths_at_least_at_1_hz_then_goes_silent(jackal_node):
    h, _ = jackal_node
    assert all(zero(c) for c in h.cmds)  # no goal yet: zero
    h.paths.clear()
    h.send_goal(6.0, 0.0)
    start = time.monotonic()
    reached = h.run(25.0, until=lambda: last_state(h) == "goal_reached")
    assert reached, f"not reached; last diagnostics {h.diags[-1:]}, robot at ({h.x:.2f}, {h.y:.2f})"
    reached_at = h.diags[-1][0]
    assert math.hypot(h.x - 6.0, h.y) < 0.35
    assert not h.blocked_visited()
    assert max(abs(y) for _, y in h.trajectory) > 1.2  # went around the wall
    stamps = [t for t, m in h.paths if t > start]
    assert len(stamps) >= 3 and np.diff(stamps).max() < 1.05
    driving = [m for t, m in h.paths if t > start]
    assert len(driving[0].poses) > 100  # about 7 m at 0.05 m spacing
    assert all(len(m.poses) >= 2 and m.header.frame_id == "odom" for m in driving)
    rates = np.diff([t for t, *_ in h.cmds if start < t < reached_at])
    assert 0.07 < float(np.median(rates)) < 0.13  # 10 Hz while driving
    h.run(2.5)
    assert zero(h.cmds[-1]) and h.diags[-1][1] == DiagnosticLevel.OK and "goal_reached" in h.diags[-1][2]
    assert_silent_after_zeros(h, reached_at)  # the zeros after the state change, then nothing
    h.send_goal(6.0, 0.0)  # the reached goal re-sent (a bag repeats it): still silent
    h.run(1.0)
    assert time.monotonic() - h.cmds[-1][0] >= 2.5


def drive_until_moving(h, goal):
    h.send_goal(*goal)
    assert h.run(5.0, until=lambda: h.cmds and h.cmds[-1][1] > 0.2), "never started to move"


def test_stopped_costmap_publisher_zeroes_cmd_vel_within_0_6_s(jackal_node):
    h, _ = jackal_node
    drive_until_moving(h, (0.0, 6.0))
    h.run(0.5)
    h.publish_costmap = False
    try:  # the node is shared: a failure here must not leave the next tests without a costmap
        t0 = time.monotonic()
        h.run(1.2)
        after = [c for c in h.cmds if c[0] > t0]
        assert len(after) >= 9  # still at the control rate
        first_zero = next(c[0] for c in after if zero(c))
        print(f"costmap stopped: first zero command after {first_zero - t0:.3f} s")
        assert first_zero - t0 <= 0.6
        assert all(zero(c) for c in after if c[0] > t0 + 0.6)
        recent = [d for d in h.diags if d[0] > t0]
        stale = DiagnosticLevel.STALE
        assert any(d[3]["state"] == "stale_costmap" and d[1] == stale for d in recent), [d[1:3] for d in recent]
    finally:
        h.publish_costmap = True
    assert h.run(2.0, until=lambda: h.cmds[-1][1] > 0.1), "did not resume with a fresh costmap"


def test_stopped_odometry_zeroes_cmd_vel_within_0_6_s(jackal_node):
    h, _ = jackal_node
    drive_until_moving(h, (-3.0, 6.0))
    h.publish_odometry = False
    try:  # the node is shared: a failure here must not leave the next tests without odometry
        t0 = time.monotonic()
        h.run(1.2)
        after = [c for c in h.cmds if c[0] > t0]
        assert len(after) >= 9
        assert next(c[0] for c in after if zero(c)) - t0 <= 0.6
        assert all(zero(c) for c in after if c[0] > t0 + 0.6)
        assert any(d[3]["state"] == "stale_odometry" for d in h.diags if d[0] > t0)
    finally:
        h.publish_odometry = True
    h.run(0.5)


def test_cancel_mid_drive_sends_zeros_then_silence(jackal_node):
    h, _ = jackal_node
    drive_until_moving(h, (-1.0, 2.0))
    t0 = time.monotonic()
    h.cancel_pub.publish(Empty())
    assert h.run(3.0, until=lambda: last_state(h) == "cancelled"), h.diags[-1:]
    h.run(2.0)
    after = [c for c in h.cmds if c[0] > t0]
    zeros = [c for c in after if zero(c)]
    assert 1 <= len(zeros) <= IDLE_ZEROS and zero(after[-1])
    # Commands computed before the node handled the cancel may still arrive (how many depends on
    # the machine's speed); once the first zero is out, every command is a zero.
    first_zero = next(i for i, c in enumerate(after) if zero(c))
    assert all(zero(c) for c in after[first_zero:])
    assert zeros[0][0] - t0 <= 0.6
    assert time.monotonic() - after[-1][0] >= 1.5
    assert any(len(m.poses) == 0 for t, m in h.paths if t > t0)  # the latched path is cleared
    assert h.diags[-1][1] == DiagnosticLevel.OK and h.diags[-1][3]["cmd_vel_silent"] == "True"


def test_a_walled_off_goal_gives_an_empty_path_zero_velocity_and_a_report(jackal_node):
    h, _ = jackal_node
    t0 = time.monotonic()
    h.send_goal(*MOAT_CENTRE)  # 8+ m away: beyond the window at first, then cut off as it comes in view
    assert h.run(20.0, until=lambda: last_state(h) == "no_path"), f"last diagnostics {h.diags[-1:]}"
    h.run(0.5)
    assert any(len(m.poses) == 0 for t, m in h.paths if t > t0)
    assert all(zero(c) for c in h.cmds[-4:])
    assert h.diags[-1][1] == DiagnosticLevel.WARN and "no_path" in h.diags[-1][2]
    assert not h.blocked_visited()


def test_bad_inputs_are_dropped_counted_and_reported(jackal_node):
    h, node = jackal_node
    grid = cost_grid_to_occupancy_grid(h.window())
    grid.info.width += 1  # data no longer fills the grid
    h.costmap_pub.publish(grid)
    odom = Odometry()
    odom.header.frame_id = "odom"
    odom.pose.pose.position.x = float("nan")
    h.odom_pub.publish(odom)
    goal = PoseStamped()
    goal.header.frame_id = "map"
    goal.pose.orientation.w = 1.0
    h.goal_pub.publish(goal)
    t0 = time.monotonic()
    keys = ("bad.costmap_truncated", "bad.odometry_nan", "bad.goal_frame")
    assert h.run(3.0, until=lambda: h.diags[-1][0] > t0 and all(k in h.diags[-1][3] for k in keys)), h.diags[-1:]
    assert node.proc.poll() is None and h.cmds[-1][0] > t0
    assert h.diags[-1][3]["state"] == "no_path"  # the map-frame goal did not replace the current one


def test_a_subscriber_of_the_other_type_is_warned_about_once_naming_both_types(jackal_node):
    h, node = jackal_node
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=DOMAIN_BASE)
    listener = rclpy.create_node("twist_listener", context=context)  # own participant: another type
    try:
        listener.create_subscription(Twist, "/cmd_vel", lambda msg: None, 10)
        assert h.run(10.0, until=lambda: node.saw("/twist_listener")), node.output()
        assert h.run(3.0, until=lambda: h.diags[-1][3].get("cmd_vel_wrong_type_subscribers") == "1")
        h.run(2.5)  # more graph polls: still one line
    finally:
        listener.destroy_node()
        rclpy.shutdown(context=context)
    (line,) = node.lines_with("/twist_listener")
    assert "WARN" in line
    assert ("/cmd_vel: subscriber /twist_listener takes geometry_msgs/msg/Twist but this node publishes "
            "geometry_msgs/msg/TwistStamped; set stamped_cmd_vel: false") in line


def test_stamped_commands_on_simulated_time():
    domain = DOMAIN_BASE + 1
    h = Harness(domain, stamped=True, sim_time=True)
    node = NodeProcess(domain, "stamped_cmd_vel:=true", "use_sim_time:=true", "base_frame:=jackal_base")
    try:
        assert h.run(30.0, until=lambda: len(h.cmds) > 3), node.output()
        stamps = np.asarray([c[3].header.stamp.sec + c[3].header.stamp.nanosec * 1e-9 for c in h.cmds])
        assert stamps.min() >= 1000.0 and stamps.max() <= h.sim_now + 1e-6  # the ROS clock is /clock
        assert h.cmds[-1][3].header.frame_id == "jackal_base"
        h.send_goal(4.0, 3.0)
        assert h.run(5.0, until=lambda: h.cmds[-1][1] > 0.2)
        # The clock stops for a second of wall time: no timer fires, and no input counts as stale.
        h.clock_running = False
        h.run(0.3)
        paused_at = time.monotonic()
        count = len(h.cmds)
        h.run(1.0)
        assert len(h.cmds) == count, "commands kept coming while /clock was paused"
        h.clock_running = True
        h.run(0.5)
        resumed = [c for c in h.cmds if c[0] > paused_at]
        assert resumed and all(c[1] > 0.1 for c in resumed)
    finally:
        h.close()
        output = node.stop()
    assert node.returncode == 0, output


def test_an_unknown_parameter_is_warned_about_and_twist_overrides_the_profile():
    domain = DOMAIN_BASE + 2
    h = Harness(domain, stamped=False)
    node = NodeProcess(domain, "robot:=husky", "stamped_cmd_vel:=false", "planner.controller.cruise:=1.0")
    try:
        assert h.run(30.0, until=lambda: node.saw("ready:")), node.output()
        assert h.run(5.0, until=lambda: h.cmds), "no plain Twist zeros on start-up"
        assert node.proc.poll() is None  # still running
    finally:
        h.close()
        output = node.stop()
    assert node.returncode == 0, output
    (warning,) = node.lines_with("unknown parameter")
    assert "'planner.controller.cruise' ignored; did you mean 'planner.controller.cruise_speed'?" in warning
    ready = node.lines_with("ready:")[0]
    assert "husky" in ready and "commands geometry_msgs/msg/Twist on /cmd_vel" in ready
    assert all(zero(c) for c in h.cmds)


def test_a_bad_parameter_value_stops_the_node_with_one_line():
    node = NodeProcess(DOMAIN_BASE + 2, "control_rate:=500.0")
    node.proc.wait(timeout=60)
    output = node.stop()
    assert node.returncode == 2, output
    # One line (after the start-up info on the DDS settings), no traceback.
    lines = [line for line in output.strip().splitlines() if not line.startswith("[INFO]")]
    assert len(lines) == 1 and lines[0].startswith("planner_node: error: "), output
    assert "control_rate: 500.0 is above the maximum 100.0" in lines[0]


def test_planner_parameters_override_single_robot_file_values():
    jackal = effective_planner_config("jackal", {})
    tuned = effective_planner_config("jackal", {"planner.controller.cruise_speed": 0.3,
                                                "planner.search.inflation_radius": 0.5})
    assert tuned.controller.cruise_speed == 0.3 and tuned.search.inflation_radius == 0.5
    assert tuned.controller.horizon == jackal.controller.horizon
    assert tuned.search.cost_weight == jackal.search.cost_weight
    with pytest.raises(ConfigError, match=r"planner\.search\.inflation_radius"):  # "" is None, and it takes a number
        effective_planner_config("jackal", {"planner.search.inflation_radius": ""})
    assert effective_planner_config("jackal", {"planner.recovery.max_attempts": 2}).recovery.max_attempts == 2
    assert effective_planner_config("husky", {}).controller.cruise_speed == 0.5
    assert PlannerNodeConfig().control_rate == 10.0 and PlannerNodeConfig().input_timeout == 0.5


def test_the_shipped_parameter_file_is_keyed_for_any_namespace_and_matches_the_defaults():
    document = read_yaml(PLANNER_YAML)
    assert list(document) == ["/**/planner_node"]
    values = dict(ros_parameters(document, "planner_node"))
    defaults = flatten(PlannerNodeConfig)
    assert set(values) <= set(defaults), set(values) - set(defaults)
    assert values["base_frame"] == ""  # "" = the robot profile's
    # unset, not "": a later file's true/false must not meet a string it cannot replace
    assert "stamped_cmd_vel" not in values and "# stamped_cmd_vel:" in PLANNER_YAML.read_text()
    for name, default in defaults.items():  # as the node reads them: "" is None where None is allowed
        if default is None and values.get(name) == "":
            values[name] = None
    assert load_config(PlannerNodeConfig, values, where="planner_node") == PlannerNodeConfig()
