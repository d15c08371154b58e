"""The dynamic window controller: rollouts against the analytic arc, limits, rejection of rollouts
whose footprint meets lethal cells, rotate in place, stop at the goal; the Navigator's zero-velocity states."""
import math

import numpy as np
import pytest

from ganav_core.grid import CostGrid
from ganav_core.planner import (
    ControllerConfig,
    ControllerStatus,
    DwaController,
    Navigator,
    NavigatorState,
    PlannerConfig,
    PlanStatus,
    SearchConfig,
    prepare_grid,
)
from ganav_core.planner.recovery import Recovery, RecoveryConfig
from ganav_core.robots import load_robot

JACKAL = load_robot("jackal")
HUSKY = load_robot("husky")


EXACT = SearchConfig(footprint_padding=0.0)  # the footprint as it is: these tests check its geometry


def open_pgrid(data=None, res=0.1, origin=(-5.0, -5.0)):
    data = np.zeros((100, 100), np.int8) if data is None else data
    return prepare_grid(CostGrid(data, res, *origin), EXACT, JACKAL)


def straight_path(x0, y0, x1, y1, n=200):
    return np.stack([np.linspace(x0, x1, n), np.linspace(y0, y1, n)], 1)


def test_rollouts_follow_the_analytic_circular_arc():
    ctrl = DwaController(ControllerConfig(horizon=1.5, rollout_step=0.1), JACKAL)
    v, w, yaw0 = 0.6, 0.8, 0.3
    roll = ctrl.rollout(1.0, 2.0, yaw0, v, w, np.asarray([v, 0.4]), np.asarray([w, 0.0]))
    t = ctrl.times
    radius = v / w
    x = 1.0 + radius * (np.sin(yaw0 + w * t) - math.sin(yaw0))
    y = 2.0 - radius * (np.cos(yaw0 + w * t) - math.cos(yaw0))
    assert np.allclose(roll.x[0], x, atol=2e-3) and np.allclose(roll.y[0], y, atol=2e-3)
    assert np.allclose(roll.yaw[0], yaw0 + w * t)
    # The second sample decelerates from 0.6 to 0.4 m/s at the Jackal's 20 m/s^2 (within one step)
    # and straightens; distance travelled is bounded by both speeds.
    travelled = np.hypot(np.diff(roll.x[1]), np.diff(roll.y[1])).sum()
    assert 0.4 * (t[-1] - t[0]) - 1e-6 <= travelled <= 0.6 * (t[-1] - t[0])


def test_window_and_commands_respect_the_husky_accelerations():
    cfg = ControllerConfig(cruise_speed=1.0, max_turn_rate=1.0, dt=0.5, control_period=0.1)
    ctrl = DwaController(cfg, HUSKY)
    vs, ws = ctrl.window(0.2, -0.1, None)
    assert vs.min() == pytest.approx(0.0) and vs.max() == pytest.approx(0.7)  # 0.2 +- 1.0 m/s^2 x 0.5 s
    assert ws.min() == pytest.approx(-0.6) and ws.max() == pytest.approx(0.4)
    assert (ws == 0.0).any()
    pgrid = open_pgrid()
    cmd = ctrl.command(pgrid, (0.0, 0.0, 0.0), (0.2, 0.0), straight_path(0, 0, 4, 0), (4.0, 0.0))
    assert cmd.status == ControllerStatus.DRIVING
    assert cmd.v == pytest.approx(0.3)  # one control period of 1.0 m/s^2 on from 0.2 m/s
    assert abs(cmd.w) <= 0.1 + 1e-9
    # Speeds never exceed the cruise speed or the robot's limit.
    jackal = DwaController(ControllerConfig(cruise_speed=5.0, max_turn_rate=9.0), JACKAL)
    assert jackal.v_max == JACKAL.max_linear_velocity and jackal.w_max == JACKAL.max_angular_velocity


def test_drives_along_a_straight_path_and_stops_inside_the_goal_tolerance():
    ctrl = DwaController(ControllerConfig(cruise_speed=0.5, goal_tolerance=0.3), JACKAL)
    pgrid = open_pgrid()
    cmd = ctrl.command(pgrid, (0.0, 0.0, 0.0), (0.5, 0.0), straight_path(0, 0, 4, 0), (4.0, 0.0))
    assert cmd.status == ControllerStatus.DRIVING and cmd.v == pytest.approx(0.5) and abs(cmd.w) < 0.05
    cmd = ctrl.command(pgrid, (3.8, 0.05, 0.0), (0.5, 0.0), straight_path(0, 0, 4, 0), (4.0, 0.0))
    assert cmd.status == ControllerStatus.GOAL_REACHED and (cmd.v, cmd.w) == (0.0, 0.0)
    # A target standing in for a goal beyond the window is not a place to stop.
    cmd = ctrl.command(pgrid, (3.8, 0.05, 0.0), (0.5, 0.0), straight_path(0, 0, 4, 0), (4.0, 0.0),
                       goal_is_final=False)
    assert cmd.status == ControllerStatus.DRIVING


def test_rotates_in_place_towards_a_path_behind_with_hysteresis():
    ctrl = DwaController(ControllerConfig(rotate_in_place_above=1.0, max_turn_rate=1.0), JACKAL)
    pgrid = open_pgrid()
    path = straight_path(0, 0, 0, 4)  # straight up (+y); the robot faces -x, so turning right (w < 0)
    cmd = ctrl.command(pgrid, (0.0, 0.0, math.pi - 0.2), (0.0, 0.0), path, (0.0, 4.0))
    assert cmd.status == ControllerStatus.ROTATING and cmd.v == 0.0 and cmd.w < 0
    cmd = ctrl.command(pgrid, (0.0, 0.0, math.pi / 2 + 0.8), (0.0, -1.0), path, (0.0, 4.0))
    assert cmd.status == ControllerStatus.ROTATING  # 0.8 rad: still above half the threshold
    cmd = ctrl.command(pgrid, (0.0, 0.0, math.pi / 2 + 0.3), (0.0, -0.5), path, (0.0, 4.0))
    assert cmd.status == ControllerStatus.DRIVING


def test_rejects_rollouts_whose_footprint_meets_a_lethal_cell():
    data = np.zeros((100, 100), np.int8)
    data[:, 62] = 100  # a wall from x = 1.2 to 1.3 m, across the whole window
    pgrid = open_pgrid(data)
    ctrl = DwaController(ControllerConfig(cruise_speed=0.65, horizon=1.5), JACKAL)
    path = straight_path(0, 0, 4, 0)  # a path through the wall (from a stale plan)
    x = 0.0
    cmd = None
    for _ in range(60):  # drive on this wall-blind path with the footprint check's rejections
        cmd = ctrl.command(pgrid, (x, 0.0, 0.0), (cmd.v if cmd else 0.0, 0.0), path, (4.0, 0.0))
        x += cmd.v * 0.1
        assert x + JACKAL.footprint_half_x < 1.2  # the bumper never reaches the wall's cells
    # It stops within a quarter metre: the slowest moving sample's 1.5 s rollout must clear the wall too.
    assert cmd.v < 0.05 and x + JACKAL.footprint_half_x > 1.2 - 0.25
    # Boxed in, the footprint already on lethal cells: nothing gets it out without closing in.
    boxed = np.full((100, 100), 100, np.int8)
    boxed[48:53, 48:53] = 0
    cmd = ctrl.command(open_pgrid(boxed), (0.05, 0.05, 0.0), (0.0, 0.0), path, (4.0, 0.0))
    assert cmd.v == 0.0
    # A Husky at speed with a short window cannot stop before the wall: no rollout is safe.
    husky = DwaController(ControllerConfig(cruise_speed=0.5, dt=0.1), HUSKY)
    husky_grid = prepare_grid(CostGrid(data, 0.1, -5.0, -5.0), EXACT, HUSKY)
    near = 1.2 - HUSKY.footprint_half_x - 0.05  # 5 cm from the wall; stopping from 0.5 m/s takes 12.5 cm
    cmd = husky.command(husky_grid, (near, 0.0, 0.0), (0.5, 0.0), path, (4.0, 0.0))
    assert cmd.status == ControllerStatus.BLOCKED and (cmd.v, cmd.w) == (0.0, 0.0) and cmd.valid_samples == 0


def test_a_rollout_that_would_clip_a_corner_is_rejected():
    # A post one cell wide beside a straight path: the centre line clears it by 0.25 m, less than
    # the Jackal's half width plus the post's half cell, so driving straight past it clips it.
    data = np.zeros((100, 100), np.int8)
    data[52, 60] = 100  # the cell x 1.0 .. 1.1, y 0.2 .. 0.3
    pgrid = open_pgrid(data)
    ctrl = DwaController(ControllerConfig(), JACKAL)
    vs, ws = np.asarray([0.5]), np.asarray([0.0])
    straight = ctrl.rollout(0.0, 0.0, 0.0, 0.5, 0.0, vs, ws, ctrl.fine_steps(pgrid))
    hits = pgrid.collides(straight.x, straight.y, straight.yaw)
    # The oracle: the footprint's left edge y = 0.2159 lies inside the post's rows (0.2 .. 0.3) while
    # its front is past x = 1.0 and its back before 1.1. The check may flag up to 6 cm early, never late.
    x = straight.x[0]

    def overlaps(margin):
        return (x + JACKAL.footprint_half_x >= 1.0 - margin) & (x - JACKAL.footprint_half_x <= 1.1 + margin)

    assert overlaps(0.0).any() and np.all(hits[0][overlaps(0.0)]) and not np.any(hits[0][~overlaps(0.06)])
    cmd = ctrl.command(pgrid, (0.0, 0.0, 0.0), (0.5, 0.0), straight_path(0, 0, 4, 0), (4.0, 0.0))
    assert cmd.status == ControllerStatus.DRIVING and cmd.valid_samples < cmd.samples
    best = ctrl.rollout(0.0, 0.0, 0.0, 0.5, 0.0, np.asarray([cmd.v]), np.asarray([cmd.w]), ctrl.fine_steps(pgrid))
    assert not pgrid.collides(best.x, best.y, best.yaw).any()
    # Shifted 0.06 m to the right, the same straight run clears the post...
    right = ctrl.rollout(0.0, -0.06, 0.0, 0.5, 0.0, vs, ws, ctrl.fine_steps(pgrid))
    assert not pgrid.collides(right.x, right.y, right.yaw).any()
    # ...unless the footprint is padded by 0.1 m (Nav2's footprint_padding): then it needs 0.1 m more.
    padded = prepare_grid(pgrid.grid, SearchConfig(footprint_padding=0.1), JACKAL)
    assert padded.collides(right.x, right.y, right.yaw).any()
    far_right = ctrl.rollout(0.0, -0.23, 0.0, 0.5, 0.0, vs, ws, ctrl.fine_steps(pgrid))
    assert not padded.collides(far_right.x, far_right.y, far_right.yaw).any()


def test_a_footprint_already_on_lethal_cells_may_back_off_but_not_approach():
    data = np.zeros((100, 100), np.int8)
    data[:, 55] = 100  # wall from x = 0.5 to 0.6; the robot's front (x0 + 0.254) is on it
    pgrid = open_pgrid(data)
    ctrl = DwaController(ControllerConfig(), JACKAL)
    path = straight_path(0.1, 0.0, 0.1, -4.0)  # escape along the wall (-y)
    x0 = 0.30
    assert pgrid.cells_under(x0, 0.0, 0.0).any()
    cmd = ctrl.command(pgrid, (x0, 0.0, -math.pi / 2 + 0.5), (0.0, 0.0), path, (0.1, -4.0))
    vs, ws = ctrl.window(0.0, 0.0, None)
    roll = ctrl.rollout(x0, 0.0, -math.pi / 2 + 0.5, 0.0, 0.0, vs, ws, ctrl.fine_steps(pgrid))
    # Every forward arc here either approaches the wall or scores below standing still, so the
    # controller says BLOCKED (the recovery's back-up gets it off) rather than "driving" at zero.
    assert cmd.status == ControllerStatus.BLOCKED and (cmd.v, cmd.w) == (0.0, 0.0)
    away = (roll.x.max(axis=1) <= x0 + 1e-3) & ((np.abs(vs) > 1e-3) | (np.abs(ws) > 1e-3))
    assert 0 < cmd.valid_samples <= int(away.sum()) + 1  # only arcs that never close in (and standing still)
    recovery = Recovery(RecoveryConfig(), JACKAL)
    assert recovery.backup_clear(pgrid, (x0, 0.0, 0.0), 0.3)  # straight back, off the wall
    assert not recovery.backup_clear(pgrid, (x0, 0.0, math.pi), 0.3)  # backing into it


def navigator(timeout=0.5):
    cfg = PlannerConfig(controller=ControllerConfig(cruise_speed=0.5, goal_tolerance=0.3))
    return Navigator(JACKAL, cfg, input_timeout=timeout)


def test_navigator_zero_velocity_states():
    nav = navigator()
    grid = CostGrid(np.zeros((100, 100), np.int8), 0.1, -5.0, -5.0)
    assert nav.control(0.0).state == NavigatorState.WAITING
    nav.set_goal(3.0, 0.0, 0.0)
    assert nav.control(0.0).state == NavigatorState.NO_COSTMAP
    nav.set_costmap(grid, 0.0)
    assert nav.control(0.1).state == NavigatorState.NO_ODOMETRY
    nav.set_odometry(0.0, 0.0, 0.0, 0.0, 0.0, 0.1)
    assert nav.replan(0.2).ok
    cmd = nav.control(0.2)
    assert cmd.moving and cmd.v > 0
    stale = nav.control(0.51)  # the costmap arrived at 0.0
    assert stale.state == NavigatorState.STALE_COSTMAP and (stale.v, stale.w) == (0.0, 0.0)
    assert nav.replan(0.51) is None
    nav.set_costmap(grid, 0.55)
    assert nav.control(0.65).state == NavigatorState.STALE_ODOMETRY  # odometry from 0.1
    nav.set_odometry(2.8, 0.0, 0.0, 0.5, 0.0, 0.6)
    reached = nav.control(0.62)
    assert reached.state == NavigatorState.GOAL_REACHED and reached.v == 0.0
    nav.set_odometry(2.0, 0.0, 0.0, 0.0, 0.0, 0.7)  # pushed away: stays done
    assert nav.control(0.7).state == NavigatorState.GOAL_REACHED
    assert not nav.set_goal(3.0, 0.0, 0.7)  # the same goal re-sent changes nothing
    assert nav.control(0.7).state == NavigatorState.GOAL_REACHED
    assert nav.set_goal(-3.0, 0.0, 0.7)
    assert nav.replan(0.7).ok and nav.control(0.7).moving


def test_navigator_reports_no_path_and_the_reached_snapped_goal():
    data = np.zeros((100, 100), np.int8)
    yy, xx = np.mgrid[:100, :100]
    data[np.abs(np.hypot(yy - 50, xx - 80) - 10) < 1.5] = 100  # a moat around (3.05, 0.05)
    nav = navigator()
    nav.set_costmap(CostGrid(data, 0.1, -5.0, -5.0), 0.0)
    nav.set_odometry(-3.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    nav.set_goal(3.05, 0.05, 0.0)
    assert nav.replan(0.0).status == PlanStatus.NO_PATH
    cmd = nav.control(0.0)
    assert cmd.state == NavigatorState.NO_PATH and (cmd.v, cmd.w) == (0.0, 0.0)
    rock = np.zeros((100, 100), np.int8)
    rock[45:56, 75:86] = 100
    nav.set_costmap(CostGrid(rock, 0.1, -5.0, -5.0), 0.1)
    plan = nav.replan(0.1)
    assert plan.ok and plan.goal_moved
    nav.set_odometry(plan.target[0] - 0.1, plan.target[1], 0.0, 0.0, 0.0, 0.1)
    assert nav.control(0.1).state == NavigatorState.GOAL_REACHED
