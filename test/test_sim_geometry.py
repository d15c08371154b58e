"""Geometry oracles for the synthetic camera and LiDAR: flat ground, tilted robots, a known tree.

Expected values come from independent constructions: extrinsics from scipy rotations and a
hand-written optical matrix, projection with cv2.projectPoints, analytic ray-plane and
ray-cylinder geometry.
"""
import math

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from test_sim_fixtures import make_test_world, pole, tree

from ganav_core.groups import RUGD_CLASS_ID
from ganav_core.robots import CameraMount, CameraSpec, LidarMount, LidarSpec
from ganav_core.sim.camera import CameraRenderer, camera_intrinsics, camera_pose
from ganav_core.sim.lidar import Lidar, lidar_pose
from ganav_core.sim.obstacle_pass import centres_in_sensor_frame
from ganav_core.sim.raycast import primitives_of
from ganav_core.sim.transforms import Pose3D

SKY = RUGD_CLASS_ID["sky"]
TREE = RUGD_CLASS_ID["tree"]
# Optical axes (x right, y down, z forward) in a body frame (x forward, y left, z up), written out.
OPTICAL_IN_BODY = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], float)


def independent_extrinsics(pose: Pose3D, mount: CameraMount):
    """world <- camera_optical rotation and origin, built with scipy (intrinsic Z-Y-X Euler angles)."""
    r_wb = Rotation.from_euler("ZYX", [pose.yaw, pose.pitch, pose.roll]).as_matrix()
    r_bc = Rotation.from_euler("ZYX", np.radians([mount.yaw_deg, mount.pitch_down_deg, mount.roll_deg])).as_matrix()
    r_wo = r_wb @ r_bc @ OPTICAL_IN_BODY
    origin = np.array([pose.x, pose.y, pose.z]) + r_wb @ np.array([mount.x, mount.y, mount.z])
    return r_wo, origin


def test_intrinsics_match_the_field_of_view():
    k = camera_intrinsics(CameraSpec(640, 480, 70.0))
    assert k.fx == pytest.approx(320.0 / math.tan(math.radians(35.0)))
    assert (k.cx, k.cy) == (319.5, 239.5)
    assert np.allclose(k.P[:, :3], k.K) and np.allclose(k.P[:, 3], 0.0)


@pytest.mark.parametrize("roll,pitch,yaw", [(0.0, 0.0, 0.0), (0.06, -0.05, 0.7), (-0.08, 0.1, -2.0)])
def test_flat_ground_pixels_hit_the_analytic_point_and_carry_its_class(roll, pitch, yaw):
    world = make_test_world()
    spec = CameraSpec(160, 120, 70.0)
    mount = CameraMount(x=0.2, y=0.05, z=0.6, pitch_down_deg=12.0, yaw_deg=5.0, roll_deg=2.0)
    pose = Pose3D(25.0, 30.0, 0.0, roll, pitch, yaw)
    renderer = CameraRenderer(world, spec, mount)
    _, classes = renderer.render(pose)
    r_wo, origin = independent_extrinsics(pose, mount)
    assert np.allclose(camera_pose(pose, mount)[:3, :3], r_wo) and np.allclose(camera_pose(pose, mount)[:3, 3], origin)

    k = renderer.intrinsics
    u, v = np.meshgrid(np.arange(k.width), np.arange(k.height))
    rays = np.stack([(u - k.cx) / k.fx, (v - k.cy) / k.fy, np.ones_like(u, float)], -1)
    rays /= np.linalg.norm(rays, axis=-1, keepdims=True)
    d = rays @ r_wo.T
    with np.errstate(divide="ignore"):
        t = np.where(d[..., 2] < 0, -origin[2] / d[..., 2], np.inf)
    horizontal = t * np.hypot(d[..., 0], d[..., 1])
    ground = np.isfinite(t) & (horizontal < renderer.caster.r_max * 0.99)
    assert ground.sum() > 0.3 * ground.size and (~ground).sum() > 0.05 * ground.size
    rendered = renderer.range_image
    assert np.allclose(rendered[ground], t[ground], rtol=2e-4, atol=1e-4)
    hit = origin + t[ground][:, None] * d[ground]
    assert np.array_equal(classes[ground], world.class_at(hit[:, 0], hit[:, 1]))
    assert np.all(classes[~ground & (d[..., 2] >= 0)] == SKY)


def test_a_world_point_projects_where_its_class_is_rendered():
    world = make_test_world()
    spec = CameraSpec(320, 240, 70.0)
    mount = CameraMount(x=0.15, z=0.45, pitch_down_deg=10.0)
    pose = Pose3D(20.0, 30.0, 0.0, 0.04, -0.03, 0.25)
    renderer = CameraRenderer(world, spec, mount)
    _, classes = renderer.render(pose)
    r_wo, origin = independent_extrinsics(pose, mount)
    r_ow = r_wo.T
    rvec, _ = cv2.Rodrigues(r_ow)
    tvec = -r_ow @ origin
    rng = np.random.default_rng(1)
    points = np.stack([rng.uniform(21.0, 32.0, 800), rng.uniform(26.0, 38.0, 800), np.zeros(800)], 1)
    pixels, _ = cv2.projectPoints(points, rvec, tvec, renderer.intrinsics.K, np.zeros(5))
    pixels = pixels.reshape(-1, 2)
    in_front = (points - origin) @ r_wo[:, 2] > 0
    col, row = np.rint(pixels[:, 0]).astype(int), np.rint(pixels[:, 1]).astype(int)
    inside = in_front & (col >= 0) & (col < spec.width) & (row >= 0) & (row < spec.height)
    points, col, row = points[inside], col[inside], row[inside]
    assert len(points) > 200
    k = renderer.intrinsics

    def ground(u, v):
        ray = np.stack([(u - k.cx) / k.fx, (v - k.cy) / k.fy, np.ones_like(u)], -1) @ r_wo.T
        return origin + (-origin[2] / ray[:, 2])[:, None] * ray

    # The pixel's ground footprint (its four corners) contains the point that projects into it ...
    corners = np.stack([ground(col + du, row + dv) for du, dv in ((-.5, -.5), (.5, -.5), (.5, .5), (-.5, .5))], 1)
    lo, hi = corners.min(axis=1), corners.max(axis=1)
    assert np.all((points[:, :2] >= lo[:, :2] - 1e-6) & (points[:, :2] <= hi[:, :2] + 1e-6))
    # ... and where that footprint lies in one class square, the rendered class is the point's class.
    cells = np.floor(corners[..., :2])
    one_class = np.all(cells == cells[:, :1], axis=(1, 2))
    assert one_class.sum() > 150
    expected = world.class_at(points[one_class, 0], points[one_class, 1])
    assert np.array_equal(classes[row[one_class], col[one_class]], expected)


def test_lidar_beams_on_flat_ground_land_at_the_analytic_range():
    world = make_test_world()
    spec = LidarSpec(range_noise_std=0.0)
    mount = LidarMount(z=0.55)
    lidar = Lidar(world, spec, mount, noise=False)
    points = lidar.scan(Pose3D(30.0, 30.0, 0.0))
    ranges = np.linalg.norm(points[:, :3], axis=1)
    rings = points[:, 4].astype(int)
    for ring, elevation in enumerate(lidar.elevations):
        mine = rings == ring
        if elevation < 0:
            assert mine.sum() == lidar.azimuths.size
            assert np.allclose(ranges[mine], 0.55 / math.sin(-elevation), rtol=1e-5)
        else:
            assert mine.sum() == 0  # nothing above the horizon on an empty plane


def test_tilted_lidar_points_lie_on_the_ground_along_their_beams():
    world = make_test_world()
    lidar = Lidar(world, LidarSpec(range_noise_std=0.0), LidarMount(x=0.1, z=0.6, pitch_deg=3.0), noise=False)
    pose = Pose3D(30.0, 30.0, 0.0, 0.07, -0.05, 1.1)
    points = lidar.scan(pose)
    world_from_lidar = lidar_pose(pose, lidar.mount)
    p_world = points[:, :3] @ world_from_lidar[:3, :3].T + world_from_lidar[:3, 3]
    assert np.abs(p_world[:, 2]).max() < 2e-4
    elevation = np.arctan2(points[:, 2], np.hypot(points[:, 0], points[:, 1]))
    assert np.allclose(elevation, lidar.elevations[points[:, 4].astype(int)], atol=2e-5)
    # Every beam pointing down within range returns, and no other.
    dirs = lidar._dirs.T @ world_from_lidar[:3, :3].T
    with np.errstate(divide="ignore"):
        reach = np.where(dirs[:, 2] < 0, -world_from_lidar[2, 3] / dirs[:, 2], np.inf)
    assert len(points) == int(np.sum((reach >= lidar.spec.min_range) & (reach <= lidar.spec.max_range)))


def test_a_known_tree_appears_where_it_should_in_camera_and_lidar():
    radius, distance = 0.3, 8.0
    world = make_test_world(obstacles=[tree(28.0, 30.0, radius, height=9.0)])
    spec = CameraSpec(640, 480, 70.0)
    renderer = CameraRenderer(world, spec, CameraMount(x=0.0, z=0.5, pitch_down_deg=0.0))
    _, classes = renderer.render(Pose3D(20.0, 30.0, 0.0))
    k = renderer.intrinsics
    half_width = k.fx * math.tan(math.asin(radius / distance))
    offset = np.abs(np.arange(k.width) - k.cx)
    for row in (120, 200, 239, 250):
        is_tree = classes[row] == TREE
        assert np.all(is_tree[offset < half_width - 0.02]) and not np.any(is_tree[offset > half_width + 0.02])
    # The centre columns see the trunk's front face at the analytic distance.
    theta = math.atan(0.5 / k.fx)
    expected = distance * math.cos(theta) - math.sqrt(radius**2 - (distance * math.sin(theta)) ** 2)
    elev = math.atan(0.5 / k.fy)
    assert renderer.range_image[240, 320] * math.cos(elev) == pytest.approx(expected, abs=2e-4)

    lidar = Lidar(world, LidarSpec(range_noise_std=0.0), LidarMount(z=0.55), noise=False)
    points = lidar.scan(Pose3D(20.0, 30.0, 0.0))
    azimuth = np.arctan2(points[:, 1], points[:, 0])
    horizontal = np.hypot(points[:, 0], points[:, 1])
    on_tree = lidar.last_classes == TREE
    limit = math.asin(radius / distance)
    assert on_tree.sum() >= 14 * 10
    assert np.all(np.abs(azimuth[on_tree]) <= limit + 1e-6)
    chord = distance * np.cos(azimuth[on_tree]) - np.sqrt(radius**2 - (distance * np.sin(azimuth[on_tree])) ** 2)
    assert np.allclose(horizontal[on_tree], chord, atol=2e-4)
    # Beams that pass beside the trunk go on to the ground (or the sky) beyond it.
    beside = (np.abs(azimuth) > limit + math.radians(0.25)) & (np.abs(azimuth) < limit + math.radians(3))
    assert np.all(lidar.last_classes[beside] != TREE)


def test_a_pole_hides_the_ground_behind_it_in_the_depth_order():
    world = make_test_world(obstacles=[pole(24.0, 30.0, 0.1, height=3.0)])
    renderer = CameraRenderer(world, CameraSpec(160, 120, 70.0), CameraMount(z=0.5, pitch_down_deg=5.0))
    _, classes = renderer.render(Pose3D(20.0, 30.0, 0.0))
    column = classes[:, 80]
    # Rows 20..60 look at the pole 4 m ahead (its foot is at row 63.7); below it, the ground.
    assert np.all(column[20:60] == RUGD_CLASS_ID["pole"])
    assert np.all(renderer.range_image[20:60, 80] < 4.1)
    assert np.all(column[66:] != RUGD_CLASS_ID["pole"]) and np.all(renderer.range_image[66:, 80] < 3.9)


def test_obstacle_centres_come_into_the_sensor_frame_as_the_inverse_pose_puts_them():
    world = make_test_world(obstacles=[pole(20.0, 31.0, 0.2), tree(12.0, 25.0, 0.4)])
    prims = primitives_of(world)
    world_from_sensor = Pose3D(10.0, 30.0, 1.5, 0.1, -0.2, 0.8).matrix()
    seen = centres_in_sensor_frame(prims, world_from_sensor)
    centres = np.stack([prims.cx, prims.cy, prims.bz, np.ones(len(prims))], 0)
    expected = (np.linalg.inv(world_from_sensor) @ centres)[:3]
    assert np.allclose(np.stack([seen.x, seen.y, seen.z]), expected, atol=1e-9)
    assert np.allclose(seen.dist, np.linalg.norm(expected, axis=0))
    assert np.allclose(seen.sensor_from_world @ world_from_sensor, np.eye(4))
