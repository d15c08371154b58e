"""Building blocks for scenario layouts: grids, routes, ponds, patches, obstacle scattering, symmetry.

All randomness comes from the caller's `numpy.random.Generator`, drawn in a fixed order.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy.spatial import cKDTree

from ..geometry import arc_lengths
from ..groups import RUGD_CLASS_ID
from .noise import fractal_noise
from .world import KIND_ID

C = RUGD_CLASS_ID


@dataclass
class Canvas:
    """A square world under construction (canonical orientation, origin at 0, 0)."""

    size: float
    resolution: float
    rng: np.random.Generator
    classes: np.ndarray = field(init=False)
    height: np.ndarray = field(init=False)
    shade: np.ndarray = field(init=False)
    x: np.ndarray = field(init=False)
    y: np.ndarray = field(init=False)
    obstacles: list = field(default_factory=list)
    water: np.ndarray | None = None
    water_level: float | None = None

    def __post_init__(self) -> None:
        n = int(round(self.size / self.resolution))
        centres = ((np.arange(n) + 0.5) * self.resolution).astype(np.float32)
        self.x, self.y = np.meshgrid(centres, centres)
        self.classes = np.full((n, n), C["grass"], np.uint8)
        self.height = np.zeros((n, n), np.float32)
        self.shade = np.ones((n, n), np.float32)

    @property
    def n(self) -> int:
        return self.classes.shape[0]

    def noise(self, metres: float, octaves: int = 4) -> np.ndarray:
        return fractal_noise(self.rng, (self.n, self.n), metres / self.resolution, octaves)

    def height_at(self, x: float, y: float) -> float:
        i = min(self.n - 1, max(0, int(y / self.resolution)))
        j = min(self.n - 1, max(0, int(x / self.resolution)))
        return float(self.height[i, j])


def smoothstep(v):
    v = np.clip(v, 0.0, 1.0)
    return v * v * (3 - 2 * v)


@dataclass
class Route:
    points: np.ndarray  # (M, 2) dense centreline, ~resolution apart
    distance: np.ndarray  # per cell, metres to the centreline
    along: np.ndarray  # per cell, arc length of the nearest centreline point (corridor only, else -1)


def curved_route(rng, start, goal, bulge: float, wiggle: float, spacing: float) -> np.ndarray:
    """A smooth centreline from start to goal bowing `bulge` metres to one side, with gentle wiggles."""
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    chord = goal - start
    length = float(np.linalg.norm(chord))
    normal = np.array([-chord[1], chord[0]]) / length
    s = np.linspace(0.0, 1.0, max(2, int(length * 1.6 / spacing)))
    phase = rng.uniform(0, 2 * np.pi, 2)
    offset = bulge * np.sin(np.pi * s) + wiggle * np.sin(np.pi * s) * (
        np.sin(3 * np.pi * s + phase[0]) + 0.5 * np.sin(7 * np.pi * s + phase[1]))
    pts = start + s[:, None] * chord + offset[:, None] * normal
    # Resample evenly by arc length.
    arc = arc_lengths(pts)
    even = np.arange(0.0, arc[-1], spacing)
    return np.stack([np.interp(even, arc, pts[:, 0]), np.interp(even, arc, pts[:, 1])], 1)


def rasterise_route(canvas: Canvas, points: np.ndarray, corridor: float) -> Route:
    """Distance from every cell to the centreline, and arc length within `corridor` metres."""
    scale = 1.0 / canvas.resolution
    image = np.full((canvas.n, canvas.n), 255, np.uint8)
    poly = np.round((points * scale - 0.5) * 16).astype(np.int32).reshape(-1, 1, 2)
    cv2.polylines(image, [poly], False, 0, 1, cv2.LINE_8, 4)
    distance = cv2.distanceTransform(image, cv2.DIST_L2, cv2.DIST_MASK_PRECISE) * canvas.resolution
    along = np.full(distance.shape, -1.0, np.float32)
    near = distance < corridor
    arc = arc_lengths(points)
    tree = cKDTree(points)
    d, nearest = tree.query(np.stack([canvas.x[near], canvas.y[near]], 1))
    distance[near] = d  # exact near the route
    along[near] = arc[nearest]
    return Route(points=points, distance=distance.astype(np.float32), along=along)


def add_pond(canvas: Canvas, centre, radius: float, elongation: float = 1.0, angle: float = 0.0,
             depth: float = 0.35, shore: float = 2.0, exclude: np.ndarray | None = None) -> np.ndarray:
    """Carve a pond: water surface `depth` below its banks, sloping shore; returns its mask."""
    dx = canvas.x - centre[0]
    dy = canvas.y - centre[1]
    ca, sa = math.cos(angle), math.sin(angle)
    u = (dx * ca + dy * sa) / elongation
    v = -dx * sa + dy * ca
    wobble = 0.18 * canvas.noise(radius * 0.8, 3)
    f = np.sqrt(u * u + v * v) / radius + wobble
    water = f < 1.0
    if exclude is not None:
        f = np.where(exclude, np.maximum(f, 1.0), f)  # keep the route dry
        water &= ~exclude
    ring = (f >= 1.0) & (f < 1.0 + shore / radius)
    bank = float(np.percentile(canvas.height[ring], 10)) if ring.any() else 0.0
    level = bank - depth
    if canvas.water_level is not None:
        level = min(level, canvas.water_level)  # one water level for the whole world
    blend = smoothstep((f - 1.0) * radius / shore)
    near = f < 1.0 + shore / radius
    canvas.height[near] = (level + 0.04 + (canvas.height[near] - level - 0.04) * blend[near])
    canvas.height[water] = level
    canvas.classes[water] = C["water"]
    # Wet, darker soil along the shore.
    canvas.shade[ring] *= (0.72 + 0.28 * blend[ring]).astype(np.float32)
    canvas.water = water if canvas.water is None else (canvas.water | water)
    if canvas.water_level is not None and canvas.water_level != level:
        canvas.height[canvas.water] = level
    canvas.water_level = level
    return water


def paint_patches(canvas: Canvas, recipe, protect: np.ndarray) -> None:
    """Paint classes where their noise field is in its top `fraction`; `protect` cells keep theirs."""
    for cls, fraction, metres in recipe:
        field_ = canvas.noise(metres, 4)
        threshold = np.quantile(field_[::8, ::8], 1.0 - fraction)
        canvas.classes[(field_ > threshold) & ~protect] = cls


def add_bumps(canvas: Canvas, where: np.ndarray, amplitude: float, metres: float,
              weight: np.ndarray | None = None) -> None:
    """Bumps up to `amplitude` metres on `where` cells, scaled by `weight` (0..1 per cell) if given."""
    bumps = amplitude * np.abs(canvas.noise(metres, 3))
    if weight is not None:
        bumps = bumps * weight
    canvas.height += np.where(where, bumps, 0.0).astype(np.float32)


def scatter(canvas: Canvas, count: int, density: np.ndarray, min_spacing: float,
            avoid: list[tuple[float, float, float]] | None = None, tries: int = 30) -> np.ndarray:
    """Up to `count` points where `density` (0..1 per cell) allows, at least `min_spacing` apart.

    `avoid` holds (x, y, radius) circles already taken (other obstacles, start, goal).
    """
    rng = canvas.rng
    pts = rng.uniform(0.0, canvas.size, (count * tries, 2))
    j = np.minimum((pts[:, 0] / canvas.resolution).astype(int), canvas.n - 1)
    i = np.minimum((pts[:, 1] / canvas.resolution).astype(int), canvas.n - 1)
    keep = rng.uniform(0.0, 1.0, len(pts)) < density[i, j]
    pts = pts[keep]
    taken = np.array(avoid, float).reshape(-1, 3) if avoid else np.zeros((0, 3))
    chosen: list[np.ndarray] = []
    for p in pts:
        if len(chosen) >= count:
            break
        if taken.size and np.any(np.hypot(taken[:, 0] - p[0], taken[:, 1] - p[1]) < taken[:, 2] + min_spacing * 0.5):
            continue
        if chosen:
            c = np.asarray(chosen)
            if np.any(np.hypot(c[:, 0] - p[0], c[:, 1] - p[1]) < min_spacing):
                continue
        chosen.append(p)
    return np.asarray(chosen, float).reshape(-1, 2)


def taken_circles(canvas: Canvas, extra: list[tuple[float, float, float]] = ()) -> list[tuple[float, float, float]]:
    out = [(o["x"], o["y"], max(o["radius"], o.get("crown_radius", 0) * 0.4)) for o in canvas.obstacles]
    return out + list(extra)


def add_tree(canvas: Canvas, x: float, y: float, scale: float = 1.0) -> None:
    rng = canvas.rng
    height = float(rng.uniform(5.0, 11.0) * scale)
    canvas.obstacles.append(dict(
        kind=KIND_ID["tree"], class_id=C["tree"], x=x, y=y, radius=float(rng.uniform(0.12, 0.32) * scale),
        height=height, crown_radius=float(rng.uniform(1.3, 2.8) * scale),
        crown_base=float(rng.uniform(1.6, 3.2)), tint=rng.uniform(0.8, 1.2, 3)))


def add_bush(canvas: Canvas, x: float, y: float) -> None:
    rng = canvas.rng
    canvas.obstacles.append(dict(
        kind=KIND_ID["bush"], class_id=C["bush"], x=x, y=y, radius=float(rng.uniform(0.45, 1.3)),
        height=float(rng.uniform(0.6, 1.6)), tint=rng.uniform(0.75, 1.25, 3)))


def add_rock(canvas: Canvas, x: float, y: float, big: bool = False) -> None:
    rng = canvas.rng
    radius = float(rng.uniform(0.35, 0.9) if big else rng.uniform(0.12, 0.4))
    canvas.obstacles.append(dict(
        kind=KIND_ID["rock"], class_id=C["rock"], x=x, y=y, radius=radius,
        height=float(radius * rng.uniform(0.5, 0.9)), tint=rng.uniform(0.85, 1.15, 3)))


def add_log(canvas: Canvas, x: float, y: float, yaw: float) -> None:
    rng = canvas.rng
    radius = float(rng.uniform(0.12, 0.25))
    canvas.obstacles.append(dict(
        kind=KIND_ID["log"], class_id=C["log"], x=x, y=y, radius=radius, height=1.8 * radius,
        length=float(rng.uniform(1.8, 4.0)), yaw=yaw, tint=rng.uniform(0.8, 1.2, 3)))


def add_pole(canvas: Canvas, x: float, y: float) -> None:
    rng = canvas.rng
    canvas.obstacles.append(dict(
        kind=KIND_ID["pole"], class_id=C["pole"], x=x, y=y, radius=float(rng.uniform(0.05, 0.12)),
        height=float(rng.uniform(3.0, 6.0)), tint=rng.uniform(0.85, 1.15, 3)))


def border_trees(canvas: Canvas, margin: float = 2.5) -> None:
    """A tree line along the map edge so views rarely see past the world."""
    rng = canvas.rng
    s = canvas.size
    for side in range(4):
        pos = rng.uniform(0.5, 2.5)
        while pos < s - 0.5:
            depth = rng.uniform(0.6, margin)
            x, y = [(pos, depth), (s - depth, pos), (s - pos, s - depth), (depth, s - pos)][side]
            add_tree(canvas, float(x), float(y))
            pos += rng.uniform(2.2, 4.0)


def symmetry(n: int, size: float, variant: int):
    """One of the 8 square symmetries: array and point transforms for the canonical layout."""
    swap, flip_x, flip_y = bool(variant & 1), bool(variant & 2), bool(variant & 4)

    def grid(a: np.ndarray) -> np.ndarray:
        if swap:
            a = a.T
        if flip_x:
            a = a[:, ::-1]
        if flip_y:
            a = a[::-1, :]
        return np.ascontiguousarray(a)

    def point(x, y):
        x, y = np.asarray(x, float), np.asarray(y, float)
        if swap:
            x, y = y, x
        if flip_x:
            x = size - x
        if flip_y:
            y = size - y
        return x, y

    def angle(yaw):
        cx, cy = np.cos(yaw), np.sin(yaw)
        if swap:
            cx, cy = cy, cx
        if flip_x:
            cx = -cx
        if flip_y:
            cy = -cy
        return np.arctan2(cy, cx)

    return grid, point, angle
