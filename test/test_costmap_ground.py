"""The ground under a base_link that sits above it (robot.base_height): masks are projected onto the
plane z = -base_height, checked against an analytic ray-plane intersection built here; the LiDAR
filter's heights are measured from that ground."""
import dataclasses
import math

import numpy as np
import pytest

from ganav_core.costmap import Costmap, CostmapConfig
from ganav_core.geometry import rigid, rotation_rpy
from ganav_core.robots import LidarMount, load_robot

JACKAL = load_robot("jackal")  # camera 0.45 m above base_link, pitched 10 degrees down, 70 degree view
MAX_RANGE = 9.0


def _robot(base_height: float, lidar_z: float | None = None):
    robot = dataclasses.replace(JACKAL, limits=dataclasses.replace(JACKAL.limits, base_height=base_height))
    if lidar_z is not None:
        robot = dataclasses.replace(robot, lidar_mount=LidarMount(z=lidar_z))
    return robot


def _pixel_ray(u: float, v: float):
    """(camera origin, ray direction) in base_link of pixel (u, v), built by hand from the Jackal's mount:
    optical x (right) is base -y, optical y (down) and z (forward) are the body's -z and x pitched down."""
    camera = Costmap(CostmapConfig(), robot=JACKAL).camera
    mount = JACKAL.camera_mount
    p = math.radians(mount.pitch_down_deg)
    right, down, forward = np.array([0.0, -1.0, 0.0]), np.array([-math.sin(p), 0.0, -math.cos(p)]), \
        np.array([math.cos(p), 0.0, -math.sin(p)])
    direction = (u - camera.cx) / camera.fx * right + (v - camera.cy) / camera.fy * down + forward
    return np.array([mount.x, mount.y, mount.z]), direction


def _ground_point(u: float, v: float, base_height: float) -> np.ndarray:
    """Where pixel (u, v)'s ray meets the plane z = -base_height of base_link."""
    origin, direction = _pixel_ray(u, v)
    return origin + (-base_height - origin[2]) / direction[2] * direction


def _code(u, v):
    """A group id per pixel that differs from every neighbour's within a few pixels."""
    return (np.asarray(u) + 7 * np.asarray(v)) % 251


CODED = _code(*np.meshgrid(np.arange(640), np.arange(480))).astype(np.uint8)


def _pose_putting(point_base: np.ndarray, tilt: bool, target=(4.05, -2.35)) -> np.ndarray:
    """odom_T_base that puts a base_link point on the centre of the cell at odom `target`."""
    rotation = rotation_rpy(0.04, -0.06, 0.7) if tilt else rotation_rpy(0.0, 0.0, 0.7)
    pose = rigid(rotation, [0.0, 0.0, 0.3 if tilt else 0.0])
    moved = pose[:3, :3] @ point_base
    pose[0, 3], pose[1, 3] = target[0] - moved[0], target[1] - moved[1]
    return pose


def _pixels_on_the_ground(base_height: float, count: int = 25) -> list[tuple[int, int]]:
    rng = np.random.default_rng(11)
    pixels = []
    while len(pixels) < count:
        u, v = int(rng.integers(5, 635)), int(rng.integers(300, 475))
        point = _ground_point(u, v, base_height)
        if np.hypot(point[0] - JACKAL.camera_mount.x, point[1]) < MAX_RANGE - 1.0:
            pixels.append((u, v))
    return pixels


@pytest.mark.parametrize("tilt", [False, True])
@pytest.mark.parametrize("base_height", [0.0, 0.13])
def test_a_ground_point_takes_the_group_of_the_pixel_whose_ray_meets_it(base_height, tilt):
    costmap = Costmap(CostmapConfig(max_range=MAX_RANGE), robot=_robot(base_height))
    for u, v in _pixels_on_the_ground(base_height):
        point = _ground_point(u, v, base_height)
        pose = _pose_putting(point, tilt)
        costmap.window.recentre(pose[0, 3], pose[1, 3])
        geometry = costmap.window.geometry
        row, col = geometry.cell_of(4.05, -2.35)
        groups, in_view = costmap.projector.flat(CODED, geometry, pose)
        assert in_view[row, col] and groups[row, col] == CODED[v, u], (u, v)
        # The elevation projection's plane where nothing is measured is the same ground.
        heights = np.full((geometry.rows, geometry.cols), np.nan)
        surface, seen = costmap.projector.on_surface(CODED, geometry, pose, heights)
        assert seen[row, col] and surface[row, col] == CODED[v, u], (u, v)


def test_ignoring_the_base_height_puts_the_ground_nearer_by_the_height_over_the_camera_height():
    base_height = 0.13
    right = Costmap(CostmapConfig(max_range=MAX_RANGE), robot=_robot(base_height))
    wrong = Costmap(CostmapConfig(max_range=MAX_RANGE), robot=JACKAL)  # base_link taken for the ground
    camera_height = JACKAL.camera_mount.z + base_height  # above the ground
    ratios = []
    for u, v in _pixels_on_the_ground(base_height, 10):
        point = _ground_point(u, v, base_height)
        pose = _pose_putting(point, tilt=False)
        for costmap in (right, wrong):
            costmap.window.recentre(pose[0, 3], pose[1, 3])
        geometry = wrong.window.geometry
        row, col = geometry.cell_of(4.05, -2.35)
        assert right.projector.flat(CODED, geometry, pose)[0][row, col] == CODED[v, u]
        assert wrong.projector.flat(CODED, geometry, pose)[0][row, col] != CODED[v, u]
        # Where the wrong plane puts this pixel: the cell whose sampled pixel is nearest to it.
        su, sv, seen = wrong.projector.flat_pixels(geometry, pose)
        miss = np.where(seen, np.hypot(su - u, sv - v), np.inf)
        r, c = np.unravel_index(np.argmin(miss), miss.shape)
        cx, cy = geometry.cell_centres()
        camera_odom = pose @ np.array([JACKAL.camera_mount.x, JACKAL.camera_mount.y, 0.0, 1.0])
        true_distance = np.hypot(4.05 - camera_odom[0], -2.35 - camera_odom[1])
        wrong_distance = np.hypot(cx[r, c] - camera_odom[0], cy[r, c] - camera_odom[1])
        assert abs(wrong_distance - true_distance * JACKAL.camera_mount.z / camera_height) <= 0.1  # a cell
        ratios.append(1.0 - wrong_distance / true_distance)
    # 0.13 / 0.58: 22 % nearer for this camera (15 % for one 0.74 m above base_link).
    assert np.median(ratios) == pytest.approx(base_height / camera_height, abs=0.02)


def _scene_above_the_ground(rng) -> np.ndarray:
    """(N, 3) points by their height above flat ground: ground all round, a crown over cells whose
    ground the LiDAR never sees, a trunk and a low branch, the robot's own body."""
    clearance = Costmap(CostmapConfig(), robot=JACKAL).terrain.max_point_height_m
    ground = np.c_[rng.uniform(-6.0, 6.0, (6000, 2)), rng.normal(0.0, 0.005, 6000)]
    ground = ground[np.hypot(ground[:, 0] - 3.2, ground[:, 1] - 3.2) > 0.6]
    crown = np.c_[rng.uniform(2.8, 3.6, (300, 2)), rng.uniform(clearance + 0.02, clearance + 0.12, 300)]
    low_crown = np.c_[rng.uniform(2.8, 3.6, (300, 2)), rng.uniform(clearance - 0.12, clearance - 0.02, 300)]
    trunk = np.c_[np.full((40, 2), -2.55), np.linspace(0.0, clearance - 0.05, 40)]
    body = np.c_[rng.uniform(-0.3, 0.3, (200, 1)), rng.uniform(-0.25, 0.25, (200, 1)), rng.uniform(0.05, 0.6, 200)]
    return np.vstack([ground, crown, low_crown, trunk, body])


def test_the_point_filter_measures_heights_from_the_ground_under_a_raised_base_link():
    scene = _scene_above_the_ground(np.random.default_rng(5))
    lidar_height = 0.55  # above the ground, on both robots
    lidar_frame = scene - [0.0, 0.0, lidar_height]
    layers = {}
    for base_height in (0.0, 0.13):
        robot = _robot(base_height, lidar_z=lidar_height - base_height)
        costmap = Costmap(CostmapConfig(), robot=robot)
        summary = costmap.update_scan(lidar_frame, 1, np.eye(4))  # base_link at odom z 0, the ground below it
        w = costmap.window
        layers[base_height] = (summary.kept, w["count"].copy(), w["mean"] + base_height, w["zmax"] + base_height,
                               costmap.layer("elevation"))
    (kept_0, count_0, mean_0, top_0, cost_0), (kept_1, count_1, mean_1, top_1, cost_1) = layers[0.0], layers[0.13]
    assert kept_0 == kept_1 and (count_0 == count_1).all()
    known = count_0 > 0
    np.testing.assert_allclose(mean_1[known], mean_0[known], atol=1e-9)
    np.testing.assert_allclose(top_1[known], top_0[known], atol=1e-6)
    assert (cost_0 == cost_1).all()
    # What the filter kept: the lower crown, not the upper one; nothing of the body.
    clearance = Costmap(CostmapConfig(), robot=JACKAL).terrain.max_point_height_m
    assert top_0[known].max() < clearance
    assert (top_0[known] > clearance - 0.15).sum() >= 30
    assert not known[97:103, 97:103].any()  # the body's own cells (window centred on base_link)


def test_a_robot_on_the_ground_keeps_base_link_heights():
    robot = _robot(0.0)
    costmap = Costmap(CostmapConfig(), robot=robot)
    keep = costmap.point_filter
    assert keep.base_height == 0.0 and keep.body_top == pytest.approx(robot.lidar_mount.z + 0.1)
    assert costmap.projector.ground_z == 0.0
    raised = Costmap(CostmapConfig(), robot=_robot(0.13))
    assert raised.point_filter.body_top == pytest.approx(robot.lidar_mount.z + 0.13 + 0.1)
    assert raised.projector.ground_z == -0.13
