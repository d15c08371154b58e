"""Path smoothing that never cuts through lethal or inflated cells.

The least-cost cell path is resampled evenly, then relaxed by Laplacian passes (each point moves
towards the mean of its neighbours). A point that would land in a blocked cell, or a segment that
would cross one, keeps its previous position, so the path stays as safe as the search's. Points
already in blocked cells (a robot escaping inflated cells) stay where they are.
"""
from __future__ import annotations

import math

import numpy as np

from ..geometry import arc_lengths
from .config import SearchConfig
from .costs import PlanningGrid

_SEGMENT_FRACTIONS = np.asarray([0.25, 0.5, 0.75])


def resample(points: np.ndarray, spacing: float) -> np.ndarray:
    """The polyline with evenly spaced points (end points kept)."""
    points = np.asarray(points, float)
    if len(points) < 2:
        return points.copy()
    arc = arc_lengths(points)
    if arc[-1] < 1e-12:
        return points[[0, -1]].copy()
    even = np.linspace(0.0, arc[-1], max(2, int(math.ceil(arc[-1] / spacing)) + 1))
    return np.stack([np.interp(even, arc, points[:, 0]), np.interp(even, arc, points[:, 1])], 1)


def blocked_at(pgrid: PlanningGrid, points: np.ndarray) -> np.ndarray:
    """Whether world points fall in blocked cells (outside the grid counts as free)."""
    row, col, inside = pgrid.lookup(points[..., 0], points[..., 1])
    return pgrid.blocked[row, col] & inside


def segments_blocked(pgrid: PlanningGrid, points: np.ndarray) -> np.ndarray:
    """(N-1,) whether each segment crosses a blocked cell, sampled at quarter points."""
    a, b = points[:-1, None, :], points[1:, None, :]
    samples = a + (b - a) * _SEGMENT_FRACTIONS[None, :, None]
    return blocked_at(pgrid, samples).any(axis=1)


def smooth_path(points: np.ndarray, pgrid: PlanningGrid, config: SearchConfig) -> np.ndarray:
    """(N, 2) smoothed, evenly spaced path with the same end points, never newly in blocked cells."""
    pts = resample(points, config.path_spacing)
    if len(pts) < 3 or config.smoothing_iterations == 0 or config.smoothing_weight == 0:
        return pts
    in_blocked = blocked_at(pgrid, pts)
    pinned = in_blocked.copy()
    pinned[[0, -1]] = True
    # Segments of an escape from inflated cells (or a diagonal step grazing a corner) stay as they are.
    exempt = in_blocked[:-1] | in_blocked[1:] | segments_blocked(pgrid, pts)
    alpha = config.smoothing_weight
    for _ in range(config.smoothing_iterations):
        new = pts.copy()
        new[1:-1] += alpha * (0.5 * (pts[:-2] + pts[2:]) - pts[1:-1])
        new[pinned] = pts[pinned]
        bad = blocked_at(pgrid, new)
        new[bad] = pts[bad]
        # Reverting both ends of a crossing segment restores the previous (valid) pass there.
        for _ in range(len(pts)):
            crossing = segments_blocked(pgrid, new) & ~exempt
            if not crossing.any():
                break
            index = np.nonzero(crossing)[0]
            revert = np.union1d(index, index + 1)
            new[revert] = pts[revert]
        pts = new
    return pts
