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
from ..planner.costs import lethal_cells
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
from ..sim.robot import SimEventKind, footprint_samples
from ..sim.scenarios import make_world
from ..sim.schedule import SensorSchedule, ticks_between
from ..sim.session import SimSession
from ..sim.transforms import Pose2D
from ..sim.world import WATER, groups_from_classes
from .config import ELEVATION, PLANNERS, SEGMENTING, TRUTH, TrialConfig, TrialOutcome
from .failures import TURN_DEADBAND, FailureFacts, classify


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


@dataclass
class FailureSnapshot:
    """What a failure picture shows beyond the world and the trajectory: the last costmap the planner got."""

    cost: np.ndarray | None  # int8 (rows, cols) fused costs; None when no costmap was handed over
    blocked: np.ndarray | None  # bool: lethal or inflated (the planner's view)
    resolution: float
    origin_x: float
    origin_y: float
    pose: tuple[float, float, float]  # true x, y, yaw at the end
    half_x: float  # footprint half sizes
    half_y: float
    goal: tuple[float, float]
    obstacle: int = -1  # index of the obstacle hit (collision)


class FailureWatch:
    """The little a trial keeps to explain a failure: one "ever lethal" grid over the world in costmap
    cells, and the last stuck_time seconds of commands and plan headings. The costmap's odom frame is
    the world frame in the bench (the simulated odometry is noiseless; `odom_drift_m` records it)."""

    def __init__(self, world, resolution: float, search, config: TrialConfig) -> None:
        self.world = world
        self.res = float(resolution)
        x0, x1, y0, y1 = world.extent
        # Whole cells from the odom origin, as the costmap window's origin.
        self.col0, self.row0 = math.floor(x0 / self.res), math.floor(y0 / self.res)
        shape = (math.ceil(y1 / self.res) - self.row0, math.ceil(x1 / self.res) - self.col0)
        self.ever = np.zeros(shape, bool)
        self.search = search
        self.config = config
        self.commands: deque = deque(maxlen=max(1, int(round(config.stuck_time * config.control_rate))))
        self.headings: deque = deque(maxlen=max(1, int(round(config.stuck_time * config.replan_rate))))
        self.drift = 0.0

    def lethal(self, data: np.ndarray) -> np.ndarray:
        """Lethal cells as the planner reads them."""
        return lethal_cells(data, self.search)

    def handed(self, grid) -> None:
        """A costmap went to the planner: OR its lethal cells into the world grid."""
        lethal = self.lethal(grid.data)
        r0 = int(round(grid.origin_y / grid.resolution)) - self.row0
        c0 = int(round(grid.origin_x / grid.resolution)) - self.col0
        rows, cols = lethal.shape
        rs, re = max(r0, 0), min(r0 + rows, self.ever.shape[0])
        cs, ce = max(c0, 0), min(c0 + cols, self.ever.shape[1])
        if rs < re and cs < ce:
            self.ever[rs:re, cs:ce] |= lethal[rs - r0:re - r0, cs - c0:ce - c0]

    def commanded(self, cmd, plan, odom_pose, true_pose) -> None:
        self.commands.append((float(cmd.v), float(cmd.w), str(cmd.state), cmd.detail))
        self.drift = max(self.drift, math.hypot(odom_pose.x - true_pose.x, odom_pose.y - true_pose.y))
        if plan is not None and plan.ok and len(plan.path) >= 2:
            along = np.hypot(*(plan.path - plan.path[0]).T)
            ahead = plan.path[min(int(np.searchsorted(along, 1.0)), len(plan.path) - 1)]
            self.headings.append(math.atan2(ahead[1] - plan.path[0][1], ahead[0] - plan.path[0][0]))

    def ever_at(self, x, y) -> np.ndarray:
        row = np.floor(np.asarray(y) / self.res).astype(np.int64) - self.row0
        col = np.floor(np.asarray(x) / self.res).astype(np.int64) - self.col0
        inside = (row >= 0) & (row < self.ever.shape[0]) & (col >= 0) & (col < self.ever.shape[1])
        out = np.zeros(row.shape, bool)
        out[inside] = self.ever[row[inside], col[inside]]
        return out

    def obstacle_points(self, index: int,
                        near: tuple[float, float, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Centres of the costmap cells within one cell of an obstacle's footprint circles; with
        `near` (x, y, reach) only of the circles within reach of that point (the part that was hit:
        a 4 m log can be well mapped at one end and missing at the other)."""
        circles = self.world.obstacles.footprint_circles()
        circles = circles[circles[:, 3] == index]
        if near is not None:
            px, py, reach = near
            close = np.hypot(circles[:, 0] - px, circles[:, 1] - py) <= circles[:, 2] + reach
            circles = circles[close] if close.any() else circles
        xs, ys = [], []
        for cx, cy, radius, _ in circles:
            reach = radius + self.res
            c = np.arange(math.floor((cx - reach) / self.res), math.floor((cx + reach) / self.res) + 1)
            r = np.arange(math.floor((cy - reach) / self.res), math.floor((cy + reach) / self.res) + 1)
            gx, gy = np.meshgrid((c + 0.5) * self.res, (r + 0.5) * self.res)
            near = np.hypot(gx - cx, gy - cy) <= reach
            xs.append(gx[near])
            ys.append(gy[near])
        return (np.concatenate(xs), np.concatenate(ys)) if xs else (np.zeros(0), np.zeros(0))

    def goal_facts(self, costmap, goal) -> dict:
        """Why the goal cell is lethal: which layers say so, the elevation terms there, and how far
        the truth's nearest obstacle is."""
        geometry = costmap.window.geometry
        row, col = geometry.cell_of(np.asarray([goal.x]), np.asarray([goal.y]))
        row, col = int(row[0]), int(col[0])
        if not (0 <= row < geometry.rows and 0 <= col < geometry.cols):
            return {}
        lethal = self.search.lethal_cost
        layers = [name for name in ("elevation", "semantic") if costmap.layer(name)[row, col] >= lethal]
        terms = costmap.elevation_terms()
        o = self.world.obstacles
        edge = np.hypot(o.x - goal.x, o.y - goal.y) - o.radius - 0.5 * o.length
        return {"goal_lethal_layers": ", ".join(layers), "goal_step_m": float(terms.step[row, col]),
                "goal_slope_deg": math.degrees(float(terms.slope[row, col])),
                "goal_obstacle_m": float(edge.min()) if edge.size else math.inf}

    def facts(self, outcome, session, nav, costmap, goal, xyz, events, profile, planner_config, limit_s,
              physics_rate) -> tuple[FailureFacts, FailureSnapshot]:
        """The facts of a failed trial (and its picture's snapshot), measured once at its end."""
        robot = session.robot
        x, y, yaw = robot.x, robot.y, robot.yaw
        pgrid = nav.planning_grid() if nav.costmap is not None else None
        last = self.commands[-1] if self.commands else (0.0, 0.0, "", "")
        f = {"outcome": str(outcome), "goal_distance_m": math.hypot(goal.x - x, goal.y - y),
             "planner_state": last[2], "planner_detail": last[3],
             "plan_status": str(nav.plan.status) if nav.plan is not None else "", "odom_drift_m": self.drift,
             "inflation_radius_m": pgrid.radius if pgrid is not None else math.nan,
             "goal_tolerance_m": planner_config.controller.goal_tolerance, "no_path_limit_s": self.config.no_path_limit,
             "time_limit_s": limit_s, "decay_time_s": costmap.config.decay_time,
             "ground_clearance_m": profile.limits.ground_clearance, "step_limit_m": costmap.terrain.step_critical_m,
             "obstacle_limit_m": costmap.terrain.obstacle_critical_m,
             "recoveries": ", ".join(nav.recovery.log)}

        def in_grid(layer: str, px, py) -> tuple[np.ndarray, np.ndarray]:
            """(layer's value, inside) of the last planning grid ("lethal" or "blocked") at world points."""
            if pgrid is None:
                return np.zeros(np.shape(px), bool), np.zeros(np.shape(px), bool)
            row, col, inside = pgrid.lookup(px, py)
            return getattr(pgrid, layer)[row, col] & inside, inside

        obstacle = -1
        if outcome == TrialOutcome.COLLISION:
            hit = next(e for e in events if e.kind == SimEventKind.COLLISION)
            obstacle = int(hit.detail.split()[-1])
            reach = math.hypot(profile.footprint_half_x, profile.footprint_half_y) + 0.1
            ox, oy = self.obstacle_points(obstacle, (x, y, reach))
            lethal_now, inside = in_grid("lethal", ox, oy)
            geometry = costmap.window.geometry
            row, col = geometry.cell_of(ox, oy)
            live = (row >= 0) & (row < geometry.rows) & (col >= 0) & (col < geometry.cols)
            age = costmap.age("elevation")[row[live], col[live]]
            # The part of the obstacle under the footprint at the collision (half a cell of margin).
            c, s = math.cos(yaw), math.sin(yaw)
            along, across = c * (ox - x) + s * (oy - y), -s * (ox - x) + c * (oy - y)
            under = ((np.abs(along) <= profile.footprint_half_x + 0.5 * self.res)
                     & (np.abs(across) <= profile.footprint_half_y + 0.5 * self.res))
            cx, cy = ox[under], oy[under]
            contact_lethal, contact_inside = in_grid("lethal", cx, cy)
            gap = math.nan
            if pgrid is not None and contact_inside.any():
                row, col, _ = pgrid.lookup(cx[contact_inside], cy[contact_inside])
                gap = float(pgrid.clearance[row, col].min())
            f.update(contact_cells=int(under.sum()), contact_lethal_cells=int(contact_lethal.sum()),
                     contact_lethal_gap_m=gap)
            f.update(obstacle=hit.detail, obstacle_height_m=float(self.world.obstacles.height[obstacle]),
                     obstacle_ever_lethal=bool(self.ever_at(ox, oy).any()),
                     obstacle_lethal_at_end=bool(lethal_now.any()),
                     obstacle_in_window=bool(inside.any()), obstacle_age_s=float(age.min()) if age.size else math.inf)
        elif outcome == TrialOutcome.WATER:
            foot = footprint_samples(profile.footprint_half_x, profile.footprint_half_y)
            c, s = math.cos(yaw), math.sin(yaw)
            px, py = x + c * foot[:, 0] - s * foot[:, 1], y + s * foot[:, 0] + c * foot[:, 1]
            wet = self.world.class_at(px, py) == WATER
            lethal_now, _ = in_grid("lethal", px[wet], py[wet])
            f.update(wet_points=int(wet.sum()), water_ever_lethal=bool(self.ever_at(px[wet], py[wet]).any()),
                     water_lethal_at_end=bool(lethal_now.any()))
        if pgrid is not None:
            rl, _ = in_grid("lethal", x, y)
            rb, _ = in_grid("blocked", x, y)
            gl, g_in = in_grid("lethal", goal.x, goal.y)
            gb, _ = in_grid("blocked", goal.x, goal.y)
            f.update(robot_lethal=bool(rl), robot_blocked=bool(rb), goal_in_window=bool(g_in), goal_lethal=bool(gl),
                     goal_blocked=bool(gb))
            if gl:
                f.update(self.goal_facts(costmap, goal))
            if outcome == TrialOutcome.NO_PATH:
                f["open_without_inflation"] = _open_without_inflation(pgrid, (x, y), (goal.x, goal.y))
            if outcome in (TrialOutcome.STUCK, TrialOutcome.TIMEOUT, TrialOutcome.RECOVERY_FAILED):
                reach = pgrid.radius + 0.25
                f.update(reach_m=reach, lethal_sectors=_lethal_sectors(pgrid, x, y, reach))
        if outcome in (TrialOutcome.STUCK, TrialOutcome.TIMEOUT, TrialOutcome.RECOVERY_FAILED):
            t = xyz[-1][0]
            window = min(self.config.stuck_time, t)
            back = min(int(round(window * physics_rate)), len(xyz) - 1)
            moved = math.hypot(xyz[-1][1] - xyz[-1 - back][1], xyz[-1][2] - xyz[-1 - back][2])
            v = np.asarray([cmd[0] for cmd in self.commands])
            w = np.asarray([cmd[1] for cmd in self.commands])
            turning = np.sign(w[np.abs(w) > TURN_DEADBAND])
            states = [cmd[2] for cmd in self.commands]
            heading = np.asarray(self.headings, float)
            turns = np.abs(np.angle(np.exp(1j * np.diff(heading)))) if heading.size > 1 else np.zeros(0)
            f.update(window_s=window, moved_m=moved, commanded_m=float(np.abs(v).sum() / self.config.control_rate),
                     turn_flips=int(np.count_nonzero(np.diff(turning))),
                     plan_flips=int(np.count_nonzero(turns > math.pi / 2)),
                     state_share={k: states.count(k) / len(states) for k in sorted(set(states))})
        snapshot = FailureSnapshot(
            None if pgrid is None else nav.costmap.data.copy(), None if pgrid is None else pgrid.blocked.copy(),
            nav.costmap.resolution if pgrid is not None else self.res,
            nav.costmap.origin_x if pgrid is not None else 0.0, nav.costmap.origin_y if pgrid is not None else 0.0,
            (x, y, yaw), profile.footprint_half_x, profile.footprint_half_y, (goal.x, goal.y), obstacle)
        return FailureFacts(**f), snapshot


def _open_without_inflation(pgrid, start_xy, goal_xy) -> bool:
    """The robot's cell reaches the goal's (or, for a goal outside the window, the window edge) through
    non-lethal cells (8-connected, as the search)."""
    import cv2

    row, col, inside = pgrid.lookup(*start_xy)
    if not inside or pgrid.lethal[row, col]:
        return False
    _, labels = cv2.connectedComponents((~pgrid.lethal).astype(np.uint8), connectivity=8)
    mine = labels[row, col]
    grow, gcol, g_in = pgrid.lookup(*goal_xy)
    if g_in:
        return bool(labels[grow, gcol] == mine)
    edge = np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]])
    return bool(np.any(edge == mine))


def _lethal_sectors(pgrid, x: float, y: float, reach: float) -> int:
    """How many of 8 directions round (x, y) hold a lethal cell within `reach` metres."""
    res = pgrid.resolution
    row, col, inside = pgrid.lookup(x, y)
    if not inside:
        return 0
    k = int(math.ceil(reach / res)) + 1
    r0, c0 = max(int(row) - k, 0), max(int(col) - k, 0)
    rr, cc = np.nonzero(pgrid.lethal[r0:int(row) + k + 1, c0:int(col) + k + 1])
    cx, cy = pgrid.grid.cell_to_world(rr + r0, cc + c0)
    near = np.hypot(cx - x, cy - y) <= reach
    angles = np.arctan2(cy[near] - y, cx[near] - x)
    return int(np.unique(np.floor((angles + math.pi) / (math.pi / 4)).astype(int) % 8).size)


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
