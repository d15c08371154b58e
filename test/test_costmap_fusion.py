"""Fusion, the rolling window in odom, ages and decay, input order, pose association, config."""
import numpy as np
import pytest

from ganav_core.config import load_config
from ganav_core.costmap import Costmap, CostmapConfig, InputRejected, PoseBuffer, TerrainCosts, fuse, shift_array
from ganav_core.errors import ConfigError
from ganav_core.geometry import base_from_lidar, planar_pose_matrix
from ganav_core.robots import load_robot

JACKAL = load_robot("jackal")
S = 1_000_000_000  # ns per second


def test_fusion_sums_known_costs_keeps_lethal_and_prefers_known_over_unknown():
    semantic = np.array([-1, -1, 0, 20, 20, 60, 100, 100, 50, -1], np.int8)
    elevation = np.array([-1, 30, -1, 10, -1, 70, -1, 5, 100, 100], np.int8)
    assert fuse(semantic, elevation).tolist() == [-1, 30, 0, 30, 20, 99, 100, 100, 100, 100]


def test_shift_array_moves_content_by_whole_cells_and_fills_the_new_edge():
    a = np.arange(12).reshape(3, 4)
    assert shift_array(a, 1, -1, -9).tolist() == [[-9, 4, 5, 6], [-9, 8, 9, 10], [-9, -9, -9, -9]]
    assert (shift_array(a, 5, 0, 0) == 0).all()


def _point_at(costmap, x, y, z, odom_T_base):
    """One LiDAR return, in the lidar frame, at odom (x, y, z) for a robot at odom_T_base."""
    lidar_T_odom = np.linalg.inv(odom_T_base @ base_from_lidar(JACKAL.lidar_mount))
    return (lidar_T_odom @ np.array([x, y, z, 1.0]))[:3][None]


def test_the_window_follows_the_robot_and_observations_stay_where_they_were_seen():
    costmap = Costmap(CostmapConfig(size=10.0, resolution=0.1, decay_time=0.0), robot=JACKAL)
    start = planar_pose_matrix(0.33, -0.27, 0.4)
    costmap.update_scan(_point_at(costmap, 2.05, 1.15, 0.2, start), 1 * S, start)
    grid = costmap.grid("elevation")
    assert grid.shape == (100, 100) and grid.frame == "odom" and grid.stamp_ns == 1 * S
    row, col = grid.world_to_cell(0.33, -0.27)
    assert (row, col) == (50, 50)  # the robot is in the middle cell
    assert grid.origin_x == pytest.approx(round(grid.origin_x / 0.1) * 0.1)  # whole cells from odom's origin
    known = np.argwhere(grid.data >= 0)
    assert known.tolist() == [list(grid.world_to_cell(2.05, 1.15))]
    moved = planar_pose_matrix(3.71, 2.48, -1.0)  # 34 and 27 cells further: the window shifts
    costmap.update_scan(np.zeros((0, 3)), 2 * S, moved)
    later = costmap.grid("elevation")
    assert (later.origin_x - grid.origin_x, later.origin_y - grid.origin_y) == pytest.approx((3.4, 2.7))
    assert np.argwhere(later.data >= 0).tolist() == [list(later.world_to_cell(2.05, 1.15))]
    gone = planar_pose_matrix(9.0, 9.0, 0.0)  # the observation leaves the window and is forgotten
    costmap.update_scan(np.zeros((0, 3)), 3 * S, gone)
    back = planar_pose_matrix(0.33, -0.27, 0.0)
    costmap.update_scan(np.zeros((0, 3)), 4 * S, back)
    assert not (costmap.layer("elevation") >= 0).any()


def test_cells_keep_their_age_and_decay_drops_stale_ones():
    costmap = Costmap(CostmapConfig(decay_time=5.0), robot=JACKAL)
    pose = np.eye(4)
    mask = np.full((JACKAL.camera.height, JACKAL.camera.width), 2, np.uint8)
    costmap.update_mask(mask, 10 * S, pose)
    seen = costmap.layer("semantic") >= 0
    costmap.update_scan(_point_at(costmap, -3.0, 0.0, 0.0, pose), 13 * S, pose)
    age = costmap.age("semantic")
    assert np.allclose(age[seen], 3.0) and np.isinf(age[~seen]).all()
    assert costmap.age("elevation")[costmap.layer("elevation") >= 0] == pytest.approx(0.0)
    assert (costmap.layer("semantic") >= 0).sum() == seen.sum()
    costmap.update_scan(np.zeros((0, 3)), int(15.5 * S), pose)  # 5.5 s after the mask
    cx, cy = costmap.window.geometry.cell_centres()
    near = np.hypot(cx, cy) <= costmap.keep_radius  # beside the robot, out of every sensor's view: kept
    far = np.hypot(cx, cy) > costmap.keep_radius + 2 * 0.1  # (the keep disc covers whole cells)
    assert not (costmap.layer("semantic")[far] >= 0).any()
    assert (costmap.layer("semantic")[near] >= 0).sum() == (seen & near).sum() > 0
    assert (costmap.layer("elevation") >= 0).sum() == 1
    costmap.update_scan(np.zeros((0, 3)), int(18.5 * S), pose)
    assert not (costmap.layer("fused")[far] >= 0).any()  # the point at 3 m, beyond the keep radius
    keep = Costmap(CostmapConfig(decay_time=0.0), robot=JACKAL)
    keep.update_mask(mask, 10 * S, pose)
    keep.update_scan(np.zeros((0, 3)), 1000 * S, pose)
    assert (keep.layer("semantic") >= 0).sum() == seen.sum()


def test_inputs_out_of_order_stale_or_with_a_bad_pose_are_refused_and_change_nothing():
    costmap = Costmap(CostmapConfig(decay_time=5.0), robot=JACKAL)
    pose = np.eye(4)
    mask = np.full((JACKAL.camera.height, JACKAL.camera.width), 2, np.uint8)
    costmap.update_mask(mask, 10 * S, pose)
    before = costmap.layer("fused")
    cases = [(lambda: costmap.update_mask(mask, 10 * S, pose), "out_of_order"),
             (lambda: costmap.update_mask(mask, 9 * S, pose), "out_of_order"),
             (lambda: costmap.update_scan(np.zeros((1, 3)), 4 * S, pose), "stale"),
             (lambda: costmap.update_mask(mask, 11 * S, np.full((4, 4), np.nan)), "pose")]
    for call, kind in cases:
        with pytest.raises(InputRejected) as err:
            call()
        assert err.value.kind == kind
    assert (costmap.layer("fused") == before).all() and costmap.stamp_ns == 10 * S
    costmap.reset()
    assert not (costmap.layer("fused") >= 0).any() and costmap.stamp_ns == 0
    costmap.update_mask(mask, 1 * S, pose)  # after a reset (an odometry jump) time may start over


def test_pose_buffer_finds_the_nearest_pose_and_catches_order_errors_and_jumps():
    buffer = PoseBuffer(horizon=1.0, max_gap=0.05, max_speed=2.0, jump_tolerance=0.3)
    for i in range(60):
        assert buffer.add(100.0 + 0.02 * i, planar_pose_matrix(0.02 * i, 0.0, 0.0)) is None
    hit = buffer.nearest(100.505)
    assert hit.stamp == pytest.approx(100.5) and hit.pose[0, 3] == pytest.approx(0.5)
    assert buffer.nearest(101.25) is None and buffer.nearest(99.0) is None  # beyond max_gap; dropped by horizon
    assert buffer.nearest(101.2) is not None and buffer.covers(101.18) and not buffer.covers(101.19)
    assert len(buffer) <= 51
    assert buffer.add(101.0, planar_pose_matrix(0.0, 0.0, 0.0)) == "out_of_order"
    assert buffer.add(101.2, planar_pose_matrix(3.0, 0.0, 0.0)) == "jump"
    assert len(buffer) == 1 and buffer.nearest(101.18).pose[0, 3] == pytest.approx(3.0)


@pytest.mark.parametrize("section,data,message", [
    (TerrainCosts, {"group_costs": {"smooth": 101}}, "group_costs.smooth: 101 is not a cost"),
    (TerrainCosts, {"step_critical_m": 0.0}, "step_critical_m: 0.0 is below the minimum"),
    (TerrainCosts, {"slope_weight": 0, "step_weight": 0, "roughness_weight": 0}, "must not all be 0"),
    (CostmapConfig, {"projection": "sphere"}, "projection: 'sphere' is not allowed"),
    (CostmapConfig, {"unseen_in_view_cost": 150}, "unseen_in_view_cost: 150 is not a cost"),
    (CostmapConfig, {"point_min_range": 5.0, "point_max_range": 2.0}, "point_max_range must be above"),
    (CostmapConfig, {"size": 400.0, "resolution": 0.05}, "gives 8000 cells a side"),
])
def test_bad_costmap_settings_name_the_key(section, data, message):
    with pytest.raises(ConfigError, match=message):
        load_config(section, data, where="costmap")
