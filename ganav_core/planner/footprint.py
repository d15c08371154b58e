"""Collision of the robot's oriented rectangular footprint with lethal cells, for many poses at once.

A pose (x, y, yaw) collides when its footprint rectangle overlaps any lethal cell. Per heading bin
(the rectangle is symmetric under a half turn, so bins cover [0, pi)) and per quarter of the cell
the pose lies in, a kernel lists every cell offset whose square the footprint can touch from any
pose of that bin and quarter: the test is a lookup of the lethal cells under the kernel, so it is
conservative (never misses a lethal cell) and errs by at most a quarter cell plus the bin's
rotation (a few centimetres) towards collision. Kernels come from the separating-axis test of the
rotated rectangle against each cell square (analytic geometry, built once per resolution).

Rollouts are checked at poses no footprint point moves more than half a cell between, so no cell
fits between two checked poses; that half cell is what the kernels' quarter-cell margin covers.
"""
from __future__ import annotations

import math

import numpy as np

HEADING_BINS = 32  # over [0, pi): 5.6 degrees each


def rectangle_touches_squares(half_x: float, half_y: float, yaw: float, cx: np.ndarray, cy: np.ndarray,
                              half_side: float) -> np.ndarray:
    """Whether the rectangle (half sizes, centred at the origin, rotated by yaw) meets axis-aligned
    squares of half side `half_side` centred at (cx, cy): the separating-axis test (closed sets)."""
    c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
    along = np.abs(cx * math.cos(yaw) + cy * math.sin(yaw))
    across = np.abs(-cx * math.sin(yaw) + cy * math.cos(yaw))
    eps = 1e-12
    return ((np.abs(cx) <= half_side + half_x * c + half_y * s + eps)
            & (np.abs(cy) <= half_side + half_x * s + half_y * c + eps)
            & (along <= half_x + half_side * (c + s) + eps)
            & (across <= half_y + half_side * (c + s) + eps))


class FootprintChecker:
    """`collides(lethal, origin_x, origin_y, x, y, yaw) -> bool` per pose, for one footprint and resolution."""

    def __init__(self, half_x: float, half_y: float, resolution: float, heading_bins: int = HEADING_BINS) -> None:
        self.half_x, self.half_y = float(half_x), float(half_y)
        self.resolution = float(resolution)
        self.bins = int(heading_bins)
        self.circumscribed = math.hypot(self.half_x, self.half_y)
        res = self.resolution
        # Rotations inside a bin move a footprint point by at most r * (bin width / 2): grow by that.
        grow = self.circumscribed * (math.pi / self.bins) / 2.0
        hx, hy = self.half_x + grow, self.half_y + grow
        k = int(math.ceil((math.hypot(hx, hy) + res) / res))
        self.reach = k
        offsets = np.arange(-k, k + 1)
        dc, dr = np.meshgrid(offsets, offsets)  # (rows, cols) of the kernel: row offset dr, column offset dc
        kernels = np.zeros((self.bins, 2, 2, 2 * k + 1, 2 * k + 1), bool)
        quarter = res / 4.0
        for b in range(self.bins):
            yaw = (b + 0.5) * math.pi / self.bins
            for qr in range(2):
                for qc in range(2):
                    # The pose lies in the quarter's centre +- res/4: lethal squares (half side res/2)
                    # grown by that are what the footprint at the quarter's centre must miss.
                    px, py = (2 * qc - 1) * quarter, (2 * qr - 1) * quarter
                    kernels[b, qr, qc] = rectangle_touches_squares(hx, hy, yaw, dc * res - px, dr * res - py,
                                                                   res / 2.0 + quarter)
        self.kernels = kernels
        self._dr = offsets[None, :, None]
        self._dc = offsets[None, None, :]
        self._source: np.ndarray | None = None  # the lethal grid `_padded` was made from (reused per grid)
        self._padded = np.zeros((0, 0), bool)

    def _padded_grid(self, lethal: np.ndarray) -> np.ndarray:
        if lethal is not self._source:
            k, (rows, cols) = self.reach, lethal.shape
            if self._padded.shape != (rows + 4 * k, cols + 4 * k):
                self._padded = np.zeros((rows + 4 * k, cols + 4 * k), bool)
            self._padded[2 * k:2 * k + rows, 2 * k:2 * k + cols] = lethal
            self._source = lethal
        return self._padded

    def heading_bin(self, yaw) -> np.ndarray:
        return (np.floor(np.mod(np.asarray(yaw, float), math.pi) / (math.pi / self.bins)).astype(np.int64)
                % self.bins)

    def collides(self, lethal: np.ndarray, origin_x: float, origin_y: float, x, y, yaw) -> np.ndarray:
        """Whether each pose's footprint meets a lethal cell of the (rows, cols) grid at that origin;
        cells beyond the grid count as free. Shapes of x, y and yaw broadcast together. The grid must
        not change in place between calls (each costmap is a new array)."""
        x, y, yaw = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float), np.asarray(yaw, float))
        shape = x.shape
        x, y, yaw = x.ravel(), y.ravel(), yaw.ravel()
        res = self.resolution
        fx, fy = (x - origin_x) / res, (y - origin_y) / res
        col, row = np.floor(fx).astype(np.int64), np.floor(fy).astype(np.int64)
        qc, qr = ((fx - col) >= 0.5).astype(np.int64), ((fy - row) >= 0.5).astype(np.int64)
        out = np.zeros(x.size, bool)
        rows, cols = lethal.shape
        k = self.reach
        near = (row >= -k) & (row < rows + k) & (col >= -k) & (col < cols + k)
        if not lethal.any() or not near.any():
            return out.reshape(shape)
        index = np.flatnonzero(near)
        padded = self._padded_grid(lethal)
        r = row[index][:, None, None] + self._dr + 2 * k
        c = col[index][:, None, None] + self._dc + 2 * k
        window = padded[r, c]
        kernel = self.kernels[self.heading_bin(yaw[index]), qr[index], qc[index]]
        out[index] = (window & kernel).any(axis=(1, 2))
        return out.reshape(shape)

    def cells_under(self, lethal: np.ndarray, origin_x: float, origin_y: float, x: float, y: float,
                    yaw: float) -> np.ndarray:
        """Bool (rows, cols): the lethal cells the footprint at one pose (conservatively) overlaps."""
        res, k = self.resolution, self.reach
        fx, fy = (x - origin_x) / res, (y - origin_y) / res
        col, row = math.floor(fx), math.floor(fy)
        kernel = self.kernels[int(self.heading_bin(yaw)), int(fy - row >= 0.5), int(fx - col >= 0.5)]
        out = np.zeros(lethal.shape, bool)
        rows, cols = lethal.shape
        r0, c0 = row - k, col - k
        rs, re = max(r0, 0), min(row + k + 1, rows)
        cs, ce = max(c0, 0), min(col + k + 1, cols)
        if rs < re and cs < ce:
            out[rs:re, cs:ce] = lethal[rs:re, cs:ce] & kernel[rs - r0:re - r0, cs - c0:ce - c0]
        return out


def substeps(v_max: float, w_max: float, step: float, circumscribed: float, resolution: float) -> int:
    """Checked poses per rollout step so that no footprint point moves more than half a cell between them."""
    travel = abs(v_max) * step + abs(w_max) * step * circumscribed
    return max(1, int(math.ceil(travel / (0.5 * resolution) - 1e-9)))
