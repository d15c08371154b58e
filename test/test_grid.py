"""CostGrid cell <-> world arithmetic by hand."""
import numpy as np

from ganav_core.grid import CostGrid


def test_cells_and_world_points_round_trip():
    grid = CostGrid(np.zeros((4, 6), np.int8), 0.5, origin_x=-1.0, origin_y=2.0)
    row, col = grid.world_to_cell([-1.0, -0.76, 1.99], [2.0, 2.49, 3.99])
    assert row.tolist() == [0, 0, 3] and col.tolist() == [0, 0, 5]
    x, y = grid.cell_to_world(3, 5)
    assert (x, y) == (1.75, 3.75)
    assert grid.inside([0, 3, 4, -1], [5, 0, 0, 0]).tolist() == [True, True, False, False]
