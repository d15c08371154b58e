"""Trajectory figures by hand on real synthetic worlds."""
import numpy as np

from ganav_core.groups import RUGD_CLASS_ID
from ganav_core.sim.nav_metrics import (
    most_navigable_classes,
    off_surface_classes,
    path_length,
    same_group_classes,
    trajectory_selection,
)
from ganav_core.sim.scenarios import make_world


def test_route_surfaces_and_selection():
    walkway = make_world("walkway", 1)
    assert RUGD_CLASS_ID["concrete"] in most_navigable_classes(walkway)
    assert trajectory_selection(walkway, walkway.route) > 0.95  # the designed route is on the walkway
    off_road = make_world("off_road", 1)
    chosen = most_navigable_classes(off_road)
    assert RUGD_CLASS_ID["concrete"] not in chosen and RUGD_CLASS_ID["grass"] in chosen


def test_selection_weights_by_length():
    class Strip:  # asphalt (9) for x < 0, grass (2) elsewhere
        @staticmethod
        def class_at(x, y):
            return np.where(np.asarray(x) < 0, 9, 2)

    xy = np.array([[-2.0, 0.0], [-1.0, 0.0], [1.0, 0.0], [4.0, 0.0]])  # 1 m on, then 2 m and 3 m off
    assert trajectory_selection(Strip(), xy, np.array([9])) == 1.0 / 6.0
    assert path_length([[0, 0], [3, 4], [3, 5]]) == 6.0


class Bands:  # concrete (22) for x < 0, asphalt (9) for 0 <= x < 2, grass (2) beyond
    @staticmethod
    def class_at(x, y):
        x = np.asarray(x)
        return np.where(x < 0, 22, np.where(x < 2, 9, 2))


BANDS_TRACK = np.array([[-3.0, 0.0], [-1.0, 0.0], [1.0, 0.0], [5.0, 0.0]])  # 2 m concrete, 2 m asphalt, 4 m grass


def test_off_surface_length_is_split_by_class_and_adds_up_with_selection():
    xy = BANDS_TRACK
    off = off_surface_classes(Bands(), xy, np.array([22]))
    assert off == {"grass": 4.0 / 8.0, "asphalt": 2.0 / 8.0}
    assert list(off) == ["grass", "asphalt"]  # largest first
    assert trajectory_selection(Bands(), xy, np.array([22])) + sum(off.values()) == 1.0
    assert off_surface_classes(Bands(), xy[:1], np.array([22])) == {}


def test_group_share_counts_a_road_grouped_with_the_walkway():
    table = np.full(256, 255, np.uint8)
    table[[22, 9]] = 1  # concrete and asphalt smooth
    table[2] = 2  # grass rough
    table[7] = 1  # another smooth class (not on the route) comes with the group
    assert same_group_classes(np.array([22]), table).tolist() == [7, 9, 22]
    xy = BANDS_TRACK
    assert trajectory_selection(Bands(), xy, same_group_classes(np.array([22]), table)) == 4.0 / 8.0
    table[9] = 2  # a grouping that ranks asphalt with grass leaves the road off
    assert trajectory_selection(Bands(), xy, same_group_classes(np.array([22]), table)) == 2.0 / 8.0
    table[22] = 255  # an ignored surface brings no group
    assert same_group_classes(np.array([22]), table).size == 0
