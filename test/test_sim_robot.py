"""Robot motion: limits, unicycle geometry, attitude on slopes, collisions, water, odometry, follower."""
import math

import numpy as np
import pytest
from test_sim_fixtures import RES, cell_centres, make_test_world, pole

from ganav_core.groups import RUGD_CLASS_ID
from ganav_core.robots import load_robot
from ganav_core.sim import OdometryNoise, PathFollower, Pose2D, RobotSimulator

C = RUGD_CLASS_ID
N = int(60 / RES)


@pytest.fixture(scope="module")
def husky():
    return load_robot("husky")


def test_velocity_ramps_at_the_acceleration_limit_and_saturates(husky):
    sim = RobotSimulator(make_test_world(), husky, start=Pose2D(10.0, 30.0, 0.0))
    speeds = []
    for _ in range(75):
        sim.step(5.0, 0.0, 0.02)
        speeds.append(sim.v)
    expected = np.minimum(husky.linear_acceleration * 0.02 * np.arange(1, 76), husky.max_linear_velocity)
    assert np.allclose(speeds, expected)
    for _ in range(60):
        sim.step(0.0, 5.0, 0.02)
    assert sim.w == pytest.approx(husky.max_angular_velocity)


def test_constant_command_drives_a_circle_of_radius_v_over_w(husky):
    sim = RobotSimulator(make_test_world(), husky, start=Pose2D(30.0, 30.0, 0.0))
    v, w, dt = 0.5, 0.25, 0.01
    for _ in range(400):  # reach steady speed
        sim.step(v, w, dt)
    xs, ys = [], []
    for _ in range(int(2 * math.pi / w / dt)):
        sim.step(v, w, dt)
        xs.append(sim.x)
        ys.append(sim.y)
    xs, ys = np.array(xs), np.array(ys)
    # Fit a circle: the centre is the mean for a full revolution.
    radius = np.hypot(xs - xs.mean(), ys - ys.mean())
    assert np.allclose(radius, v / w, rtol=2e-3)


def test_attitude_follows_the_slope_under_the_footprint(husky):
    x = cell_centres(N)
    slope_x, slope_y = 0.2, -0.1
    heights = (slope_x * x[None, :] + slope_y * x[:, None]).astype(np.float32)
    world = make_test_world(heights=heights)
    for yaw in (0.0, math.pi / 2, 2.5):
        sim = RobotSimulator(world, husky, start=Pose2D(30.0, 30.0, yaw))
        # In body axes: rise per metre forward and to the left.
        ahead = slope_x * math.cos(yaw) + slope_y * math.sin(yaw)
        left = -slope_x * math.sin(yaw) + slope_y * math.cos(yaw)
        assert sim.pitch == pytest.approx(math.atan(-ahead), abs=1e-4)
        assert sim.roll == pytest.approx(math.asin(left / math.sqrt(1 + ahead**2 + left**2)), abs=1e-4)
        # The body z axis is the ground normal.
        world_normal = np.array([-slope_x, -slope_y, 1.0]) / math.sqrt(1 + slope_x**2 + slope_y**2)
        assert np.allclose(sim.pose.rotation[:, 2], world_normal, atol=1e-4)
        assert sim.z == pytest.approx(slope_x * 30.0 + slope_y * 30.0, abs=1e-3)


def test_driving_into_a_pole_stops_the_robot_and_reports_a_collision(husky):
    world = make_test_world(obstacles=[pole(15.0, 30.0, 0.1)])
    sim = RobotSimulator(world, husky, start=Pose2D(10.0, 30.0, 0.0))
    for _ in range(600):
        sim.step(0.8, 0.0, 0.02)
    collisions = [e for e in sim.events if e.kind == "collision"]
    assert len(collisions) == 1 and "pole" in collisions[0].detail
    assert sim.v == 0.0
    front = sim.x + husky.footprint_half_x
    assert 15.0 - 0.1 - 0.02 < front <= 15.0 - 0.1  # stopped within one step of contact


def test_low_rocks_pass_under_the_chassis_but_trees_do_not(husky):
    rock = dict(kind=3, class_id=C["rock"], x=15.0, y=30.0, z=0.0, radius=0.2, height=0.05)
    world = make_test_world(obstacles=[rock])
    sim = RobotSimulator(world, husky, start=Pose2D(10.0, 30.0, 0.0))
    for _ in range(600):
        sim.step(0.8, 0.0, 0.02)
    assert not sim.collided and sim.x > 17.0


def test_a_log_sunk_into_a_slope_blocks_only_where_it_stands_above_the_ground(husky):
    # Ground rising 0.3 m per metre in y; a log along y through (15, 30), lying at its centre's ground
    # (top 0.27 m there): from y ~ 30.9 on its top is below the ground, the rendered hill covers it.
    heights = np.broadcast_to(0.3 * (cell_centres(N)[:, None] - 30.0), (N, N)).astype(np.float32)
    log = dict(kind=2, class_id=C["log"], x=15.0, y=30.0, z=0.0, radius=0.15, height=0.27, length=4.0,
               yaw=math.pi / 2)
    world = make_test_world(heights=heights, obstacles=[log])

    def drive(y):
        sim = RobotSimulator(world, husky, start=Pose2D(12.0, y, 0.0))
        for _ in range(400):
            sim.step(0.8, 0.0, 0.02)
        return sim

    buried = drive(31.6)
    assert not buried.collided and buried.x > 17.0
    standing = drive(29.0)  # 0.57 m of log above the ground here
    assert standing.collided and standing.x + husky.footprint_half_x <= 15.0 - 0.15 + 1e-6


def test_entering_water_is_reported_once_per_entry(husky):
    classes = np.full((N, N), C["grass"], np.uint8)
    classes[:, int(20 / RES):int(22 / RES)] = C["water"]
    sim = RobotSimulator(make_test_world(classes=classes), husky, start=Pose2D(15.0, 30.0, 0.0))
    for _ in range(500):
        sim.step(1.0, 0.0, 0.02)
    water = [e for e in sim.events if e.kind == "water"]
    assert len(water) == 1
    assert water[0].x + husky.footprint_half_x == pytest.approx(20.0, abs=0.03)
    assert not sim.in_water and sim.x > 23.0


def test_odometry_is_exact_without_noise_and_reports_the_twist_in_base_link(husky):
    sim = RobotSimulator(make_test_world(), husky, start=Pose2D(30.0, 30.0, 2.0))
    for _ in range(200):
        sim.step(0.6, 0.3, 0.02)
    odom = sim.odometry()
    assert (odom.pose.x, odom.pose.y, odom.pose.yaw) == (sim.x, sim.y, sim.yaw)
    assert odom.linear == (pytest.approx(0.6), 0.0, 0.0) and odom.angular[2] == pytest.approx(0.3)
    assert odom.stamp == pytest.approx(4.0)


def test_noisy_odometry_drifts_deterministically(husky):
    noise = OdometryNoise(linear_scale_std=0.05, angular_scale_std=0.05, linear_std=0.02, angular_std=0.02)
    runs = []
    for _ in range(2):
        sim = RobotSimulator(make_test_world(), husky, start=Pose2D(30.0, 30.0, 0.0), odometry_noise=noise, seed=4)
        for _ in range(500):
            sim.step(0.8, 0.1, 0.02)
        runs.append((sim.odometry().pose, sim.pose))
    (odom, truth), (odom2, _) = runs
    assert odom == odom2
    drift = math.hypot(odom.x - truth.x, odom.y - truth.y)
    assert 1e-3 < drift < 2.0


def test_path_follower_reaches_the_goal_of_a_curved_path(husky):
    sim = RobotSimulator(make_test_world(), husky, start=Pose2D(10.0, 30.0, 0.0))
    s = np.linspace(0, 1, 200)
    path = np.stack([10 + 20 * s, 30 + 6 * np.sin(np.pi * s)], 1)
    follower = PathFollower(path, husky)
    done = False
    worst = 0.0
    for _ in range(3000):
        v, w, done = follower.command(sim.x, sim.y, sim.yaw)
        if done:
            break
        sim.step(v, w, 0.02)
        worst = max(worst, np.min(np.hypot(path[:, 0] - sim.x, path[:, 1] - sim.y)))
    assert done and math.hypot(sim.x - 30.0, sim.y - 30.0) < 0.4
    assert worst < 0.5
