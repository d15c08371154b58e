"""Camera model, mounts and the analytic ground homography against independent references
(the synthetic camera's own projection, OpenCV's four-point homography)."""
import math

import cv2
import numpy as np
import pytest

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
