"""Path search: the optimum against scipy's Dijkstra, inflation against brute force, goal handling,
smoothing that never cuts through blocked cells."""
import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from ganav_core.config import load_config
from ganav_core.errors import ConfigError
from ganav_core.grid import CostGrid
from ganav_core.planner import (
    PlannerConfig,
    PlanStatus,
    SearchConfig,
    least_cost_cells,
    load_planner_config,
    plan_path,
    prepare_grid,
)
from ganav_core.planner.smoothing import blocked_at, resample
from ganav_core.robots import load_robot

JACKAL = load_robot("jackal")
HUSKY = load_robot("husky")
STEPS = ((0, 1), (1, 0), (1, 1), (1, -1))  # each undirected 8-neighbour edge once


def scipy_optimum(traversal: np.ndarray, res: float, start, goal) -> float:
    """Dijkstra on the same graph: edge a-b weighs |a - b| * (t_a + t_b) / 2, blocked (inf) cells absent."""
    rows, cols = traversal.shape
    index = np.arange(rows * cols).reshape(rows, cols)
    a_idx, b_idx, weights = [], [], []
    for dr, dc in STEPS:
        r0, r1 = max(0, -dr), rows - max(0, dr)
        c0, c1 = max(0, -dc), cols - max(0, dc)
        ta = traversal[r0:r1, c0:c1]
        tb = traversal[r0 + dr : r1 + dr, c0 + dc : c1 + dc]
        ok = np.isfinite(ta) & np.isfinite(tb)
        a_idx.append(index[r0:r1, c0:c1][ok])
        b_idx.append(index[r0 + dr : r1 + dr, c0 + dc : c1 + dc][ok])
        weights.append(math.hypot(dr, dc) * res * 0.5 * (ta[ok] + tb[ok]))
    graph = coo_matrix((np.concatenate(weights), (np.concatenate(a_idx), np.concatenate(b_idx))),
                       shape=(rows * cols, rows * cols)).tocsr()
    dist = dijkstra(graph, directed=False, indices=index[start])
    return float(dist[index[goal]])


def random_grid(rng, rows, cols, res=0.1) -> CostGrid:
    data = rng.integers(0, 100, (rows, cols)).astype(np.int8)
    data[rng.random((rows, cols)) < 0.15] = -1
    data[rng.random((rows, cols)) < 0.02] = 100
    for _ in range(rng.integers(1, 4)):  # walls with gaps
        r, c = rng.integers(0, rows), rng.integers(0, cols)
        if rng.random() < 0.5:
            data[r, max(c - 15, 0) : c + 15] = 100
        else:
            data[max(r - 15, 0) : r + 15, c] = 100
    return CostGrid(data, res, float(rng.uniform(-5, 5)), float(rng.uniform(-5, 5)))


def step_cost(traversal, res, cells) -> float:
    d = np.diff(cells, axis=0)
    assert np.all(np.abs(d).max(axis=1) == 1), "consecutive cells must be 8-neighbours"
    t = traversal[cells[:, 0], cells[:, 1]]
    return float((np.hypot(d[:, 0], d[:, 1]) * res * 0.5 * (t[:-1] + t[1:])).sum())


@pytest.mark.parametrize("seed", range(12))
def test_path_cost_equals_scipy_dijkstra_optimum(seed):
    rng = np.random.default_rng(seed)
    rows, cols = int(rng.integers(25, 70)), int(rng.integers(25, 70))
    grid = random_grid(rng, rows, cols, res=float(rng.choice([0.05, 0.1, 0.2])))
    config = SearchConfig(cost_weight=float(rng.uniform(0.5, 10.0)), unknown_cost=int(rng.integers(0, 90)),
                          inflation_margin=float(rng.uniform(0.0, 0.2)), footprint_check_passes=0)
    pgrid = prepare_grid(grid, config, JACKAL)
    free = np.argwhere(~pgrid.blocked)
    checked = 0
    for _ in range(6):
        start, goal = (tuple(int(v) for v in free[rng.integers(len(free))]) for _ in range(2))
        expected = scipy_optimum(pgrid.traversal, grid.resolution, start, goal)
        cells, cost = least_cost_cells(pgrid.traversal, grid.resolution, start, goal)
        sx, sy = grid.cell_to_world(*start)
        gx, gy = grid.cell_to_world(*goal)
        plan = plan_path(pgrid, (float(sx), float(sy)), (float(gx), float(gy)), config)
        if not math.isfinite(expected):
            assert not len(cells) and cost == math.inf
            # Cut off inside the window: no path, or (when its side reaches the edge) a boundary target.
            assert plan.status == PlanStatus.NO_PATH or (plan.ok and not plan.final and plan.goal_moved)
            continue
        checked += 1
        assert cost == pytest.approx(expected, rel=1e-6)
        assert plan.ok and plan.cost == pytest.approx(expected, rel=1e-6)
        assert tuple(cells[0]) == start and tuple(cells[-1]) == goal
        assert not pgrid.blocked[cells[:, 0], cells[:, 1]].any()
        assert step_cost(pgrid.traversal, grid.resolution, cells) == pytest.approx(cost, rel=1e-9)
    assert checked >= 1


def test_inflation_matches_brute_force_distances_and_nav2_ramp():
    rng = np.random.default_rng(5)
    data = np.zeros((40, 50), np.int8)
    data[rng.random(data.shape) < 0.01] = 100
    data[10, 10:30] = 100
    data[30, 5] = -1
    grid = CostGrid(data, 0.1, 0.0, 0.0)
    config = SearchConfig(inflation_margin=0.05, inflation_radius=0.9, cost_scaling_factor=4.0, inscribed_cost=90,
                          unknown_cost=30, footprint_padding=0.1)
    pgrid = prepare_grid(grid, config, JACKAL)
    radius = min(JACKAL.footprint_half_x, JACKAL.footprint_half_y) + 0.1 + 0.05  # padded inscribed radius + margin
    assert pgrid.radius == pytest.approx(radius)
    lethal = np.argwhere(data == 100)
    cells = np.argwhere(np.ones(data.shape, bool))
    dist = np.sqrt(((cells[:, None, :] - lethal[None, :, :]) ** 2).sum(-1)).min(1).reshape(data.shape) * 0.1
    assert np.array_equal(pgrid.blocked, dist <= radius + 1e-9)
    assert np.allclose(pgrid.clearance, dist, atol=1e-4)
    # Nav2's inflation layer: cost = inscribed * exp(-factor * (d - inscribed radius)) out to the radius.
    ramp = np.where(dist <= 0.9, 90 * np.exp(-4.0 * (dist - radius)), 0.0)
    base = np.where(data == -1, 30, data).astype(float)
    free = ~pgrid.blocked & (np.abs(dist - 0.9) > 1e-4)  # off the ramp's outer edge (float32 distances)
    assert np.allclose(pgrid.cost[free], np.maximum(base, ramp)[free], atol=1e-2)
    assert np.isinf(pgrid.traversal[pgrid.blocked]).all()
    assert np.allclose(pgrid.traversal[free], 1 + config.cost_weight * pgrid.cost[free] / 100)


def test_a_gap_wider_than_the_footprint_but_narrower_than_its_circle_stays_open():
    # A 0.7 m thick wall with a 0.65 m gap: wider than the Jackal (0.43 m) but narrower than its
    # circumscribed circle (0.67 m): the search passes it (at a price), as Nav2's inflation allows,
    # and the footprint fits along it; the Husky (0.9 m wide) does not.
    data = np.zeros((120, 120), np.int8)  # 5 cm cells
    data[:, 40:54] = 100
    data[56:69, 40:54] = 0  # rows 56-68: y 2.8 .. 3.45
    grid = CostGrid(data, 0.05, 0.0, 0.0)
    exact = SearchConfig(footprint_padding=0.0)  # the footprint as it is
    pgrid = prepare_grid(grid, exact, JACKAL)
    plan = plan_path(pgrid, (1.0, 3.125), (5.0, 3.125), exact)
    assert plan.ok and plan.final
    inside = (plan.path[:, 0] > 2.0) & (plan.path[:, 0] < 2.7)
    assert inside.any() and np.all(np.abs(plan.path[inside, 1] - 3.125) < 0.03)
    assert not pgrid.collides(plan.path[inside, 0], plan.path[inside, 1], np.zeros(inside.sum())).any()
    husky = plan_path(prepare_grid(grid, exact, HUSKY), (1.0, 3.125), (5.0, 3.125), exact)
    # Walled off inside the window: at most a boundary target on the robot's own side.
    assert not husky.ok or (not husky.final and np.all(husky.path[:, 0] < 2.0))


def test_lethal_threshold_and_unknown_cost():
    data = np.array([[0, 79, 80, -1, 0, 0, 0, 0]], np.int8).repeat(3, 0)
    grid = CostGrid(data, 0.1, 0.0, 0.0)
    terp = prepare_grid(grid, SearchConfig(lethal_cost=80, inscribed_cost=0, unknown_cost=50), JACKAL)
    assert terp.lethal[0].tolist() == [False, False, True, False, False, False, False, False]
    assert terp.cost[0, 3] == 50
    unknown_lethal = prepare_grid(grid, SearchConfig(unknown_cost=100, inscribed_cost=0),
                                  JACKAL)
    assert unknown_lethal.lethal[0, 3] and not unknown_lethal.lethal[0, 2]


def open_grid(rows=100, cols=100, res=0.1, origin=(-5.0, -5.0)) -> CostGrid:
    return CostGrid(np.zeros((rows, cols), np.int8), res, *origin)


def test_goal_beyond_the_window_becomes_the_boundary_cell_in_its_direction():
    grid = open_grid()
    pgrid = prepare_grid(grid, SearchConfig(), JACKAL)
    plan = plan_path(pgrid, (0.0, 0.0), (30.0, 10.0), SearchConfig())  # bearing atan(1/3)
    assert plan.ok and plan.goal_moved and not plan.goal_in_window
    tx, ty = plan.target
    assert tx == pytest.approx(4.95)  # the last column's centre
    assert ty == pytest.approx(4.95 / 3, abs=0.1)
    assert np.allclose(plan.path[-1], plan.target) and np.allclose(plan.path[0], (0.0, 0.0))


def test_blocked_exit_falls_back_to_the_boundary_cell_with_the_least_estimated_cost():
    data = np.zeros((100, 100), np.int8)
    data[30:70, 90:] = 100  # a lake on the east edge, where the ray would leave
    data[:30, 60:] = 60  # costly ground south-east of it (rows grow with y): the cheaper way round is north
    grid = CostGrid(data, 0.1, -5.0, -5.0)
    config = SearchConfig()
    pgrid = prepare_grid(grid, config, JACKAL)
    goal = (40.0, 0.0)
    plan = plan_path(pgrid, (0.0, 0.0), goal, config)
    assert plan.ok
    row, col = (int(v) for v in grid.world_to_cell(*plan.target))
    assert not pgrid.blocked[row, col] and (row in (0, 99) or col in (0, 99))
    # Oracle: every reachable border cell's least cost (scipy's Dijkstra on the same graph) plus the
    # straight line on to the goal; the plan's target must reach the minimum.
    border = [(r, c) for r in range(100) for c in range(100) if (r in (0, 99) or c in (0, 99))
              and not pgrid.blocked[r, c]]
    start = tuple(int(v) for v in grid.world_to_cell(0.0, 0.0))

    def estimate(cell):
        x, y = grid.cell_to_world(*cell)
        return scipy_optimum(pgrid.traversal, 0.1, start, cell) + math.hypot(goal[0] - x, goal[1] - y)

    best = min(estimate(cell) for cell in border[::7] + [(row, col)])
    assert estimate((row, col)) == pytest.approx(best, rel=1e-6)
    assert row >= 70  # north of the lake, not through the costly south-east


def test_an_exit_reached_only_the_long_way_round_gives_way_to_the_cheapest_border_cell():
    # A pocket round the east edge where the ray to the goal leaves: its exit cells are reachable,
    # but only round the pocket's wall (about 11 m); the north-east border is 6 m away.
    data = np.zeros((100, 100), np.int8)
    data[40:60, 80] = 100  # the pocket's west wall, facing the robot
    data[40, 80:] = 100  # its south wall, to the edge
    data[60, 80:96] = 100  # its north wall, open at the edge's last cells
    grid = CostGrid(data, 0.1, -5.0, -5.0)
    goal = (8.0, 0.0)  # 3 m beyond the window's east edge
    start = tuple(int(v) for v in grid.world_to_cell(0.0, 0.0))

    def estimate(pgrid, cell):
        x, y = grid.cell_to_world(*cell)
        return scipy_optimum(pgrid.traversal, 0.1, start, cell) + math.hypot(goal[0] - x, goal[1] - y)

    config = SearchConfig(footprint_check_passes=0)
    pgrid = prepare_grid(grid, config, JACKAL)
    exit_cell = (50, 99)
    assert math.isfinite(estimate(pgrid, exit_cell))  # reachable: TERP's rule alone would head there
    plan = plan_path(pgrid, (0.0, 0.0), goal, config)
    target = tuple(int(v) for v in grid.world_to_cell(*plan.target))
    assert plan.ok and target != exit_cell and target[0] not in range(40, 61)
    # Oracle: the target's estimate is the least over the border (sampled) and well under the exit's.
    border = [(r, c) for r in range(100) for c in range(100) if (r in (0, 99) or c in (0, 99))
              and not pgrid.blocked[r, c]]
    best = min(estimate(pgrid, cell) for cell in border[::5] + [target])
    assert estimate(pgrid, target) == pytest.approx(best, rel=1e-6)
    assert estimate(pgrid, exit_cell) > (1.0 + config.boundary_ray_tolerance) * best
    # Without the pocket's wall the exit is the cheapest way and stays the target (TERP's choice).
    open_pgrid = prepare_grid(CostGrid(np.zeros((100, 100), np.int8), 0.1, -5.0, -5.0), config, JACKAL)
    open_plan = plan_path(open_pgrid, (0.0, 0.0), goal, config)
    assert tuple(int(v) for v in grid.world_to_cell(*open_plan.target)) == exit_cell
    # A tolerance as large as the detour brings the exit back.
    loose = replace(config, boundary_ray_tolerance=1.0)
    assert tuple(int(v) for v in grid.world_to_cell(*plan_path(pgrid, (0.0, 0.0), goal, loose).target)) == exit_cell


def test_a_path_setting_off_behind_the_robot_pays_its_turn():
    # Open ground, the goal 3 m straight behind: the path leaves straight back and pays
    # metres_per_radian x (pi - pi/4) over the priced disc; facing the goal it pays nothing.
    config = SearchConfig(footprint_check_passes=0, turn_cost=1.0, turn_cost_radius=1.5)
    pgrid = prepare_grid(open_grid(), config, JACKAL)
    free = plan_path(pgrid, (0.0, 0.0), (-3.0, 0.0), config)
    facing = plan_path(pgrid, (0.0, 0.0), (-3.0, 0.0), config, start_yaw=math.pi, turn_metres_per_radian=0.5)
    away = plan_path(pgrid, (0.0, 0.0), (-3.0, 0.0), config, start_yaw=0.0, turn_metres_per_radian=0.5)
    assert facing.cost == pytest.approx(free.cost, abs=1e-9)
    assert away.cost - free.cost == pytest.approx(0.5 * 0.75 * math.pi, rel=0.08)
    assert np.abs(away.path[:, 1]).max() <= 0.2  # still straight back: going round costs more


def test_a_robot_off_the_grid_with_a_heading_is_a_result_not_an_exception():
    config = SearchConfig(footprint_check_passes=0)
    pgrid = prepare_grid(open_grid(), config, JACKAL)
    for start in ((5.05, 0.0), (5.3, 0.0), (-5.05, 0.0), (0.0, 5.2)):
        plan = plan_path(pgrid, start, (8.0, 0.0), config, start_yaw=0.0, turn_metres_per_radian=0.8)
        assert plan.status == PlanStatus.START_OUTSIDE


def test_of_two_near_equal_routes_the_one_the_robot_faces_is_kept():
    # A wall across the way to the goal; round its south end is 0.6 m shorter than round its north.
    data = np.zeros((100, 100), np.int8)
    data[23:81, 70] = 100  # x = 2 m, y from -2.7 to 3.1 m
    grid = CostGrid(data, 0.1, -5.0, -5.0)
    config = SearchConfig(footprint_check_passes=0)
    pgrid = prepare_grid(grid, config, JACKAL)
    goal = (4.0, 0.0)

    def side(plan):
        return "north" if plan.path[:, 1].max() > 3.0 else "south"

    unpriced = replace(config, turn_cost=0.0)
    unpriced_north = plan_path(pgrid, (0.0, 0.0), goal, unpriced, start_yaw=math.pi / 2, turn_metres_per_radian=0.83)
    assert side(unpriced_north) == "south"
    north = plan_path(pgrid, (0.0, 0.0), goal, config, start_yaw=math.pi / 2, turn_metres_per_radian=0.83)
    south = plan_path(pgrid, (0.0, 0.0), goal, config, start_yaw=-math.pi / 2, turn_metres_per_radian=0.83)
    assert side(north) == "north" and side(south) == "south"


def test_goal_in_a_lethal_cell_snaps_to_the_nearest_free_cell_within_the_tolerance():
    data = np.zeros((100, 100), np.int8)
    data[45:56, 45:65] = 100  # a rock; the goal sits in it, nearer its west edge
    grid = CostGrid(data, 0.1, -5.0, -5.0)
    config = SearchConfig(goal_snap_radius=1.5, footprint_check_passes=0)  # the snap alone
    pgrid = prepare_grid(grid, config, JACKAL)
    goal_cell = (50, 48)
    goal = tuple(float(v) for v in grid.cell_to_world(*goal_cell))
    plan = plan_path(pgrid, (-4.0, 0.05), goal, config)
    assert plan.ok and plan.goal_moved and plan.goal_in_window
    row, col = grid.world_to_cell(*plan.target)
    assert not pgrid.blocked[row, col]
    free = np.argwhere(~pgrid.blocked)
    nearest = np.sqrt(((free - goal_cell) ** 2).sum(1)).min()
    assert math.hypot(int(row) - goal_cell[0], int(col) - goal_cell[1]) == pytest.approx(nearest)
    assert (int(row), int(col)) == (50, 41)  # west edge 45, minus the 0.366 m blocking radius
    assert np.allclose(plan.path[-1], plan.target)
    too_far = plan_path(pgrid, (-4.0, 0.05), goal, SearchConfig(goal_snap_radius=0.3, footprint_check_passes=0))
    assert too_far.status == PlanStatus.GOAL_BLOCKED and not too_far.ok and len(too_far.path) == 0


def test_a_walled_off_goal_is_a_result_not_an_exception():
    data = np.zeros((100, 100), np.int8)
    yy, xx = np.mgrid[:100, :100]
    ring = np.abs(np.hypot(yy - 50, xx - 70) - 12) < 1.5
    data[ring] = 100
    grid = CostGrid(data, 0.1, -5.0, -5.0)
    pgrid = prepare_grid(grid, SearchConfig(), JACKAL)
    plan = plan_path(pgrid, (-4.0, 0.0), (2.05, 0.05), SearchConfig())
    assert plan.status == PlanStatus.NO_PATH and plan.cost == math.inf and len(plan.path) == 0
    assert "walled off" in plan.detail
    assert plan_path(pgrid, (8.0, 0.0), (0.0, 0.0), SearchConfig()).status == PlanStatus.START_OUTSIDE


def test_a_goal_cut_off_by_a_wall_running_out_of_the_window_becomes_a_boundary_target():
    data = np.zeros((100, 100), np.int8)
    data[:, 60] = 100  # a wall across the whole window between the robot and the goal
    grid = CostGrid(data, 0.1, -5.0, -5.0)
    pgrid = prepare_grid(grid, SearchConfig(), JACKAL)
    plan = plan_path(pgrid, (-3.0, 0.0), (3.0, 1.0), SearchConfig())
    assert plan.ok and not plan.final and plan.goal_in_window and plan.goal_moved
    row, col = grid.world_to_cell(*plan.target)
    assert (int(row) in (0, 99) or int(col) == 0) and int(col) < 60  # on the robot's side of the wall
    walled = plan_path(pgrid, (-3.0, 0.0), (-1.0, 1.0), SearchConfig())
    assert walled.ok and walled.final and not walled.goal_moved


def test_a_robot_inside_inflated_cells_starts_from_the_nearest_free_cell():
    data = np.zeros((60, 60), np.int8)
    data[:, 30] = 100
    data[59, 30] = 0
    grid = CostGrid(data, 0.1, 0.0, 0.0)
    config = SearchConfig()
    pgrid = prepare_grid(grid, config, JACKAL)
    start = (2.85, 1.0)  # 0.2 m from the wall: inside the 0.38 m inflation
    assert blocked_at(pgrid, np.asarray([start]))[0]
    plan = plan_path(pgrid, start, (1.0, 1.0), config)
    assert plan.ok and np.allclose(plan.path[0], start)
    assert not pgrid.blocked[plan.cells[:, 0], plan.cells[:, 1]].any()
    # Only the escape leaves blocked cells; the rest of the path stays free.
    inside = blocked_at(pgrid, plan.path)
    assert inside[0] and not inside[np.argmax(~inside):].any()


def test_smoothing_keeps_end_points_shortens_the_path_and_never_enters_blocked_cells():
    rng = np.random.default_rng(3)
    data = np.zeros((120, 120), np.int8)
    yy, xx = np.mgrid[:120, :120]
    for _ in range(25):
        cy, cx, r = rng.integers(10, 110), rng.integers(10, 110), rng.integers(2, 6)
        data[np.hypot(yy - cy, xx - cx) < r] = 100
    data[rng.random(data.shape) < 0.3] = 40
    grid = CostGrid(data, 0.1, 0.0, 0.0)
    config = SearchConfig()
    pgrid = prepare_grid(grid, config, JACKAL)
    free = np.argwhere(~pgrid.blocked)
    smoothed = 0
    for _ in range(5):
        a, b = free[rng.integers(len(free))], free[rng.integers(len(free))]
        start = tuple(float(v) for v in grid.cell_to_world(*a))
        goal = tuple(float(v) for v in grid.cell_to_world(*b))
        plan = plan_path(pgrid, start, goal, config)
        if not plan.ok:
            continue
        raw = np.stack(grid.cell_to_world(plan.cells[:, 0], plan.cells[:, 1]), 1)
        assert np.allclose(plan.path[0], start) and np.allclose(plan.path[-1], goal)
        dense = resample(plan.path, 0.01)
        assert not blocked_at(pgrid, dense).any()
        if len(raw) > 10:
            smoothed += 1
            assert plan.length < float(np.linalg.norm(np.diff(raw, axis=0), axis=1).sum())
            spacing = np.linalg.norm(np.diff(plan.path, axis=0), axis=1)
            assert spacing.max() <= config.path_spacing * 1.01
    assert smoothed >= 2


def test_robot_files_carry_planner_sections_and_bad_keys_are_named():
    jackal, husky = load_planner_config("jackal"), load_planner_config("husky")
    assert jackal.controller.cruise_speed <= 0.65 and husky.controller.cruise_speed <= 1.0
    assert jackal.controller.horizon == 1.5 and jackal.controller.dt == 0.5
    with pytest.raises(ConfigError, match=r"planner\.search\.cost_weight: -1.0 is below the minimum 0.0"):
        load_config(PlannerConfig, {"search": {"cost_weight": -1.0}}, where="planner")
    with pytest.raises(ConfigError, match=r"planner\.controller\.cruise: unknown key"):
        load_config(PlannerConfig, {"controller": {"cruise": 1.0}}, where="planner")


def test_a_path_the_footprint_does_not_fit_is_searched_again_round_the_misfit():
    # Two ways through a wall: a corridor 0.45 m wide (its centre line clears the inscribed radius,
    # 0.216 m, but the 0.432 m wide Jackal would scrape it) straight ahead, and a 1.2 m gap 2 m aside.
    data = np.zeros((120, 120), np.int8)  # 5 cm cells, origin 0
    data[:, 50:60] = 100  # wall x 2.5 .. 3.0
    data[55:64, 50:60] = 0  # corridor y 2.75 .. 3.2 (0.45 m)
    data[95:119, 50:60] = 0  # gap y 4.75 .. 5.95
    grid = CostGrid(data, 0.05, 0.0, 0.0)
    config = SearchConfig(inflation_margin=0.0, footprint_padding=0.0)
    pgrid = prepare_grid(grid, config, JACKAL)
    start, goal = (1.0, 2.975), (4.5, 2.975)
    through = plan_path(pgrid, start, goal, replace(config, footprint_check_passes=0))
    assert through.ok and np.all(np.abs(through.path[:, 1] - 2.975) < 0.05)  # the search alone squeezes through
    in_wall = (through.path[:, 0] > 2.5) & (through.path[:, 0] < 3.0)
    heading = np.zeros(in_wall.sum())
    assert pgrid.collides(through.path[in_wall, 0], through.path[in_wall, 1], heading).any()
    around = plan_path(pgrid, start, goal, config)
    assert around.ok and around.path[:, 1].max() > 4.75  # through the wide gap
    ahead = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(around.path, axis=0).T))]) <= 5.0
    headings = np.arctan2(*np.gradient(around.path, axis=0)[:, ::-1].T)
    assert not pgrid.collides(around.path[ahead, 0], around.path[ahead, 1], headings[ahead]).any()


def _walkway_grid(radius: float, half_width: float = 1.0, depth: float = 0.0) -> CostGrid:
    """Grass (rough, cost 20) with a smooth (cost 0) walkway: a half circle of `radius` round (0, 0)
    from (-radius, 0) to (radius, 0) on the y > 0 side, its ends stretched `depth` m down to y = -depth."""
    res, size = 0.1, 2 * radius + 8.0
    n = int(round(size / res))
    origin = (-size / 2, -size / 2)
    cx = origin[0] + (np.arange(n) + 0.5) * res
    cy = origin[1] + (np.arange(n) + 0.5) * res
    x, y = np.meshgrid(cx, cy)
    ring = (np.abs(np.hypot(x, y) - radius) <= half_width) & (y >= 0)
    legs = (np.abs(np.abs(x) - radius) <= half_width) & (y < 0) & (y >= -depth)
    data = np.where(ring | legs, 0, 20).astype(np.int8)
    return CostGrid(data, res, *origin)


def _share_on(grid: CostGrid, path: np.ndarray, cost: int) -> float:
    """Share of the path's length whose points lie on cells of that cost."""
    row, col = grid.world_to_cell(path[:, 0], path[:, 1])
    on = grid.data[row, col] == cost
    step = np.hypot(*np.diff(path, axis=0).T)
    return float((step * on[1:]).sum() / step.sum())


def test_the_path_keeps_to_a_curved_walkway_that_leads_to_the_goal():
    # A half circle of radius 8 m: 25.1 m on the walkway against 16 m straight over grass, which
    # costs twice as much per metre (cost_weight 5, rough 20): the walkway is cheaper.
    grid = _walkway_grid(8.0)
    config = load_planner_config("jackal").search
    plan = plan_path(prepare_grid(grid, config, JACKAL), (-8.0, -0.5), (8.0, -0.5), config)
    assert plan.ok and plan.final
    assert _share_on(grid, plan.path, 0) >= 0.9
    assert plan.length == pytest.approx(math.pi * 8.0 + 1.0, rel=0.1)


def test_a_walkway_that_leads_far_out_of_the_way_is_cut_across():
    # The same walkway reached over 8 m legs from y = -8: 41 m on it against 16 m of grass.
    grid = _walkway_grid(8.0, depth=8.0)
    config = load_planner_config("jackal").search
    plan = plan_path(prepare_grid(grid, config, JACKAL), (-8.0, -7.5), (8.0, -7.5), config)
    assert plan.ok and plan.length < 20.0
    assert _share_on(grid, plan.path, 20) >= 0.8


def _two_routes(north_cost: int, south_cost: int) -> CostGrid:
    """10 m x 10 m: a wall across the straight line start -> goal, open round both ends; the
    north half (y >= 0) costs north_cost, the south half south_cost."""
    grid = open_grid()
    grid.data[50:, :] = north_cost
    grid.data[:50, :] = south_cost
    grid.data[10:90, 45:55] = 100  # wall x -0.5 .. 0.5, y -4 .. 4
    return grid


def _side(plan) -> str:
    mid = plan.path[np.argmin(np.abs(plan.path[:, 0]))]
    return "north" if mid[1] > 0 else "south"


def test_a_replan_keeps_the_route_being_driven_unless_another_is_clearly_cheaper():
    config = SearchConfig(path_bias=0.2)  # off by default (see docs/planner.md)
    start, goal = (-4.0, 0.05), (4.0, 0.05)
    driven = plan_path(prepare_grid(_two_routes(10, 30), config, JACKAL), start, goal, config)
    assert driven.ok and _side(driven) == "north"
    # The south becomes ~15 % cheaper (traversal 1.7 against 2.0 per metre): alone it wins...
    slightly = prepare_grid(_two_routes(20, 14), config, JACKAL)
    assert _side(plan_path(slightly, start, goal, config)) == "south"
    assert _side(plan_path(slightly, start, goal, replace(config, path_bias=0.0), driven.path)) == "south"
    # ...but not against the route being driven, priced 20 % lower.
    assert _side(plan_path(slightly, start, goal, config, driven.path)) == "north"
    # Half the price (1.0 against 2.0 per metre) is clearly cheaper: the replan switches.
    clearly = prepare_grid(_two_routes(20, 0), config, JACKAL)
    assert _side(plan_path(clearly, start, goal, config, driven.path)) == "south"
    # A blocked route is left at once, however it was priced.
    cut = _two_routes(20, 14)
    cut.data[50:, 45:55] = 100
    assert _side(plan_path(prepare_grid(cut, config, JACKAL), start, goal, config, driven.path)) == "south"
