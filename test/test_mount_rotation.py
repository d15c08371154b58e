"""Mounts take any rotation: angles over the full circle or a quaternion, checked against scipy's
rotations, and an upside-down camera projects the ground where OpenCV says it appears."""
import dataclasses

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ganav_core.config import load_config
from ganav_core.costmap import Costmap, CostmapConfig
from ganav_core.errors import ConfigError
from ganav_core.geometry import BODY_FROM_OPTICAL, CameraModel, base_from_camera, base_from_lidar, planar_pose_matrix
from ganav_core.robots import CameraMount, LidarMount, load_robot

JACKAL = load_robot("jackal")


@pytest.mark.parametrize("roll, pitch, yaw", [(180.0, 20.0, 0.0), (-170.0, 200.0, -270.0), (90.0, -60.0, 135.0)])
def test_camera_and_lidar_mounts_take_angles_over_the_full_circle(roll, pitch, yaw):
    camera = load_config(CameraMount, {"x": 0.1, "z": 0.4, "roll_deg": roll, "pitch_down_deg": pitch, "yaw_deg": yaw},
                         where="camera_mount")
    body = Rotation.from_euler("ZYX", [yaw, pitch, roll], degrees=True).as_matrix()  # Rz Ry Rx, as a URDF's rpy
    np.testing.assert_allclose(base_from_camera(camera)[:3, :3], body @ BODY_FROM_OPTICAL, atol=1e-12)
    np.testing.assert_allclose(base_from_camera(camera)[:3, 3], [0.1, 0.0, 0.4])
    lidar = load_config(LidarMount, {"z": 0.5, "roll_deg": roll, "pitch_deg": pitch, "yaw_deg": yaw}, where="lidar")
    np.testing.assert_allclose(base_from_lidar(lidar)[:3, :3], body, atol=1e-12)


def test_a_quaternion_replaces_the_angles_and_a_degenerate_one_is_refused():
    rotation = Rotation.from_euler("ZYX", [30.0, 15.0, 180.0], degrees=True)
    x, y, z, w = rotation.as_quat()
    scaled = [2 * x, 2 * y, 2 * z, 2 * w]  # not normalised: the mount normalises it
    mount = load_config(CameraMount, {"z": 0.4, "quaternion": scaled, "pitch_down_deg": 99.0}, where="camera_mount")
    np.testing.assert_allclose(base_from_camera(mount)[:3, :3], rotation.as_matrix() @ BODY_FROM_OPTICAL, atol=1e-12)
    with pytest.raises(ConfigError, match="quaternion"):
        load_config(LidarMount, {"quaternion": [0, 0, 0, 0]}, where="lidar_mount")
    with pytest.raises(ConfigError, match=r"roll_deg: 400\.0 is above the maximum 360\.0"):
        load_config(LidarMount, {"roll_deg": 400}, where="lidar_mount")


def test_an_upside_down_camera_projects_the_ground_where_opencv_sees_it():
    # Mounted under a bracket, image upside down (roll 180), looking 20 degrees down.
    mount = CameraMount(x=0.25, z=0.45, pitch_down_deg=20.0, roll_deg=180.0)
    camera = CameraModel.from_spec(JACKAL.camera)
    robot = dataclasses.replace(JACKAL, camera_mount=mount)
    pose = planar_pose_matrix(1.0, 2.0, 0.3)
    costmap = Costmap(CostmapConfig(max_range=8.0), robot=robot, camera=camera)
    costmap.window.recentre(pose[0, 3], pose[1, 3])
    window = costmap.window.geometry
    u, v, in_view = costmap.projector.flat_pixels(window, pose)
    assert in_view.sum() > 2000
    x, y = window.cell_centres()
    odom_points = np.stack([x[in_view], y[in_view], np.zeros(int(in_view.sum()))], 1)
    optical_T_odom = np.linalg.inv(pose @ base_from_camera(mount))
    rvec, _ = cv2.Rodrigues(optical_T_odom[:3, :3])
    expected, _ = cv2.projectPoints(odom_points, rvec, optical_T_odom[:3, 3], camera.K, np.zeros(5))
    expected = expected.reshape(-1, 2)
    np.testing.assert_allclose(np.stack([u[in_view], v[in_view]], 1), expected, atol=1e-6)
    # Upside down: the nearest ground is at the top of the image, the far ground at the bottom.
    near = np.hypot(odom_points[:, 0] - pose[0, 3], odom_points[:, 1] - pose[1, 3]) < 2.0
    assert np.median(expected[near, 1]) < camera.height / 2 < np.median(expected[~near, 1])
