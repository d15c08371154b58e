"""Obstacle memory: a low obstacle that drops below the LiDAR's lowest beam as the robot closes in
stays in the map past the decay time; what is far and unseen still decays; clearing round the
robot keeps the near cells. Scenes from the analytic ray caster of test_costmap_elevation."""
import math

import numpy as np
import pytest
from test_costmap_elevation import cast, footprint_cells

from ganav_core.costmap import Costmap, CostmapConfig
from ganav_core.costmap.rolling import keep_radius, lidar_blind_radius
from ganav_core.geometry import base_from_lidar, planar_pose_matrix
from ganav_core.robots import load_robot

S = 1_000_000_000

JACKAL = load_robot("jackal")
LOW_BOX = (3.0, 3.3, -0.15, 0.15, 0.15)  # 0.15 m tall: below the lowest beam within 1.49 m
BEHIND = (-4.3, -4.0, -0.15, 0.15, 0.3)  # seen from the start, beyond the scanner's range later


def drive_up(config: CostmapConfig) -> Costmap:
    """Approach from x = 0 to 1.5 in 1.5 s (the low box comes into full view, the box behind is
    seen), then stand at x = 2.3 for 13.5 s: the low box's front is 0.45 m from the bumper and
    below every beam; the box behind is 6.3 m away, out of the 3.5 m range."""
    costmap = Costmap(config, robot=JACKAL)
    stamp = 1_000_000_000
    for t in np.arange(0.0, 15.0, 0.1):
        x = t if t < 1.55 else 2.3
        odom_T_base = planar_pose_matrix(x, 0.0, 0.0)
        points = cast(odom_T_base @ base_from_lidar(JACKAL.lidar_mount), boxes=[LOW_BOX, BEHIND], max_range=3.5)
        costmap.update_scan(points, stamp + int(round(t * 1e9)), odom_T_base)
    return costmap


def test_the_lowest_beam_meets_the_ground_where_the_mount_says():
    # 0.55 m up, lowest beam 15 degrees down: tan(15) = 0.55 / r.
    assert lidar_blind_radius(JACKAL) == pytest.approx(0.55 / math.tan(math.radians(15.0)), rel=1e-6)
    assert keep_radius(CostmapConfig(), JACKAL) == pytest.approx(lidar_blind_radius(JACKAL)
                                                                 + JACKAL.circumscribed_radius)
    assert keep_radius(CostmapConfig(decay_keep_radius=0.7), JACKAL) == 0.7


def test_an_obstacle_that_leaves_the_lidars_view_stays_in_the_map():
    costmap = drive_up(CostmapConfig(decay_time=10.0))
    lethal = costmap.layer("elevation") == 100
    box = footprint_cells(costmap, *LOW_BOX[:4])
    behind = footprint_cells(costmap, *BEHIND[:4])
    assert lethal[box].all()  # last measured over 10 s ago, 0.7 m from the robot: kept
    assert not lethal[behind].any() and (costmap.layer("elevation")[behind] == -1).all()  # 6.3 m away: decayed
    assert np.isfinite(costmap.age("elevation")[box]).all() and costmap.age("elevation")[box].min() > 10.5


def test_without_the_keep_radius_the_low_obstacle_is_forgotten():
    costmap = drive_up(CostmapConfig(decay_time=10.0, decay_keep_radius=0.0))
    box = footprint_cells(costmap, *LOW_BOX[:4])
    assert not (costmap.layer("elevation")[box] == 100).any()


def test_clearing_outside_a_radius_keeps_the_cells_round_the_robot():
    costmap = Costmap(CostmapConfig(decay_time=0.0), robot=JACKAL)
    stamp = 1_000_000_000
    for i, x in enumerate(np.arange(0.0, 1.6, 0.1)):
        odom_T_base = planar_pose_matrix(x, 0.0, 0.0)
        points = cast(odom_T_base @ base_from_lidar(JACKAL.lidar_mount), boxes=[LOW_BOX, BEHIND])
        costmap.update_scan(points, stamp + i * 100_000_000, odom_T_base)
    assert (costmap.layer("elevation")[footprint_cells(costmap, *BEHIND[:4])] == 100).any()
    cleared = costmap.clear_outside(3.0)  # the robot at x = 1.5: the low box 1.5-1.8 m, the other 5.5 m away
    cost = costmap.layer("elevation")
    assert cleared > 0
    assert (cost[footprint_cells(costmap, *LOW_BOX[:4])] == 100).all()
    assert (cost[footprint_cells(costmap, *BEHIND[:4])] == -1).all()
    cx, cy = costmap.window.geometry.cell_centres()
    distance = np.hypot(cx - 1.5, cy)
    assert (cost[distance > 3.0 + 3 * 0.1] == -1).all() and (cost[distance < 2.8] >= 0).mean() > 0.3


def test_a_mask_that_scrolls_the_window_never_publishes_the_elevation_of_the_old_cells():
    # The elevation terms are cached from the last scan; a mask whose pose moves the window must not
    # fuse them into the scrolled cells (the box would be published one cell off until the next scan).
    costmap = Costmap(CostmapConfig(decay_time=0.0), robot=JACKAL)
    odom_T_base = planar_pose_matrix(0.0, 0.0, 0.0)
    points = cast(odom_T_base @ base_from_lidar(JACKAL.lidar_mount), boxes=[LOW_BOX], max_range=3.5)
    costmap.update_scan(points, 1_000_000_000, odom_T_base)
    before = costmap.layer("fused")
    mask = np.full((JACKAL.camera.height, JACKAL.camera.width), 255, np.uint8)  # nothing seen
    costmap.update_mask(mask, 1_100_000_000, planar_pose_matrix(1.55, 0.0, 0.0))  # 15 cells on: past the slack
    after = costmap.layer("fused")
    costmap._terms = None  # the oracle: the same window with the terms computed afresh
    assert np.array_equal(after, costmap.layer("fused"))
    box = np.argwhere(before == before.max())
    assert before.max() > 0 and np.array_equal(np.argwhere(after == before.max()), box - [0, 15])


def test_a_mask_posed_behind_the_last_scan_leaves_the_window_and_its_elevation_terms_alone(monkeypatch):
    # A mask is posed at its camera frame, a segmentation time behind the scan that centred the
    # window: within the slack (1 m here) it neither scrolls the window nor makes the terms be
    # computed again, so its costmap is a fusion away. The scan computed them (once).
    import ganav_core.costmap.rolling as rolling

    costmap = Costmap(CostmapConfig(decay_time=30.0), robot=JACKAL)
    calls = []
    real = rolling.terrain_terms
    monkeypatch.setattr(rolling, "terrain_terms", lambda *a, **k: calls.append(1) or real(*a, **k))
    scan_pose = planar_pose_matrix(0.95, 0.0, 0.0)
    costmap.update_scan(np.zeros((0, 3)), 1 * S, planar_pose_matrix(0.0, 0.0, 0.0))
    points = cast(scan_pose @ base_from_lidar(JACKAL.lidar_mount), boxes=[LOW_BOX], max_range=3.5)
    costmap.update_scan(points, 2 * S, scan_pose)
    assert len(calls) == 2
    origin = costmap.window.geometry
    expected = costmap.layer("fused")
    mask = np.full((JACKAL.camera.height, JACKAL.camera.width), 255, np.uint8)  # nothing seen
    costmap.update_mask(mask, 2 * S + 1, planar_pose_matrix(0.30, 0.05, 0.0))  # 0.65 m behind the scan
    assert costmap.window.geometry == origin and len(calls) == 2
    assert np.array_equal(costmap.layer("fused"), expected) and len(calls) == 2
    # A mask with the LiDAR silent for longer than the slack still takes the window along.
    costmap.update_mask(mask, 3 * S, planar_pose_matrix(2.2, 0.0, 0.0))
    assert costmap.window.geometry.origin_col == origin.origin_col + 13
    # LiDAR cells expire at a scan, not at a mask: the mask keeps the terms it is fused with.
    known, made = int((costmap.layer("elevation") >= 0).sum()), len(calls)
    costmap.update_mask(mask, 40 * S, planar_pose_matrix(2.2, 0.0, 0.0))  # 38 s after the scan
    assert len(calls) == made and int((costmap.layer("elevation") >= 0).sum()) == known > 0
    costmap.update_scan(np.zeros((0, 3)), 41 * S, planar_pose_matrix(2.2, 0.0, 0.0))
    assert 0 < int((costmap.layer("elevation") >= 0).sum()) < known  # the keep disc's stay


def test_clearing_never_forgets_what_the_lidar_cannot_see_again_beside_the_robot():
    # A Husky's lowest beam meets the ground 3.46 m out; its keep radius is 4.17 m. Asked to clear
    # beyond 3 m, it keeps a box 3.5-3.8 m away, inside that radius, and forgets one 8.7 m away.
    husky = load_robot("husky")
    costmap = Costmap(CostmapConfig(decay_time=0.0, robot="husky"), robot=husky)
    near, far = (7.5, 7.8, -0.2, 0.2, 0.3), (-5.0, -4.7, -0.2, 0.2, 0.5)
    for i, x in enumerate((0.0, 4.0)):
        odom_T_base = planar_pose_matrix(x, 0.0, 0.0)
        points = cast(odom_T_base @ base_from_lidar(husky.lidar_mount), boxes=[near, far])
        costmap.update_scan(points, 1_000_000_000 + i * 100_000_000, odom_T_base)
    cost = costmap.layer("elevation")
    assert (cost[footprint_cells(costmap, *near[:4])] == 100).any()
    assert (cost[footprint_cells(costmap, *far[:4])] == 100).any()
    assert costmap.keep_radius == pytest.approx(keep_radius(CostmapConfig(robot="husky"), husky))
    costmap.clear_outside(3.0)
    cost = costmap.layer("elevation")
    assert (cost[footprint_cells(costmap, *near[:4])] == 100).any()
    assert (cost[footprint_cells(costmap, *far[:4])] == -1).all()
    cx, cy = costmap.window.geometry.cell_centres()
    distance = np.hypot(cx - 4.0, cy)
    assert (cost[distance > costmap.keep_radius + 3 * 0.1] == -1).all()
