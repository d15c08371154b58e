"""A robot-centred square window of grid layers in the odom frame that shifts by whole cells.

The window origin is always a whole number of cells from the odom origin, so shifting moves
data by integer offsets and earlier observations land exactly on the cells they described;
cells that enter the window start at each layer's fill value.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class WindowGeometry:
    """Cell (row, col) covers x in [origin_x + col*res, +res), y likewise with row (CostGrid layout)."""

    resolution: float
    rows: int
    cols: int
    origin_row: int  # origin in whole cells from the odom origin
    origin_col: int

    @property
    def origin_x(self) -> float:
        return self.origin_col * self.resolution

    @property
    def origin_y(self) -> float:
        return self.origin_row * self.resolution

    def odom_from_cell(self) -> np.ndarray:
        """3x3 affine: (col, row, 1) -> cell-centre (x, y, 1) in odom."""
        r = self.resolution
        return np.array([[r, 0.0, self.origin_x + 0.5 * r], [0.0, r, self.origin_y + 0.5 * r], [0.0, 0.0, 1.0]])

    def cell_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """(x, y) of every cell centre, each (rows, cols) float64."""
        r = self.resolution
        x = self.origin_x + (np.arange(self.cols) + 0.5) * r
        y = self.origin_y + (np.arange(self.rows) + 0.5) * r
        return np.broadcast_to(x[None, :], (self.rows, self.cols)), np.broadcast_to(y[:, None], (self.rows, self.cols))

    def cell_of(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Integer (row, col) of odom points (floor), possibly outside the window."""
        inv = 1.0 / self.resolution
        col = np.floor(np.asarray(x) * inv).astype(np.int64) - self.origin_col
        row = np.floor(np.asarray(y) * inv).astype(np.int64) - self.origin_row
        return row, col


def centred_origin(x: float, y: float, resolution: float, rows: int, cols: int) -> tuple[int, int]:
    """Origin (row, col) in whole cells that puts (x, y) in the window's middle cell."""
    return int(math.floor(y / resolution)) - rows // 2, int(math.floor(x / resolution)) - cols // 2


def shift_array(array: np.ndarray, d_row: int, d_col: int, fill) -> np.ndarray:
    """out[r, c] = array[r + d_row, c + d_col], `fill` where that falls outside."""
    rows, cols = array.shape[:2]
    out = np.full_like(array, fill)
    if abs(d_row) >= rows or abs(d_col) >= cols:
        return out
    src_r = slice(max(d_row, 0), rows + min(d_row, 0))
    dst_r = slice(max(-d_row, 0), rows + min(-d_row, 0))
    src_c = slice(max(d_col, 0), cols + min(d_col, 0))
    dst_c = slice(max(-d_col, 0), cols + min(-d_col, 0))
    out[dst_r, dst_c] = array[src_r, src_c]
    return out


class RollingWindow:
    """Named layers over one WindowGeometry; `recentre(x, y)` shifts them all with the robot."""

    def __init__(self, resolution: float, cells: int) -> None:
        self.resolution = resolution
        self.rows = self.cols = cells
        self.geometry = WindowGeometry(resolution, cells, cells, -(cells // 2), -(cells // 2))
        self.layers: dict[str, np.ndarray] = {}
        self._fills: dict[str, object] = {}

    def add_layer(self, name: str, dtype, fill) -> np.ndarray:
        self.layers[name] = np.full((self.rows, self.cols), fill, dtype)
        self._fills[name] = fill
        return self.layers[name]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.layers[name]

    def clear(self) -> None:
        for name, layer in self.layers.items():
            layer.fill(self._fills[name])

    def recentre(self, x: float, y: float, slack: int = 0) -> tuple[int, int]:
        """Move the window so (x, y) is in its middle cell, unless that is at most `slack` cells away
        along both axes; returns the (row, col) shift in cells."""
        row0, col0 = centred_origin(x, y, self.resolution, self.rows, self.cols)
        d_row, d_col = row0 - self.geometry.origin_row, col0 - self.geometry.origin_col
        if max(abs(d_row), abs(d_col)) <= slack:
            return 0, 0
        if d_row or d_col:
            for name in list(self.layers):
                self.layers[name] = shift_array(self.layers[name], d_row, d_col, self._fills[name])
            self.geometry = WindowGeometry(self.resolution, self.rows, self.cols, row0, col0)
        return d_row, d_col
