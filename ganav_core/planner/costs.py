"""From the costmap to what the search and the controller use: lethal cells inflated by the
robot's radius (OpenCV dilation with an exact disk), a soft cost ramp beyond, unknown cells at a
configured cost, and each cell's clearance (distance to the nearest lethal cell).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from ..grid import UNKNOWN, CostGrid
from ..robots import RobotProfile
from .config import SearchConfig

# Clearance of cells when the grid holds no lethal cell at all.
FAR = 1e6


def disk_kernel(radius_cells: float) -> np.ndarray:
    """uint8 kernel of every cell offset (i, j) with i^2 + j^2 <= radius^2 (cell-centre distances)."""
    k = int(math.floor(radius_cells + 1e-9))
    i, j = np.mgrid[-k : k + 1, -k : k + 1]
    return (i * i + j * j <= radius_cells * radius_cells + 1e-9).astype(np.uint8)


def inflation_radius(config: SearchConfig, profile: RobotProfile) -> float:
    """Metres by which lethal cells grow: the footprint's circumscribed radius (or the configured one) + margin."""
    base = profile.circumscribed_radius if config.inflation_radius is None else config.inflation_radius
    return base + config.inflation_margin


@dataclass
class PlanningGrid:
    """One costmap prepared for planning; arrays are (rows, cols) like the grid."""

    grid: CostGrid
    cost: np.ndarray  # float32 0..100: the map's cost (unknown replaced) raised by the ramp
    lethal: np.ndarray  # bool: cost >= lethal_cost (after the unknown replacement)
    blocked: np.ndarray  # bool: lethal or within the inflation radius of a lethal cell
    clearance: np.ndarray  # float32 metres from the cell centre to the nearest lethal cell centre
    traversal: np.ndarray  # float64 1 + cost_weight * cost / 100, inf where blocked (per-cell search cost)
    radius: float  # the inflation radius used, metres
    outside_cost: float  # cost the controller assumes beyond the grid (the unknown cost)

    @property
    def resolution(self) -> float:
        return self.grid.resolution

    @property
    def shape(self) -> tuple[int, int]:
        return self.grid.shape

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
    """Inflate, ramp and price one costmap (vectorised: OpenCV dilation and distance transform)."""
    cost = cell_costs(grid.data, config)
    lethal = cost >= config.lethal_cost
    res = grid.resolution
    radius = inflation_radius(config, profile)
    if lethal.any():
        # Exact Euclidean distance between cell centres to the nearest lethal cell.
        clearance = cv2.distanceTransform((~lethal).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE) * res
        blocked = cv2.dilate(lethal.astype(np.uint8), disk_kernel(radius / res)).astype(bool)
        if config.ramp_distance > 0 and config.ramp_cost > 0:
            ramp = config.ramp_cost * np.clip(1.0 - (clearance - radius) / config.ramp_distance, 0.0, 1.0)
            cost = np.maximum(cost, ramp.astype(np.float32))
    else:
        clearance = np.full(grid.shape, FAR, np.float32)
        blocked = np.zeros(grid.shape, bool)
    traversal = 1.0 + config.cost_weight * cost.astype(np.float64) / 100.0
    traversal[blocked] = np.inf
    return PlanningGrid(grid, cost, lethal, blocked, clearance.astype(np.float32), traversal, radius,
                        float(config.unknown_cost))
