"""Procedural looks: per-class ground palettes, the baked (lit, shadowed) ground texture, sky colours.

Everything view-independent (albedo, sun shading by the terrain normal, obstacle shadows) is
baked once per world into `World.ground_texture`; the renderer adds the view-dependent parts
(fine detail, water reflections, haze).
"""
from __future__ import annotations

import functools

import cv2
import numpy as np

from ..groups import RUGD_CLASS_ID
from .noise import fractal_noise, tileable_noise

C = RUGD_CLASS_ID

# class -> (base colour, second colour mixed in by noise, large-scale variation, mid-scale variation)
GROUND_PALETTE: dict[int, tuple[tuple[float, float, float], tuple[float, float, float], float, float]] = {
    C["dirt"]: ((0.45, 0.33, 0.22), (0.36, 0.26, 0.17), 0.10, 0.12),
    C["sand"]: ((0.78, 0.71, 0.56), (0.70, 0.62, 0.47), 0.06, 0.05),
    C["grass"]: ((0.26, 0.42, 0.14), (0.45, 0.50, 0.20), 0.12, 0.18),
    C["gravel"]: ((0.56, 0.54, 0.50), (0.47, 0.45, 0.42), 0.05, 0.10),
    C["mulch"]: ((0.33, 0.20, 0.12), (0.24, 0.14, 0.09), 0.08, 0.16),
    C["rock-bed"]: ((0.52, 0.50, 0.46), (0.36, 0.34, 0.31), 0.08, 0.25),
    C["rock"]: ((0.55, 0.54, 0.51), (0.43, 0.42, 0.40), 0.08, 0.15),
    C["asphalt"]: ((0.23, 0.23, 0.24), (0.19, 0.19, 0.20), 0.04, 0.05),
    C["concrete"]: ((0.63, 0.61, 0.57), (0.56, 0.55, 0.52), 0.04, 0.04),
    C["water"]: ((0.10, 0.15, 0.16), (0.08, 0.12, 0.10), 0.05, 0.05),
}
DEFAULT_GROUND = ((0.45, 0.42, 0.38), (0.40, 0.37, 0.33), 0.08, 0.10)

# Fine (1 cm) detail amplitude per class, applied by the renderer near the camera.
DETAIL_AMPLITUDE = np.zeros(256, np.float32)
for _name, _amp in {
    "dirt": 0.18, "sand": 0.08, "grass": 0.38, "gravel": 0.42, "mulch": 0.32, "rock-bed": 0.22,
    "rock": 0.15, "asphalt": 0.12, "concrete": 0.05, "water": 0.0,
}.items():
    DETAIL_AMPLITUDE[C[_name]] = _amp

# obstacle class -> albedo; trees have a bark and a foliage colour
OBSTACLE_ALBEDO = {
    "bark": (0.30, 0.24, 0.18),
    "foliage": (0.16, 0.30, 0.10),
    "bush": (0.22, 0.36, 0.13),
    "pole": (0.46, 0.45, 0.43),
    "log": (0.38, 0.29, 0.19),
    "rock": (0.52, 0.51, 0.48),
}

# LiDAR reflectivity per class (0..1), scaled by the cosine of incidence.
REFLECTIVITY = np.full(256, 0.3, np.float32)
for _name, _r in {
    "dirt": 0.30, "sand": 0.45, "grass": 0.35, "gravel": 0.40, "mulch": 0.25, "rock-bed": 0.35,
    "rock": 0.40, "asphalt": 0.12, "concrete": 0.50, "water": 0.03, "tree": 0.45, "pole": 0.60,
    "log": 0.35, "bush": 0.40, "fence": 0.5,
}.items():
    REFLECTIVITY[C[_name]] = _r


def random_look(rng: np.random.Generator):
    """A seeded Look: sun, sky, haze, exposure and per-class tints."""
    from .world import Look

    elevation = rng.uniform(np.radians(25), np.radians(65))
    azimuth = rng.uniform(-np.pi, np.pi)
    sun = (np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth), np.sin(elevation))
    warmth = rng.uniform(-0.06, 0.08)
    sun_colour = (1.0 + warmth, 1.0, 1.0 - warmth)
    zenith = np.array([0.25, 0.45, 0.80]) * rng.uniform(0.85, 1.1)
    horizon = np.array([0.72, 0.80, 0.88]) * rng.uniform(0.9, 1.05)
    haze = horizon * rng.uniform(0.92, 1.02)
    tint = np.ones((256, 3))
    tint[:] = 1.0 + rng.uniform(-0.08, 0.08, (256, 3)) + rng.uniform(-0.08, 0.08, (256, 1))
    return Look(
        sun_direction=tuple(float(v) for v in sun),
        sun_colour=tuple(float(v) for v in sun_colour),
        ambient=float(rng.uniform(0.35, 0.5)),
        sky_horizon=tuple(float(v) for v in np.clip(horizon, 0, 1)),
        sky_zenith=tuple(float(v) for v in np.clip(zenith, 0, 1)),
        haze_colour=tuple(float(v) for v in np.clip(haze, 0, 1)),
        haze_distance=float(rng.uniform(90.0, 300.0)),
        cloud_cover=float(rng.uniform(0.1, 0.7)),
        exposure=float(rng.uniform(0.9, 1.1)),
        class_tint=tint,
    )


def _albedo(world, rng: np.random.Generator) -> np.ndarray:
    classes = world.class_map
    shape = classes.shape
    cells_per_m = 1.0 / world.resolution
    large = fractal_noise(rng, shape, 8.0 * cells_per_m, 3)
    mid = fractal_noise(rng, shape, 0.6 * cells_per_m, 3)
    mix = np.clip(0.5 + 0.5 * fractal_noise(rng, shape, 1.5 * cells_per_m, 4), 0.0, 1.0)
    base = np.zeros((256, 3), np.float32)
    other = np.zeros((256, 3), np.float32)
    large_amp = np.zeros(256, np.float32)
    mid_amp = np.zeros(256, np.float32)
    for cls in range(256):
        b, o, la, ma = GROUND_PALETTE.get(cls, DEFAULT_GROUND)
        base[cls], other[cls], large_amp[cls], mid_amp[cls] = b, o, la, ma
    tint = world.look.class_tint.astype(np.float32)
    base *= tint
    other *= tint
    m = mix[..., None]
    albedo = base[classes] * (1 - m) + other[classes] * m
    albedo *= (1.0 + large_amp[classes] * large + mid_amp[classes] * mid)[..., None]
    # Stones of rock-bed: dark gaps between bright blobs.
    stony = (classes == C["rock-bed"]) | (classes == C["rock"])
    if stony.any():
        stones = fractal_noise(rng, shape, 0.25 * cells_per_m, 2)
        albedo[stony] *= np.clip(0.75 + 0.35 * stones[stony], 0.45, 1.2)[:, None]
    if getattr(world, "ground_shade", None) is not None:
        albedo *= world.ground_shade[..., None]
    return albedo


def _shadow_mask(world) -> np.ndarray:
    """Soft obstacle shadows on the ground (1 = full shadow), drawn in cell coordinates."""
    rows, cols = world.shape
    mask = np.zeros((rows, cols), np.float32)
    sun = np.asarray(world.look.sun_direction)
    elevation = np.arcsin(sun[2])
    away = -sun[:2] / (np.linalg.norm(sun[:2]) + 1e-9)  # shadows fall away from the sun
    stretch = 1.0 / np.tan(elevation)
    angle = float(np.degrees(np.arctan2(away[1], away[0])))
    obs = world.obstacles
    scale = 1.0 / world.resolution
    x0, y0 = world.origin
    shift = 4  # sub-cell precision for cv2 drawing

    def pt(x, y):
        return (int(round((x - x0) * scale * 16 - 8)), int(round((y - y0) * scale * 16 - 8)))

    for i in range(len(obs)):
        kind = obs.kind_name(i)
        x, y, r, h = obs.x[i], obs.y[i], obs.radius[i], obs.height[i]
        if kind in ("tree", "pole"):
            top = (x + away[0] * h * stretch, y + away[1] * h * stretch)
            thickness = max(1, int(round(2 * r * scale)))
            cv2.line(mask, pt(x, y), pt(*top), 0.9, thickness, cv2.LINE_AA, shift)
            if kind == "tree" and obs.crown_radius[i] > 0:
                cr = obs.crown_radius[i]
                mid_h = 0.5 * (obs.crown_base[i] + h)
                centre = (x + away[0] * mid_h * stretch, y + away[1] * mid_h * stretch)
                half_len = 0.5 * (h - obs.crown_base[i]) * stretch + cr
                axes = (max(1, int(half_len * scale * 16)), max(1, int(cr * scale * 16)))
                cv2.ellipse(mask, pt(*centre), axes, angle, 0, 360, 0.85, -1, cv2.LINE_AA, shift)
        elif kind in ("rock", "bush"):
            centre = (x + away[0] * 0.5 * h * stretch, y + away[1] * 0.5 * h * stretch)
            axes = (max(1, int((r + 0.5 * h * stretch) * scale * 16)), max(1, int(r * scale * 16)))
            cv2.ellipse(mask, pt(*centre), axes, angle, 0, 360, 0.8, -1, cv2.LINE_AA, shift)
        elif kind == "log":
            u = np.array([np.cos(obs.yaw[i]), np.sin(obs.yaw[i])]) * obs.length[i] / 2
            off = away * h * stretch
            corners = np.array([[x, y] - u, [x, y] + u, [x, y] + u + off, [x, y] - u + off])
            poly = np.array([pt(*c) for c in corners], np.int32)
            cv2.fillConvexPoly(mask, poly, 0.85, cv2.LINE_AA, shift)
    return cv2.GaussianBlur(mask, (0, 0), 1.5)


def noise_seed(seed: int, stream: int, salt: int | None = None) -> list[int]:
    """The seed of one of a world's texture-noise streams. A salt (>= 1; SeedSequence treats a
    trailing 0 as absent) gives noise no unsalted world, whatever its seed, ever draws."""
    if salt is None:
        return [int(seed), stream]
    if int(salt) < 1:
        raise ValueError(f"texture salt must be >= 1, got {salt}")
    return [int(seed), stream, int(salt)]


def bake_ground_texture(world) -> np.ndarray:
    """uint8 (rows, cols, 3): albedo lit by the sun through the terrain normal, with shadows."""
    rng = np.random.default_rng(noise_seed(world.seed, 7001, getattr(world, "texture_salt", None)))
    albedo = _albedo(world, rng)
    gy, gx = np.gradient(world.height_map.astype(np.float32), world.resolution)
    normal = np.stack([-gx, -gy, np.ones_like(gx)], -1)
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    sun = np.asarray(world.look.sun_direction, np.float32)
    lambert = np.clip(normal @ sun, 0.0, 1.0)
    shadow = _shadow_mask(world)
    ambient = world.look.ambient
    # Flat, unshadowed ground comes out at brightness 1 whatever the sun elevation.
    light = (ambient + (1 - ambient) * lambert * (1 - shadow) / max(sun[2], 0.2))
    colour = albedo * light[..., None] * np.asarray(world.look.sun_colour, np.float32)
    colour *= world.look.exposure
    return np.clip(colour * 255.0 + 0.5, 0, 255).astype(np.uint8)


DETAIL_TEXELS_PER_M = 250  # the detail tile has 4 mm texels


@functools.lru_cache(maxsize=4)
def detail_tile(seed: int, size: int = 1024, salt: int | None = None) -> np.ndarray:
    """A periodic fine-detail luminance tile (std 1), 4 mm texels: grain about 1 cm and 4 cm."""
    rng = np.random.default_rng(noise_seed(seed, 7002, salt))
    fine = tileable_noise(rng, size, 3.0, 1.0)
    coarse = tileable_noise(rng, size, 10.0, 1.2)
    tile = 0.6 * fine + 0.8 * coarse
    return (tile / tile.std()).astype(np.float32)


@functools.lru_cache(maxsize=4)
def cloud_tile(seed: int, size: int = 256, salt: int | None = None) -> np.ndarray:
    """A periodic cloud-density tile in 0..1 (before the cover threshold)."""
    rng = np.random.default_rng(noise_seed(seed, 7003, salt))
    tile = tileable_noise(rng, size, 24.0, 1.1) + 0.35 * tileable_noise(rng, size, 6.0, 1.0)
    tile -= tile.min()
    return (tile / tile.max()).astype(np.float32)
