"""A distribution-shifted held-out set: looks and camera effects that training never shows.

Training worlds draw their look from `appearance.random_look` (sun 25-65 deg up, a blue sky
gradient with 10-70 % cloud cover, haze at 90-300 m, exposure 0.9-1.1, class tints within
+-8 % per channel plus +-8 % per class) and the renderer adds no sensor effects. A shift kind
replaces one part of that with values outside those ranges:

    lighting  low sun (5-20 deg up, warm light) or overcast (ambient 0.7-0.9, cool light)
    sky       overcast grey, white haze, sunset or deep-blue skies; cloud cover 0.8-1.0 or none
    haze      haze distance 15-60 m
    exposure  0.55-0.8 or 1.25-1.6
    texture   class tints +-20-30 % per channel, and texture noise no training world has
    blur      motion blur, a 5-15 px line at a random angle (per frame)
    noise     Gaussian sensor noise, sigma 4-10 of 255, per-channel gain 0.95-1.05 (per frame)

Only colours change: geometry, poses and labels stay those of the unshifted world.
Pure numpy/OpenCV.
"""
from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np

from ..errors import GanavError
from .world import Look, World

SHIFT_KINDS = ("lighting", "sky", "haze", "exposure", "noise", "blur", "texture")
LOOK_KINDS = frozenset({"lighting", "sky", "haze", "exposure", "texture"})
IMAGE_KINDS = frozenset({"noise", "blur"})

# Sky styles of the `sky` kind; none of them is a blue gradient of the training kind.
SKY_STYLES = ("overcast", "white_haze", "sunset", "deep_blue")


def shift_kinds(kinds) -> tuple[str, ...]:
    """The shift kinds in SHIFT_KINDS order, each once; GanavError naming an unknown one."""
    if kinds is None:
        return ()
    if isinstance(kinds, str):
        kinds = (kinds,)
    kinds = tuple(kinds)
    for kind in kinds:
        if kind not in SHIFT_KINDS:
            raise GanavError(f"unknown shift kind {kind!r}; choose from {', '.join(SHIFT_KINDS)}")
    return tuple(kind for kind in SHIFT_KINDS if kind in kinds)


def _sun(elevation: float, azimuth: float) -> tuple[float, float, float]:
    return (math.cos(elevation) * math.cos(azimuth), math.cos(elevation) * math.sin(azimuth), math.sin(elevation))


def _warm(warmth: float) -> tuple[float, float, float]:
    return (1.0 + warmth, 1.0, 1.0 - warmth)


def _lighting(rng: np.random.Generator, look: Look) -> dict:
    """Low warm sun from the world's own azimuth, or a cool overcast light (training's sun colour
    spans warmth -0.06..0.08)."""
    sx, sy, _ = look.sun_direction
    azimuth = math.atan2(sy, sx)
    if rng.uniform() < 0.5:
        elevation = math.radians(rng.uniform(5.0, 20.0))
        return dict(sun_direction=_sun(elevation, azimuth), sun_colour=_warm(rng.uniform(0.12, 0.25)))
    # Overcast: the ambient term carries most of the light, so shading and shadows fade.
    return dict(ambient=float(rng.uniform(0.7, 0.9)), sun_colour=_warm(-rng.uniform(0.10, 0.20)))


def _sky(rng: np.random.Generator) -> dict:
    style = SKY_STYLES[int(rng.integers(0, len(SKY_STYLES)))]
    if style == "overcast":
        grey = rng.uniform(0.62, 0.78)
        horizon = np.array([grey, grey, grey * 1.02])
        zenith = horizon * rng.uniform(0.75, 0.9)
    elif style == "white_haze":
        horizon = np.array([1.0, 1.0, 1.01]) * rng.uniform(0.9, 0.97)
        zenith = np.array([0.78, 0.83, 0.90]) * rng.uniform(0.95, 1.05)
    elif style == "sunset":
        # orange (little blue) to pink (more blue) at the horizon, dusky violet above
        horizon = np.array([rng.uniform(0.9, 1.0), rng.uniform(0.45, 0.65), rng.uniform(0.3, 0.55)])
        zenith = np.array([rng.uniform(0.3, 0.45), rng.uniform(0.2, 0.3), rng.uniform(0.45, 0.6)])
    else:  # deep_blue
        horizon = np.array([0.40, 0.55, 0.82]) * rng.uniform(0.9, 1.1)
        zenith = np.array([0.05, 0.12, 0.42]) * rng.uniform(0.8, 1.2)
    heavy = style == "overcast" or rng.uniform() < 0.5
    cover = rng.uniform(0.8, 1.0) if heavy else 0.0
    # Distant ground fades into the horizon colour, as in training (haze = horizon * 0.92-1.02).
    haze = horizon * rng.uniform(0.92, 1.02)

    def colour(c):
        return tuple(float(v) for v in np.clip(c, 0.0, 1.0))

    return dict(sky_horizon=colour(horizon), sky_zenith=colour(zenith), haze_colour=colour(haze),
                cloud_cover=float(cover))


def _exposure(rng: np.random.Generator) -> dict:
    low = rng.uniform() < 0.5
    return dict(exposure=float(rng.uniform(0.55, 0.8) if low else rng.uniform(1.25, 1.6)))


def _texture_tint(rng: np.random.Generator) -> dict:
    """Each class and channel 20-30 % off, up or down: beyond training's largest +-16 %."""
    size = rng.uniform(0.20, 0.30, (256, 3))
    sign = np.where(rng.uniform(size=(256, 3)) < 0.5, -1.0, 1.0)
    return dict(class_tint=1.0 + sign * size)


@dataclasses.dataclass(frozen=True)
class Corruption:
    """One frame's camera effects; 0 turns one off."""

    blur_length: int = 0  # motion blur line, pixels
    blur_angle_deg: float = 0.0
    noise_sigma: float = 0.0  # Gaussian sensor noise, on 0..255
    channel_gain: tuple[float, float, float] = (1.0, 1.0, 1.0)


def motion_kernel(length: int, angle_deg: float) -> np.ndarray:
    """A normalised float32 line kernel: a segment `length` px long through the centre of an odd
    square, each pixel weighted by how much of the segment crosses it (dense samples, nearest pixel)."""
    size = length | 1
    centre = (size - 1) / 2.0
    steps = 32 * length
    along = (np.arange(steps) + 0.5) * (length / steps) - length / 2.0
    angle = math.radians(angle_deg)
    cols = np.rint(centre + along * math.cos(angle)).astype(np.int64)
    rows = np.rint(centre + along * math.sin(angle)).astype(np.int64)
    kernel = np.bincount(rows * size + cols, minlength=size * size).astype(np.float32).reshape(size, size)
    return kernel / kernel.sum()


def motion_blur(rgb: np.ndarray, length: int, angle_deg: float) -> np.ndarray:
    return cv2.filter2D(rgb, -1, motion_kernel(length, angle_deg), borderType=cv2.BORDER_REFLECT_101)


def sensor_noise(rgb: np.ndarray, sigma: float, gain, rng: np.random.Generator) -> np.ndarray:
    """rgb * per-channel gain + N(0, sigma), rounded and clipped to uint8."""
    noisy = rgb.astype(np.float32) * np.asarray(gain, np.float32)
    noisy += rng.standard_normal(rgb.shape, dtype=np.float32) * np.float32(sigma)
    return np.clip(np.rint(noisy), 0, 255).astype(np.uint8)


class Shift:
    """The shift of one world: its look, texture salt and each frame's camera effects.

    Every kind draws from its own stream, split off `rng` in SHIFT_KINDS order whatever the
    kinds chosen, so one kind's values are the same alone or with others.
    """

    def __init__(self, kinds, rng: np.random.Generator):
        self.kinds = shift_kinds(kinds)
        seeds = rng.integers(0, 2**63, len(SHIFT_KINDS), dtype=np.uint64)
        self._rng = {kind: np.random.default_rng(int(s)) for kind, s in zip(SHIFT_KINDS, seeds)}

    def look(self, base: Look) -> Look:
        """`base` with the chosen kinds' fields redrawn outside the training ranges (draws anew each call)."""
        changes: dict = {}
        if "lighting" in self.kinds:
            changes.update(_lighting(self._rng["lighting"], base))
        if "sky" in self.kinds:
            changes.update(_sky(self._rng["sky"]))
        if "haze" in self.kinds:
            changes.update(haze_distance=float(self._rng["haze"].uniform(15.0, 60.0)))
        if "exposure" in self.kinds:
            changes.update(_exposure(self._rng["exposure"]))
        if "texture" in self.kinds:
            changes.update(_texture_tint(self._rng["texture"]))
        return dataclasses.replace(base, **changes)

    def world(self, world: World) -> World:
        """A copy of `world` with the shifted look: the same grids, obstacles and route."""
        if not LOOK_KINDS & set(self.kinds):
            return world
        look = self.look(world.look)
        obstacles, salt = world.obstacles, world.texture_salt
        if "texture" in self.kinds:
            # Obstacles take their class's tint too (their own training tints stay under it).
            obstacles = dataclasses.replace(obstacles, tint=obstacles.tint * look.class_tint[obstacles.class_id])
            salt = int(self._rng["texture"].integers(1, 2**31))
        return dataclasses.replace(world, look=look, obstacles=obstacles, texture_salt=salt)

    def corruption(self) -> Corruption:
        """The next frame's camera effects (each drawn from its kind's stream)."""
        blur, noise = {}, {}
        if "blur" in self.kinds:
            rng = self._rng["blur"]
            blur = dict(blur_length=int(rng.integers(5, 16)), blur_angle_deg=float(rng.uniform(0.0, 180.0)))
        if "noise" in self.kinds:
            rng = self._rng["noise"]
            noise = dict(noise_sigma=float(rng.uniform(4.0, 10.0)),
                         channel_gain=tuple(float(g) for g in rng.uniform(0.95, 1.05, 3)))
        return Corruption(**blur, **noise)

    def image(self, rgb: np.ndarray, corruption: Corruption | None = None) -> np.ndarray:
        """A rendered frame through the chosen camera effects: blur (optics) before noise (sensor)."""
        if not IMAGE_KINDS & set(self.kinds):
            return rgb
        corruption = self.corruption() if corruption is None else corruption
        if corruption.blur_length:
            rgb = motion_blur(rgb, corruption.blur_length, corruption.blur_angle_deg)
        if corruption.noise_sigma:
            rgb = sensor_noise(rgb, corruption.noise_sigma, corruption.channel_gain, self._rng["noise"])
        return rgb


def shifted_look(rng: np.random.Generator, kinds, base: Look | None = None) -> Look:
    """A Look with the chosen kinds outside the training ranges; the other fields are `base`'s,
    or drawn by `random_look(rng)` when there is no base."""
    from .appearance import random_look

    if base is None:
        base = random_look(rng)
    return Shift(kinds, rng).look(base)
