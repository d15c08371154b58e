"""A synthetic world: ground class and height maps, 3-D obstacles, start and goal, and its look.

Grid convention: cell (row i, col j) covers x in [x0 + j*res, x0 + (j+1)*res) and
y in [y0 + i*res, y0 + (i+1)*res); rows grow with y. `class_at` is nearest-cell (void 255
outside the grid); `height_at` interpolates bilinearly between cell centres and clamps at the
edges, so the ground goes on flat beyond the map.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from ..groups import IGNORE_INDEX, RUGD_6_GROUPS, RUGD_CLASS_ID
from .transforms import Pose2D

# The paper's four test scenarios (built by scenarios.make_world).
SCENARIOS = ("walkway", "trail", "dirt_road", "off_road")
OBSTACLE_KINDS = ("tree", "pole", "log", "rock", "bush")
KIND_ID = {name: i for i, name in enumerate(OBSTACLE_KINDS)}
WATER = RUGD_CLASS_ID["water"]

_RUGD_6_LUT = np.full(256, IGNORE_INDEX, np.uint8)
_RUGD_6_LUT[: len(RUGD_6_GROUPS)] = RUGD_6_GROUPS


def groups_from_classes(class_ids: np.ndarray, lut=RUGD_6_GROUPS, void: int = IGNORE_INDEX) -> np.ndarray:
    """Group ids of RUGD class ids (default: the 6-group RUGD list); void (255) stays `void`."""
    table = _RUGD_6_LUT if lut is RUGD_6_GROUPS and void == IGNORE_INDEX else None
    if table is None:
        table = np.full(256, void, np.uint8)
        table[: len(lut)] = lut
    return table[class_ids]


@dataclass(frozen=True)
class Obstacles:
    """3-D obstacles as parallel arrays (one row per obstacle).

    x, y: base centre; z: ground height there; radius: trunk, pole, log cross-section, rock or
    bush horizontal radius; height: top above z. Logs lie along `yaw` with `length`; trees have
    a crown of `crown_radius` from `crown_base` above z up to the top.
    """

    kind: np.ndarray
    class_id: np.ndarray
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    radius: np.ndarray
    height: np.ndarray
    length: np.ndarray
    yaw: np.ndarray
    crown_radius: np.ndarray
    crown_base: np.ndarray
    tint: np.ndarray  # per-obstacle colour factor, (N, 3)

    FIELDS = ("kind", "class_id", "x", "y", "z", "radius", "height", "length", "yaw", "crown_radius", "crown_base")

    @staticmethod
    def from_rows(rows: list[dict], tints: np.ndarray | None = None) -> Obstacles:
        n = len(rows)
        data = {}
        for name in Obstacles.FIELDS:
            dtype = np.uint8 if name in ("kind", "class_id") else np.float64
            data[name] = np.array([r.get(name, 0) for r in rows], dtype=dtype).reshape(n)
        tint = np.ones((n, 3)) if tints is None else np.asarray(tints, float).reshape(n, 3)
        return Obstacles(tint=tint, **data)

    def __len__(self) -> int:
        return int(self.kind.shape[0])

    def kind_name(self, index: int) -> str:
        return OBSTACLE_KINDS[int(self.kind[index])]

    def protrusion(self, circles: np.ndarray, ground: np.ndarray) -> np.ndarray:
        """(M,) how far each footprint circle's obstacle stands above `ground` (the terrain height
        under the circle's centre): its top (z + height) less that ground. A log lies where its
        centre's ground is, so on a slope one end can sink into the hill."""
        index = circles[:, 3].astype(int)
        return self.z[index] + self.height[index] - np.asarray(ground, float)

    def footprint_circles(self, min_height: float = 0.0) -> np.ndarray:
        """(M, 4) circles x, y, radius, obstacle index covering each footprint (logs as a chain)."""
        keep = self.height > min_height
        out = []
        for kind_id in range(len(OBSTACLE_KINDS)):
            sel = np.nonzero(keep & (self.kind == kind_id))[0]
            if sel.size == 0:
                continue
            if OBSTACLE_KINDS[kind_id] != "log":
                out.append(np.stack([self.x[sel], self.y[sel], self.radius[sel], sel.astype(float)], 1))
                continue
            steps = np.linspace(-0.5, 0.5, 9)
            along = self.length[sel, None] * steps[None, :]
            cx = self.x[sel, None] + along * np.cos(self.yaw[sel, None])
            cy = self.y[sel, None] + along * np.sin(self.yaw[sel, None])
            r = np.broadcast_to(self.radius[sel, None], cx.shape)
            idx = np.broadcast_to(sel[:, None].astype(float), cx.shape)
            out.append(np.stack([cx.ravel(), cy.ravel(), r.ravel(), idx.ravel()], 1))
        return np.concatenate(out, 0) if out else np.zeros((0, 4))


@dataclass(frozen=True)
class Look:
    """How a world looks: sun, sky, haze and per-class colour tints (all seeded)."""

    sun_direction: tuple[float, float, float]  # unit vector towards the sun
    sun_colour: tuple[float, float, float]
    ambient: float
    sky_horizon: tuple[float, float, float]
    sky_zenith: tuple[float, float, float]
    haze_colour: tuple[float, float, float]
    haze_distance: float
    cloud_cover: float
    exposure: float
    class_tint: np.ndarray = field(repr=False)  # (256, 3) colour factor per class


@dataclass(eq=False)
class World:
    """A synthetic world; build one with `ganav_core.sim.make_world(scenario, seed)`."""

    scenario: str
    seed: int
    resolution: float
    origin: tuple[float, float]
    class_map: np.ndarray  # uint8 (rows, cols) RUGD class ids
    height_map: np.ndarray  # float32 (rows, cols) ground (water: its surface) height, metres
    obstacles: Obstacles
    start: Pose2D
    goal: Pose2D
    look: Look
    water_level: float | None = None
    route: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # designed smooth route, (M, 2)
    ground_shade: np.ndarray | None = None  # optional per-cell albedo factor (wheel tracks, wet shores)
    # None: the texture noise of the seed; an int >= 1 mixes into its seeds (held-out looks, sim.shift)
    texture_salt: int | None = None

    def __post_init__(self) -> None:
        self.class_map = np.ascontiguousarray(self.class_map, np.uint8)
        self.height_map = np.ascontiguousarray(self.height_map, np.float32)
        if self.class_map.shape != self.height_map.shape:
            raise ValueError("class_map and height_map must have the same shape")

    @property
    def shape(self) -> tuple[int, int]:
        return self.class_map.shape

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) in metres."""
        rows, cols = self.shape
        x0, y0 = self.origin
        return x0, x0 + cols * self.resolution, y0, y0 + rows * self.resolution

    def flat_cell(self, x, y):
        """(flat cell index, inside) of points: the index into class_map.ravel() (clamped)."""
        rows, cols = self.shape
        col = (np.asarray(x, np.float32) - np.float32(self.origin[0])) * np.float32(1.0 / self.resolution)
        row = (np.asarray(y, np.float32) - np.float32(self.origin[1])) * np.float32(1.0 / self.resolution)
        inside = (col >= 0) & (col < cols) & (row >= 0) & (row < rows)
        col = np.clip(col, 0, cols - 1).astype(np.int32)
        row = np.clip(row, 0, rows - 1).astype(np.int32)
        return row * np.int32(cols) + col, inside

    def class_at(self, x, y) -> np.ndarray:
        """RUGD class ids at world points (vectorised); 255 outside the map. The renderer uses the same lookup."""
        flat, inside = self.flat_cell(x, y)
        out = np.take(self.class_map.ravel(), flat)
        return np.where(inside, out, np.uint8(IGNORE_INDEX)).astype(np.uint8)

    def height_at(self, x, y) -> np.ndarray:
        """Ground height at world points (bilinear between cell centres, clamped at the edges)."""
        return bilinear(self.height_map, (np.asarray(x) - self.origin[0]) / self.resolution - 0.5,
                        (np.asarray(y) - self.origin[1]) / self.resolution - 0.5)

    @functools.cached_property
    def ground_texture(self) -> np.ndarray:
        """Lit ground colours per cell, uint8 (rows, cols, 3): albedo, sun shading, obstacle shadows."""
        from .appearance import bake_ground_texture

        return bake_ground_texture(self)


def bilinear(grid: np.ndarray, fx, fy) -> np.ndarray:
    """Bilinear samples of `grid` at fractional (col, row) coordinates, clamped to the grid."""
    rows, cols = grid.shape
    fx = np.clip(np.asarray(fx, np.float32), np.float32(0.0), np.float32(cols - 1.001))
    fy = np.clip(np.asarray(fy, np.float32), np.float32(0.0), np.float32(rows - 1.001))
    j0 = fx.astype(np.int32)
    i0 = fy.astype(np.int32)
    wx = fx - j0
    wy = fy - i0
    flat = grid.ravel()
    idx = i0 * np.int32(cols) + j0
    h00 = np.take(flat, idx)
    h01 = np.take(flat, idx + 1)
    h10 = np.take(flat, idx + cols)
    h11 = np.take(flat, idx + (cols + 1))
    top = h00 + (h01 - h00) * wx
    bottom = h10 + (h11 - h10) * wx
    return top + (bottom - top) * wy
