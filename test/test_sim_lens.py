"""The synthetic camera through a lens: plumb_bob, rational_polynomial and equidistant images agree with
OpenCV's projection (cv2.projectPoints, cv2.fisheye.projectPoints) and undistortion
(cv2.undistortPoints, cv2.fisheye.undistortPoints); a pinhole renders as it always has; CameraInfo
carries the lens.

Expected values: camera poses from scipy rotations, ground hits from ray-plane geometry on flat
ground, obstacles from their analytic shapes.
"""
import math

import cv2
import numpy as np
import pytest
from lens_oracle import opencv_pixels
from scipy.spatial.transform import Rotation
from test_sim_fixtures import make_test_world, pole, tree

from ganav_core.bags import messages as m
from ganav_core.bags import read_messages
from ganav_core.bags.make import MakeBagConfig, make_bag
from ganav_core.errors import GanavError
from ganav_core.geometry import CameraModel
from ganav_core.groups import RUGD_CLASS_ID
from ganav_core.robots import CameraMount, CameraSpec, load_robot
from ganav_core.sim.camera import CameraRenderer
from ganav_core.sim.transforms import Pose3D

POLE = RUGD_CLASS_ID["pole"]
OPTICAL_IN_BODY = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], float)
LENSES = {
    "plumb_bob": ("plumb_bob", (-0.3, 0.1, 0.001, -0.0008, 0.0)),
    "rational_polynomial": ("rational_polynomial", (-0.28, 0.07, 0.0005, 0.0005, 0.0, 0.04, 0.0, 0.0)),
    "equidistant": ("equidistant", (0.08, -0.02, 0.004, 0.0)),
}
MOUNT = CameraMount(x=0.15, y=0.02, z=0.45, pitch_down_deg=12.0, yaw_deg=3.0, roll_deg=1.5)
POSE = Pose3D(20.0, 30.0, 0.0, 0.03, -0.02, 0.1)


def extrinsics(pose: Pose3D, mount: CameraMount):
    """world <- camera_optical rotation and origin (scipy, intrinsic Z-Y-X Euler angles)."""
    r_wb = Rotation.from_euler("ZYX", [pose.yaw, pose.pitch, pose.roll]).as_matrix()
    r_bc = Rotation.from_euler("ZYX", np.radians([mount.yaw_deg, mount.pitch_down_deg, mount.roll_deg])).as_matrix()
    return r_wb @ r_bc @ OPTICAL_IN_BODY, np.array([pose.x, pose.y, pose.z]) + r_wb @ [mount.x, mount.y, mount.z]


def opencv_project(points, r_wo, origin, model, coefficients, k):
    """Pixels of world points through the lens, with OpenCV."""
    rvec, _ = cv2.Rodrigues(r_wo.T)
    return opencv_pixels(points, model, coefficients, k, rvec.ravel(), -r_wo.T @ origin)


def opencv_undistort(u, v, model, coefficients, k):
    """Normalised pinhole coordinates of pixels, with OpenCV (iterated to convergence)."""
    points = np.stack([np.ravel(u), np.ravel(v)], 1).astype(float).reshape(-1, 1, 2)
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-14)
    d = np.asarray(coefficients, float)
    if model == "equidistant":
        out = cv2.fisheye.undistortPoints(points, k, d, criteria=criteria)
    else:
        out = cv2.undistortPoints(points, k, d, criteria=criteria)
    return out[:, 0, 0].reshape(np.shape(u)), out[:, 0, 1].reshape(np.shape(u))


def lens_spec(name: str, width: int = 320, height: int = 240) -> CameraSpec:
    model, coefficients = LENSES[name]
    return CameraSpec(width, height, 70.0, distortion_model=model, distortion=coefficients)


@pytest.mark.parametrize("lens", list(LENSES))
def test_the_ray_through_a_lens_pixel_meets_the_rendered_depth(lens):
    world = make_test_world()
    spec = lens_spec(lens)
    renderer = CameraRenderer(world, spec, MOUNT)
    renderer.render(POSE)
    depth = renderer.depth
    r_wo, origin = extrinsics(POSE, MOUNT)
    k = renderer.intrinsics.K
    v, u = np.mgrid[0:spec.height, 0:spec.width].astype(float)
    x, y = opencv_undistort(u, v, *LENSES[lens], k)
    # Flat ground z = 0 in the optical frame: n . P = -origin_z, so 1 / depth = n . (x, y, 1) / -origin_z,
    # linear in (x, y). The image shows, at each pixel, the traced pinhole ray nearest its own direction:
    # within half a pinhole pixel per axis, so 1 / depth lies between its values at that square's corners.
    n = r_wo[2]
    half = 0.5 / renderer.intrinsics.fx + 1e-9
    corners = np.stack([(n[0] * (x + du) + n[1] * (y + dv) + n[2]) / -origin[2]
                        for du in (-half, half) for dv in (-half, half)])
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    reach = np.hypot(x, y)  # keep hits well inside the caster's range (150 m)
    ground = (lo > 1.0 / 60.0) & (reach < 5.0)
    assert ground.mean() > 0.4
    inverse = 1.0 / depth[ground]
    assert np.all(inverse >= lo[ground] * (1 - 2e-5) - 1e-7) and np.all(inverse <= hi[ground] * (1 + 2e-5) + 1e-7)
    # The lens matters here: read as a pinhole's rays, the same depths miss the ground at the image's edges.
    pinhole_x = (u - renderer.intrinsics.cx) / renderer.intrinsics.fx
    pinhole_y = (v - renderer.intrinsics.cy) / renderer.intrinsics.fy
    naive = (n[0] * pinhole_x + n[1] * pinhole_y + n[2]) / -origin[2]
    off = np.abs(1.0 / np.where(ground, depth, np.nan) - naive) > 2.0 * (hi - lo) + 1e-4
    assert np.nanmean(off[ground]) > 0.3
    # Ranges come from the same traced rays: range / depth is that ray's length over its optical z.
    ratio = renderer.range_image[ground] / depth[ground]
    near_x = np.clip(0.0, x[ground] - half, x[ground] + half)
    near_y = np.clip(0.0, y[ground] - half, y[ground] + half)
    assert np.all(ratio >= np.sqrt(near_x**2 + near_y**2 + 1) * (1 - 1e-5))
    assert np.all(ratio <= np.sqrt((np.abs(x[ground]) + half) ** 2 + (np.abs(y[ground]) + half) ** 2 + 1) * (1 + 1e-5))


@pytest.mark.parametrize("lens", list(LENSES))
def test_a_ground_point_projects_through_opencv_onto_its_rendered_class(lens):
    world = make_test_world()
    spec = lens_spec(lens)
    renderer = CameraRenderer(world, spec, MOUNT)
    _, classes = renderer.render(POSE)
    r_wo, origin = extrinsics(POSE, MOUNT)
    k = renderer.intrinsics.K
    rng = np.random.default_rng(3)
    heading = math.atan2(r_wo[1, 2], r_wo[0, 2])
    distance, bearing = rng.uniform(1.2, 9.0, 4000), heading + rng.uniform(-1.2, 1.2, 4000)
    points = np.stack([origin[0] + distance * np.cos(bearing), origin[1] + distance * np.sin(bearing),
                       np.zeros(4000)], 1)
    in_front = (points - origin) @ r_wo[:, 2] > 0.5
    pixels = opencv_project(points[in_front], r_wo, origin, *LENSES[lens], k)
    pinhole = opencv_project(points[in_front], r_wo, origin, "plumb_bob", np.zeros(5), k)
    points = points[in_front]
    col, row = np.rint(pixels[:, 0]).astype(int), np.rint(pixels[:, 1]).astype(int)
    inside = (col >= 0) & (col < spec.width) & (row >= 0) & (row < spec.height)
    points, col, row, bend = points[inside], col[inside], row[inside], np.hypot(*(pixels - pinhole)[inside].T)

    def ground(du, dv):
        x, y = opencv_undistort(col + du, row + dv, *LENSES[lens], k)
        ray = np.stack([x, y, np.ones_like(x)], -1) @ r_wo.T
        return origin + (-origin[2] / ray[:, 2])[:, None] * ray

    # The ground seen by a pixel, grown by a pixel each way (the image samples the traced pinhole
    # rays at the nearest pixel); where that patch lies in one class square, the rendered class is the
    # class of every point in it, so also of the point OpenCV projects to this pixel.
    corners = np.stack([ground(du, dv) for du, dv in ((-1, -1), (1, -1), (1, 1), (-1, 1))], 1)
    lo, hi = corners.min(axis=1), corners.max(axis=1)
    assert np.all((points[:, :2] >= lo[:, :2] - 1e-6) & (points[:, :2] <= hi[:, :2] + 1e-6))
    cells = np.floor(corners[..., :2])
    one_class = np.all(cells == cells[:, :1], axis=(1, 2))
    bent = one_class & (bend > 5.0)  # points the lens moves by more than 5 pixels
    assert one_class.sum() > 600 and bent.sum() > 200
    expected = world.class_at(points[one_class, 0], points[one_class, 1])
    assert np.array_equal(classes[row[one_class], col[one_class]], expected)


@pytest.mark.parametrize("lens", ["plumb_bob", "equidistant"])
def test_poles_near_the_image_edges_are_rendered_where_opencv_projects_them(lens):
    # Poles straight ahead and off to the sides, where the lens moves them most.
    r_wo, origin = extrinsics(POSE, MOUNT)
    forward = r_wo[:, 2] * np.array([1, 1, 0])
    forward /= np.linalg.norm(forward)
    left = np.array([-forward[1], forward[0], 0.0])
    radius, spots = 0.12, [(6.0, 0.0), (5.0, 2.6), (5.0, -2.6), (9.0, 6.0), (9.0, -6.0)]  # none behind another
    centres = [origin[:2] + a * forward[:2] + b * left[:2] for a, b in spots]
    world = make_test_world(obstacles=[pole(float(c[0]), float(c[1]), radius, height=4.0) for c in centres])
    spec = lens_spec(lens, 480, 360)
    renderer = CameraRenderer(world, spec, MOUNT)
    _, classes = renderer.render(POSE)
    depth = renderer.depth
    k = renderer.intrinsics.K
    checked = moved = 0
    for c in centres:
        # The pole's face towards the camera, at several heights.
        towards = (origin[:2] - c) / np.linalg.norm(origin[:2] - c)
        face = np.array([[c[0] + radius * towards[0], c[1] + radius * towards[1], z] for z in np.linspace(0.1, 1.5, 8)])
        pixels = opencv_project(face, r_wo, origin, *LENSES[lens], k)
        pinhole = opencv_project(face, r_wo, origin, "plumb_bob", np.zeros(5), k)
        col, row = np.rint(pixels[:, 0]).astype(int), np.rint(pixels[:, 1]).astype(int)
        inside = (col >= 0) & (col < spec.width) & (row >= 0) & (row < spec.height)
        assert inside.sum() >= 4
        optical_z = (face[inside] - origin) @ r_wo[:, 2]
        assert np.all(classes[row[inside], col[inside]] == POLE)
        # The face is nearly square to the view: a neighbouring ray's depth differs by millimetres.
        assert np.allclose(depth[row[inside], col[inside]], optical_z, atol=0.03)
        checked += int(inside.sum())
        moved += int(np.sum(np.hypot(*(pixels - pinhole)[inside].T) > 6.0))
    assert checked >= 30 and moved >= 10


def test_a_pinhole_spec_and_all_zero_coefficients_take_the_plain_pinhole_path():
    world = make_test_world(obstacles=[tree(27.0, 31.0, 0.3, crown_radius=1.5), pole(24.0, 28.5, 0.1)])
    renderer = CameraRenderer(world, CameraSpec(96, 72, 70.0), CameraMount(x=0.15, z=0.45, pitch_down_deg=10.0))
    assert renderer.lens is None and renderer.render_camera is renderer.intrinsics
    rgb, classes = renderer.render(POSE)
    # All-zero plumb_bob coefficients are a pinhole: the same image.
    zero = CameraRenderer(world, CameraSpec(96, 72, 70.0, distortion_model="plumb_bob", distortion=(0.0,) * 5),
                          CameraMount(x=0.15, z=0.45, pitch_down_deg=10.0))
    again, again_classes = zero.render(POSE)
    assert zero.lens is None and np.array_equal(again, rgb) and np.array_equal(again_classes, classes)


def test_the_render_covers_every_lens_pixel_and_a_folding_lens_is_one_clear_error():
    spec = lens_spec("plumb_bob", 640, 480)
    renderer = CameraRenderer(make_test_world(), spec, MOUNT)
    lens, pinhole = renderer.intrinsics, renderer.render_camera
    assert (pinhole.fx, pinhole.fy, pinhole.distortion_model) == (lens.fx, lens.fy, "none")
    # The lens widens the view (barrel distortion): the image corners look further out than a pinhole's.
    x, y = opencv_undistort(np.array([0.0, 639.0]), np.array([0.0, 479.0]), *LENSES["plumb_bob"], lens.K)
    u, v = pinhole.fx * x + pinhole.cx, pinhole.fy * y + pinhole.cy
    assert np.all((u >= 0) & (u <= pinhole.width - 1) & (v >= 0) & (v <= pinhole.height - 1))
    assert pinhole.width > 1.2 * spec.width and pinhole.height > 1.2 * spec.height
    # k1 = -0.3 alone: r (1 - 0.3 r^2) peaks at 0.70 < 0.875, the corners' distorted radius.
    with pytest.raises(GanavError, match="cannot be inverted"):
        CameraRenderer(make_test_world(), CameraSpec(640, 480, 70.0, distortion_model="plumb_bob",
                                                     distortion=(-0.3, 0.0, 0.0, 0.0, 0.0)), MOUNT)
    # A fisheye whose image reaches past 90 degrees off its axis; one nearly that wide.
    for fov, message in ((160.0, "cannot be inverted"), (100.0, "sees too wide for the pinhole renderer")):
        wide = CameraSpec(640, 480, fov, distortion_model="equidistant", distortion=(0.0, 0.0, 0.0, 0.0))
        with pytest.raises(GanavError, match=message):
            CameraRenderer(make_test_world(), wide, MOUNT)


def test_camera_info_and_the_bag_carry_the_lens(tmp_path):
    for name in LENSES:
        camera = CameraModel.from_spec(lens_spec(name))
        info = m.camera_info_msg(camera, 5, "camera_optical")
        assert info.distortion_model == LENSES[name][0] and np.array_equal(info.d, LENSES[name][1])
        assert np.array_equal(info.k.reshape(3, 3), camera.K) and np.array_equal(info.p.reshape(3, 4)[:, :3], camera.K)
    pinhole = m.camera_info_msg(CameraModel.from_spec(CameraSpec(64, 48, 70.0)), 5, "camera_optical")
    assert pinhole.distortion_model == "plumb_bob" and np.array_equal(pinhole.d, np.zeros(5))
    # A robot whose camera has a fisheye lens: the bag's CameraInfo says so, at the bag's image size.
    text = load_robot("jackal").path.read_text().replace(
        "  rate_hz: 10.0\n\ncamera_mount:",
        "  rate_hz: 10.0\n  distortion_model: equidistant\n  distortion: [0.08, -0.02, 0.004, 0.0]\n\ncamera_mount:", 1)
    robot = tmp_path / "fisheye.yaml"
    robot.write_text(text)
    assert load_robot(robot).camera.distortion_model == "equidistant"
    make_bag(tmp_path / "bag", MakeBagConfig(scenario="trail", seed=1, duration=0.2, robot=str(robot), width=96,
                                             height=72, lidar_azimuth_step=4.0))
    infos = [msg for _, _, _, msg in read_messages(tmp_path / "bag", ["/camera/camera_info"])]
    assert infos and all(i.distortion_model == "equidistant" and np.allclose(i.d, LENSES["equidistant"][1])
                         for i in infos)
    fx = 48.0 / math.tan(math.radians(35.0))
    assert (infos[0].width, infos[0].height) == (96, 72) and infos[0].k[0] == pytest.approx(fx)
