"""Hand-built worlds for the simulator oracle tests (flat ground, ramps, one tree); no tests here."""
from __future__ import annotations

import numpy as np

from ganav_core.groups import RUGD_CLASS_ID
from ganav_core.sim.appearance import random_look
from ganav_core.sim.transforms import Pose2D
from ganav_core.sim.world import KIND_ID, Obstacles, World

C = RUGD_CLASS_ID
SIZE = 60.0
RES = 0.05
CHECKER_CLASSES = np.array([C["grass"], C["concrete"], C["gravel"], C["dirt"], C["asphalt"], C["mulch"]], np.uint8)


def checker_classes(n: int, cell_m: float) -> np.ndarray:
    """Class map of 1-cell_m squares cycling through six ground classes."""
    idx = (np.arange(n) * RES // cell_m).astype(int)
    return CHECKER_CLASSES[(idx[:, None] * 2 + idx[None, :] * 3) % len(CHECKER_CLASSES)]


def make_test_world(classes=None, heights=None, obstacles=(), water_level=None) -> World:
    n = int(SIZE / RES)
    classes = checker_classes(n, 1.0) if classes is None else classes
    heights = np.zeros((n, n), np.float32) if heights is None else heights
    return World(
        scenario="test", seed=0, resolution=RES, origin=(0.0, 0.0), class_map=classes, height_map=heights,
        obstacles=Obstacles.from_rows(list(obstacles)), start=Pose2D(5.0, 30.0, 0.0), goal=Pose2D(55.0, 30.0, 0.0),
        look=random_look(np.random.default_rng(0)), water_level=water_level,
    )


def tree(x: float, y: float, radius: float, height: float = 9.0, crown_radius: float = 0.0, crown_base: float = 6.0):
    return dict(kind=KIND_ID["tree"], class_id=C["tree"], x=x, y=y, z=0.0, radius=radius, height=height,
                crown_radius=crown_radius, crown_base=crown_base)


def pole(x: float, y: float, radius: float, height: float = 4.0):
    return dict(kind=KIND_ID["pole"], class_id=C["pole"], x=x, y=y, z=0.0, radius=radius, height=height)


def cell_centres(n: int) -> np.ndarray:
    return ((np.arange(n) + 0.5) * RES).astype(np.float32)
