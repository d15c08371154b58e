"""What a closed-loop trial keeps to explain a failure, and the facts it measures at the end.

    watch = FailureWatch(world, resolution, planner_config.search, trial_config)
    watch.handed(grid); watch.commanded(cmd, plan, odom_pose, true_pose)   # every step
    facts, snapshot = watch.facts(outcome, session, nav, costmap, goal, ...)  # once, when a trial fails

`failures.classify` turns the facts into the one-line cause; the snapshot is the failure picture's
costmap.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from ..planner.costs import lethal_cells
from ..sim.robot import SimEventKind, footprint_samples
from ..sim.world import WATER
from .config import TrialConfig, TrialOutcome
from .failures import TURN_DEADBAND, FailureFacts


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
                f["open_without_inflation"] = open_without_inflation(pgrid, (x, y), (goal.x, goal.y))
            if outcome in (TrialOutcome.STUCK, TrialOutcome.TIMEOUT, TrialOutcome.RECOVERY_FAILED):
                reach = pgrid.radius + 0.25
                f.update(reach_m=reach, lethal_sectors=lethal_sectors(pgrid, x, y, reach))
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


def open_without_inflation(pgrid, start_xy, goal_xy) -> bool:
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


def lethal_sectors(pgrid, x: float, y: float, reach: float) -> int:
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
