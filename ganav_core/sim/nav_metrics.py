"""Navigation figures of a driven trajectory in a synthetic world (the GA-Nav paper's definitions)."""
from __future__ import annotations

import numpy as np

from ..geometry import arc_lengths
from ..geometry import path_length as path_length  # a trajectory's driven length, for the demo and tests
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


def same_group_classes(classes: np.ndarray, class_groups: np.ndarray) -> np.ndarray:
    """RUGD class ids in the terrain group(s) of `classes` under `class_groups` (a 256-entry table
    RUGD class id -> group id, 255 ignored): the walkway's concrete brings every surface its grouping
    ranks with it (asphalt in GA-Nav's `smooth`), so a road as smooth as the walkway counts."""
    table = np.asarray(class_groups).reshape(-1)[:256]
    groups = np.setdiff1d(table[np.asarray(classes, np.int64)], [255])
    return np.flatnonzero(np.isin(table, groups)).astype(np.uint8)


def off_surface_classes(world: World, xy: np.ndarray, classes: np.ndarray | None = None) -> dict[str, float]:
    """Where the driven length off the most navigable surface went: RUGD class name -> share (0..1) of
    the whole driven length (segment midpoints), largest first. With `trajectory_selection` the shares
    add up to 1: they tell an equally smooth road taken instead of the walkway from grass cut across."""
    from ..groups import RUGD_CLASSES

    xy = np.asarray(xy, float).reshape(-1, 2)
    if len(xy) < 2:
        return {}
    classes = most_navigable_classes(world) if classes is None else classes
    seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    total = seg.sum()
    if total == 0:
        return {}
    mid = 0.5 * (xy[1:] + xy[:-1])
    at = world.class_at(mid[:, 0], mid[:, 1]).astype(np.int64)
    off = ~np.isin(at, classes)
    lengths = np.bincount(at[off], weights=seg[off], minlength=256)
    order = np.argsort(-lengths)
    names = {c.id: c.name for c in RUGD_CLASSES}
    return {names.get(int(c), "outside" if c == 255 else str(int(c))): float(lengths[c] / total)
            for c in order if lengths[c] > 0}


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


def trajectory_roughness(xyz: np.ndarray, spacing: float = 0.1) -> float:
    """Cumulative vertical motion gradient per metre driven: the base height z resampled every
    `spacing` metres of driven length, its gradient dz/ds per step, and the summed absolute change
    of that gradient divided by the length (1/m). A constant slope scores 0 (a hill is not rough);
    every bump, step or hollow under the robot adds to it."""
    xyz = np.asarray(xyz, float).reshape(-1, 3)
    if len(xyz) < 2:
        return float("nan")
    arc = arc_lengths(xyz[:, :2])
    if arc[-1] < 2 * spacing:
        return float("nan")
    moved = np.concatenate([[True], np.diff(arc) > 1e-9])  # standing still adds no samples
    s = np.arange(0.0, arc[-1] + 1e-9, spacing)
    z = np.interp(s, arc[moved], xyz[moved, 2])
    gradient = np.diff(z) / spacing
    return float(np.abs(np.diff(gradient)).sum() / arc[-1])


def false_forbidden_regions(predicted: np.ndarray, truth: np.ndarray, forbidden: int, min_pixels: int = 25,
                            void: int = 255) -> int:
    """Connected regions (8-connected) of predicted `forbidden` pixels that touch no true forbidden
    pixel and cover at least `min_pixels` pixels of known ground truth (void pixels do not count)."""
    import cv2

    predicted, truth = np.asarray(predicted), np.asarray(truth)
    if predicted.shape != truth.shape:
        raise ValueError(f"prediction {predicted.shape} and truth {truth.shape} differ in shape")
    mask = (predicted == forbidden).astype(np.uint8)
    if not mask.any():
        return 0
    count, labels = cv2.connectedComponents(mask, connectivity=8)
    known = np.bincount(labels[truth != void], minlength=count)
    touching = np.bincount(labels[truth == forbidden], minlength=count)
    false = (known >= min_pixels) & (touching == 0)
    false[0] = False  # label 0 is everything not predicted forbidden
    return int(np.count_nonzero(false))


def forbidden_false_positive_rate(false_regions_per_frame) -> float:
    """Share (0..1) of frames containing at least one false forbidden region."""
    counts = np.asarray(false_regions_per_frame).reshape(-1)
    return float(np.mean(counts > 0)) if counts.size else float("nan")
