"""The failure watch's measurements on hand-built grids: the ever-lethal world grid a moving window
fills, the directions round the robot that hold lethal cells, and whether the robot's cell still
reaches the goal through non-lethal cells (against scipy's labelling)."""
import numpy as np
import pytest
from scipy import ndimage

from ganav_core.grid import CostGrid
from ganav_core.nav_bench.config import TrialConfig
from ganav_core.nav_bench.failure_watch import FailureWatch, lethal_sectors, open_without_inflation
from ganav_core.planner import load_planner_config
from ganav_core.planner.costs import prepare_grid
from ganav_core.robots import load_robot

RES = 0.1
SEARCH = load_planner_config("jackal").search


class _World:
    """The one attribute FailureWatch reads of a world outside a failure: its extent."""

    extent = (-5.0, 15.0, -5.0, 15.0)  # x0, x1, y0, y1


def _planning_grid(data: np.ndarray, origin=(0.0, 0.0)):
    return prepare_grid(CostGrid(data.astype(np.int8), RES, *origin), SEARCH, load_robot("jackal"))


def test_the_ever_lethal_grid_keeps_what_a_moving_window_once_marked():
    watch = FailureWatch(_World(), RES, SEARCH, TrialConfig())
    first = np.zeros((40, 40), np.int8)
    first[10, 20] = 100  # world cell centre (2.05, 1.05)
    watch.handed(CostGrid(first, RES, 0.0, 0.0))
    watch.handed(CostGrid(np.zeros((40, 40), np.int8), RES, 5.0, 0.0))  # the window moved on, nothing lethal
    assert watch.ever_at(2.05, 1.05)
    assert not watch.ever_at(2.15, 1.05).any() and not watch.ever_at(6.0, 1.0).any()
    # A window hanging over the world's corner is clipped; its inside part counts.
    corner = np.zeros((40, 40), np.int8)
    corner[0, 0] = 100  # (-7.95, -7.95): outside the world
    corner[35, 35] = 100  # (-4.45, -4.45): inside
    watch.handed(CostGrid(corner, RES, -8.0, -8.0))
    assert watch.ever_at(np.array([-4.45, -7.95, 20.0]), np.array([-4.45, -7.95, 0.0])).tolist() == [True, False, False]
    # Unknown (-1) is lethal only when the search prices it so.
    unknown = np.full((10, 10), -1, np.int8)
    watch.handed(CostGrid(unknown, RES, 10.0, 10.0))
    assert bool(watch.ever_at(10.55, 10.55)) == (SEARCH.unknown_cost >= SEARCH.lethal_cost)


def test_lethal_sectors_counts_the_directions_that_hold_lethal_cells_within_reach():
    data = np.zeros((41, 41), np.int8)
    cx = cy = 20.5 * RES  # the centre of cell (20, 20); sectors are 45 degrees wide from -180
    data[21, 25] = 100  # 0.51 m at 11 degrees
    data[25, 19] = 100  # 0.51 m at 101 degrees
    data[27, 26] = 100  # 0.92 m at 49 degrees
    data[19, 5] = 100  # 1.50 m at -176 degrees
    data[20, 26] = 100  # 0.6 m at 0 degrees: the 11-degree cell's sector
    pgrid = _planning_grid(data)
    assert lethal_sectors(pgrid, cx, cy, 0.4) == 0
    assert lethal_sectors(pgrid, cx, cy, 0.55) == 2
    assert lethal_sectors(pgrid, cx, cy, 1.0) == 3
    assert lethal_sectors(pgrid, cx, cy, 2.0) == 4
    assert lethal_sectors(pgrid, -1.0, cy, 5.0) == 0  # the robot outside the window: no sectors


@pytest.mark.parametrize("seed", range(6))
def test_open_without_inflation_agrees_with_scipy_8_connected_labelling(seed):
    rng = np.random.default_rng(seed)
    data = np.where(rng.random((30, 40)) < 0.4, 100, 0).astype(np.int8)
    start, goal = (5, 5), (24, 33)  # (row, col)
    data[start] = data[goal] = 0
    pgrid = _planning_grid(data)
    labels, _ = ndimage.label(data < SEARCH.lethal_cost, structure=np.ones((3, 3)))

    def centre(cell):
        return ((cell[1] + 0.5) * RES, (cell[0] + 0.5) * RES)

    assert open_without_inflation(pgrid, centre(start), centre(goal)) == (labels[start] == labels[goal])
    # A goal beyond the window: open when the robot's component reaches the window's edge.
    edge = np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]])
    assert open_without_inflation(pgrid, centre(start), (100.0, 100.0)) == bool(np.any(edge == labels[start]))


def test_open_without_inflation_is_false_from_a_lethal_or_outside_cell():
    data = np.zeros((20, 20), np.int8)
    data[3, 3] = 100
    pgrid = _planning_grid(data)
    assert not open_without_inflation(pgrid, (0.35, 0.35), (1.55, 1.55))
    assert not open_without_inflation(pgrid, (-1.0, 0.5), (1.55, 1.55))
    assert open_without_inflation(pgrid, (0.55, 0.35), (1.55, 1.55))
