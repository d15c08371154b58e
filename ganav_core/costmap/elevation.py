"""LiDAR elevation: point filtering and frames, per-cell height statistics, and terrain cost.

Per cell the layer keeps the point count, mean and sum of squared deviations (merged scan by
scan with Chan's formula, so accumulation is exact and stable), the minimum and maximum height.
Terrain cost follows the common slope / step / roughness traversability recipe (TERP, GA-Nav's
planner, uses the same terms). A least-squares plane through the mean heights of
each cell's neighbourhood (moments by box filters; the next wider window where the cells lie on
a line, as on one LiDAR ring) gives the slope and the roughness (std of the point-to-plane
distance, the cells' own spread included). The step is the largest of (a) the rise of a cell's
mean height over a 3x3 neighbour's, less the ground plane's rise between them, so slopes are not
steps (rims, ledges, cliffs); (b) the top-hat: its mean over the morphological opening of the
means with an `obstacle_radius` square (planes and valleys pass an opening unchanged, anything
narrower than the square is removed, so a box is a step over its whole footprint, its top
included), taken of the heights less their trend plane so that heights rising into cells without
data do not sink the opening there; it is lethal once it reaches the obstacle height limit (at
most the step limit; the Husky's is its ground clearance: what it cannot straddle); below that only
as far as the top-hat of a `bump_radius` square reaches (a bump is felt, a graded walkway a few cm
above the slope it crosses is not); (c) the height range of its own points less the LiDAR noise (a
face inside the cell).
The ground plane comes from the opened heights, so a box edge in the window does not tilt it.
Each term is value / critical, clipped at 1; the cost is their weighted sum x 99, and a slope or
step at its critical value is lethal. Cells without returns stay unknown.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import cv2
import numpy as np

from ..grid import LETHAL, UNKNOWN
from .config import TerrainCosts

# Regularises the plane fit where a neighbourhood's points lie on a line (a single LiDAR ring):
# the slope across the line is then taken as flat. In units of resolution squared.
PLANE_RIDGE = 0.01
# A window whose points spread less than this across their narrowest direction (variance, in
# resolution squared) lies on a line; the plane then comes from the next wider window.
DEGENERATE_SPREAD = 0.1
# Cells this far above the first trend plane (m) are obstacles, not ground, for the second fit:
# above what a hillside's curvature puts there over the trend window (0.23 m on a hill 5 m in
# radius), below a tree's or a tall rock's returns.
TREND_OUTLIER = 0.3
NEIGHBOUR_OFFSETS = [(dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc]


@dataclass(frozen=True)
class PointFilter:
    """Which returns are kept: finite, within the LiDAR range, off the robot body, below the ceiling.
    Heights are above the ground under the robot: base_link's z plus `base_height`."""

    min_range: float  # m from the LiDAR
    max_range: float
    body_half_x: float  # the footprint plus margin, base_link
    body_half_y: float
    body_top: float  # m above the ground
    max_height: float  # m above the ground
    base_height: float = 0.0  # m of base_link above the ground


@dataclass
class ScanSummary:
    received: int
    kept: int
    in_window: int
    non_finite: int


def transform_points(matrix: np.ndarray, x: np.ndarray, y: np.ndarray, z: np.ndarray):
    """Element-wise 4x4 transform (no BLAS threads for a 3x3 product)."""
    m = matrix
    return (m[0, 0] * x + m[0, 1] * y + m[0, 2] * z + m[0, 3],
            m[1, 0] * x + m[1, 1] * y + m[1, 2] * z + m[1, 3],
            m[2, 0] * x + m[2, 1] * y + m[2, 2] * z + m[2, 3])


def filter_points(points: np.ndarray, base_T_lidar: np.ndarray, keep: PointFilter, range_origin=None):
    """(x, y, z in base_link of the kept points, number of non-finite points) of (N, >=3) points in
    the frame that `base_T_lidar` places in base_link. Ranges are measured from `range_origin` (the
    LiDAR's position in the points' frame; default that frame's origin, the LiDAR's own frame)."""
    p = np.asarray(points)
    if p.ndim != 2 or p.shape[1] < 3:
        raise ValueError(f"points must be (N, 3+), got shape {p.shape}")
    x, y, z = (p[:, k].astype(np.float64) for k in range(3))
    finite = np.isfinite(x) & np.isfinite(y) & np.isfinite(z)
    non_finite = int(finite.size - np.count_nonzero(finite))
    if non_finite:
        x, y, z = x[finite], y[finite], z[finite]
    if range_origin is None:
        r2 = x * x + y * y + z * z
    else:
        ox, oy, oz = (float(c) for c in range_origin)
        r2 = (x - ox) ** 2 + (y - oy) ** 2 + (z - oz) ** 2
    bx, by, bz = transform_points(base_T_lidar, x, y, z)
    height = bz + keep.base_height if keep.base_height else bz
    on_body = (np.abs(bx) <= keep.body_half_x) & (np.abs(by) <= keep.body_half_y) & (height <= keep.body_top)
    ok = (r2 >= keep.min_range ** 2) & (r2 <= keep.max_range ** 2) & ~on_body & (height <= keep.max_height)
    return bx[ok], by[ok], bz[ok], non_finite


class ElevationStats:
    """Per-cell height statistics on window-shaped arrays (owned by the RollingWindow)."""

    LAYERS: ClassVar[dict] = {"count": (np.float64, 0.0), "mean": (np.float64, 0.0), "m2": (np.float64, 0.0),
              "zmin": (np.float32, np.inf), "zmax": (np.float32, -np.inf), "elevation_stamp": (np.float64, -np.inf)}

    @staticmethod
    def merge(layers: dict, flat: np.ndarray, z: np.ndarray, stamp: float, stale_before: float) -> int:
        """Add points (flat cell index, odom z) observed at `stamp`; cells last seen before
        `stale_before` restart from these points. Returns the number of cells touched."""
        if flat.size == 0:
            return 0
        size = layers["count"].size
        count_b = np.bincount(flat, minlength=size)
        cells = np.flatnonzero(count_b)
        nb = count_b[cells].astype(np.float64)
        ref = float(z.mean())  # sums about a reference height keep the variance exact
        dz = z - ref
        mean_b = np.bincount(flat, weights=dz, minlength=size)[cells] / nb
        sq_b = np.bincount(flat, weights=dz * dz, minlength=size)[cells]
        m2_b = np.maximum(sq_b - nb * mean_b * mean_b, 0.0)
        mean_b += ref
        zmin_b = np.full(size, np.inf, np.float32)
        zmax_b = np.full(size, -np.inf, np.float32)
        z32 = z.astype(np.float32)
        np.minimum.at(zmin_b, flat, z32)
        np.maximum.at(zmax_b, flat, z32)
        count, mean, m2 = (layers[k].reshape(-1) for k in ("count", "mean", "m2"))
        zmin, zmax, seen = (layers[k].reshape(-1) for k in ("zmin", "zmax", "elevation_stamp"))
        stale = seen[cells] < stale_before
        na = np.where(stale, 0.0, count[cells])
        ma = mean[cells]
        n = na + nb
        delta = mean_b - ma
        mean[cells] = np.where(stale, mean_b, ma + delta * nb / n)
        m2[cells] = np.where(stale, 0.0, m2[cells]) + m2_b + delta * delta * na * nb / n
        count[cells] = n
        zmin[cells] = np.where(stale, zmin_b[cells], np.minimum(zmin[cells], zmin_b[cells]))
        zmax[cells] = np.where(stale, zmax_b[cells], np.maximum(zmax[cells], zmax_b[cells]))
        seen[cells] = stamp
        return int(cells.size)


@dataclass
class TerrainTerms:
    """Per-cell slope (rad), step (m), roughness (m) and cost (int8, -1 unknown)."""

    slope: np.ndarray
    step: np.ndarray
    roughness: np.ndarray
    cost: np.ndarray
    # Cells read at or above the obstacle height limit, or held there (`terrain_terms`' `held`):
    # the next update's `held`. None where the caller asked for no hold.
    obstacle_core: np.ndarray | None = None


def _box(array: np.ndarray, radius: int) -> np.ndarray:
    k = 2 * radius + 1
    return cv2.boxFilter(array.astype(np.float32, copy=False), -1, (k, k), normalize=False,
                         borderType=cv2.BORDER_CONSTANT)


def terrain_terms(count: np.ndarray, mean: np.ndarray, m2: np.ndarray, zmin: np.ndarray, zmax: np.ndarray,
                  known: np.ndarray, resolution: float, costs: TerrainCosts, radius: int = 1,
                  obstacle_radius: int = 4, height_noise: float = 0.02, bump_radius: int | None = None,
                  held: np.ndarray | None = None, hold_fraction: float = 1.0, grow_cells: int = 0,
                  hold_support: float = 0.0) -> TerrainTerms:
    """Slope, step, roughness and cost of every cell from its height statistics (radii in cells;
    `bump_radius` None: the obstacle radius, whose top-hat then counts below the step limit too).

    Obstacle hysteresis (`hold_fraction` < 1): the cells of a narrow obstacle that read at least the
    obstacle height limit above the ground (the core), and the cells of `held` (the last update's
    core) that still read `hold_fraction` of it, are lethal, and so is the obstacle's flank out to
    `grow_cells` from them while it reads that fraction too. A held cell whose obstacle square has
    less than `hold_support` of its cells known stays held whatever it reads (its ground is not
    measured); one that is no longer known is let go. An estimate of a rock's height wavers by
    centimetres from scan to scan as the ground round it comes in and out of the LiDAR's shadow:
    once seen tall it stays lethal unless it is seen clearly lower, and its flank, read lower than its
    top, counts with it."""
    bump_radius = obstacle_radius if bump_radius is None else min(bump_radius, obstacle_radius)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # empty windows: masked by `known`
        return _terrain_terms(count, mean, m2, zmin, zmax, known, resolution, costs, radius, obstacle_radius,
                              height_noise, bump_radius, held, hold_fraction, grow_cells, hold_support)


class _Neighbourhoods:
    """xy moments of the known cells over every (2r+1)^2 window (box filters, float32), for plane
    fits of per-cell heights. Coordinates are metres from the grid centre."""

    def __init__(self, known: np.ndarray, resolution: float, radius: int) -> None:
        rows, cols = known.shape
        self.w, self.radius = known.astype(np.float32), radius
        self.x = ((np.arange(cols, dtype=np.float32) - cols / 2.0) * np.float32(resolution))[None, :]
        self.y = ((np.arange(rows, dtype=np.float32) - rows / 2.0) * np.float32(resolution))[:, None]
        w, x, y = self.w, self.x, self.y
        wx, wy = w * x, w * y
        self.inv = 1.0 / _box(w, radius)
        self.mx, self.my = _box(wx, radius) * self.inv, _box(wy, radius) * self.inv
        cxx = _box(wx * x, radius) * self.inv - self.mx * self.mx
        cyy = _box(wy * y, radius) * self.inv - self.my * self.my
        self.cxy = _box(wx * y, radius) * self.inv - self.mx * self.my
        self._raw = cxx, cyy
        self.ridge = np.float32(PLANE_RIDGE * resolution ** 2)
        self.cxx, self.cyy = cxx + self.ridge, cyy + self.ridge
        self.inv_det = 1.0 / (self.cxx * self.cyy - self.cxy * self.cxy)

    @property
    def narrowest(self) -> np.ndarray:
        """The spread across each window's narrowest direction: ~0 when its cells lie on a line."""
        cxx, cyy = self._raw
        return 0.5 * (cxx + cyy) - np.sqrt(np.maximum(0.25 * (cxx - cyy) ** 2 + self.cxy ** 2, 0.0))

    def fit(self, z: np.ndarray, spread: np.ndarray | None = None):
        """(dz/dx, dz/dy, residual variance or None) of the least-squares plane per window; `spread`
        adds each cell's own height variance to the residual."""
        return self._fit(z, spread)[:3]

    def _fit(self, z: np.ndarray, spread: np.ndarray | None = None):
        """`fit`'s figures and the windows' mean heights."""
        r, w, x, y = self.radius, self.w, self.x, self.y
        wz = w * z
        mz = _box(wz, r) * self.inv
        cxz = _box(wz * x, r) * self.inv - self.mx * mz
        cyz = _box(wz * y, r) * self.inv - self.my * mz
        a = (self.cyy * cxz - self.cxy * cyz) * self.inv_det
        b = (self.cxx * cyz - self.cxy * cxz) * self.inv_det
        if spread is None:
            return a, b, None, mz
        czz = _box(wz * z + spread, r) * self.inv - mz * mz
        # Residual variance of z - (a x + b y) (the ridge is not part of the data).
        residual = (czz - 2 * (a * cxz + b * cyz) + a * a * (self.cxx - self.ridge) + 2 * a * b * self.cxy
                    + b * b * (self.cyy - self.ridge))
        return a, b, residual, mz

    def level(self, z: np.ndarray) -> np.ndarray:
        """The least-squares plane of each window evaluated at the window's own centre cell."""
        a, b, _, mz = self._fit(z)
        return mz + a * (self.x - self.mx) + b * (self.y - self.my)


def _robust_fit(near: _Neighbourhoods, wide: _Neighbourhoods, resolution: float, z, spread=None):
    """The near window's plane, or the wider window's where the near one's cells lie on a line
    (a LiDAR ring): across the ring the near window knows nothing."""
    a, b, var = near.fit(z, spread)
    a2, b2, var2 = wide.fit(z, spread)
    line = near.narrowest < DEGENERATE_SPREAD * resolution ** 2
    a, b = np.where(line, a2, a), np.where(line, b2, b)
    return a, b, (None if var is None else np.where(line, var2, var))


def _terrain_terms(count, mean, m2, zmin, zmax, known, resolution, costs, radius, obstacle_radius,
                   height_noise, bump_radius, held=None, hold_fraction=1.0, grow_cells=0,
                   hold_support=0.0) -> TerrainTerms:
    # Heights about a reference keep float32 exact enough (odom z can be far from 0).
    reference = float(mean[known].mean()) if known.any() else 0.0
    m = np.where(known, mean - reference, 0.0).astype(np.float32)
    variance = np.where(known, m2 / np.maximum(count, 1.0), 0.0).astype(np.float32)
    near, wide = _Neighbourhoods(known, resolution, radius), _Neighbourhoods(known, resolution, radius + 1)
    a, b, residual = _robust_fit(near, wide, resolution, m, variance)
    a, b = np.where(known, a, 0.0), np.where(known, b, 0.0)
    gradient = np.hypot(a, b)
    slope = np.arctan(gradient)
    roughness = np.sqrt(np.clip(np.where(known, residual, 0.0), 0.0, None)) / np.sqrt(1.0 + gradient * gradient)
    # The ground under obstacles: the opening removes what is narrower than the obstacle square and
    # keeps planes, so its plane is the ground's slope, not tilted by a box edge in the window.
    if obstacle_radius > 0:
        ground_cells, first = _ground_cells(m, known, resolution, obstacle_radius)
        ground = _ground(m, known, resolution, obstacle_radius, ground_cells, first)
    else:
        ground = m
    ga, gb, _ = wide.fit(ground)
    ga, gb = _gentlest_neighbour(np.where(known, ga, 0.0), np.where(known, gb, 0.0), known)
    spread = np.where(known, zmax - zmin, 0.0)
    wheel, rise = _step_heights(m, spread, ground if obstacle_radius > 0 else None, known, ga, gb, resolution,
                                height_noise)
    # What stands above the opened ground (a rock's gentle flank) is lethal once it reaches the obstacle
    # height limit. Below it, only what also stands above the bump square's opened ground counts: a bump
    # (a root, a stone) is felt by a wheel, a graded walkway a few cm above the hillside it crosses
    # is not (it is wider than the bump square), so it costs what its curbs cost.
    if 0 < bump_radius < obstacle_radius:
        bump = np.where(known, m - _ground(m, known, resolution, bump_radius, ground_cells, first),
                        0.0).astype(np.float32)
        below = np.maximum(wheel, np.minimum(rise, bump))
    else:
        below = np.maximum(wheel, rise)
    # What the chassis cannot clear is lethal even below the step a wheel climbs.
    core = rise >= costs.obstacle_critical_m
    tall = core
    if hold_fraction < 1.0 and obstacle_radius > 0:
        weak = known & (rise >= hold_fraction * costs.obstacle_critical_m)
        if held is not None:
            hold = weak
            if hold_support > 0:  # where the ground round it is not measured, a low reading says nothing
                side = 2 * obstacle_radius + 1
                hold = hold | (_box(known, obstacle_radius) < hold_support * side * side)
            core = core | (held & known & hold)
        tall = _grow_within(core, weak, grow_cells)
    step = np.where(tall, np.maximum(wheel, rise), below)
    cost = terrain_cost(slope, step, roughness, known, costs, lethal=tall)
    return TerrainTerms(slope.astype(np.float32), step, roughness.astype(np.float32), cost,
                        core if hold_fraction < 1.0 else None)


def _grow_within(seed: np.ndarray, within: np.ndarray, steps: int) -> np.ndarray:
    """`seed` grown `steps` cells (8-connected) through the cells of `within` only."""
    if steps <= 0 or not seed.any():
        return seed
    kernel = np.ones((3, 3), np.uint8)
    grown = seed.astype(np.uint8)
    allowed = (within | seed).astype(np.uint8)
    for _ in range(steps):  # a few whole-grid dilations, not a loop over cells
        grown = cv2.dilate(grown, kernel) & allowed
    return grown.astype(bool)


def _gentlest_neighbour(a: np.ndarray, b: np.ndarray, known: np.ndarray):
    """Per cell, its gradient direction at the least magnitude among its own and its known 3x3
    neighbours'. A fit across a step edge tilts towards the step, but some neighbour lies wholly on
    one side of it; on a real slope all neighbours agree, so nothing changes there."""
    magnitude = np.where(known, np.hypot(a, b), np.inf).astype(np.float32)
    least = cv2.erode(magnitude, np.ones((3, 3), np.uint8), borderType=cv2.BORDER_CONSTANT, borderValue=np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(magnitude > 0, least / magnitude, 0.0)
    scale = np.where(known, scale, 0.0).astype(np.float32)
    return a * scale, b * scale


def _ground(m: np.ndarray, known: np.ndarray, resolution: float, radius: int, ground_cells: np.ndarray,
            fallback: np.ndarray) -> np.ndarray:
    """The ground under obstacles narrower than the (2 radius + 1) square: the opening of the
    heights less their trend (the plane of a window twice as wide, fitted at each cell), plus the
    trend. An opening alone sinks where heights rise into cells without data (the top edge of a
    slope at the window's edge or in a LiDAR shadow: only the lower side is in the square), which
    reads as a step there; a trend plane follows the slope to the edge, so its residual does not.
    The plane is fitted to `ground_cells` only (see `_ground_cells`); windows without any take
    `fallback`."""
    trend = _Neighbourhoods(ground_cells, resolution, 2 * radius).level(m)
    trend = np.where(known, np.where(np.isfinite(trend), trend, fallback), 0.0).astype(np.float32)
    return np.where(known, trend + _opening(m - trend, known, radius), 0.0).astype(np.float32)


def _ground_cells(m: np.ndarray, known: np.ndarray, resolution: float, radius: int):
    """(cells to fit trend planes to, the first plane): the known cells less those standing more
    than TREND_OUTLIER above the plane of the (4 radius + 1) window fitted to all of them. Trees
    and tall rocks in a window would lift and tilt its plane, sink the residual of the ground round
    them below that of a cell a little further off, and make the bare ground there read as
    standing above the ground."""
    first = _Neighbourhoods(known, resolution, 2 * radius).level(m)
    return known & (m - first < TREND_OUTLIER), first


def _opening(heights: np.ndarray, known: np.ndarray, radius: int) -> np.ndarray:
    """Grey opening (min then max filter, (2r+1)^2 square) of the known heights; unknown cells
    take part in neither filter."""
    kernel = np.ones((2 * radius + 1, 2 * radius + 1), np.uint8)
    eroded = cv2.erode(np.where(known, heights, np.inf).astype(np.float32), kernel, borderType=cv2.BORDER_CONSTANT,
                       borderValue=np.inf)
    eroded[~np.isfinite(eroded)] = -np.inf  # a window without data gives no evidence
    return cv2.dilate(eroded, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=-np.inf)


def _step_heights(mean, spread, ground, known, a, b, resolution, noise) -> tuple[np.ndarray, np.ndarray]:
    """(wheel, rise) per cell. wheel: the larger of the rise of a cell's mean height over a 3x3
    neighbour's less the ground plane's rise between them, and the height range of its own points
    less the LiDAR's noise (a face inside one cell): the steps a wheel meets. rise: its mean over
    the opened ground (the top-hat; zeros without `ground`). Means make the neighbour and top-hat
    terms insensitive to noise; what a plane puts between two points of a cell or two centroids is
    taken off each."""
    height = np.where(known, mean, -np.inf).astype(np.float32)
    below = np.pad(np.where(known, mean, np.inf).astype(np.float32), 1, constant_values=np.inf)
    rows, cols = height.shape
    a32, b32 = (a * resolution).astype(np.float32), (b * resolution).astype(np.float32)
    step = np.full_like(height, -np.inf)
    tmp = np.empty_like(step)
    for dr, dc in NEIGHBOUR_OFFSETS:
        # The plane makes the neighbour (dc, dr) cells away higher by a*dc + b*dr cells' worth.
        np.subtract(height, below[1 + dr:1 + dr + rows, 1 + dc:1 + dc + cols], out=tmp)
        if dc:
            np.add(tmp, a32, out=tmp) if dc > 0 else np.subtract(tmp, a32, out=tmp)
        if dr:
            np.add(tmp, b32, out=tmp) if dr > 0 else np.subtract(tmp, b32, out=tmp)
        np.maximum(step, tmp, out=step)
    gradient = np.hypot(a, b).astype(np.float32) * np.float32(resolution)
    off_centre = gradient * np.float32(math.sqrt(0.5))  # centroids sit up to half a cell off centre
    step -= off_centre
    own = spread.astype(np.float32) - gradient * np.float32(math.sqrt(2.0)) - np.float32(noise)
    np.maximum(step, own, out=step)
    rise = (height - ground.astype(np.float32) - off_centre) if ground is not None else np.zeros_like(step)
    return (np.where(known, np.clip(step, 0.0, None), 0.0).astype(np.float32),
            np.where(known, np.clip(rise, 0.0, None), 0.0).astype(np.float32))


def terrain_cost(slope, step, roughness, known, costs: TerrainCosts, lethal: np.ndarray | None = None) -> np.ndarray:
    """int8 cost: weighted (value / critical, clipped at 1) x 99; lethal at a critical slope or step,
    and where `lethal` is set (a narrow obstacle at the obstacle height limit)."""
    w_slope, w_step, w_rough = costs.weights
    s = np.minimum(slope / costs.slope_critical_rad, 1.0)
    st = np.minimum(step / costs.step_critical_m, 1.0)
    r = np.minimum(roughness / costs.roughness_critical_m, 1.0)
    value = np.rint((LETHAL - 1) * (w_slope * s + w_step * st + w_rough * r))
    over = (s >= 1.0) | (st >= 1.0)
    cost = np.where(over if lethal is None else over | lethal, LETHAL, value)
    return np.where(known, cost, UNKNOWN).astype(np.int8)
