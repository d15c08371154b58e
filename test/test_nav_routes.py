"""The full-knowledge route check against hand-built worlds with known answers."""
import math

import numpy as np
import pytest
from test_sim_fixtures import RES, cell_centres, make_test_world, pole

from ganav_core.groups import RUGD_CLASS_ID
from ganav_core.nav_bench.routes import full_knowledge_route

C = RUGD_CLASS_ID
N = int(60 / RES)
GRASS = np.full((N, N), C["grass"], np.uint8)


def stepped_band(step: float, gap: tuple[float, float] | None = None) -> np.ndarray:
    """Flat ground with a band x 25..35 m of 0.4 m squares alternately `step` high (a rock bed),
    across the whole world from y = 0 to 60, except where `gap` (y0, y1) leaves it flat."""
    centres = cell_centres(N)
    x, y = centres[None, :], centres[:, None]
    checker = ((np.floor(x / 0.4) + np.floor(y / 0.4)) % 2).astype(np.float32)
    band = (x >= 25.0) & (x < 35.0) & np.ones_like(y, bool)
    if gap is not None:
        band &= ~((y >= gap[0]) & (y < gap[1]))
    return np.where(band, step * checker, 0.0).astype(np.float32)


def test_open_ground_has_the_straight_route():
    check = full_knowledge_route(make_test_world(classes=GRASS), "jackal")
    assert check.exists and check.terrain_lethal == 0.0
    assert check.length_m == pytest.approx(check.straight_m, abs=0.2) and check.straight_m == pytest.approx(50.0)


def test_a_rock_bed_across_the_world_stops_a_jackal_but_not_a_husky():
    # 0.12 m steps: over the Jackal's 0.08 m step limit, under the Husky's 0.15 m.
    world = make_test_world(classes=GRASS, heights=stepped_band(0.12))
    jackal, husky = full_knowledge_route(world, "jackal"), full_knowledge_route(world, "husky")
    assert not jackal.exists and math.isnan(jackal.length_m) and jackal.terrain_lethal > 0.05
    assert husky.exists and husky.length_m == pytest.approx(50.0, abs=0.5)


def test_a_gap_in_the_rock_bed_is_the_jackals_route_round_it():
    # A 3 m flat gap at y 40..43: start (5, 30) -> the gap -> goal (55, 30).
    world = make_test_world(classes=GRASS, heights=stepped_band(0.12, gap=(40.0, 43.0)))
    check = full_knowledge_route(world, "jackal")
    # Oracle: the polyline start -> the gap's near corner -> along the gap -> goal, measured as the
    # 8-connected grid measures (octile: the longer side + (sqrt 2 - 1) x the shorter), with the
    # corner between y = 40 (the gap's edge) and 41 (its edge plus the blocking radius and more).
    def octile(dx, dy):
        return max(abs(dx), abs(dy)) + (math.sqrt(2.0) - 1.0) * min(abs(dx), abs(dy))

    def detour(corner_y):
        return octile(20.0, corner_y - 30.0) + 10.0 + octile(20.0, corner_y - 30.0)

    assert check.exists and detour(40.0) - 0.1 <= check.length_m <= detour(41.0)


def test_water_or_a_wall_of_poles_closes_the_way_for_both():
    water = GRASS.copy()
    water[:, int(29 / RES):int(31 / RES)] = C["water"]
    for robot in ("jackal", "husky"):
        assert not full_knowledge_route(make_test_world(classes=water, water_level=0.0), robot).exists
    # Poles 0.1 m across every 0.7 m: the Jackal (0.73 m between blocked discs needed) cannot pass.
    poles = [pole(30.0, y, 0.05) for y in np.arange(0.35, 60.0, 0.7)]
    assert not full_knowledge_route(make_test_world(classes=GRASS, obstacles=poles), "jackal").exists
    wide = [pole(30.0, y, 0.05) for y in np.arange(0.5, 60.0, 1.6)]
    assert full_knowledge_route(make_test_world(classes=GRASS, obstacles=wide), "jackal").exists


def u_walkway(top: float, half_width: float = 1.0) -> np.ndarray:
    """Grass with a concrete walkway 2 x `half_width` wide: up from the start (5, 30) to y = top,
    across to x = 55, down to the goal (55, 30)."""
    centres = cell_centres(N)
    x, y = centres[None, :], centres[:, None]
    w = half_width
    legs = ((np.abs(x - 5.0) <= w) | (np.abs(x - 55.0) <= w)) & (y >= 29.0) & (y <= top + w)
    across = (np.abs(y - top) <= w) & (x >= 5.0 - w) & (x <= 55.0 + w)
    return np.where(legs | across, C["concrete"], C["grass"]).astype(np.uint8)


@pytest.mark.parametrize("top, on_walkway", [(40.0, True), (58.0, False)])
def test_the_least_cost_route_keeps_to_a_walkway_while_its_detour_is_cheaper_than_the_grass(top, on_walkway):
    # Flat ground, so only the group costs price the cells: grass (rough, 20) costs 1 + 5 x 0.2 = 2 per
    # metre, concrete (smooth, 0) 1. Over the grass: 50 m x 2 = 100. Along the walkway's inner edges:
    # 9 + 48 + 9 m, plus the octile (sqrt 2 - 1) x 1 m of stepping from each leg's centre line to its
    # inner edge: 66.8 at top = 40 (cheaper); about 102 at top = 58 (dearer than the grass).
    check = full_knowledge_route(make_test_world(classes=u_walkway(top)), "jackal")
    if on_walkway:
        assert check.least_cost_selection > 0.95
        assert check.least_cost_length_m == pytest.approx(66.0 + 2 * (math.sqrt(2.0) - 1.0), abs=0.3)
    else:
        assert check.least_cost_selection < 0.1  # only the legs' 1 m beside the start and the goal
        assert check.least_cost_length_m == pytest.approx(50.0, abs=1.0)


def test_a_walkway_graded_a_few_cm_above_the_ground_keeps_its_route():
    # The walkway of the test above (top = 40), 1.5 m wide (narrower than the 1.9 m obstacle window,
    # so the opened ground runs under it), laid 5 cm proud of flat grass, below the Jackal's step
    # limit: a wheel on it meets only the curb where it joins the grass, so the least-cost route keeps
    # to it as if it were flush (its height above the opened ground is no cost of its own).
    classes = u_walkway(40.0, half_width=0.75)
    heights = np.where(classes == C["concrete"], 0.05, 0.0).astype(np.float32)
    check = full_knowledge_route(make_test_world(classes=classes, heights=heights), "jackal")
    assert check.exists and check.terrain_lethal == 0.0
    assert check.least_cost_selection > 0.95


@pytest.mark.parametrize("seed", [3, 6, 1003])
def test_every_off_road_world_has_a_way_through_for_both_robots(seed):
    # Seeds 3 and 6 had none for a Jackal (3 none for a Husky either) before the passage existed.
    from ganav_core.sim.scenarios import make_world

    world = make_world("off_road", seed)
    assert len(world.route) == 0  # the passage is not given away
    for robot in ("jackal", "husky"):
        check = full_knowledge_route(world, robot)
        assert check.exists, (seed, robot)
        assert check.length_m < 1.6 * check.straight_m
    # The rock beds are still there, and the pond still lies across the straight line (the lure for
    # a colour-blind planner): the passage bows round it.
    assert np.mean(world.class_map == C["rock-bed"]) > 0.1
    t = np.linspace(0.0, 1.0, 600)
    line = world.class_at(world.start.x + t * (world.goal.x - world.start.x),
                          world.start.y + t * (world.goal.y - world.start.y))
    assert np.mean(line == C["water"]) > 0.03
