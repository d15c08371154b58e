"""Recovery behaviours on hand-built costmaps, closed loop with a unicycle that follows the commands:
the progress checker fires and the behaviours run in order; a robot boxed in on three sides backs
out and reaches a goal behind the box; a blocked back-up or spin is skipped; giving up is a state."""
import math
from dataclasses import replace

import cv2
import numpy as np
import pytest

from ganav_core.grid import CostGrid
from ganav_core.planner import NavigatorState, load_planner_config
from ganav_core.planner.navigator import Navigator
from ganav_core.planner.recovery import ProgressChecker, RecoveryConfig
from ganav_core.planner.states import PlanStatus
from ganav_core.robots import load_robot

JACKAL = load_robot("jackal")
RES = 0.05


def grid_with(*boxes, size=12.0) -> CostGrid:
    """A free grid centred on the origin with lethal axis-aligned boxes (x0, x1, y0, y1)."""
    n = int(round(size / RES))
    data = np.zeros((n, n), np.int8)
    for x0, x1, y0, y1 in boxes:
        c0, c1 = int(round((x0 + size / 2) / RES)), int(round((x1 + size / 2) / RES))
        r0, r1 = int(round((y0 + size / 2) / RES)), int(round((y1 + size / 2) / RES))
        data[r0:r1, c0:c1] = 100
    return CostGrid(data, RES, -size / 2, -size / 2)


def footprint_hits(grid: CostGrid, x: float, y: float, yaw: float) -> bool:
    """Oracle: the footprint rectangle against every lethal cell square (OpenCV polygon intersection)."""
    hx, hy = JACKAL.footprint_half_x, JACKAL.footprint_half_y
    c, s = math.cos(yaw), math.sin(yaw)
    foot = np.asarray([[x + c * px - s * py, y + s * px + c * py]
                       for px, py in ((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy))], np.float32)
    rows, cols = np.nonzero(grid.data >= 100)
    cx, cy = grid.cell_to_world(rows, cols)
    near = np.hypot(cx - x, cy - y) < math.hypot(hx, hy) + RES
    for px, py in zip(cx[near], cy[near]):
        h = RES / 2
        cell = np.asarray([[px - h, py - h], [px + h, py - h], [px + h, py + h], [px - h, py + h]], np.float32)
        if cv2.intersectConvexConvex(foot, cell)[0] > 1e-9:
            return True
    return False


def drive(nav: Navigator, grid: CostGrid, pose, seconds: float, frozen: bool = False, dt: float = 0.1):
    """Closed loop at 10 Hz (replans at 2 Hz); `frozen`: the robot does not move whatever it is told.
    Returns (poses, states, details, clears)."""
    x, y, yaw = pose
    v = w = 0.0
    poses, states, details, clears = [], [], [], []
    for k in range(int(round(seconds / dt))):
        t = k * dt
        nav.set_costmap(grid, t)
        nav.set_odometry(x, y, yaw, v, w, t)
        if k % 5 == 0:
            nav.replan(t)
        cmd = nav.control(t)
        states.append(cmd.state)
        details.append(cmd.detail)
        if cmd.clear_radius > 0:
            clears.append(cmd.clear_radius)
        if not frozen:
            v, w = cmd.v, cmd.w
            yaw += w * dt
            x += v * dt * math.cos(yaw)
            y += v * dt * math.sin(yaw)
        poses.append((x, y, yaw))
        if cmd.state in (NavigatorState.GOAL_REACHED, NavigatorState.RECOVERY_FAILED):
            break
    return poses, states, details, clears


def jackal_navigator(reverse_speed: float | None = None, **recovery) -> Navigator:
    config = load_planner_config("jackal")
    config = replace(config, recovery=replace(config.recovery, **recovery))
    if reverse_speed is not None:
        config = replace(config, controller=replace(config.controller, reverse_speed=reverse_speed))
    return Navigator(JACKAL, config, input_timeout=0.5)


def test_progress_checker_is_nav2s_radius_in_time():
    checker = ProgressChecker(0.5, 10.0)
    assert checker.check(0.0, 0.0, 0.0) and checker.check(0.3, 0.0, 9.9)
    assert not checker.check(0.4, 0.0, 10.0)  # 10 s without getting 0.5 m from where it was at t = 0
    assert checker.check(0.5, 0.0, 10.1)  # 0.5 m: progress, a new anchor
    assert checker.check(0.5, 0.0, 20.0) and not checker.check(0.5, 0.0, 20.1)


def test_the_progress_checker_fires_and_the_behaviours_run_in_order_then_it_gives_up():
    nav = jackal_navigator()
    nav.set_goal(4.0, 0.0, 0.0)
    _, states, details, clears = drive(nav, grid_with(), (0.0, 0.0, 0.0), 200.0, frozen=True)
    first = states.index(NavigatorState.RECOVERING)
    assert first * 0.1 == pytest.approx(10.0, abs=0.15)  # Nav2's 0.5 m in 10 s
    assert all(s == NavigatorState.DRIVING for s in states[:first])
    assert nav.recovery.history == ["clear", "backup", "spin", "wait", "clear", "backup"]
    assert clears == [3.0, 3.0]
    assert states[-1] == NavigatorState.RECOVERY_FAILED
    assert "no progress after 6 recovery behaviours (clear, backup, spin, wait, clear, backup)" in details[-1]
    nav.set_goal(-4.0, 0.0, 200.0)  # a new goal starts afresh
    assert nav.recovery.attempts == 0 and not nav.recovery.exhausted


def test_a_robot_boxed_in_on_three_sides_backs_out_and_reaches_the_goal_behind():
    # A pocket 0.8 m wide and 1 m deep opening towards -x; the Jackal inside, nose in, too long
    # to turn (its footprint padded by 0.1 m is 0.71 x 0.63 m, 0.95 m across). The goal lies behind
    # the pocket's end.
    pocket = grid_with((0.0, 1.1, 0.4, 0.5), (0.0, 1.1, -0.5, -0.4), (1.0, 1.1, -0.5, 0.5))
    start = (0.45, 0.0, 0.0)
    # The controller backs along the path (behind it) as soon as neither turn is clear: no recovery.
    nav = jackal_navigator()
    nav.set_goal(2.5, 0.0, 0.0)
    poses, states, details, _ = drive(nav, pocket, start, 150.0)
    assert not any(footprint_hits(pocket, *p) for p in poses[::2])
    out = next(i for i, p in enumerate(poses) if p[0] < start[0] - 0.25)
    assert all(s == NavigatorState.DRIVING for s in states[:out]) and abs(poses[out][2]) < 0.05  # straight back
    assert nav.recovery.total == 0
    assert states[-1] == NavigatorState.GOAL_REACHED, (states[-1], details[-1], nav.recovery.history)
    assert math.hypot(poses[-1][0] - 2.5, poses[-1][1]) < 0.35
    # A controller that never reverses leaves it to the recovery's back-up.
    nav = jackal_navigator(reverse_speed=0.0)
    nav.set_goal(2.5, 0.0, 0.0)
    poses, states, details, _ = drive(nav, pocket, start, 150.0)
    assert not any(footprint_hits(pocket, *p) for p in poses[::2])
    backed = [p for p, s, d in zip(poses, states, details) if s == NavigatorState.RECOVERING and "backing up" in d]
    assert backed and min(p[0] for p in backed) < start[0] - 0.25  # it backed straight out
    assert nav.recovery.total >= 2
    assert states[-1] == NavigatorState.GOAL_REACHED, (states[-1], details[-1], nav.recovery.history)
    assert math.hypot(poses[-1][0] - 2.5, poses[-1][1]) < 0.35


def test_a_blocked_backup_and_spin_are_skipped_not_driven():
    # Boxed in on all four sides, tight: no back-up or spin is safe, so every behaviour but clear and
    # wait is skipped.
    box = grid_with((-0.55, 0.55, 0.33, 0.45), (-0.55, 0.55, -0.45, -0.33), (0.4, 0.55, -0.45, 0.45),
                    (-0.55, -0.4, -0.45, 0.45))
    nav = jackal_navigator(max_attempts=4)
    nav.set_goal(3.0, 0.0, 0.0)
    poses, states, _, _ = drive(nav, box, (0.0, 0.0, 0.0), 120.0)
    # Skipped behaviours do not count: four that ran (clear, wait, clear, wait).
    assert nav.recovery.history == ["clear", "backup (blocked)", "spin (blocked)", "wait"] * 2
    assert states[-1] == NavigatorState.RECOVERY_FAILED
    # It may turn a little inside the box (its footprint as it is, not the padded one, is what must
    # not touch), but it never touches and never gets out.
    assert not any(footprint_hits(box, *p) for p in poses)
    assert max(math.hypot(x, y) for x, y, _ in poses) < 0.05


def test_a_robot_swinging_between_two_plans_trips_the_slow_progress_checker():
    # Back and forth over 0.6 m every 3 s: Nav2's checker (0.5 m in 10 s) is satisfied for ever,
    # the slow one (2 m in 30 s) fires after 30 s.
    def first_recovery(**config):
        recovery = jackal_navigator(**config).recovery
        for k in range(900):
            t = k * 0.1
            x = 0.6 * abs(((t / 3.0) % 2.0) - 1.0)
            if recovery.watch(False, (x, 0.0, 0.0), t):
                return t
        return None

    assert first_recovery() == pytest.approx(30.0, abs=0.15)
    assert first_recovery(slow_progress_time=600.0) is None
    # A robot that keeps moving on is never stopped, however winding its way.
    recovery = jackal_navigator().recovery
    assert not any(recovery.watch(False, (0.3 * k * 0.1, 0.5 * math.sin(k * 0.1), 0.0), k * 0.1) for k in range(900))


def test_a_robot_swinging_wide_but_no_nearer_the_goal_trips_the_goal_progress_checker():
    # Back and forth over 5 m across the way every 8 s, 20 m from the goal: both radius checkers are
    # satisfied for ever (it keeps getting 2 m from its anchor); neither the straight-line nor the
    # along-plan distance to the goal beats its best by 1 m, so the goal check fires after 40 s.
    goal = (20.0, 0.0)

    def first_recovery(route=True, **config):
        recovery = jackal_navigator(**config).recovery
        for k in range(1200):
            t = k * 0.1
            y = 5.0 * abs(((t / 8.0) % 2.0) - 1.0) - 2.5
            straight = math.hypot(goal[0], goal[1] - y)
            if recovery.watch(False, (0.0, y, 0.0), t, straight, straight + 1.5 if route else None):
                return t
        return None

    assert first_recovery() == pytest.approx(40.0, abs=0.15)
    assert first_recovery(route=False) == pytest.approx(40.0, abs=0.15)
    assert first_recovery(goal_progress_time=600.0) is None
    # Without the goal check, the same swing never stops: the radius checkers alone miss it.
    recovery = jackal_navigator().recovery
    assert not any(recovery.watch(False, (0.0, 5.0 * abs((((k * 0.1) / 8.0) % 2.0) - 1.0) - 2.5, 0.0), k * 0.1)
                   for k in range(1200))


def test_a_long_detour_along_the_plan_is_progress_though_the_goal_gets_further():
    # Driving 60 s straight away from the goal at 0.5 m/s (the plan goes round a lake): the
    # straight-line distance grows, the distance along the plan shrinks, so no recovery starts.
    recovery = jackal_navigator().recovery
    fired = [recovery.watch(False, (-0.05 * k, 0.0, math.pi), k * 0.1, 10.0 + 0.05 * k, 60.0 - 0.05 * k)
             for k in range(600)]
    assert not any(fired)
    # The same drive with no plan to measure along: only the straight line counts, and it fires.
    recovery = jackal_navigator().recovery
    fired = [recovery.watch(False, (-0.05 * k, 0.0, math.pi), k * 0.1, 10.0 + 0.05 * k) for k in range(600)]
    assert any(fired) and fired.index(True) * 0.1 == pytest.approx(40.0, abs=0.15)


def test_route_distance_is_the_rest_of_the_plan_then_straight_to_the_goal():
    # An L-shaped plan (0,0) -> (4,0) -> (4,3) ending at the window's edge, goal at (4,7); the robot
    # at (1,0.2): 3 m to the corner (from the path point at x=1), 3 m up, 4 m on to the goal, plus
    # the 0.2 m from the robot to the path.
    nav = jackal_navigator()
    grid = grid_with()
    nav.set_costmap(grid, 0.0)
    nav.set_odometry(1.0, 0.2, 0.0, 0.0, 0.0, 0.0)
    nav.set_goal(4.0, 7.0, 0.0)
    path = np.concatenate([np.stack([np.linspace(0, 4, 81), np.zeros(81)], 1),
                           np.stack([np.full(60, 4.0), np.linspace(0.05, 3, 60)], 1)])
    nav.plan = replace(nav.replan(0.0), path=path)
    assert nav.route_distance() == pytest.approx(0.2 + 3.0 + 3.0 + 4.0, abs=1e-6)
    nav.plan = replace(nav.plan, status=PlanStatus.NO_PATH)
    assert nav.route_distance() is None


def test_where_the_robot_stalled_is_kept_off_so_the_next_plan_takes_another_gap():
    # A wall across the way with a tight gap on the straight line (0.9 m: 0.45 m clearance at its
    # centre) and a wide one (1.5 m) 3 m aside. The robot, frozen, makes no progress through the
    # tight gap; after the first recovery the search keeps off it and plans through the wide one.
    wall = grid_with((1.0, 1.2, -6.0, -0.45), (1.0, 1.2, 0.45, 2.5), (1.0, 1.2, 4.0, 6.0))
    nav = jackal_navigator()
    nav.set_goal(3.0, 0.0, 0.0)
    nav.set_costmap(wall, 0.0)
    nav.set_odometry(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    through_tight = nav.replan(0.0)
    assert through_tight.ok and np.abs(through_tight.path[:, 1]).max() < 0.3
    drive(nav, wall, (0.0, 0.0, 0.0), 10.5, frozen=True)
    assert nav.recovery.total == 1 and len(nav.avoid) == 1
    ax, ay = nav.avoid[0]
    assert 0.9 <= ax <= 1.3 and abs(ay) < 0.2  # the tight gap
    detour = nav.replan(10.5)
    assert detour.ok and detour.path[:, 1].max() > 2.5  # through the wide gap
    # Where the kept-off spot is the only way, the search forgets it rather than find no path.
    only_tight = grid_with((1.0, 1.2, -2.0, -0.45), (1.0, 1.2, 0.45, 2.0), (1.0, 5.0, 1.8, 2.0),
                           (1.0, 5.0, -2.0, -1.8), (4.8, 5.0, -2.0, 2.0))  # the goal's room: one way in
    nav.set_costmap(only_tight, 10.6)
    back = nav.replan(10.6)
    assert back.ok and np.abs(back.path[:, 1]).max() < 0.3 and nav.avoid == []
    nav.avoid = [(1.1, 0.0)]
    nav.set_goal(3.0, 1.0, 11.0)  # a new goal forgets them
    assert nav.avoid == []
    # A stall in the open (no tight spot ahead) remembers nothing.
    open_nav = jackal_navigator()
    open_nav.set_goal(3.0, 0.0, 0.0)
    drive(open_nav, grid_with(), (0.0, 0.0, 0.0), 10.5, frozen=True)
    assert open_nav.recovery.total == 1 and open_nav.avoid == []


def test_recovery_config_names_a_bad_behaviour():
    from ganav_core.errors import ConfigError

    with pytest.raises(ConfigError, match=r"recovery\.behaviours"):
        RecoveryConfig(behaviours=("clear", "dance"))



def swing(progress_per_swing: float, seconds: float = 2000.0):
    """A robot swinging 5 m across the way (covering metres, far more than reset_distance from where
    the first recovery began) with wait-only recoveries; it gets `progress_per_swing` m nearer the
    goal, 200 m ahead, every 16 s swing. Returns (time it gave up or None, the Recovery)."""
    recovery = jackal_navigator(behaviours=("wait",), wait_time=1.0).recovery
    for k in range(int(seconds / 0.1)):
        t = k * 0.1
        y = 5.0 * abs(((t / 8.0) % 2.0) - 1.0) - 2.5
        x = progress_per_swing * t / 16.0
        pose = (x, y, 0.0)
        if recovery.active or recovery.watch(False, pose, t, math.hypot(200.0 - x, y)):
            recovery.step(None, pose, t)
        if recovery.exhausted:
            return t, recovery
    return None, recovery


def test_swinging_far_from_where_recovery_began_is_not_progress_so_attempts_run_out():
    # Every 40 s the goal check fires (never 1 m nearer the goal); the swing takes the robot 5 m
    # from where the first recovery began, which is no reason to start counting again: 6 attempts,
    # then it gives up (7 checks of 40 s, 6 waits of 1 s).
    gave_up, recovery = swing(0.0)
    assert recovery.total == 6 and gave_up == pytest.approx(7 * 40.0 + 6 * 1.0, abs=2.0)
    # 1.5 m nearer per swing beats the goal check's 1 m in 40 s: no recovery at all.
    gave_up, recovery = swing(1.5)
    assert gave_up is None and recovery.total == 0
    # 0.3 m per swing: the checks fire every 41 s, but every third attempt finds the robot 2 m
    # nearer the goal than where the run of attempts began, so it starts counting again.
    gave_up, recovery = swing(0.3)
    assert gave_up is None and recovery.total > 2 * 6
    assert recovery.attempts <= 3
    # The log keeps every behaviour since the goal; the history only those since the count reset.
    assert recovery.log == ["wait"] * recovery.total and len(recovery.history) == recovery.attempts


def test_without_goal_distances_moving_away_from_where_recovery_began_resets_the_count():
    # A caller that gives no goal distance: the distance moved is all there is to go by.
    recovery = jackal_navigator(behaviours=("wait",), wait_time=1.0).recovery
    assert recovery.watch(True, (0.0, 0.0, 0.0), 0.0) is False
    assert recovery.watch(True, (0.0, 0.0, 0.0), 2.0)  # stalled for 2 s
    recovery.step(None, (0.0, 0.0, 0.0), 2.0)
    recovery.step(None, (0.0, 0.0, 0.0), 3.0)
    assert not recovery.active and recovery.attempts == 1
    recovery.watch(False, (1.9, 0.0, 0.0), 3.1)
    assert recovery.attempts == 1
    recovery.watch(False, (0.0, 2.0, 0.0), 3.2)
    assert recovery.attempts == 0
