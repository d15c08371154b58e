"""The cost grid every navigation component shares: nav_msgs/OccupancyGrid semantics, no ROS.

`data[row, col]` is int8: 0 free .. 100 lethal, -1 unknown. Row-major from the origin cell: cell
(row, col) covers x in [origin_x + col * res, origin_x + (col + 1) * res) and y likewise with row,
in `frame` (default odom). The grid is axis-aligned (no origin rotation).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

LETHAL = 100
UNKNOWN = -1


@dataclass
class CostGrid:
    data: np.ndarray  # (rows, cols) int8
    resolution: float  # metres per cell
    origin_x: float  # world position of the corner of cell (0, 0)
    origin_y: float
    frame: str = "odom"
    stamp_ns: int = 0

    def __post_init__(self) -> None:
        if self.data.ndim != 2:
            raise ValueError(f"cost grid data must be 2-D, got shape {self.data.shape}")
        if self.resolution <= 0:
            raise ValueError(f"cost grid resolution must be positive, got {self.resolution}")

    @property
    def shape(self) -> tuple[int, int]:
        return self.data.shape

    def world_to_cell(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Integer (row, col) of world points (floor), possibly outside the grid."""
        col = np.floor((np.asarray(x, float) - self.origin_x) / self.resolution).astype(np.int64)
        row = np.floor((np.asarray(y, float) - self.origin_y) / self.resolution).astype(np.int64)
        return row, col

    def cell_to_world(self, row, col) -> tuple[np.ndarray, np.ndarray]:
        """World coordinates of cell centres."""
        x = self.origin_x + (np.asarray(col, float) + 0.5) * self.resolution
        y = self.origin_y + (np.asarray(row, float) + 0.5) * self.resolution
        return x, y

    def inside(self, row, col) -> np.ndarray:
        row, col = np.asarray(row), np.asarray(col)
        return (row >= 0) & (row < self.data.shape[0]) & (col >= 0) & (col < self.data.shape[1])
