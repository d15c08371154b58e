"""Least-cost path search on a prepared costmap, with TERP's goal handling.

Graph: 8-connected cells; the step between neighbours a and b costs
    |a - b| * (traversal_a + traversal_b) / 2,   traversal = 1 + cost_weight * cost / 100,
i.e. step length x (1 + w x cost / 100) with the mean cost of the two cells (the trapezoid rule,
so a path's cost does not depend on its direction). Blocked cells (lethal, or inflated) are
impassable. The search is skimage's MCP_Geometric, which implements exactly this cost.

A goal outside the window becomes the reachable boundary cell in the goal's direction, or where
that is blocked, the one with the least estimated cost to the goal; so does a goal in the window
cut off from the robot inside it, when its side reaches the window's edge (it may connect beyond);
a goal walled off within the window is no path. A goal in a blocked cell
becomes the nearest free reachable cell within a tolerance; a robot inside inflated cells starts
from the nearest free cell. No path is a result (`Plan.status`), not an exception.

`plan_path` then checks the first `footprint_check_distance` metres of the smoothed path with the
robot's oriented footprint, heading along the path: where the footprint meets a lethal cell (a gap
the centre line clears but the robot does not fit through at that heading) the spot is blocked for
the search and the search runs again, at most `footprint_check_passes` more times. Given the path
being driven and `path_bias` > 0 (off by default), the search prices its cells that much lower
(`keep_to`), so a replan switches routes only for a clearly cheaper one.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import cv2
import numpy as np
from skimage.graph import MCP_Geometric

from ..geometry import arc_lengths, path_length
from .config import SearchConfig
from .costs import PlanningGrid, disk_kernel
from .smoothing import smooth_path
from .states import PlanStatus


@dataclass
class Plan:
    """A search result; `path` is empty unless `status` is OK."""

    status: PlanStatus
    path: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # (N, 2) smoothed world points, from the robot
    cells: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int64))  # least-cost (row, col) path
    cost: float = math.inf  # cost of `cells` under the step cost above
    target: tuple[float, float] | None = None  # where the search went: the goal, or its replacement
    goal_in_window: bool = False
    goal_moved: bool = False  # snapped out of a blocked cell or replaced by a boundary cell
    final: bool = False  # the target is the goal (or its snapped stand-in): stop there; else a boundary cell
    detail: str = ""

    @property
    def ok(self) -> bool:
        return self.status == PlanStatus.OK

    @property
    def length(self) -> float:
        return path_length(self.path)


def least_cost_cells(traversal: np.ndarray, resolution: float, start: tuple[int, int],
                     goal: tuple[int, int]) -> tuple[np.ndarray, float]:
    """((M, 2) cells from start to goal, cost) of the least-cost path; (empty, inf) when unreachable."""
    if not (np.isfinite(traversal[start]) and np.isfinite(traversal[goal])):
        return np.zeros((0, 2), np.int64), math.inf
    if start == goal:
        return np.asarray([start], np.int64), 0.0
    mcp = MCP_Geometric(traversal, fully_connected=True, sampling=(resolution, resolution))
    cumulative, _ = mcp.find_costs([start], [goal], find_all_ends=True)
    cost = float(cumulative[goal])
    if not math.isfinite(cost):
        return np.zeros((0, 2), np.int64), math.inf
    return np.asarray(mcp.traceback(goal), np.int64), cost


def component_labels(free: np.ndarray) -> np.ndarray:
    """Connected regions of free cells in the search's graph (8-connected); blocked cells are 0."""
    return cv2.connectedComponents(free.astype(np.uint8), connectivity=8)[1]


def nearest_cell(candidates: np.ndarray, cell: tuple[int, int], radius_cells: float) -> tuple[int, int] | None:
    """The candidate cell nearest to `cell` within `radius_cells` (searched in a window around it)."""
    k = int(math.ceil(radius_cells))
    r0, c0 = max(cell[0] - k, 0), max(cell[1] - k, 0)
    window = candidates[r0 : cell[0] + k + 1, c0 : cell[1] + k + 1]
    rows, cols = np.nonzero(window)
    if rows.size == 0:
        return None
    d2 = (rows + r0 - cell[0]) ** 2 + (cols + c0 - cell[1]) ** 2
    best = int(np.argmin(d2))
    if d2[best] > radius_cells * radius_cells + 1e-9:
        return None
    return int(rows[best] + r0), int(cols[best] + c0)


def boundary_cell(pgrid: PlanningGrid, start_xy, goal_xy, cumulative: np.ndarray,
                  ray_tolerance: float = 0.05) -> tuple[int, int] | None:
    """The reachable border cell to head for when the goal lies beyond the window. Each reachable
    border cell's estimated cost to the goal is its least cost from the robot plus the straight line
    on to the goal at the cheapest ground's price (A*'s optimistic estimate). The cell where the ray
    robot -> goal leaves the window (TERP's choice) is taken while its estimate is within
    `ray_tolerance` of the least one; otherwise the cell with the least estimate. The ray's cell
    alone jumps whenever the costmap opens or closes the way to it (a 10 m route one scan, a 50 m
    one round the clutter the next), and the robot turns back and forth; the estimate changes
    with the costmap only as much as the routes' costs do."""
    grid = pgrid.grid
    rows, cols = grid.shape
    res = grid.resolution
    sx, sy = float(start_xy[0]), float(start_xy[1])
    dx, dy = float(goal_xy[0]) - sx, float(goal_xy[1]) - sy
    border = np.zeros(grid.shape, bool)
    border[[0, -1], :] = True
    border[:, [0, -1]] = True
    border &= np.isfinite(cumulative)
    rr, cc = np.nonzero(border)
    if rr.size == 0:
        return None

    def estimate_of(r, c):
        x, y = grid.cell_to_world(r, c)
        return cumulative[r, c] + np.hypot(float(goal_xy[0]) - x, float(goal_xy[1]) - y)

    estimate = estimate_of(rr, cc)
    best = int(np.argmin(estimate))
    # Ray against the rectangle of border-cell centres.
    lo_x, hi_x = grid.origin_x + 0.5 * res, grid.origin_x + (cols - 0.5) * res
    lo_y, hi_y = grid.origin_y + 0.5 * res, grid.origin_y + (rows - 0.5) * res
    t = math.inf
    if dx > 1e-12:
        t = min(t, (hi_x - sx) / dx)
    elif dx < -1e-12:
        t = min(t, (lo_x - sx) / dx)
    if dy > 1e-12:
        t = min(t, (hi_y - sy) / dy)
    elif dy < -1e-12:
        t = min(t, (lo_y - sy) / dy)
    if math.isfinite(t):
        row, col = grid.world_to_cell(sx + max(t, 0.0) * dx, sy + max(t, 0.0) * dy)
        exit_cell = (int(np.clip(row, 0, rows - 1)), int(np.clip(col, 0, cols - 1)))
        if border[exit_cell] and estimate_of(*exit_cell) <= estimate[best] * (1.0 + ray_tolerance):
            return exit_cell
    return int(rr[best]), int(cc[best])


def plan_path(pgrid: PlanningGrid, start_xy, goal_xy, config: SearchConfig, previous: np.ndarray | None = None,
              avoid=(), avoid_radius: float = 0.0, start_yaw: float | None = None,
              turn_metres_per_radian: float = 0.0) -> Plan:
    """The least-cost path from the robot's position to the goal (both world x, y in the grid frame),
    re-searched round spots where the footprint does not fit along it. With `previous` (the path
    being driven) the search prefers it: see `keep_to`; `avoid` spots are kept off by `avoid_radius`;
    with `start_yaw` the turn the path starts with is priced (`price_turn`, `turn_cost` x
    `turn_metres_per_radian` metres per radian outside the cone ahead)."""
    if previous is not None:
        pgrid = keep_to(pgrid, previous, start_xy, config.path_bias)
    if start_yaw is not None and config.turn_cost > 0 and turn_metres_per_radian > 0:
        pgrid = price_turn(pgrid, start_xy, float(start_yaw), config.turn_cost * turn_metres_per_radian,
                           config.turn_cost_radius)
    if len(avoid) and avoid_radius > 0:
        pgrid = keep_off(pgrid, avoid, avoid_radius)
    plan = search_path(pgrid, start_xy, goal_xy, config)
    for _ in range(config.footprint_check_passes):
        if not plan.ok or config.footprint_check_distance <= 0:
            break
        spot = first_misfit(pgrid, plan.path, config.footprint_check_distance)
        if spot is None:
            break
        pgrid = keep_off(pgrid, spot)
        retry = search_path(pgrid, start_xy, goal_xy, config)
        if not retry.ok:
            break  # keep the path that may not fit over none: the controller's check still holds
        plan = retry
    return plan


def path_headings(path: np.ndarray) -> np.ndarray:
    """(N,) heading of the path's tangent at each point (central differences)."""
    d = np.gradient(path, axis=0) if len(path) > 1 else np.zeros_like(path)
    return np.arctan2(d[:, 1], d[:, 0])


def first_misfit(pgrid: PlanningGrid, path: np.ndarray, distance: float) -> tuple[float, float] | None:
    """The first point of the path's first `distance` metres (beyond the robot's own footprint)
    where the footprint, heading along the path, meets a lethal cell; None when it fits throughout."""
    if len(path) < 3:
        return None
    along = arc_lengths(path)
    check = (along > pgrid.footprint.circumscribed) & (along <= distance)
    if not check.any():
        return None
    index = np.flatnonzero(check)
    hits = pgrid.collides(path[index, 0], path[index, 1], path_headings(path)[index])
    if not hits.any():
        return None
    x, y = path[index[np.argmax(hits)]]
    return float(x), float(y)


def keep_to(pgrid: PlanningGrid, path: np.ndarray, start_xy, bias: float) -> PlanningGrid:
    """A copy of the planning grid whose cells along `path` ahead of the robot (and their 8
    neighbours) cost (1 - bias) times as much to cross: plan hysteresis. A route the robot is on is
    left only for one that is at least that much cheaper, so two near-equal routes (the view of one
    changing its price as the robot turns) do not swap at every replan. Blocked cells stay blocked."""
    path = np.asarray(path, float)
    if bias <= 0 or len(path) < 2:
        return pgrid
    here = int(np.argmin(np.hypot(path[:, 0] - start_xy[0], path[:, 1] - start_xy[1])))
    row, col = pgrid.grid.world_to_cell(path[here:, 0], path[here:, 1])
    inside = pgrid.grid.inside(row, col)
    if not inside.any():
        return pgrid
    along = np.zeros(pgrid.shape, np.uint8)
    along[np.asarray(row)[inside].astype(np.int64), np.asarray(col)[inside].astype(np.int64)] = 1
    along = cv2.dilate(along, np.ones((3, 3), np.uint8)).astype(bool)
    traversal = pgrid.traversal.copy()
    traversal[along] *= 1.0 - bias  # inf stays inf
    return replace(pgrid, traversal=traversal)


def price_turn(pgrid: PlanningGrid, start_xy, yaw: float, metres_per_radian: float, radius: float) -> PlanningGrid:
    """A copy of the planning grid whose free cells within `radius` of the robot cost more to cross
    by their bearing from it outside the 45-degree cone either side of its heading: a path leaving
    at bearing b pays about metres_per_radian x (|b| - pi/4) over the disc (the time the turn takes,
    as distance). Blocked cells stay blocked."""
    if metres_per_radian <= 0 or radius <= 0:
        return pgrid
    res = pgrid.resolution
    rows, cols = pgrid.shape
    row, col = (int(v) for v in pgrid.grid.world_to_cell(start_xy[0], start_xy[1]))
    if not pgrid.grid.inside(row, col):  # the search reports a robot off the grid; nothing to price
        return pgrid
    k = int(math.ceil(radius / res))
    r0, r1, c0, c1 = max(row - k, 0), min(row + k + 1, rows), max(col - k, 0), min(col + k + 1, cols)
    cy, cx = np.mgrid[r0:r1, c0:c1]
    wx, wy = pgrid.grid.cell_to_world(cy, cx)
    dx, dy = wx - float(start_xy[0]), wy - float(start_xy[1])
    relative = np.arctan2(dy, dx) - yaw
    bearing = np.abs(np.arctan2(np.sin(relative), np.cos(relative)))  # 0..pi off the heading
    extra = metres_per_radian * np.maximum(bearing - 0.25 * math.pi, 0.0) / radius
    extra[np.hypot(dx, dy) > radius] = 0.0
    extra[row - r0, col - c0] = 0.0  # the robot's own cell: its centre's bearing means nothing
    traversal = pgrid.traversal.copy()
    traversal[r0:r1, c0:c1] += extra  # inf stays inf
    return replace(pgrid, traversal=traversal)


def keep_off(pgrid: PlanningGrid, spots, radius: float | None = None) -> PlanningGrid:
    """A copy of the planning grid with the cells round each of `spots` ((x, y) world points, or
    one point) within `radius` (default: the circumscribed less the inscribed radius; at least a
    cell) blocked for the search; its lethal cells are unchanged."""
    res = pgrid.resolution
    if radius is None:
        radius = pgrid.footprint.circumscribed - min(pgrid.half_x, pgrid.half_y)
    radius = max(float(radius), res)
    spots = np.asarray(spots, float).reshape(-1, 2)
    kernel = disk_kernel(radius / res)
    k = kernel.shape[0] // 2
    rows, cols = pgrid.shape
    disc = np.zeros(pgrid.shape, np.uint8)
    for x, y in spots:  # a handful of spots, each a window copy
        row, col = pgrid.grid.world_to_cell(x, y)
        r0, c0 = int(row) - k, int(col) - k
        rs, re, cs, ce = max(r0, 0), min(r0 + 2 * k + 1, rows), max(c0, 0), min(c0 + 2 * k + 1, cols)
        if rs < re and cs < ce:
            disc[rs:re, cs:ce] |= kernel[rs - r0:re - r0, cs - c0:ce - c0]
    if not disc.any():
        return pgrid
    blocked = pgrid.blocked | disc.astype(bool)
    traversal = pgrid.traversal.copy()
    traversal[blocked] = np.inf
    return replace(pgrid, blocked=blocked, traversal=traversal)


def narrowest_point(pgrid: PlanningGrid, path: np.ndarray, start_xy, lookahead: float) -> tuple[float, float] | None:
    """The point of the path within `lookahead` m ahead of the robot (beyond its own footprint) with
    the least clearance, when that is a tight spot (clearance at most the footprint's circumscribed
    radius + 0.2 m); None otherwise."""
    path = np.asarray(path, float)
    if len(path) < 2:
        return None
    here = int(np.argmin(np.hypot(path[:, 0] - start_xy[0], path[:, 1] - start_xy[1])))
    ahead = path[here:]
    along = arc_lengths(ahead)
    index = np.flatnonzero((along > pgrid.footprint.circumscribed) & (along <= lookahead))
    if index.size == 0:
        return None
    row, col, inside = pgrid.lookup(ahead[index, 0], ahead[index, 1])
    clearance = np.where(inside, pgrid.clearance[row, col], np.inf)
    best = int(np.argmin(clearance))
    if clearance[best] > pgrid.footprint.circumscribed + 0.2:
        return None
    return float(ahead[index[best], 0]), float(ahead[index[best], 1])


def search_path(pgrid: PlanningGrid, start_xy, goal_xy, config: SearchConfig) -> Plan:
    """The least-cost path from the robot's position to the goal, without the footprint check."""
    grid = pgrid.grid
    res = grid.resolution
    free = ~pgrid.blocked
    row, col = grid.world_to_cell(start_xy[0], start_xy[1])
    if not grid.inside(row, col):
        return Plan(PlanStatus.START_OUTSIDE, detail="the robot is outside the costmap")
    start = (int(row), int(col))
    escaped = not free[start]
    if escaped:
        start = nearest_cell(free, start, config.start_escape_radius / res)
        if start is None:
            return Plan(PlanStatus.START_BLOCKED,
                        detail=f"no free cell within {config.start_escape_radius} m of the robot")
    labels = component_labels(free)
    reachable = labels == labels[start]
    grow, gcol = grid.world_to_cell(goal_xy[0], goal_xy[1])
    in_window = bool(grid.inside(grow, gcol))
    goal, moved, final = (int(grow), int(gcol)), False, in_window
    if in_window and not free[goal]:
        goal = nearest_cell(reachable, goal, config.goal_snap_radius / res)
        if goal is None:
            return Plan(PlanStatus.GOAL_BLOCKED, goal_in_window=True,
                        detail="the goal is blocked and no reachable free cell lies within "
                               f"{config.goal_snap_radius} m")
        moved = True
    elif in_window and not reachable[goal]:
        border = np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]])
        if labels[goal] not in border:
            return Plan(PlanStatus.NO_PATH, goal_in_window=True, detail="the goal is walled off from the robot")
        final = False  # cut off inside the window, but its side may connect beyond it
    if final:
        cells, cost = least_cost_cells(pgrid.traversal, res, start, goal)
    else:
        mcp = MCP_Geometric(pgrid.traversal, fully_connected=True, sampling=(res, res))
        cumulative, _ = mcp.find_costs([start])
        goal = boundary_cell(pgrid, start_xy, goal_xy, cumulative, config.boundary_ray_tolerance)
        moved = True
        if goal is None:
            return Plan(PlanStatus.NO_PATH, goal_in_window=in_window,
                        detail="no reachable boundary cell towards the goal")
        cells, cost = np.asarray(mcp.traceback(goal), np.int64), float(cumulative[goal])
    if not len(cells):  # cannot happen for a reachable goal; kept as a result, not an exception
        return Plan(PlanStatus.NO_PATH, goal_in_window=in_window, detail="the search found no path")
    gx, gy = grid.cell_to_world(goal[0], goal[1])
    target = (float(goal_xy[0]), float(goal_xy[1])) if not moved else (float(gx), float(gy))
    cx, cy = grid.cell_to_world(cells[:, 0], cells[:, 1])
    centres = np.stack([cx, cy], 1)
    # The robot's own position replaces its cell's centre; an escape cell stays as the first waypoint.
    head = [np.asarray(start_xy, float)[:2]] + ([centres[0]] if escaped else [])
    points = np.vstack(head + [centres[1:-1], np.asarray([target], float)])
    path = smooth_path(points, pgrid, config)
    return Plan(PlanStatus.OK, path, cells, cost, target, in_window, moved, final)
