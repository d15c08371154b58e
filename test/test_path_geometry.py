"""Polyline length and arc length: oracles worked by hand, empty and one-point paths."""
import math

import numpy as np
import pytest

from ganav_core.geometry import arc_lengths, path_length


def test_path_length_of_hand_computed_polylines():
    assert path_length([[0, 0], [3, 4]]) == 5.0
    assert path_length([[0, 0], [3, 4], [3, 5], [0, 1]]) == 5.0 + 1.0 + 5.0
    assert path_length(np.array([[1.0, 1.0], [1.0, 1.0], [2.0, 1.0]])) == 1.0  # a repeated point adds nothing
    assert path_length([[0, 0, 0], [1, 2, 2]]) == 3.0  # any dimension: sqrt(1 + 4 + 4)
    square = [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]]
    assert path_length(square) == 4.0
    assert path_length([[0, 0], [1, 1]]) == pytest.approx(math.sqrt(2), abs=1e-15)


def test_path_length_of_empty_and_one_point_paths_is_zero():
    assert path_length([]) == 0.0
    assert path_length(np.zeros((0, 2))) == 0.0
    assert path_length([[2.0, -3.0]]) == 0.0
    assert isinstance(path_length([[0, 0], [3, 4]]), float)


def test_arc_lengths_run_from_zero_along_the_polyline():
    arc = arc_lengths([[0, 0], [3, 4], [3, 5], [0, 1]])
    assert arc.tolist() == [0.0, 5.0, 6.0, 11.0]
    assert arc_lengths(np.array([[1.0, 1.0], [1.0, 1.0], [2.0, 1.0]])).tolist() == [0.0, 0.0, 1.0]
    assert arc_lengths([[0, 0, 0], [1, 2, 2], [1, 2, 5]]).tolist() == [0.0, 3.0, 6.0]
    assert arc_lengths([[0, 0], [3, 4]]).dtype == np.float64


def test_arc_lengths_of_empty_and_one_point_paths():
    assert arc_lengths([]).shape == (0,)
    assert arc_lengths(np.zeros((0, 2))).shape == (0,)
    assert arc_lengths([[2.0, -3.0]]).tolist() == [0.0]


def test_the_last_arc_length_is_the_path_length():
    points = np.random.default_rng(0).normal(size=(200, 2))
    arc = arc_lengths(points)
    assert len(arc) == len(points) and np.all(np.diff(arc) > 0)
    assert arc[-1] == pytest.approx(path_length(points), rel=1e-12)  # a running sum against a pairwise one
