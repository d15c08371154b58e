"""The expert: a least-cost route on the ground-truth map and a pure-pursuit path follower.

The route minimises the sum of per-class surface costs (smooth < rough < bumpy; water and
obstacles impassable, obstacles inflated by the robot's size) plus a slope term, with
`skimage.graph.MCP_Geometric` on a 0.1 m grid.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np
from skimage.graph import MCP_Geometric

from ..errors import GanavError
from ..geometry import arc_lengths
from ..geometry import path_length as path_length  # the route's length, for the bag maker and tests
from ..groups import RUGD_CLASS_ID
from ..robots import RobotProfile
from .transforms import Pose2D, wrap_angle
from .world import KIND_ID, World

C = RUGD_CLASS_ID
INF = np.inf

# Surface cost per RUGD class for the expert (per metre); classes not listed are impassable.
EXPERT_CLASS_COST: dict[str, float] = {
    "asphalt": 1.0, "concrete": 1.0, "dirt": 1.6, "gravel": 2.2, "sand": 3.0, "grass": 3.0,
    "mulch": 3.0, "rock-bed": 8.0, "rock": 10.0,
}


@dataclass(frozen=True)
class ExpertConfig:
    """Least-cost route settings."""

    grid_resolution: float = field(default=0.1, metadata={"min": 0.05, "max": 1.0})
    slope_weight: float = field(default=20.0, metadata={"min": 0.0})  # cost per unit slope (rise/run)
    clearance: float = field(default=0.15, metadata={"min": 0.0, "max": 2.0})  # m beyond the robot radius
    near_obstacle_cost: float = field(default=2.0, metadata={"min": 0.0})  # extra cost within 0.6 m of clearance


def class_cost_table(costs: dict[str, float] = EXPERT_CLASS_COST) -> np.ndarray:
    table = np.full(256, INF)
    for name, cost in costs.items():
        table[C[name]] = cost
    return table


def cost_grid(world: World, profile: RobotProfile, config: ExpertConfig = ExpertConfig()):
    """(costs, resolution) on the planning grid: per-cell cost per metre, inf where impassable."""
    factor = max(1, int(round(config.grid_resolution / world.resolution)))
    rows, cols = (s // factor for s in world.shape)
    table = class_cost_table()
    fine = table[world.class_map[: rows * factor, : cols * factor]]
    # The worst class inside each planning cell counts (water edges stay impassable).
    costs = fine.reshape(rows, factor, cols, factor).max(axis=(1, 3))
    res = world.resolution * factor
    height = world.height_map[: rows * factor, : cols * factor].reshape(rows, factor, cols, factor).mean(axis=(1, 3))
    gy, gx = np.gradient(height, res)
    costs = costs + config.slope_weight * np.hypot(gx, gy)
    inflate = profile.circumscribed_radius + config.clearance
    # Impassable surfaces (water) grow by the robot's size: no part of the footprint may enter.
    k = int(math.ceil(inflate / res))
    disk = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * k + 1, 2 * k + 1))
    blocked = cv2.dilate((~np.isfinite(costs)).astype(np.uint8), disk)
    circles = world.obstacles.footprint_circles()
    if len(circles):
        kinds = world.obstacles.kind[circles[:, 3].astype(int)]
        heights = world.obstacles.height[circles[:, 3].astype(int)]
        solid = (kinds != KIND_ID["rock"]) | (heights > profile.limits.ground_clearance)
        x0, y0 = world.origin
        for x, y, r, _ in circles[solid]:
            centre = (int(round((x - x0) / res - 0.5)), int(round((y - y0) / res - 0.5)))
            cv2.circle(blocked, centre, int(math.ceil((r + inflate) / res)), 1, -1)
    if blocked.any():
        distance = cv2.distanceTransform((1 - blocked).astype(np.uint8), cv2.DIST_L2, 5) * res
        costs = costs + config.near_obstacle_cost * np.clip(1.0 - distance / 0.6, 0.0, 1.0)
        costs[blocked > 0] = INF
    return costs, res


def expert_route(world: World, profile: RobotProfile, start: Pose2D | None = None, goal: Pose2D | None = None,
                 config: ExpertConfig = ExpertConfig()) -> np.ndarray:
    """(M, 2) world points of the least-cost route from start to goal, about 0.25 m apart."""
    start = start or world.start
    goal = goal or world.goal
    costs, res = cost_grid(world, profile, config)
    x0, y0 = world.origin

    def cell(p: Pose2D):
        row = int(np.clip((p.y - y0) / res, 0, costs.shape[0] - 1))
        return row, int(np.clip((p.x - x0) / res, 0, costs.shape[1] - 1))

    s_cell, g_cell = cell(start), cell(goal)
    for _name, c in (("start", s_cell), ("goal", g_cell)):
        if not np.isfinite(costs[c]):
            costs[c] = 1.0  # the robot is already there; let the search leave the cell
    mcp = MCP_Geometric(costs, fully_connected=True, sampling=(res, res))
    cumulative, _ = mcp.find_costs([s_cell], [g_cell])
    if not np.isfinite(cumulative[g_cell]):
        raise GanavError(f"{world.scenario} seed {world.seed}: no passable route from start to goal")
    cells = np.asarray(mcp.traceback(g_cell), float)
    points = np.stack([x0 + (cells[:, 1] + 0.5) * res, y0 + (cells[:, 0] + 0.5) * res], 1)
    points[0] = (start.x, start.y)
    points[-1] = (goal.x, goal.y)
    return smooth_path(points, spacing=0.25)


def smooth_path(points: np.ndarray, spacing: float = 0.25, window: int = 5) -> np.ndarray:
    """Resample a polyline evenly and smooth it with a moving average (end points kept)."""
    arc = arc_lengths(points)
    if arc[-1] < 1e-9:
        return points[:1].copy()
    even = np.linspace(0.0, arc[-1], max(2, int(math.ceil(arc[-1] / spacing)) + 1))
    out = np.stack([np.interp(even, arc, points[:, 0]), np.interp(even, arc, points[:, 1])], 1)
    if len(out) > 2 * window:
        kernel = np.ones(window) / window
        padded = np.pad(out, ((window // 2, window // 2), (0, 0)), mode="edge")
        out[1:-1] = np.stack([np.convolve(padded[:, k], kernel, mode="valid") for k in range(2)], 1)[1:-1]
    return out


@dataclass(frozen=True)
class FollowerConfig:
    """Pure-pursuit settings; speeds are also capped by the robot's limits."""

    lookahead: float = field(default=1.2, metadata={"min": 0.1, "max": 10.0})
    cruise_speed: float = field(default=0.8, metadata={"min": 0.05, "max": 5.0})
    max_turn_rate: float = field(default=1.2, metadata={"min": 0.05, "max": 10.0})
    goal_tolerance: float = field(default=0.4, metadata={"min": 0.05, "max": 5.0})
    rotate_in_place_above: float = field(default=1.0, metadata={"min": 0.1, "max": 3.2})  # rad heading error


class PathFollower:
    """Pure pursuit along a path: `command(x, y, yaw) -> (v, w, done)`."""

    def __init__(self, path: np.ndarray, profile: RobotProfile, config: FollowerConfig = FollowerConfig()):
        if len(path) < 1:
            raise ValueError("empty path")
        self.path = np.asarray(path, float)
        self.config = config
        self.v_max = min(config.cruise_speed, profile.max_linear_velocity)
        self.w_max = min(config.max_turn_rate, profile.max_angular_velocity)
        self._index = 0

    def command(self, x: float, y: float, yaw: float) -> tuple[float, float, bool]:
        cfg = self.config
        goal = self.path[-1]
        to_goal = math.hypot(goal[0] - x, goal[1] - y)
        if to_goal < cfg.goal_tolerance:
            return 0.0, 0.0, True
        # Closest point, searched forward from the last one so the follower never runs backwards.
        window = self.path[self._index : self._index + 80]
        d = np.hypot(window[:, 0] - x, window[:, 1] - y)
        self._index += int(np.argmin(d))
        ahead = self.path[self._index :]
        dist = np.hypot(ahead[:, 0] - x, ahead[:, 1] - y)
        beyond = np.nonzero(dist >= cfg.lookahead)[0]
        target = ahead[beyond[0]] if beyond.size else goal
        alpha = float(wrap_angle(math.atan2(target[1] - y, target[0] - x) - yaw))
        if abs(alpha) > cfg.rotate_in_place_above:
            return 0.0, math.copysign(self.w_max * 0.8, alpha), False
        look = max(math.hypot(target[0] - x, target[1] - y), 1e-3)
        curvature = 2.0 * math.sin(alpha) / look
        v = self.v_max * (1.0 - 0.5 * abs(alpha) / cfg.rotate_in_place_above)
        v = min(v, max(0.15, to_goal))  # ease into the goal
        if abs(curvature) * v > self.w_max:
            v = self.w_max / abs(curvature)
        return v, curvature * v, False


def route_point(path: np.ndarray, fraction: float) -> tuple[float, float, float]:
    """(x, y, heading) at `fraction` (0..1) of a path's length."""
    arc = arc_lengths(path)
    i = int(np.clip(np.searchsorted(arc, fraction * arc[-1]), 1, len(path) - 1))
    (x0, y0), (x1, y1) = path[i - 1], path[i]
    return float(x1), float(y1), float(np.arctan2(y1 - y0, x1 - x0))
