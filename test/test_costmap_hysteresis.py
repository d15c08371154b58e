"""Obstacle hysteresis (the Husky's robot file turns it on): a narrow obstacle once read at the
obstacle height limit stays lethal while it reads at least `obstacle_hold_fraction` of it, and its
flank reading that fraction is lethal out to `obstacle_grow_radius` from its tall cells. Exact
height grids on flat ground (where a cell's height above the opened ground is its height), checked
against scipy's binary dilation."""
import dataclasses

import numpy as np
import pytest
from scipy import ndimage
from test_costmap_elevation import cast, footprint_cells

from ganav_core.config import load_config
from ganav_core.costmap import Costmap, CostmapConfig, TerrainCosts
from ganav_core.costmap.elevation import terrain_terms
from ganav_core.errors import ConfigError
from ganav_core.geometry import base_from_lidar, planar_pose_matrix
from ganav_core.robots import load_robot, load_robot_section

HUSKY = load_robot("husky")
TERRAIN = load_robot_section("husky", TerrainCosts, "costmap")  # obstacle limit 0.13 m, step limit 0.15 m
LIMIT = TERRAIN.obstacle_critical_m


def terms(heights, held=None, fraction=0.5, grow=3):
    """terrain_terms of exact heights (one point per cell, all known, 0.1 m cells, 1.9 m obstacle square)."""
    ones = np.ones_like(heights)
    return terrain_terms(ones, heights, np.zeros_like(heights), heights, heights, np.ones(heights.shape, bool),
                         0.1, TERRAIN, 1, 9, bump_radius=4, held=held, hold_fraction=fraction, grow_cells=grow)


def dome(top: float, radius: float = 0.4, size: int = 60) -> np.ndarray:
    """A rock: the upper half of an ellipsoid `top` high and `radius` m across, mid-grid, 0.1 m cells."""
    c = (np.arange(size) - size / 2 + 0.5) * 0.1
    r2 = (c[:, None] ** 2 + c[None, :] ** 2) / radius ** 2
    return (top * np.sqrt(np.clip(1.0 - r2, 0.0, None))).astype(np.float32)


def test_a_rock_is_lethal_over_its_flank_within_the_grow_radius_of_its_tall_top():
    rock = dome(0.2)
    lethal = terms(rock).cost == 100
    core = rock >= LIMIT
    # Independent: the tall cells grown 3 cells (8-connected) through cells at least half the limit high.
    expected = ndimage.binary_dilation(core, np.ones((3, 3), bool), iterations=3, mask=rock >= 0.5 * LIMIT)
    assert core.any() and (expected & ~core).any()  # the flank adds cells
    assert np.array_equal(lethal, expected)
    # Without hysteresis only the top, where it reads the limit, is lethal.
    assert np.array_equal(terms(rock, fraction=1.0).cost == 100, core)


def test_the_flank_grows_no_further_than_the_grow_radius():
    # A tall post 0.2 m across with a low ridge (0.08 m, over half the limit) running 3 m from it.
    heights = np.zeros((60, 80), np.float32)
    heights[29:32, 10:40] = 0.08
    heights[29:32, 8:10] = 0.2
    lethal = terms(heights).cost == 100
    assert lethal[29:32, 8:13].all()  # the post and the ridge's first 3 cells
    assert not lethal[:, 13:].any()  # the rest of the ridge stays what it costs as a bump


def test_a_rock_once_seen_tall_stays_lethal_until_it_reads_clearly_lower():
    seen = terms(dome(0.16))
    assert (seen.cost == 100).any() and seen.obstacle_core.any()
    # The next reading puts its top at 0.11 m: under the 0.13 m limit, over half of it.
    lower = dome(0.11)
    held = terms(lower, held=seen.obstacle_core)
    fresh = terms(lower)
    assert not (fresh.cost == 100).any()  # never seen tall: free
    assert (held.cost == 100)[seen.obstacle_core].all()  # held
    assert np.array_equal(held.obstacle_core, seen.obstacle_core & (lower >= 0.5 * LIMIT))
    # Read at 0.05 m, under half the limit: seen clearly lower, and let go.
    gone = terms(dome(0.05), held=held.obstacle_core)
    assert not (gone.cost == 100).any() and not gone.obstacle_core.any()


def terms_known(heights, known, held, support):
    ones = np.where(known, 1.0, 0.0).astype(np.float32)
    return terrain_terms(ones, heights, np.zeros_like(heights), heights, heights, known, 0.1, TERRAIN, 1, 9,
                         bump_radius=4, held=held, hold_fraction=0.5, grow_cells=3, hold_support=support)


def test_a_held_rock_whose_ground_has_decayed_stays_lethal_until_its_ground_is_measured_again():
    """Off-road seed 5, Husky: a rock's surroundings decayed while its top, seen from further off,
    stayed fresh; with little ground left round it its height above the ground read under half the
    limit, the hold let go, and the robot drove onto it. A low reading lets go only where at least
    `obstacle_hold_support` of the obstacle square round the cell is known."""
    everywhere = np.ones((60, 60), bool)
    seen = terms_known(dome(0.2), everywhere, None, TERRAIN.obstacle_hold_support)
    assert seen.obstacle_core.any()
    low = dome(0.05)  # a reading under half the limit
    only_rock = dome(1.0) > 0.05  # the rock's own cells known, the ground round it decayed
    side = 19  # the Husky's obstacle square, cells
    support = ndimage.uniform_filter(only_rock.astype(float), side, mode="constant")
    assert support[seen.obstacle_core].max() < TERRAIN.obstacle_hold_support  # under a quarter known
    blind = terms_known(low, only_rock, seen.obstacle_core, TERRAIN.obstacle_hold_support)
    assert np.array_equal(blind.obstacle_core, seen.obstacle_core)
    assert (blind.cost == 100)[seen.obstacle_core].all()
    # Without the support rule the same reading lets it go.
    assert not terms_known(low, only_rock, seen.obstacle_core, 0.0).obstacle_core.any()
    # With the ground round it measured, the same low reading lets it go (seen clearly lower); so
    # does a held cell that is no longer known at all.
    assert not terms_known(low, everywhere, blind.obstacle_core, TERRAIN.obstacle_hold_support).obstacle_core.any()
    gone = only_rock & ~seen.obstacle_core
    assert not terms_known(low, gone, blind.obstacle_core, TERRAIN.obstacle_hold_support).obstacle_core.any()


def test_the_costmap_holds_a_narrow_obstacle_that_reads_lower_and_forgets_it_on_a_clear():
    box = (6.0, 6.3, -0.15, 0.15, 0.4)  # its face, seen from 6 m, reads about 0.28 m: over the 0.13 m limit
    pose = planar_pose_matrix(0.0, 0.0, 0.0)
    points = cast(pose @ base_from_lidar(HUSKY.lidar_mount), boxes=[box])

    def scanned(terrain):
        costmap = Costmap(CostmapConfig(robot="husky"), robot=HUSKY, terrain=terrain)
        costmap.update_scan(points, 1_000_000_000, pose)
        return costmap

    assert TERRAIN.obstacle_hold_fraction == 0.5
    held = scanned(TERRAIN)
    plain = scanned(dataclasses.replace(TERRAIN, obstacle_hold_fraction=1.0))
    cells = footprint_cells(held, *box[:4]) & (held.window["count"] > 0)
    for costmap in (held, plain):
        assert (costmap.layer("elevation")[cells] == 100).all()
        # The next estimate reads it at 0.1 m (as when the ground round it comes into view): under the
        # limit, over half of it.
        for layer in ("mean", "zmin", "zmax"):
            costmap.window[layer][cells] = 0.1
        costmap._terms = None
    assert (held.layer("elevation")[cells] == 100).all()
    assert not (plain.layer("elevation")[cells] == 100).any()
    # A clear forgets the box (6 m away, beyond the Husky's 4.2 m keep radius) and what was held there.
    held.clear_outside(3.0)
    assert not held.window["obstacle_core"].any() and not (held.layer("elevation") == 100).any()


def test_a_held_rock_out_of_view_for_the_decay_time_stays_lethal_and_when_seen_again_from_the_blind_ring():
    """Off-road seed 9, Husky: a rock held lethal was not hit by a beam for the decay time while the
    robot waited 5-6 m off (beyond its 4.2 m keep radius); its cells decayed, and coming back the
    robot saw only its top from inside the 3.5 m blind ring, none of the ground round it, read it
    flat and drove onto it. A held core does not decay; the ground round it does."""
    rock = (6.0, 0.0, 0.4, 0.23)
    config = CostmapConfig(robot="husky")
    start = planar_pose_matrix(0.0, 0.0, 0.0)
    ground = cast(start @ base_from_lidar(HUSKY.lidar_mount))
    near = ground[np.hypot(ground[:, 0], ground[:, 1]) < 4.0]  # returns that miss the rock
    late = int((config.decay_time + 2.0) * 1e9)
    close = planar_pose_matrix(3.0, 0.0, 0.0)  # 3 m from the rock: only its top in view

    def run(terrain, seen_first=True):
        costmap = Costmap(config, robot=HUSKY, terrain=terrain)
        if seen_first:
            costmap.update_scan(cast(start @ base_from_lidar(HUSKY.lidar_mount), domes=[rock]), 1_000_000_000, start)
        costmap.update_scan(near, late, start)
        cells = footprint_cells(costmap, 5.6, 6.4, -0.4, 0.4)
        decayed = (costmap.layer("elevation")[cells] == 100).sum()
        assert not costmap.window["count"][footprint_cells(costmap, 6.7, 7.5, -0.4, 0.4)].any()  # its ground decayed
        costmap.update_scan(cast(close @ base_from_lidar(HUSKY.lidar_mount), domes=[rock]), late + 100_000_000, close)
        cells = footprint_cells(costmap, 5.6, 6.4, -0.4, 0.4)  # the window moved with the robot
        return costmap, decayed, (costmap.layer("elevation")[cells] == 100).sum()

    _, after_decay, seen_again = run(TERRAIN)
    assert after_decay > 0 and seen_again > 0
    # Without the hysteresis the rock decays, and so it does where it was never seen: the same
    # reading from 3 m is flat.
    _, plain_decayed, plain_again = run(dataclasses.replace(TERRAIN, obstacle_hold_fraction=1.0))
    assert plain_decayed == 0 and plain_again == 0
    assert run(TERRAIN, seen_first=False)[2] == 0
    # A clear forgets it (6 m off, beyond the 4.2 m a clear keeps round the robot).
    cleared = Costmap(config, robot=HUSKY, terrain=TERRAIN)
    cleared.update_scan(cast(start @ base_from_lidar(HUSKY.lidar_mount), domes=[rock]), 1_000_000_000, start)
    cleared.update_scan(near, late, start)
    assert (cleared.layer("elevation") == 100).any()
    cleared.clear_outside(2.0)
    assert not (cleared.layer("elevation") == 100).any()


@pytest.mark.parametrize("key, value", [("obstacle_hold_fraction", 1.5), ("obstacle_grow_radius", -0.1),
                                        ("obstacle_hold_support", 1.2)])
def test_hysteresis_settings_out_of_range_are_refused_by_name(key, value):
    with pytest.raises(ConfigError, match=key):
        load_config(TerrainCosts, {key: value}, "costmap")
