"""From the costmap to what the search and the controller use, as Nav2's inflation layer does it:
cells within the footprint's inscribed radius of a lethal cell are blocked (a robot centred there
surely collides), and beyond it the cost falls exponentially out to the inflation radius; unknown
cells cost a configured amount; each cell keeps its clearance (distance to the nearest lethal cell,
an exact Euclidean distance transform). Whether the footprint fits at a heading in the band
between the inscribed and circumscribed radii is the controller's footprint check (footprint.py).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import cv2
import numpy as np

from ..grid import UNKNOWN, CostGrid
from ..robots import RobotProfile
from .config import SearchConfig
from .footprint import FootprintChecker

# Clearance of cells when the grid holds no lethal cell at all.
FAR = 1e6


def disk_kernel(radius_cells: float) -> np.ndarray:
    """uint8 kernel of every cell offset (i, j) with i^2 + j^2 <= radius^2 (cell-centre distances)."""
    k = int(math.floor(radius_cells + 1e-9))
    i, j = np.mgrid[-k : k + 1, -k : k + 1]
    return (i * i + j * j <= radius_cells * radius_cells + 1e-9).astype(np.uint8)


def inscribed_radius(profile: RobotProfile) -> float:
    """The radius of the largest circle inside the footprint rectangle."""
    return min(profile.footprint_half_x, profile.footprint_half_y)


def blocking_radius(config: SearchConfig, profile: RobotProfile) -> float:
    """Metres from a lethal cell within which a cell is blocked: the padded footprint's inscribed
    radius + the margin."""
    return inscribed_radius(profile) + config.footprint_padding + config.inflation_margin


def inflation_cost(clearance: np.ndarray, config: SearchConfig, radius: float) -> np.ndarray:
    """Nav2's inflation cost beyond the blocking radius (0 past inflation_radius), float32."""
    ramp = config.inscribed_cost * np.exp(-config.cost_scaling_factor * np.maximum(clearance - radius, 0.0))
    return np.where(clearance <= config.inflation_radius, ramp, 0.0).astype(np.float32)


@dataclass
class PlanningGrid:
    """One costmap prepared for planning; arrays are (rows, cols) like the grid."""

    grid: CostGrid
    cost: np.ndarray  # float32 0..100: the map's cost (unknown replaced) raised by the ramp
    lethal: np.ndarray  # bool: cost >= lethal_cost (after the unknown replacement)
    blocked: np.ndarray  # bool: lethal or within the blocking (inscribed) radius of a lethal cell
    clearance: np.ndarray  # float32 metres from the cell centre to the nearest lethal cell centre
    traversal: np.ndarray  # float64 1 + cost_weight * cost / 100, inf where blocked (per-cell search cost)
    radius: float  # the blocking radius used, metres
    outside_cost: float  # cost the controller assumes beyond the grid (the unknown cost)
    half_x: float = 0.0  # the padded footprint's half sizes (its collision check)
    half_y: float = 0.0
    padding: float = 0.0  # how much of half_x / half_y is padding

    @property
    def resolution(self) -> float:
        return self.grid.resolution

    @property
    def shape(self) -> tuple[int, int]:
        return self.grid.shape

    @property
    def footprint(self) -> FootprintChecker:
        return footprint_checker(self.half_x, self.half_y, self.grid.resolution)

    def collides(self, x, y, yaw, lethal: np.ndarray | None = None) -> np.ndarray:
        """Whether the footprint at each pose meets a lethal cell (of `lethal` when given: the
        grid's lethal cells less some). Only poses whose cell lies within the circumscribed radius
        plus a cell diagonal of a lethal cell can touch one; the rest are not looked at."""
        x, y, yaw = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float), np.asarray(yaw, float))
        out = np.zeros(x.shape, bool)
        if not self.lethal.any():
            return out
        checker = self.footprint
        row, col, _ = self.lookup(x, y)  # clipped: a clipped cell is no further from any lethal cell
        near = self.clearance[row, col] <= checker.circumscribed + math.sqrt(2.0) * self.resolution + 1e-6
        if near.any():
            g = self.grid
            out[near] = checker.collides(self.lethal if lethal is None else lethal, g.origin_x, g.origin_y,
                                         x[near], y[near], yaw[near])
        return out

    def cells_under(self, x: float, y: float, yaw: float) -> np.ndarray:
        """Bool (rows, cols): the lethal cells the footprint at this pose overlaps."""
        return self.footprint.cells_under(self.lethal, self.grid.origin_x, self.grid.origin_y, x, y, yaw)

    def lethal_except_under(self, pose) -> np.ndarray | None:
        """The lethal cells less those the footprint at `pose` already overlaps; None when it overlaps none."""
        under = self.cells_under(*pose)
        return self.lethal & ~under if under.any() else None

    def unpadded(self) -> PlanningGrid:
        """The same grid checked with the footprint as it is (no padding)."""
        if self.padding <= 0:
            return self
        return replace(self, half_x=self.half_x - self.padding, half_y=self.half_y - self.padding, padding=0.0)

    def checks_at(self, pose) -> tuple[PlanningGrid, np.ndarray | None]:
        """(grid, lethal) to check motions from `pose` with. The padding is a margin, not a wall:
        where the padded footprint already overlaps lethal cells the footprint as it is is checked
        instead; only cells that one overlaps (map noise under the robot) are left out."""
        if not self.cells_under(*pose).any():
            return self, None
        exact = self.unpadded()
        return exact, exact.lethal_except_under(pose)

    def spin_collides(self, pose, angle: float, lethal: np.ndarray | None = None) -> bool:
        """Whether turning in place by `angle` (rad, signed) brings the footprint onto a lethal cell
        (checked at turns that move its corners at most half a cell)."""
        x, y, yaw = pose
        n = max(2, int(math.ceil(abs(angle) * self.footprint.circumscribed / (0.5 * self.resolution))) + 1)
        return bool(self.collides(x, y, yaw + np.linspace(0.0, angle, n), lethal).any())

    def reverse_collides(self, pose, distance: float, lethal: np.ndarray | None = None) -> bool:
        """Whether driving straight back `distance` m brings the footprint onto a lethal cell."""
        x, y, yaw = pose
        n = max(2, int(math.ceil(distance / (0.5 * self.resolution))) + 1)
        s = np.linspace(0.0, distance, n)
        return bool(self.collides(x - s * math.cos(yaw), y - s * math.sin(yaw), np.full(n, yaw), lethal).any())

    def lookup(self, x, y) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(row, col, inside) of world points; row/col are clipped into the grid (check `inside`)."""
        row, col = self.grid.world_to_cell(x, y)
        inside = self.grid.inside(row, col)
        rows, cols = self.shape
        return np.clip(row, 0, rows - 1), np.clip(col, 0, cols - 1), inside


def cell_costs(data: np.ndarray, config: SearchConfig) -> np.ndarray:
    """The cost the search reads per cell (float32): unknown (-1) cells cost `unknown_cost`."""
    raw = data.astype(np.int16)
    return np.where(raw == UNKNOWN, config.unknown_cost, np.clip(raw, 0, 100)).astype(np.float32)


def lethal_cells(data: np.ndarray, config: SearchConfig) -> np.ndarray:
    """Cells the search treats as lethal (before inflation)."""
    return cell_costs(data, config) >= config.lethal_cost


def prepare_grid(grid: CostGrid, config: SearchConfig, profile: RobotProfile) -> PlanningGrid:
    """Inflate and price one costmap (vectorised: OpenCV dilation and distance transform)."""
    cost = cell_costs(grid.data, config)
    lethal = cost >= config.lethal_cost
    res = grid.resolution
    radius = blocking_radius(config, profile)
    if lethal.any():
        # Exact Euclidean distance between cell centres to the nearest lethal cell.
        clearance = cv2.distanceTransform((~lethal).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE) * res
        blocked = cv2.dilate(lethal.astype(np.uint8), disk_kernel(radius / res)).astype(bool)
        if config.inscribed_cost > 0 and config.inflation_radius > radius:
            cost = np.maximum(cost, inflation_cost(clearance, config, radius))
    else:
        clearance = np.full(grid.shape, FAR, np.float32)
        blocked = np.zeros(grid.shape, bool)
    traversal = 1.0 + config.cost_weight * cost.astype(np.float64) / 100.0
    traversal[blocked] = np.inf
    return PlanningGrid(grid, cost, lethal, blocked, clearance.astype(np.float32), traversal, radius,
                        float(config.unknown_cost), profile.footprint_half_x + config.footprint_padding,
                        profile.footprint_half_y + config.footprint_padding, config.footprint_padding)


@functools.lru_cache(maxsize=8)
def footprint_checker(half_x: float, half_y: float, resolution: float) -> FootprintChecker:
    """One checker (its kernels) per footprint and resolution."""
    return FootprintChecker(half_x, half_y, resolution)
