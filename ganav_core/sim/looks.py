"""Wide looks: a training set whose lighting, skies, haze, exposure and colours vary more than the
standard worlds' (`appearance.random_look`), and still stop short of the shifted held-out set's
ranges (`shift.py`), so that set keeps measuring looks no training frame has.

                 standard (random_look)         wide (this module)               shifted held-out
    sun          25-65 deg up, warmth -.06-.08  20-75 deg up, warmth -.09-.11    5-20 deg, warmth .12-.25
    ambient      0.35-0.5                       0.3-0.62                         overcast 0.7-0.9
    sky          one blue gradient x0.85-1.1    pale to saturated blue, hue      grey, white, sunset,
                                                +-0.06, brightness x0.8-1.15;    deep (saturated) blue
                                                a quarter dark: the standard
                                                blue x0.35-0.8, horizon x0.59-0.89
    clouds       10-70 %                        5-78 %                           80-100 % or none
    haze         90-300 m                       65-400 m                         15-60 m
    exposure     0.9-1.1                        0.83-1.2                         0.55-0.8, 1.25-1.6
    class tints  +-8 % channel, +-8 % class     +-12 % channel, +-6 % class      +-20-30 % channel

Only colours change: the world's geometry, labels and every pose stay those of the standard set of
the same seed (the wide draw has a stream of its own). Pure numpy.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from .world import World

LOOKS = ("standard", "wide")
# Written into a wide folder's recipe, so a folder made before a change of these looks is told apart
# (1: the first wide looks; 2: a quarter of the skies dark).
WIDE_LOOKS_VERSION = 2

# Zenith colours between which a wide sky's zenith is mixed: pale, the standard blue, saturated.
_PALE_ZENITH = np.array([0.50, 0.62, 0.84])
_STANDARD_ZENITH = np.array([0.25, 0.45, 0.80])
_SATURATED_ZENITH = np.array([0.14, 0.32, 0.74])
_STANDARD_HORIZON = np.array([0.72, 0.80, 0.88])


def _clipped(colour) -> tuple[float, float, float]:
    return tuple(float(v) for v in np.clip(colour, 0.0, 1.0))


def wide_look_changes(rng: np.random.Generator, sun_azimuth: float) -> dict:
    """The Look fields of one wide world, drawn from the ranges in the module docstring."""
    elevation = math.radians(rng.uniform(20.0, 75.0))
    sun = (math.cos(elevation) * math.cos(sun_azimuth), math.cos(elevation) * math.sin(sun_azimuth),
           math.sin(elevation))
    warmth = rng.uniform(-0.09, 0.11)
    mix = rng.uniform(-1.0, 1.0)  # -1 pale, 0 the standard blue, 1 saturated
    zenith = _STANDARD_ZENITH + (_PALE_ZENITH - _STANDARD_ZENITH) * max(-mix, 0.0) \
        + (_SATURATED_ZENITH - _STANDARD_ZENITH) * max(mix, 0.0)
    hue = rng.uniform(-0.06, 0.06, 3)
    zenith = (zenith + hue) * rng.uniform(0.8, 1.15)
    horizon = (_STANDARD_HORIZON + 0.5 * hue) * rng.uniform(0.85, 1.08)
    haze = horizon * rng.uniform(0.92, 1.02)  # distant ground fades into the horizon, as in training
    tint = 1.0 + rng.uniform(-0.12, 0.12, (256, 3)) + rng.uniform(-0.06, 0.06, (256, 1))
    ambient, haze_distance = float(rng.uniform(0.3, 0.62)), float(rng.uniform(65.0, 400.0))
    cloud_cover, exposure = float(rng.uniform(0.05, 0.78)), float(rng.uniform(0.83, 1.2))
    # A quarter of the skies are dark (a deep, polarised-looking blue over a ground exposed as usual):
    # without them the only dark blue in any training frame is water, and a real photo's dark sky is
    # called water. Drawn last, so the other worlds keep the looks they had before dark skies.
    if rng.uniform() < 0.25:
        darkness = rng.uniform(0.35, 0.8)
        # The standard blue darkened: a saturated one as dark would be the shifted set's deep blue.
        zenith = (_STANDARD_ZENITH + hue) * darkness
        horizon, haze = horizon * math.sqrt(darkness), haze * math.sqrt(darkness)
    return dict(sun_direction=sun, sun_colour=(1.0 + warmth, 1.0, 1.0 - warmth), ambient=ambient,
                sky_horizon=_clipped(horizon), sky_zenith=_clipped(zenith), haze_colour=_clipped(haze),
                haze_distance=haze_distance, cloud_cover=cloud_cover, exposure=exposure, class_tint=tint)


def widen(world: World, rng: np.random.Generator) -> World:
    """A copy of `world` with a wide look: the same grids, obstacles, route and texture noise.
    Obstacles take the change of their class's tint on top of their own tints."""
    sx, sy, _ = world.look.sun_direction
    changes = wide_look_changes(rng, math.atan2(sy, sx))
    ratio = changes["class_tint"] / world.look.class_tint
    obstacles = dataclasses.replace(world.obstacles, tint=world.obstacles.tint * ratio[world.obstacles.class_id])
    return dataclasses.replace(world, look=dataclasses.replace(world.look, **changes), obstacles=obstacles)
