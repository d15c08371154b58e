"""The oriented footprint check against OpenCV's convex polygon intersection (an independent oracle):
never a miss, false alarms only within the kernels' stated margin; the prefilter changes nothing."""
import math

import cv2
import numpy as np
import pytest

from ganav_core.grid import CostGrid
from ganav_core.planner import SearchConfig, prepare_grid
from ganav_core.planner.footprint import FootprintChecker, substeps
from ganav_core.robots import load_robot


def rectangle(x, y, yaw, hx, hy) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.asarray([[x + c * px - s * py, y + s * px + c * py]
                       for px, py in ((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy))], np.float32)


def polygon_gap(a: np.ndarray, b: np.ndarray) -> float:
    """Distance between two disjoint convex polygons (vertex to polygon, both ways)."""
    return max(max(cv2.pointPolygonTest(a.reshape(-1, 1, 2), (float(px), float(py)), True) for px, py in b),
               max(cv2.pointPolygonTest(b.reshape(-1, 1, 2), (float(px), float(py)), True) for px, py in a)) * -1.0


@pytest.mark.parametrize("robot, margin", [("jackal", 0.065), ("husky", 0.11)])
def test_never_misses_a_lethal_cell_and_errs_by_a_few_centimetres(robot, margin):
    profile = load_robot(robot)
    hx, hy, res = profile.footprint_half_x, profile.footprint_half_y, 0.1
    checker = FootprintChecker(hx, hy, res)
    rng = np.random.default_rng(3)
    hits = 0
    for _ in range(1500):
        lethal = np.zeros((40, 40), bool)
        r, c = (int(v) for v in rng.integers(8, 32, 2))
        lethal[r, c] = True
        x, y = rng.uniform(0.6, 3.4, 2)
        yaw = float(rng.uniform(-4.0, 4.0))
        got = bool(checker.collides(lethal, 0.0, 0.0, x, y, yaw)[()])
        foot = rectangle(x, y, yaw, hx, hy)
        cell = np.asarray([[c * res, r * res], [(c + 1) * res, r * res], [(c + 1) * res, (r + 1) * res],
                           [c * res, (r + 1) * res]], np.float32)
        area, _ = cv2.intersectConvexConvex(foot, cell)
        if area > 1e-9:
            hits += 1
            assert got, f"missed a lethal cell under the footprint at ({x:.3f}, {y:.3f}, {yaw:.3f})"
        elif got:
            assert polygon_gap(foot, cell) <= margin
    assert hits > 50


def test_prefilter_and_full_check_agree_on_a_cluttered_grid():
    profile = load_robot("husky")
    rng = np.random.default_rng(0)
    data = np.where(rng.random((80, 80)) < 0.02, 100, 0).astype(np.int8)
    pgrid = prepare_grid(CostGrid(data, 0.1, -4.0, -4.0), SearchConfig(), profile)
    x, y, yaw = rng.uniform(-4.5, 4.5, 4000), rng.uniform(-4.5, 4.5, 4000), rng.uniform(-3.2, 3.2, 4000)
    full = pgrid.footprint.collides(pgrid.lethal, -4.0, -4.0, x, y, yaw)
    filtered = pgrid.collides(x, y, yaw)
    # The prefilter drops only poses too far from every lethal cell to touch one (the kernels' own
    # conservative margin may flag some of those).
    assert not (filtered & ~full).any()
    row, col, _ = pgrid.lookup(x, y)
    far = pgrid.clearance[row, col] > pgrid.footprint.circumscribed + math.sqrt(2) * 0.1
    assert np.array_equal(filtered, full & ~far)
    assert 0 < filtered.sum() < filtered.size


def test_cells_under_is_the_check_of_each_cell_alone():
    profile = load_robot("jackal")
    data = np.zeros((30, 30), np.int8)
    data[10:20, 14] = 100
    data[12, 8:20] = 100
    pgrid = prepare_grid(CostGrid(data, 0.1, 0.0, 0.0), SearchConfig(), profile)
    pose = (1.45, 1.3, 0.7)
    under = pgrid.cells_under(*pose)
    for r, c in np.argwhere(pgrid.lethal):
        alone = np.zeros_like(pgrid.lethal)
        alone[r, c] = True
        assert under[r, c] == pgrid.footprint.collides(alone, 0.0, 0.0, *pose)[()]
    assert under.any()


def test_substeps_keep_every_footprint_point_within_half_a_cell():
    # 0.65 m/s and 1 rad/s for 0.1 s move the Jackal's corner 0.065 + 0.033 m: two checks per step.
    assert substeps(0.65, 1.0, 0.1, math.hypot(0.254, 0.2159), 0.1) == 2
    assert substeps(0.0, 0.0, 0.1, 0.3, 0.1) == 1
    assert substeps(1.0, 0.6, 0.1, 0.711, 0.05) == 6
