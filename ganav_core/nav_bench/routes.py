"""Is a world passable for a robot by the stack's own rules, with the whole world known?

    check = full_knowledge_route(make_world("off_road", 3), "jackal")
    check.exists, check.length_m            # True, its length in metres (False, nan: no way at all)

The costmap's terrain rules applied to the world's true height map (cell means at the costmap's
resolution, the robot file's slope / step limits and the costmap's obstacle opening), the obstacles
the chassis cannot pass over and the water are lethal; cells within the planner's blocking radius
of them are blocked, as the search blocks them. A route exists when the start and the goal (each
moved to the nearest free cell within 1 m) are connected through free cells; its length is the
shortest such path. A trial in a world without one cannot succeed unless the robot drives over
ground its own costmap calls impassable: the benchmark's figure for that world says so, not the
planner.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from skimage.graph import MCP_Geometric

from ..costmap.config import TerrainCosts
from ..costmap.elevation import terrain_terms
from ..geometry import path_length
from ..groups import GROUP_NAMES
from ..groups.grouping import Grouping, load_grouping
from ..planner import blocking_radius, load_planner_config
from ..planner.costs import disk_kernel
from ..planner.search import nearest_cell
from ..robots import load_robot, load_robot_section
from ..sim.nav_metrics import trajectory_selection
from ..sim.robot import solid_circles
from ..sim.world import WATER, World
from .loop import node_costmap_config


@dataclass(frozen=True)
class RouteCheck:
    exists: bool
    length_m: float  # shortest route through free cells; nan without one
    straight_m: float  # start to goal
    terrain_lethal: float  # share of the world's cells too steep or stepped for the robot
    blocked: float  # share of cells blocked (lethal or within the blocking radius)
    # Share of the least-cost route (the planner's step costs on ground-truth groups and terrain, the
    # whole world known) on the most navigable surface: what a planner with full knowledge selects.
    least_cost_selection: float = math.nan
    least_cost_length_m: float = math.nan


def full_knowledge_route(world: World, robot: str = "jackal", grouping: Grouping | None = None) -> RouteCheck:
    """The route check for one world and robot (name or robot file), at the costmap node's
    resolution, neighbourhood and obstacle radius (params/costmap.yaml). The least-cost route prices
    each cell as the planner does (1 + cost_weight x cost / 100 per metre), its cost the robot file's
    group cost of the world's class in `grouping` (default rugd_6; unknown groups at the planner's
    unknown cost) plus the terrain cost, the inflation ramp left out."""
    costmap = node_costmap_config(robot, GROUP_NAMES)
    resolution, neighbourhood, obstacle_radius = costmap.resolution, costmap.neighbourhood, costmap.obstacle_radius
    profile = load_robot(robot)
    terrain = load_robot_section(robot, TerrainCosts, "costmap")
    search = load_planner_config(robot).search
    radius = blocking_radius(search, profile)
    x0, x1, y0, y1 = world.extent
    cols, rows = int(round((x1 - x0) / resolution)), int(round((y1 - y0) / resolution))
    x = x0 + (np.arange(cols) + 0.5) * resolution
    y = y0 + (np.arange(rows) + 0.5) * resolution
    gx, gy = np.meshgrid(x, y)
    q = resolution / 4.0  # the mean of four samples per cell stands for the LiDAR's cell mean
    heights = np.mean([world.height_at(gx + dx, gy + dy) for dx in (-q, q) for dy in (-q, q)], axis=0)
    heights = heights.astype(np.float32)
    known = np.ones((rows, cols), bool)
    flat = np.zeros_like(heights)
    terms = terrain_terms(np.ones_like(heights), heights, flat, heights, heights, known, resolution, terrain,
                          neighbourhood, int(round(obstacle_radius / resolution)),
                          bump_radius=int(round(costmap.bump_radius / resolution)))
    terrain_lethal = terms.cost >= 100
    classes = world.class_at(gx, gy)
    lethal = terrain_lethal | (classes == WATER)
    for cx, cy, r, _ in solid_circles(world, profile.limits.ground_clearance):
        c_lo, c_hi = max(int((cx - r - x0) / resolution), 0), min(int((cx + r - x0) / resolution) + 2, cols)
        r_lo, r_hi = max(int((cy - r - y0) / resolution), 0), min(int((cy + r - y0) / resolution) + 2, rows)
        if c_lo < c_hi and r_lo < r_hi:
            window = np.hypot(gx[r_lo:r_hi, c_lo:c_hi] - cx, gy[r_lo:r_hi, c_lo:c_hi] - cy) <= r
            lethal[r_lo:r_hi, c_lo:c_hi] |= window
    blocked = cv2.dilate(lethal.astype(np.uint8), disk_kernel(radius / resolution)).astype(bool)
    free = ~blocked
    straight = math.hypot(world.goal.x - world.start.x, world.goal.y - world.start.y)

    def cell(pose) -> tuple[int, int]:
        return (int(np.clip((pose.y - y0) / resolution, 0, rows - 1)),
                int(np.clip((pose.x - x0) / resolution, 0, cols - 1)))

    reach = int(round(1.0 / resolution))
    start, goal = nearest_cell(free, cell(world.start), reach), nearest_cell(free, cell(world.goal), reach)
    length = selection = cheapest_length = math.nan
    exists = False
    if start is not None and goal is not None:
        labels = cv2.connectedComponents(free.astype(np.uint8), connectivity=8)[1]
        exists = bool(labels[start] == labels[goal])
        if exists:
            mcp = MCP_Geometric(np.where(free, 1.0, np.inf), fully_connected=True, sampling=(resolution, resolution))
            cumulative, _ = mcp.find_costs([start], [goal])
            length = float(cumulative[goal])
            cost = np.minimum(_group_costs(grouping or load_grouping("rugd_6"), terrain, search)[classes]
                              + terms.cost, 100.0)
            step = np.where(free & (cost < search.lethal_cost), 1.0 + search.cost_weight * cost / 100.0, np.inf)
            mcp = MCP_Geometric(step, fully_connected=True, sampling=(resolution, resolution))
            cumulative, _ = mcp.find_costs([start], [goal])
            if np.isfinite(cumulative[goal]):
                cells = np.asarray(mcp.traceback(goal), float)
                xy = np.stack([x0 + (cells[:, 1] + 0.5) * resolution, y0 + (cells[:, 0] + 0.5) * resolution], 1)
                selection = trajectory_selection(world, xy)
                cheapest_length = path_length(xy)
    return RouteCheck(exists, length, straight, float(terrain_lethal.mean()), float(blocked.mean()), selection,
                      cheapest_length)


def _group_costs(grouping: Grouping, terrain: TerrainCosts, search) -> np.ndarray:
    """Cost 0..100 per RUGD class id (256 entries): its group's cost in the robot file, unknown groups
    (cost -1, or none listed) and ignored classes at the planner's unknown cost."""
    per_group = np.array([terrain.group_costs.get(name, -1) for name in grouping.group_names], float)
    per_group[per_group < 0] = search.unknown_cost
    lut = np.full(256, float(search.unknown_cost))
    known = grouping.lut < len(per_group)
    lut[known] = per_group[grouping.lut[known]]
    return lut
