"""One closed-loop trial in the core: simulated robot and sensors -> (segmentation) -> costmap -> planner.

    result = run_trial("trail", seed=3, robot="jackal", source=GANAV, segmenter=Segmenter(...))
    result.success, result.roughness, result.selection, result.false_forbidden_frames
    result.cause, result.failure_facts      # a failed trial's cause and its facts (failures.classify)

Everything runs on simulated time, in the order the nodes would see it with sim_node waiting for
each frame's segmentation: the physics ticks at 50 Hz; on a camera tick the frame is rendered,
segmented (or its exact ground truth taken) and projected, and the fused grid goes to the planner at
once; on a LiDAR tick the scan goes in, handed on at the costmap rate; the planner commands on each
grid and at its control rate, and replans at its replan rate or at once when a grid blocks its path
(ganav_core.planner.schedule, as the nodes do).
No wall clock enters a decision, so a trial is the same for the same seed (and thread count).
"""
from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from ..config import load_config_file
from ..costmap import Costmap, CostmapConfig
from ..errors import GanavError
from ..geometry import path_length
from ..groups import GROUP_NAMES, Grouping
from ..paths import params_dir
from ..planner import Navigator, NavigatorState, load_planner_config
from ..planner.schedule import CommandSchedule, PublishGate
from ..robots import load_robot
from ..sim.expert import expert_route, route_point
from ..sim.nav_metrics import (
    false_forbidden_regions,
    most_navigable_classes,
    off_surface_classes,
    same_group_classes,
    trajectory_roughness,
    trajectory_selection,
)
from ..sim.robot import SimEventKind
from ..sim.scenarios import make_world
from ..sim.schedule import SensorSchedule, ticks_between
from ..sim.session import SimSession
from ..sim.transforms import Pose2D
from ..sim.world import groups_from_classes
from .config import ELEVATION, PLANNERS, SEGMENTING, TRUTH, TrialConfig, TrialOutcome
from .failure_watch import FailureSnapshot, FailureWatch
from .failures import classify


@dataclass
class TrialResult:
    scenario: str
    seed: int
    robot: str
    planner: str
    outcome: str = ""  # a TrialOutcome once the trial ends
    success: bool = False
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    path_length_m: float = 0.0
    straight_distance_m: float = 0.0
    roughness: float = float("nan")
    selection: float = float("nan")
    group_selection: float = float("nan")  # share on ground in the best surface's terrain group (same_group_classes)
    off_surface: dict = field(default_factory=dict)  # RUGD class -> share of the length off the best surface
    frames: int = 0  # camera frames segmented
    false_forbidden_frames: int = 0  # of those, frames with a false forbidden region
    recoveries: int = 0  # recovery behaviours the navigator ran (clear, back up, spin, wait)
    events: list = field(default_factory=list)
    stage_wall_s: dict = field(default_factory=dict)  # render, segment, lidar, costmap, planner
    trajectory: list = field(default_factory=list)  # [t, x, y, z] every few physics ticks
    cause: str = ""  # a failed trial's cause in one line (failures.classify), "" when it reached the goal
    cause_key: str = ""  # the cause's class, e.g. "collision: obstacle never in the costmap"
    failure_facts: dict = field(default_factory=dict)  # the FailureFacts the cause came from
    failure_snapshot: FailureSnapshot | None = field(default=None, repr=False)  # for the picture; not in the JSON

    @property
    def forbidden_false_positive(self) -> float:
        return self.false_forbidden_frames / self.frames if self.frames else float("nan")

    def to_dict(self, with_trajectory: bool = True) -> dict:
        """The JSON record (the failure snapshot stays out)."""
        d = asdict(replace(self, failure_snapshot=None))
        d.pop("failure_snapshot")
        d["forbidden_false_positive"] = self.forbidden_false_positive
        if not with_trajectory:
            d.pop("trajectory")
        return d


def trial_schedule(config: TrialConfig) -> tuple[SensorSchedule, dict[str, int]]:
    """The sensor schedule and the physics ticks between costmap handovers, replans and commands."""
    try:
        sensors = SensorSchedule.exact(config.camera_rate, config.lidar_rate)
        every = {what: ticks_between(rate, what, sensors.physics_rate) for what, rate in
                 (("costmap", config.costmap_rate), ("replan", config.replan_rate), ("control", config.control_rate))}
    except GanavError as exc:
        raise GanavError(f"nav bench: {exc}") from None
    return sensors, every


def node_costmap_config(robot: str, group_names: tuple[str, ...], projection: str | None = None) -> CostmapConfig:
    """The costmap node's settings (params/costmap.yaml) for this robot, grouping and projection."""
    base = load_config_file(CostmapConfig, params_dir() / "costmap.yaml", node_name="costmap_node", section="costmap")
    return replace(base, robot=robot, group_names=tuple(group_names), projection=projection or base.projection)


def trial_goal(world, profile, config: TrialConfig) -> Pose2D:
    if config.goal_route_fraction >= 1.0:
        return world.goal
    x, y, yaw = route_point(expert_route(world, profile), config.goal_route_fraction)
    return Pose2D(x, y, yaw)


def run_trial(scenario: str, seed: int, robot: str = "jackal", source: str = ELEVATION, segmenter=None,
              config: TrialConfig = TrialConfig(), truth_grouping: Grouping | None = None) -> TrialResult:
    """Drive one trial to its end (goal, collision, water, no path, stuck or time limit).

    `truth_grouping` groups the renderer's RUGD classes for the ground-truth planner and for the
    elevation-only planner's selection by group (default rugd_6); a segmenting planner is scored
    against its own checkpoint's grouping.
    """
    if source not in PLANNERS:
        raise GanavError(f"nav bench: unknown planner {source!r}; use one of {', '.join(PLANNERS)}")
    if source in SEGMENTING and segmenter is None:
        raise GanavError(f"nav bench: planner {source!r} needs a segmenter")
    wall0 = time.perf_counter()
    profile = load_robot(robot)
    profile = replace(profile, lidar=replace(profile.lidar, azimuth_step_deg=config.lidar_azimuth_step,
                                             rate_hz=config.lidar_rate))
    camera = replace(profile.camera, width=config.camera_width, height=config.camera_height,
                     rate_hz=config.camera_rate)
    world = make_world(scenario, seed)
    goal = trial_goal(world, profile, config)
    session = SimSession(world, profile, seed=seed, camera=camera)
    truth_groups = TruthLabeller(segmenter.grouping if source in SEGMENTING else truth_grouping)
    group_names = truth_groups.group_names
    forbidden = group_names.index("forbidden") if "forbidden" in group_names else None
    costmap = Costmap(node_costmap_config(robot, group_names, config.projection), robot=profile,
                      camera=session.intrinsics)
    planner_config = load_planner_config(robot)
    planner_config = replace(planner_config, controller=replace(planner_config.controller,
                                                                control_period=1.0 / config.control_rate))
    nav = Navigator(profile, planner_config, input_timeout=config.input_timeout)
    nav.set_goal(goal.x, goal.y, 0.0)

    schedule, every = trial_schedule(config)
    straight = math.hypot(goal.x - world.start.x, goal.y - world.start.y)
    limit_s = config.time_limit_factor * straight / planner_config.controller.cruise_speed + 30.0
    dt = schedule.dt
    result = TrialResult(scenario, seed, robot, source, straight_distance_m=straight)
    stage = dict.fromkeys(("render", "segment", "lidar", "costmap", "planner"), 0.0)
    xyz: list[tuple[float, float, float, float]] = []
    false_regions: list[int] = []
    fresh = False  # something went into the costmap since the planner last got it
    command = (0.0, 0.0)
    no_path_since = None
    watch = FailureWatch(world, costmap.config.resolution, planner_config.search, config)
    gate = PublishGate(config.max_costmap_rate)
    masks_waiting: deque = deque()  # (time it takes effect, mask, its frame's stamp, odometry pose)
    commands_waiting: deque = deque()  # (time it takes effect, v, w)
    commands = CommandSchedule(config.control_rate, config.replan_rate, config.max_replan_rate)
    new_mask = False
    events: list = []
    tick = 0
    while True:
        t = tick * dt
        pose = session.pose
        xyz.append((t, pose.x, pose.y, pose.z))
        odom = session.odometry()
        odom_matrix = odom.pose.matrix()
        stamp_ns = int(round(t * 1e9))
        if schedule.camera_due(tick) and source != ELEVATION:
            c0 = time.perf_counter()
            rgb, class_ids = session.camera_frame()
            c1 = time.perf_counter()
            truth = truth_groups(class_ids)
            if source == TRUTH:
                mask = truth
            else:
                mask = segmenter(rgb)
                false_regions.append(0 if forbidden is None else false_forbidden_regions(
                    mask, truth, forbidden, config.forbidden_min_pixels))
            c2 = time.perf_counter()
            stage["render"] += c1 - c0
            stage["segment"] += c2 - c1
            masks_waiting.append((t + _delay(config, c2 - c1), mask, stamp_ns, odom_matrix))
        while masks_waiting and masks_waiting[0][0] <= t + 1e-9:  # its segmentation is done: it goes in
            _, mask, mask_stamp, mask_pose = masks_waiting.popleft()
            c0 = time.perf_counter()
            costmap.update_mask(mask, mask_stamp, mask_pose)  # stamped and posed at its frame, as the node
            stage["costmap"] += time.perf_counter() - c0
            fresh = True
            new_mask = True
        if schedule.lidar_due(tick):
            c0 = time.perf_counter()
            points = session.lidar_scan()
            c1 = time.perf_counter()
            costmap.update_scan(points, stamp_ns + 1, odom_matrix)  # +1 ns: never the mask's stamp
            stage["lidar"] += c1 - c0
            stage["costmap"] += time.perf_counter() - c1
            fresh = True
        # As the nodes do: a new mask is handed on at once, what scans added at the costmap timer
        # (both within the gate); a handed grid gets a command at once and a replan if it blocks the path.
        if fresh and (new_mask or tick % every["costmap"] == 0) and gate.ready(t):
            c0 = time.perf_counter()
            handed = costmap.grid("fused")
            nav.set_costmap(handed, t)
            gate.published(t)
            commands.costmap_arrived(path_blocked=nav.path_blocked())
            stage["costmap"] += time.perf_counter() - c0
            fresh = False
            watch.handed(handed)
        new_mask = False
        replanned = commands.replan_due(t)
        if replanned or commands.control_due(t):
            c0 = time.perf_counter()
            nav.set_odometry(odom.pose.x, odom.pose.y, odom.pose.yaw, odom.linear[0], odom.angular[2], t)
            if replanned:
                commands.replanned(t)
                nav.replan(t)
            commands.controlled(t)
            cmd = nav.control(t)
            spent = time.perf_counter() - c0
            stage["planner"] += spent
            commands_waiting.append((t + (spent if config.latency == "measured" else 0.0), cmd.v, cmd.w))
            if cmd.clear_radius > 0:  # a recovery behaviour: what the costmap node does on ganav/clear_costmap
                costmap.clear_outside(cmd.clear_radius)
                fresh = True
            watch.commanded(cmd, nav.plan if replanned else None, odom.pose, pose)
            if cmd.state == NavigatorState.GOAL_REACHED:
                near = math.hypot(pose.x - goal.x, pose.y - goal.y) <= planner_config.controller.goal_tolerance + 0.1
                result.outcome = TrialOutcome.REACHED if near else TrialOutcome.STOPPED_SHORT
                break
            if cmd.state == NavigatorState.RECOVERY_FAILED:
                result.outcome = TrialOutcome.RECOVERY_FAILED
                break
            no_path = cmd.state == NavigatorState.NO_PATH
            no_path_since = (no_path_since if no_path_since is not None else t) if no_path else None
            if no_path_since is not None and t - no_path_since >= config.no_path_limit:
                result.outcome = TrialOutcome.NO_PATH
                break
            if _stuck(xyz, t, config, schedule.physics_rate):
                result.outcome = TrialOutcome.STUCK
                break
            if t >= limit_s:
                result.outcome = TrialOutcome.TIMEOUT
                break
        while commands_waiting and commands_waiting[0][0] <= t + 1e-9:  # computed: the robot gets it
            command = commands_waiting.popleft()[1:]
        events = session.step(command[0], command[1], dt)
        if events:
            result.events += [f"{e.time:.2f} s {e.kind} at ({e.x:.1f}, {e.y:.1f}) {e.detail}".rstrip() for e in events]
            collided = any(e.kind == SimEventKind.COLLISION for e in events)
            result.outcome = TrialOutcome.COLLISION if collided else TrialOutcome.WATER
            tick += 1
            pose = session.pose
            xyz.append((tick * dt, pose.x, pose.y, pose.z))
            break
        tick += 1
    track = np.asarray(xyz, float)
    result.success = result.outcome == TrialOutcome.REACHED
    result.sim_time_s = float(track[-1, 0])
    result.path_length_m = path_length(track[:, 1:3])
    result.roughness = trajectory_roughness(track[:, 1:4])
    best = most_navigable_classes(world)
    result.selection = trajectory_selection(world, track[:, 1:3], best)
    result.group_selection = trajectory_selection(
        world, track[:, 1:3], same_group_classes(best, truth_groups(np.arange(256, dtype=np.uint8))))
    result.off_surface = {k: round(v, 4) for k, v in off_surface_classes(world, track[:, 1:3], best).items()}
    result.frames = len(false_regions)
    result.recoveries = nav.recovery.total
    result.false_forbidden_frames = int(np.count_nonzero(np.asarray(false_regions) > 0))
    result.stage_wall_s = {k: round(v, 3) for k, v in stage.items()}
    result.trajectory = np.round(track[:: config.trajectory_every], 3).tolist()
    if result.trajectory[-1] != np.round(track[-1], 3).tolist():
        result.trajectory.append(np.round(track[-1], 3).tolist())
    if not result.success:
        facts, result.failure_snapshot = watch.facts(result.outcome, session, nav, costmap, goal, xyz, events,
                                                     profile, planner_config, limit_s, schedule.physics_rate)
        cause = classify(facts)
        result.cause, result.cause_key, result.failure_facts = cause.text, cause.key, asdict(facts)
    result.wall_time_s = time.perf_counter() - wall0
    return result


class TruthLabeller:
    """Ground-truth group ids of the renderer's RUGD class ids, in `grouping`'s ids.

    A RUGD grouping applies its own class table (so a grouping that moves a class moves it in the
    truth too); a grouping of another dataset gets rugd_6's groups mapped by group name (groups it
    lacks -> 255, ignored); None means rugd_6. The class-id table is built once per trial.
    """

    def __init__(self, grouping: Grouping | None = None) -> None:
        self.group_names = tuple(grouping.group_names) if grouping is not None else GROUP_NAMES
        if grouping is not None and grouping.dataset == "rugd":
            self._lut = grouping.lut
            return
        by_name = np.full(256, 255, np.uint8)  # rugd_6 group id -> this grouping's id
        for gid, name in enumerate(GROUP_NAMES):
            if name in self.group_names:
                by_name[gid] = self.group_names.index(name)
        self._lut = by_name[groups_from_classes(np.arange(256, dtype=np.uint8))]

    def __call__(self, class_ids: np.ndarray) -> np.ndarray:
        return self._lut[class_ids]


def _delay(config: TrialConfig, segment_wall_s: float) -> float:
    """Simulated seconds from a frame to its mask going into the costmap."""
    if config.latency == "measured":
        return segment_wall_s
    return config.latency_s if config.latency == "fixed" else 0.0


def _stuck(xyz: list, t: float, config: TrialConfig, physics_rate: int) -> bool:
    """Moved less than stuck_distance in the last stuck_time seconds (poses are kept every tick)."""
    if t < config.stuck_time:
        return False
    back = int(round(config.stuck_time * physics_rate))
    _, x0, y0, _ = xyz[-1 - back]
    _, x1, y1, _ = xyz[-1]
    return math.hypot(x1 - x0, y1 - y0) < config.stuck_distance
