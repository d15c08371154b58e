"""Navigation figures of a driven trajectory in a synthetic world (REFERENCE.md section 4 definitions)."""
from __future__ import annotations

import numpy as np

from ..groups import RUGD_6_GROUPS
from .world import World

_GROUP_OF_CLASS = np.full(256, 255, np.uint8)
_GROUP_OF_CLASS[: len(RUGD_6_GROUPS)] = RUGD_6_GROUPS
NAVIGABLE_GROUP_ORDER = (1, 2, 3)  # smooth, rough, bumpy: best first


def most_navigable_classes(world: World, min_share: float = 0.1) -> np.ndarray:
    """RUGD class ids of the most navigable surface the world offers: the surface of its designed
    route (walkway concrete, trail or road dirt), or, without one (off-road), the best ground group
    present."""
    if len(world.route):
        classes = world.class_at(world.route[:, 0], world.route[:, 1]).astype(np.int64)
        counts = np.bincount(classes, minlength=256)
        return np.flatnonzero(counts >= min_share * len(classes)).astype(np.uint8)
    present = np.unique(world.class_map)
    for group in NAVIGABLE_GROUP_ORDER:
        chosen = present[_GROUP_OF_CLASS[present] == group]
        if len(chosen):
            return chosen.astype(np.uint8)
    return np.zeros(0, np.uint8)


def path_length(xy: np.ndarray) -> float:
    xy = np.asarray(xy, float).reshape(-1, 2)
    return float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum()) if len(xy) > 1 else 0.0


def trajectory_selection(world: World, xy: np.ndarray, classes: np.ndarray | None = None) -> float:
    """Share (0..1) of the driven length on the most navigable surface (segment midpoints)."""
    xy = np.asarray(xy, float).reshape(-1, 2)
    if len(xy) < 2:
        return float("nan")
    classes = most_navigable_classes(world) if classes is None else classes
    seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    if seg.sum() == 0:
        return float("nan")
    mid = 0.5 * (xy[1:] + xy[:-1])
    on = np.isin(world.class_at(mid[:, 0], mid[:, 1]), classes)
    return float((seg * on).sum() / seg.sum())
