"""The event-driven schedule: publish gate, command and replan decisions, and the navigator's test of
whether a new costmap blocks the current path (hand-built grids)."""
import math

import numpy as np
import pytest

from ganav_core.grid import CostGrid
from ganav_core.planner.config import load_planner_config
from ganav_core.planner.navigator import Navigator
from ganav_core.planner.schedule import CommandSchedule, PublishGate
from ganav_core.robots import load_robot


def test_publish_gate_caps_the_rate_and_the_share_of_time_spent_publishing():
    gate = PublishGate(max_rate=10.0, max_duty=0.5)
    assert gate.ready(0.0)
    gate.published(0.0, took=0.01)
    assert not gate.ready(0.05) and gate.ready(0.1)
    gate.published(0.1, took=0.08)  # a slow publish: the next waits until it is at most half the time
    assert not gate.ready(0.2) and not gate.ready(0.25) and gate.ready(0.26)


def test_a_new_costmap_gets_a_command_at_once_odometry_only_at_the_control_rate():
    s = CommandSchedule(control_rate=10.0, replan_rate=2.0, max_replan_rate=10.0)
    assert s.control_due(0.0)
    s.controlled(0.0)
    assert not s.control_due(0.03)  # odometry 30 ms later: capped
    s.costmap_arrived()
    assert s.control_due(0.04)  # a costmap: now, not at the next tick
    s.controlled(0.04)
    assert not s.control_due(0.1) and s.control_due(0.14)  # the period counts from the last command
    s.controlled(0.14)
    s.costmap_arrived()
    assert not s.control_due(0.14)  # a paused simulated clock: no second command at one instant
    # Odometry at exactly the control rate (50 Hz ticks, 10 Hz control) never skips one.
    s = CommandSchedule(control_rate=10.0, replan_rate=2.0)
    fired = []
    for k in range(100):
        t = k * 0.02
        if s.control_due(t):
            s.controlled(t)
            fired.append(k)
    assert np.all(np.diff(fired) == 5)


def test_a_blocked_path_replans_at_once_within_the_cap_else_at_the_period():
    s = CommandSchedule(control_rate=10.0, replan_rate=2.0, max_replan_rate=5.0)
    assert s.replan_due(0.0)
    s.replanned(0.0)
    s.costmap_arrived(path_blocked=False)
    assert not s.replan_due(0.3)
    s.costmap_arrived(path_blocked=True)
    assert not s.replan_due(0.15)  # within 1 / max_replan_rate of the last replan
    assert s.replan_due(0.2)
    s.replanned(0.2)
    assert not s.replan_due(0.5) and s.replan_due(0.7)
    s.replanned(0.7)
    assert s.reasons == {"period": 2, "blocked": 1}


def _grid(data: np.ndarray) -> CostGrid:
    return CostGrid(data=data.astype(np.int8), resolution=0.1, origin_x=-5.0, origin_y=-5.0)


@pytest.fixture
def navigator() -> Navigator:
    nav = Navigator(load_robot("jackal"), load_planner_config("jackal"), input_timeout=5.0)
    nav.set_costmap(_grid(np.zeros((100, 100))), 0.0)
    nav.set_odometry(-3.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    nav.set_goal(3.0, 0.0, 0.0)
    assert nav.replan(0.0).ok
    return nav


def test_an_obstacle_on_the_path_ahead_blocks_it_one_beside_or_behind_does_not(navigator):
    assert not navigator.path_blocked()
    free = np.zeros((100, 100))
    beside, behind, ahead = free.copy(), free.copy(), free.copy()
    beside[70:75, 48:53] = 100  # 2 m to the side of the straight path
    behind[48:53, 10:13] = 100  # behind the robot (x = -4 m)
    ahead[47:54, 69:72] = 100  # across the path at x = 2 m
    for data, expected in ((beside, False), (behind, False), (ahead, True)):
        navigator.set_costmap(_grid(data), 0.1)
        assert navigator.path_blocked() is expected
    # The robot's own neighbourhood blocked (it drove close to a rock) is not the path being blocked.
    near = free.copy()
    near[44:48, 18:22] = 100  # 0.2 m beside the robot at (-3, 0)
    navigator.set_costmap(_grid(near), 0.2)
    assert not navigator.path_blocked()
    # A replan on the blocked map goes around: the new path is free again.
    navigator.set_costmap(_grid(ahead), 0.3)
    plan = navigator.replan(0.3)
    assert plan.ok and not navigator.path_blocked()
    assert np.abs(plan.path[:, 1]).max() > 0.3 and math.isclose(plan.path[-1, 0], 3.0, abs_tol=0.15)
