"""Camera model, mounts and the analytic ground homography against independent references
(the synthetic camera's own projection, OpenCV's four-point homography)."""
import math

import cv2
import numpy as np
import pytest
from lens_oracle import opencv_pixels

from ganav_core.errors import GanavError
from ganav_core.geometry import (
    CameraModel,
    base_from_camera,
    ground_pixel_mask,
    ground_to_image,
    horizon_line,
    image_to_ground,
    pose_matrix,
    rotation_rpy,
)
from ganav_core.robots import CameraMount, CameraSpec, load_robot
from ganav_core.sim.camera import base_to_optical, camera_intrinsics
from ganav_core.sim.transforms import Pose3D, quaternion_from_rotation

MOUNTS = [
    CameraMount(x=0.15, y=0.0, z=0.45, pitch_down_deg=10.0),
    CameraMount(x=0.35, y=-0.1, z=0.8, pitch_down_deg=25.0, yaw_deg=12.0, roll_deg=4.0),
]


def _sim_pixels(mount: CameraMount, spec: CameraSpec, ground_xy: np.ndarray) -> np.ndarray:
    """Pixels of base_link ground points through the simulator's camera model (an independent path)."""
    optical_T_base = np.linalg.inv(base_to_optical(mount))
    points = np.c_[ground_xy, np.zeros(len(ground_xy)), np.ones(len(ground_xy))]
    optical = (optical_T_base @ points.T).T[:, :3]
    return camera_intrinsics(spec).project(optical)


@pytest.mark.parametrize("mount", MOUNTS)
def test_analytic_homography_equals_the_four_point_homography(mount):
    spec = CameraSpec()
    camera = CameraModel.from_spec(spec)
    ground = np.array([[2.0, -1.0], [2.5, 1.2], [6.0, 2.0], [7.0, -2.5]])
    pixels = _sim_pixels(mount, spec, ground)
    reference = cv2.getPerspectiveTransform(ground.astype(np.float32), pixels.astype(np.float32))
    h = ground_to_image(camera, base_from_camera(mount))
    h, reference = h / h[2, 2], reference / reference[2, 2]
    np.testing.assert_allclose(h, reference, rtol=1e-4, atol=1e-5 * np.abs(reference).max())
    grid = np.stack(np.meshgrid(np.linspace(1.5, 9, 7), np.linspace(-3, 3, 7)), -1).reshape(-1, 1, 2)
    np.testing.assert_allclose(cv2.perspectiveTransform(grid, h), cv2.perspectiveTransform(grid, reference), atol=0.01)
    # And the inverse takes other pixels back to where the simulator's camera saw them.
    more = np.array([[1.5, 0.3], [3.3, -0.7], [9.0, 1.0]])
    seen = _sim_pixels(mount, spec, more)
    back = image_to_ground(camera, base_from_camera(mount)) @ np.c_[seen, np.ones(3)].T
    np.testing.assert_allclose((back[:2] / back[2]).T, more, atol=1e-6)


def test_camera_model_from_camera_info_k_matches_the_profile():
    spec = load_robot("husky").camera  # 640 x 480, 70 degrees
    fx = 320.0 / math.tan(math.radians(35.0))  # by hand: half width over tan(half field of view)
    k = [fx, 0.0, 319.5, 0.0, fx, 239.5, 0.0, 0.0, 1.0]
    from_k = CameraModel.from_k(k, 640, 480)
    assert from_k == CameraModel.from_spec(spec) == camera_intrinsics(spec)
    np.testing.assert_allclose(from_k.P[:, :3], np.reshape(k, (3, 3)))
    with pytest.raises(GanavError, match="K must be"):
        CameraModel.from_k([500, 1, 320, 0, 500, 240, 0, 0, 1], 640, 480)
    with pytest.raises(GanavError, match="not valid"):
        CameraModel.from_k([0, 0, 320, 0, 500, 240, 0, 0, 1], 640, 480)
    with pytest.raises(GanavError, match="must be positive"):
        CameraModel.from_k(k, 0, 480)


@pytest.mark.parametrize("mount", MOUNTS)
def test_ground_pixels_are_below_the_horizon_and_within_range(mount):
    camera = CameraModel(64, 48, 40.0, 40.0, 31.5, 23.5)
    base_T_camera = base_from_camera(mount)
    max_range = 6.0
    mask = ground_pixel_mask(camera, base_T_camera, max_range)
    v, u = np.mgrid[0:48, 0:64]
    a, b, c = horizon_line(camera, base_T_camera)
    below = a * u + b * v + c < 0
    assert mask.any() and (~mask).any()
    assert not (mask & ~below).any()
    # Every ground pixel's ground point, by the homography, lies ahead of the camera within range.
    g = image_to_ground(camera, base_T_camera) @ np.stack([u[mask], v[mask], np.ones(mask.sum())])
    x, y = g[0] / g[2], g[1] / g[2]
    reach = np.hypot(x - mount.x, y - mount.y)
    assert reach.max() <= max_range + 1e-6
    # Below-horizon pixels left out are exactly those beyond the range.
    out = below & ~mask
    g = image_to_ground(camera, base_T_camera) @ np.stack([u[out], v[out], np.ones(out.sum())])
    assert (np.hypot(g[0] / g[2] - mount.x, g[1] / g[2] - mount.y) > max_range - 1e-6).all()


def test_camera_mount_and_quaternion_pose_match_the_simulator_transforms():
    mount = MOUNTS[1]
    np.testing.assert_allclose(base_from_camera(mount), base_to_optical(mount), atol=1e-12)
    pose = Pose3D(3.0, -2.0, 0.4, roll=0.1, pitch=-0.2, yaw=2.5)
    q = quaternion_from_rotation(pose.rotation)
    np.testing.assert_allclose(pose_matrix(pose.position, q), pose.matrix(), atol=1e-9)
    # A positive pitch turns x towards -z (nose down), as REP-103 and the robot files say.
    assert rotation_rpy(0.0, math.radians(30), 0.0)[2, 0] < 0


# Lenses as CameraInfo carries them (sensor_msgs/distortion_models.hpp), with coefficients of real cameras' size.
LENSES = [
    ("plumb_bob", (-0.3, 0.0, 0.0, 0.0, 0.0)),
    ("plumb_bob", (-0.28, 0.07, 0.001, -0.0005, -0.008)),
    ("rational_polynomial", (0.45, -0.1, 0.0008, -0.0004, 0.02, 0.8, 0.05, 0.06)),
    ("equidistant", (-0.02, 0.004, -0.001, 0.0002)),
]


def _opencv_pixels(camera: CameraModel, points: np.ndarray) -> np.ndarray:
    return opencv_pixels(points, camera.distortion_model, camera.distortion, camera.K)


@pytest.mark.parametrize("model,coefficients", LENSES)
def test_lens_projection_equals_opencv(model, coefficients):
    camera = CameraModel(640, 480, 420.0, 415.0, 322.0, 236.5, model, coefficients)
    rng = np.random.default_rng(3)
    points = np.c_[rng.uniform(-1.0, 1.0, (500, 2)), np.ones(500)] * rng.uniform(0.5, 20.0, (500, 1))
    np.testing.assert_allclose(camera.project(points), _opencv_pixels(camera, points), atol=1e-9)
    pinhole = camera.pinhole()
    assert not pinhole.is_distorted and pinhole.K.tolist() == camera.K.tolist()
    assert np.abs(pinhole.project(points) - camera.project(points)).max() > 5.0  # the lens matters


def test_a_polynomial_lens_folds_back_beyond_its_maximum_radius():
    camera = CameraModel(640, 480, 450.0, 450.0, 319.5, 239.5, "plumb_bob", (-0.3, 0.0, 0.0, 0.0, 0.0))
    # r (1 - 0.3 r^2) peaks where its derivative 1 - 0.9 r^2 is 0.
    assert camera.max_radius == pytest.approx(1.0 / math.sqrt(0.9), rel=1e-3)
    beyond = np.array([[1.5, 0.0, 1.0]])  # 56 degrees off the axis, outside this lens's view...
    assert 0 < camera.project(beyond)[0, 0] < 640  # ...yet the polynomial puts it inside the image
    assert camera.max_view_angle == pytest.approx(math.atan(camera.max_radius), abs=1e-3)  # the corners are dark
    assert CameraModel(640, 480, 450.0, 450.0, 319.5, 239.5).max_radius == math.inf


def test_an_equidistant_lens_sees_past_90_degrees_of_field_and_stays_a_lens_without_coefficients():
    fx = 320.0 / math.radians(60.0)  # r = f theta: 60 degrees at the image's side edges
    camera = CameraModel(640, 480, fx, fx, 319.5, 239.5, "equidistant", (0.0, 0.0, 0.0, 0.0))
    assert camera.is_distorted and camera.max_radius == math.inf
    side = np.array([[math.tan(math.radians(60.0)), 0.0, 1.0]])
    assert camera.project(side)[0, 0] == pytest.approx(639.5, abs=1e-9)  # the right edge of the last pixel
    np.testing.assert_allclose(camera.project(side), _opencv_pixels(camera, side), atol=1e-9)
    assert math.degrees(camera.max_view_angle) == pytest.approx(math.hypot(320.0, 240.0) / fx * 180 / math.pi)


def test_ground_homographies_take_a_plane_below_base_link():
    mount = MOUNTS[1]
    camera = CameraModel.from_spec(CameraSpec())
    base_T_camera = base_from_camera(mount)
    ground_z = -0.13
    ground = np.array([[2.0, -1.0], [3.5, 0.4], [7.0, 2.0]])
    optical = (np.linalg.inv(base_T_camera) @ np.c_[ground, np.full(3, ground_z), np.ones(3)].T).T[:, :3]
    pixels = camera.project(optical)
    h = ground_to_image(camera, base_T_camera, ground_z) @ np.c_[ground, np.ones(3)].T
    np.testing.assert_allclose((h[:2] / h[2]).T, pixels, atol=1e-9)
    back = image_to_ground(camera, base_T_camera, ground_z) @ np.c_[pixels, np.ones(3)].T
    np.testing.assert_allclose((back[:2] / back[2]).T, ground, atol=1e-9)
    # Pixels within range of the lower plane: their rays meet z = ground_z no farther than max_range.
    mask = ground_pixel_mask(camera, base_T_camera, 6.0, ground_z)
    v, u = np.nonzero(mask)
    g = image_to_ground(camera, base_T_camera, ground_z) @ np.stack([u, v, np.ones(u.size)])
    assert np.hypot(g[0] / g[2] - mount.x, g[1] / g[2] - mount.y).max() <= 6.0 + 1e-6
    assert mask.sum() != ground_pixel_mask(camera, base_T_camera, 6.0).sum()
