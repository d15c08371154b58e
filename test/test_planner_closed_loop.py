"""Closed loop in the synthetic world on a ground-truth costmap: the Navigator drives the simulated
robot to the goal without collisions or water, and stops outside water that walls the goal off."""
import dataclasses
import math

import cv2
import numpy as np

from ganav_core.grid import CostGrid
from ganav_core.planner import Navigator, NavigatorState, load_planner_config
from ganav_core.robots import load_robot
from ganav_core.sim import RobotSimulator, make_world
from ganav_core.sim.transforms import Pose2D
from ganav_core.sim.world import KIND_ID, WATER, groups_from_classes

# background, smooth, rough, bumpy, forbidden, obstacle (the costmap's default group costs)
GROUP_COST = np.array([-1, 0, 20, 50, 100, 100], np.int16)
RES = 0.1
HALF_WINDOW = 10.0  # m: a 20 m x 20 m robot-centred window, as the costmap publishes


def truth_costs(world, profile):
    """(costs int8, x0, y0): the world's ground truth as a costmap at 0.1 m (solid obstacles lethal)."""
    x0, x1, y0, y1 = world.extent
    cols, rows = int(round((x1 - x0) / RES)), int(round((y1 - y0) / RES))
    gx, gy = np.meshgrid(x0 + (np.arange(cols) + 0.5) * RES, y0 + (np.arange(rows) + 0.5) * RES)
    groups = groups_from_classes(world.class_at(gx, gy))
    costs = np.where(groups < 6, GROUP_COST[np.minimum(groups, 5)], -1).astype(np.int8)
    circles = world.obstacles.footprint_circles()
    index = circles[:, 3].astype(int)
    tall = world.obstacles.height[index] > profile.limits.ground_clearance
    solid = (world.obstacles.kind[index] != KIND_ID["rock"]) | tall
    mask = np.zeros(costs.shape, np.uint8)
    for x, y, r, _ in circles[solid]:
        cv2.circle(mask, (int(round((x - x0) / RES - 0.5)), int(round((y - y0) / RES - 0.5))),
                   int(math.ceil(r / RES)), 1, -1)
    costs[mask > 0] = 100
    return costs, x0, y0


def window(costs, x0, y0, x, y) -> CostGrid:
    """The robot-centred window (unknown beyond the world), aligned with the truth grid's cells."""
    n = int(round(2 * HALF_WINDOW / RES))
    c0, r0 = int(math.floor((x - HALF_WINDOW - x0) / RES)), int(math.floor((y - HALF_WINDOW - y0) / RES))
    out = np.full((n, n), -1, np.int8)
    rs = slice(max(r0, 0), min(r0 + n, costs.shape[0]))
    cs = slice(max(c0, 0), min(c0 + n, costs.shape[1]))
    out[rs.start - r0 : rs.stop - r0, cs.start - c0 : cs.stop - c0] = costs[rs, cs]
    return CostGrid(out, RES, x0 + c0 * RES, y0 + r0 * RES)


def drive(world, robot, goal, start=None, limit_s=200.0):
    """Costmap and replan at 2 Hz, control at 10 Hz, physics at 50 Hz; returns (sim, states, time)."""
    profile = load_robot(robot)
    costs, x0, y0 = truth_costs(world, profile)
    sim = RobotSimulator(world, profile, start=start)
    nav = Navigator(profile, load_planner_config(robot), input_timeout=0.5)
    nav.set_goal(goal[0], goal[1], 0.0)
    states = []
    for tick in range(int(limit_s * 10)):
        t = tick * 0.1
        nav.set_odometry(sim.x, sim.y, sim.yaw, sim.v, sim.w, t)
        if tick % 5 == 0:
            nav.set_costmap(window(costs, x0, y0, sim.x, sim.y), t)
            nav.replan(t)
        cmd = nav.control(t)
        states.append(cmd.state)
        if cmd.state == NavigatorState.GOAL_REACHED:
            break
        for _ in range(5):
            sim.step(cmd.v, cmd.w, 0.02)
    return sim, states, t


def test_jackal_reaches_the_trail_goal_without_collision_or_water():
    world = make_world("trail", 1)
    sim, states, t = drive(world, "jackal", (world.goal.x, world.goal.y))
    assert states[-1] == NavigatorState.GOAL_REACHED, f"stopped in {states[-1]} after {t:.0f} s"
    assert math.hypot(sim.x - world.goal.x, sim.y - world.goal.y) < 0.3
    assert not sim.collided and not sim.entered_water, sim.events
    assert t < 160.0  # 65 m straight-line at a 0.65 m/s cruise: well under that
    assert states.count(NavigatorState.BLOCKED) == 0


def toward_goal(world, metres):
    heading = math.atan2(world.goal.y - world.start.y, world.goal.x - world.start.x)
    return heading, (world.start.x + metres * math.cos(heading), world.start.y + metres * math.sin(heading))


def test_husky_crosses_a_stretch_of_off_road_terrain():
    world = make_world("off_road", 2)
    _, goal = toward_goal(world, 20.0)
    sim, states, t = drive(world, "husky", goal, limit_s=90.0)
    assert states[-1] == NavigatorState.GOAL_REACHED, f"stopped in {states[-1]} after {t:.0f} s"
    assert not sim.collided and not sim.entered_water, sim.events


def test_a_goal_walled_off_by_water_stops_the_robot_outside_the_water():
    world = make_world("walkway", 1)
    start = world.start
    heading, goal = toward_goal(world, 9.0)
    classes = world.class_map.copy()
    x0, y0 = world.origin
    rows, cols = np.mgrid[: classes.shape[0], : classes.shape[1]]
    ring = np.abs(np.hypot((cols + 0.5) * world.resolution + x0 - goal[0],
                           (rows + 0.5) * world.resolution + y0 - goal[1]) - 2.5) < 0.6
    classes[ring] = WATER
    walled = dataclasses.replace(world, class_map=classes)
    sim, states, _t = drive(walled, "jackal", goal, start=Pose2D(start.x, start.y, heading), limit_s=40.0)
    assert not sim.entered_water and not sim.collided, sim.events
    # No path, the recovery behaviours in turn, then a clear stop until a new goal.
    assert NavigatorState.NO_PATH in states and NavigatorState.RECOVERING in states
    assert states[-1] == NavigatorState.RECOVERY_FAILED and states[-10:] == [NavigatorState.RECOVERY_FAILED] * 10
    assert math.hypot(sim.x - goal[0], sim.y - goal[1]) > 2.5 + 0.6
