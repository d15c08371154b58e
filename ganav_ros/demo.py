"""`ganav-ros demo`: the whole stack closed-loop on a synthetic world, recorded, with a summary.

A Jackal drives to a goal in the embedded default world (walkway, seed 1) with the shipped
checkpoint; sim_node runs on simulated time and waits for each frame's segmentation, so the demo
keeps its behaviour on a slow machine. DDS stays on this host (localhost discovery, the demo's
own domain: ROS_DOMAIN_ID if set, else 57) with the shipped large-frames profile. Everything is
recorded to OUT/demo.mcap (a rosbag2 folder); OUT/summary.png shows the world from above with the
driven trajectory, the last costmap, and a camera frame with its overlay; OUT/summary.json has the
figures.
"""
from __future__ import annotations

import json
import math
import shutil
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ganav_core.errors import GanavError

from .launcher import Stack, stack_spec
from .tool_node import BackgroundSpin

DEMO_PRODUCTS = {"metadata.yaml", "summary.png", "summary.json"}  # plus <out name>.mcap
# Every topic of the run, with its type (the recorder subscribes before the nodes start).
RECORDED = {
    "/camera/image_raw/compressed": "sensor_msgs/msg/CompressedImage",
    "/camera/camera_info": "sensor_msgs/msg/CameraInfo",
    "/lidar/points": "sensor_msgs/msg/PointCloud2", "/odom": "nav_msgs/msg/Odometry",
    "/goal_pose": "geometry_msgs/msg/PoseStamped", "/ganav/groups": "sensor_msgs/msg/Image",
    "/ganav/overlay": "sensor_msgs/msg/Image", "/ganav/costmap": "nav_msgs/msg/OccupancyGrid",
    "/ganav/path": "nav_msgs/msg/Path",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray", "/ganav/sim/pose": "nav_msgs/msg/Odometry",
    "/clock": "rosgraph_msgs/msg/Clock",
}


@dataclass
class DemoSummary:
    scenario: str
    seed: int
    robot: str
    reached: bool = False
    outcome: str = ""
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    path_length_m: float = 0.0
    on_most_navigable_surface: float = float("nan")
    collisions: int = 0
    entered_water: bool = False
    recorded: dict = field(default_factory=dict)


def recorded_topics(robot: str) -> dict[str, str]:
    """RECORDED plus /cmd_vel with the command type the robot's base takes (its profile's)."""
    from ganav_core.robots import load_command_spec

    return {**RECORDED, "/cmd_vel": f"geometry_msgs/msg/{load_command_spec(robot).type}"}


class _Watcher:
    """In-process node: records, follows the true pose, the planner state and the last frames."""

    def __init__(self, out: Path, robot: str) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PoseStamped
        from nav_msgs.msg import OccupancyGrid, Odometry
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import Image

        from .record import Recorder

        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("ganav_demo", context=self.context)
        sensors = {"/camera/image_raw/compressed", "/camera/camera_info", "/lidar/points"}
        self.recorder = Recorder(self.node, out, recorded_topics(robot), compress=True, best_effort=sensors)
        self.trajectory: list[tuple[float, float, float]] = []
        self.state, self.sim_values, self.last = "", {}, {}
        self.node.create_subscription(Odometry, "/ganav/sim/pose", self._pose, 50)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._diag, 50)
        self.node.create_subscription(Image, "/ganav/overlay", lambda m: self.last.__setitem__("overlay", m), 5)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.node.create_subscription(PoseStamped, "/goal_pose", lambda m: self.last.__setitem__("goal", m), latched)
        self.node.create_subscription(OccupancyGrid, "/ganav/costmap", lambda m: self.last.__setitem__("costmap", m),
                                      latched)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._spinner = BackgroundSpin(self.executor)

    def _pose(self, msg) -> None:
        p = msg.pose.pose.position
        self.trajectory.append((msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, p.x, p.y))

    def _diag(self, msg) -> None:
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if status.name == "ganav/planner_node":
                self.state = values.get("state", self.state)
            elif status.name == "ganav/sim_node":
                self.sim_values = values

    def close(self) -> dict:
        import rclpy

        self.recorder.close()
        self._spinner.stop()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)
        return dict(self.recorder.counts)


def _prepare(out: Path) -> None:
    if out.exists():
        extra = {p.name for p in out.iterdir()} - DEMO_PRODUCTS - {f"{out.name}.mcap"}
        if extra:
            raise GanavError(f"{out}: holds files that are not a previous demo's ({sorted(extra)[0]}); choose --out")
        shutil.rmtree(out)
    out.parent.mkdir(parents=True, exist_ok=True)


def run_demo(out: str | Path = "out/demo", scenario: str = "walkway", seed: int = 1, robot: str = "jackal",
             goal_fraction: float = 0.5, sim_time_limit: float = 240.0, wall_time_limit: float = 900.0,
             checkpoint: str | None = None, echo=print) -> DemoSummary:
    from ganav_core.inference import FAST_INPUT_SIZE
    from ganav_core.planner.states import NavigatorState

    from .dds import pin_to_localhost

    # A self-contained job: DDS stays on this host, in the demo's own domain unless one is set.
    echo(f"[demo] {pin_to_localhost().describe()}")
    out = Path(out)
    _prepare(out)
    # Frames rendered at the 2-core input size and segmented unresized, so the closed loop keeps up
    # in real time on this machine (the shipped checkpoint's own 480 x 640 input is ~4x the work).
    height, width = FAST_INPUT_SIZE
    overrides = {
        "sim_node": {"camera_width": width, "camera_height": height, "compressed": True, "jpeg_quality": 85,
                     "lidar_azimuth_step": 1.0, "goal_route_fraction": goal_fraction},
        "segmentation_node": {"compressed": True, "input_size": list(FAST_INPUT_SIZE),
                              "checkpoint": checkpoint or ""},
    }
    stack = Stack(stack_spec(robot, scenario, seed, overrides=overrides), echo=lambda line: _quiet_echo(line, echo))
    summary = DemoSummary(scenario, seed, robot)
    watcher = _Watcher(out, robot)
    started = time.monotonic()
    stack.start()
    try:
        def finished() -> bool:
            t = watcher.trajectory
            elapsed = t[-1][0] - t[0][0] if len(t) > 1 else 0.0
            return watcher.state in (NavigatorState.GOAL_REACHED, NavigatorState.NO_PATH) or elapsed > sim_time_limit
        dead, code = stack.run(until=finished, timeout=wall_time_limit)
    finally:
        stack.stop()
        summary.recorded = watcher.close()
    if dead is not None:
        raise GanavError(f"demo: {dead} died (status {code}); its last output: " + " | ".join(stack.tails[dead][-3:]))
    summary.wall_time_s = time.monotonic() - started
    _fill_summary(summary, watcher, out)
    return summary


def _quiet_echo(line: str, echo) -> None:
    # Node start-up lines and warnings are worth showing; per-frame chatter is not.
    if line.startswith("[launch]") or "WARN" in line or "ERROR" in line or "error" in line or "INFO" in line:
        echo(line)


def _fill_summary(summary: DemoSummary, watcher: _Watcher, out: Path) -> None:
    from ganav_core.planner.states import NavigatorState
    from ganav_core.sim.nav_metrics import path_length, trajectory_selection
    from ganav_core.sim.scenarios import make_world

    traj = np.asarray(watcher.trajectory, float).reshape(-1, 3)
    world = make_world(summary.scenario, summary.seed)
    summary.reached = watcher.state == NavigatorState.GOAL_REACHED
    summary.outcome = watcher.state or "no planner state"
    if len(traj) > 1:
        summary.sim_time_s = float(traj[-1, 0] - traj[0, 0])
        summary.path_length_m = path_length(traj[:, 1:])
        summary.on_most_navigable_surface = trajectory_selection(world, traj[:, 1:])
    summary.collisions = int(float(watcher.sim_values.get("collisions", 0)))
    summary.entered_water = bool(int(float(watcher.sim_values.get("entered_water", 0))))
    (out / "summary.json").write_text(json.dumps(asdict(summary), indent=2, default=float))
    _summary_png(world, traj, watcher.last, out / "summary.png")


def _summary_png(world, traj: np.ndarray, last: dict, path: Path) -> None:
    """World from above with the driven trajectory and the goal | last costmap | last overlay."""
    import cv2

    from ganav_core.sim.preview import top_down_map

    from .conversions import image_to_rgb
    from .nav_conversions import occupancy_grid_to_cost_grid

    ppm = 8.0
    top = top_down_map(world, traj[:, 1:] if len(traj) > 1 else None, pixels_per_m=ppm)
    if "goal" in last:
        g = last["goal"].pose.position
        centre = (int(round((g.x - world.origin[0]) * ppm)), int(round((world.extent[3] - g.y) * ppm)))
        cv2.drawMarker(top, centre, (255, 255, 255), cv2.MARKER_STAR, 22, 5)
        cv2.drawMarker(top, centre, (255, 40, 40), cv2.MARKER_STAR, 18, 2)
    height = top.shape[0]
    panels = [(top, "trajectory (magenta), demo goal (star)")]
    if "costmap" in last:
        grid = occupancy_grid_to_cost_grid(last["costmap"])
        data = grid.data[::-1].astype(np.int32)  # north up
        shade = np.where(data < 0, 128, 255 - data * 255 // 100).astype(np.uint8)
        panels.append((cv2.cvtColor(cv2.resize(shade, (height, height), interpolation=cv2.INTER_NEAREST),
                                    cv2.COLOR_GRAY2RGB), "last costmap (black lethal, grey unknown)"))
    if "overlay" in last:
        overlay = image_to_rgb(last["overlay"])
        panels.append((cv2.resize(overlay, (int(overlay.shape[1] * height / overlay.shape[0]), height)),
                       "camera with GA-Nav groups"))
    for image, title in panels:
        cv2.putText(image, title, (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (0, 0, 0), 3, cv2.LINE_AA)
        cv2.putText(image, title, (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 255), 1, cv2.LINE_AA)
    cv2.imwrite(str(path), cv2.cvtColor(np.hstack([p for p, _ in panels]), cv2.COLOR_RGB2BGR))


def print_summary(summary: DemoSummary, out: Path, echo=print) -> None:
    share = summary.on_most_navigable_surface
    echo(f"demo: {summary.robot} in {summary.scenario} (seed {summary.seed}): "
         f"{'reached the goal' if summary.reached else 'did not reach the goal'} ({summary.outcome})")
    echo(f"  simulated time {summary.sim_time_s:.1f} s, wall time {summary.wall_time_s:.0f} s, "
         f"path {summary.path_length_m:.1f} m, on the most navigable surface "
         f"{'-' if math.isnan(share) else f'{100 * share:.0f}%'}, collisions {summary.collisions}, "
         f"water {'entered' if summary.entered_water else 'avoided'}")
    echo(f"  recorded {sum(summary.recorded.values())} messages to {out / (out.name + '.mcap')}; "
         f"picture {out / 'summary.png'}")
