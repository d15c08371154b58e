"""Group masks through a lens: the pixel each cell samples against OpenCV's own projection of the
same 3D point (cv2.projectPoints for plumb_bob and rational_polynomial, cv2.fisheye.projectPoints
for equidistant), in flat and elevation projection, and a rectified image (CameraInfo's P) as a
plain pinhole."""
import dataclasses
import math

import cv2
import numpy as np
import pytest
from lens_oracle import opencv_pixels

from ganav_core.costmap import NOT_SEEN, Costmap, CostmapConfig
from ganav_core.geometry import CameraModel, base_from_camera, planar_pose_matrix
from ganav_core.robots import CameraMount, load_robot

JACKAL = load_robot("jackal")
PINHOLE = CameraModel.from_spec(JACKAL.camera)  # 640 x 480, 70 degrees
MIN_DEPTH, MAX_RANGE = 0.2, 9.0
# A camera turned a little in every axis, so no term of the mount drops out.
MOUNT = CameraMount(x=0.2, y=-0.05, z=0.5, pitch_down_deg=14.0, yaw_deg=8.0, roll_deg=3.0)


def _fisheye_120() -> CameraModel:
    """An equidistant lens whose image spans 120 degrees across: theta_d(60 degrees) fx = 320 px."""
    k = (-0.02, 0.004, -0.001, 0.0002)
    theta = math.radians(60.0)
    t2 = theta * theta
    theta_d = theta * (1 + t2 * (k[0] + t2 * (k[1] + t2 * (k[2] + t2 * k[3]))))
    fx = 320.0 / theta_d
    return CameraModel(640, 480, fx, fx, 319.5, 239.5, "equidistant", k)


def _lens(model, coefficients) -> CameraModel:
    return CameraModel(640, 480, PINHOLE.fx, PINHOLE.fy, PINHOLE.cx, PINHOLE.cy, model, coefficients)


LENSES = {
    "plumb_bob k1=-0.3": _lens("plumb_bob", (-0.3, 0.0, 0.0, 0.0, 0.0)),
    "plumb_bob": _lens("plumb_bob", (-0.28, 0.07, 0.001, -0.0005, -0.008)),
    "rational_polynomial": _lens("rational_polynomial", (0.45, -0.1, 0.0008, -0.0004, 0.02, 0.8, 0.05, 0.06)),
    "equidistant 120 deg": _fisheye_120(),
}
POSE = planar_pose_matrix(3.2, -1.7, 0.6)


def _robot(base_height: float):
    limits = dataclasses.replace(JACKAL.limits, base_height=base_height)
    return dataclasses.replace(JACKAL, limits=limits, camera_mount=MOUNT)


def _costmap(camera: CameraModel, base_height: float = 0.0, **config) -> Costmap:
    settings = {"max_range": MAX_RANGE, "min_depth": MIN_DEPTH, **config}
    costmap = Costmap(CostmapConfig(**settings), robot=_robot(base_height), camera=camera)
    costmap.window.recentre(POSE[0, 3], POSE[1, 3])
    return costmap


def _opencv_pixels(camera: CameraModel, optical: np.ndarray) -> np.ndarray:
    return opencv_pixels(optical, camera.distortion_model, camera.distortion, camera.K)


def _optical(costmap: Costmap, heights: np.ndarray) -> np.ndarray:
    """(cells, 3) optical-frame points of every cell centre at odom height `heights`, by the mount chain."""
    cx, cy = costmap.window.geometry.cell_centres()
    world = np.stack([cx.ravel(), cy.ravel(), np.broadcast_to(heights, cx.shape).ravel(), np.ones(cx.size)])
    return (np.linalg.inv(POSE @ base_from_camera(MOUNT)) @ world)[:3].T


def _reference_view(costmap: Costmap, camera: CameraModel, optical: np.ndarray):
    """(pixels, in view) by OpenCV: in front beyond min_depth, within range, inside the lens's unfolded
    radius, landing in the image."""
    cx, cy = costmap.window.geometry.cell_centres()
    camera_xy = (POSE @ base_from_camera(MOUNT))[:2, 3]
    reach = np.hypot(cx.ravel() - camera_xy[0], cy.ravel() - camera_xy[1])
    depth = optical[:, 2]
    front = depth > MIN_DEPTH
    pixels = np.full((len(optical), 2), -1e6)
    pixels[front] = _opencv_pixels(camera, optical[front])
    radius = np.hypot(optical[:, 0], optical[:, 1]) / np.where(front, depth, 1.0)
    u, v = pixels[:, 0], pixels[:, 1]
    inside = (u > -0.5) & (u < camera.width - 0.5) & (v > -0.5) & (v < camera.height - 0.5)
    return pixels, front & (reach <= MAX_RANGE) & (radius <= camera.max_radius) & inside


def _coded_masks(camera: CameraModel) -> tuple[np.ndarray, np.ndarray]:
    """Masks whose pixels hold their own u and v (mod 256)."""
    v, u = np.mgrid[0:camera.height, 0:camera.width]
    return (u % 256).astype(np.uint8), (v % 256).astype(np.uint8)


def _coded_error(sampled: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """|sampled pixel - reference coordinate| from a coordinate sampled mod 256."""
    return np.abs((sampled.astype(np.float64) - reference + 128.0) % 256.0 - 128.0)


@pytest.mark.parametrize("base_height", [0.0, 0.13])
@pytest.mark.parametrize("name", list(LENSES))
def test_flat_projection_samples_the_pixel_opencv_projects_each_cell_to(name, base_height):
    camera = LENSES[name]
    costmap = _costmap(camera, base_height)
    geometry = costmap.window.geometry
    optical = _optical(costmap, -base_height)  # the ground is base_height below base_link
    reference, reference_view = _reference_view(costmap, camera, optical)
    u, v, in_view = (a.ravel() for a in costmap.projector.flat_pixels(geometry, POSE))
    assert in_view.sum() > 3000
    error = np.hypot(u[in_view] - reference[in_view, 0], v[in_view] - reference[in_view, 1])
    assert error.max() < 1e-3  # float32 maps: ~1e-4 px
    # The same cells are in view, save those within a hair of the image's edge.
    ru, rv = reference[:, 0], reference[:, 1]
    edge = np.minimum.reduce([np.abs(ru + 0.5), np.abs(ru - camera.width + 0.5), np.abs(rv + 0.5),
                              np.abs(rv - camera.height + 0.5)])
    assert not ((in_view != reference_view) & (edge > 1e-3)).any()
    assert (optical[in_view, 2] > MIN_DEPTH).all()  # nothing behind the camera or too near it is sampled
    # The pinhole part alone misses by far: the test sees the lens.
    pinhole = camera.pinhole().project(optical[in_view])
    assert np.hypot(*(pinhole - reference[in_view]).T).max() > 5.0
    # And the mask is sampled at those pixels (nearest neighbour): coded masks read them back.
    mask_u, mask_v = _coded_masks(camera)
    sampled_u, view_u = costmap.projector.flat(mask_u, geometry, POSE)
    sampled_v, view_v = costmap.projector.flat(mask_v, geometry, POSE)
    assert (view_u.ravel() == in_view).all() and (view_v.ravel() == in_view).all()
    assert _coded_error(sampled_u.ravel()[in_view], reference[in_view, 0]).max() <= 0.5 + 1e-3
    assert _coded_error(sampled_v.ravel()[in_view], reference[in_view, 1]).max() <= 0.5 + 1e-3
    assert (sampled_u.ravel()[~in_view] == NOT_SEEN).all()


def test_pinhole_error_at_the_edge_of_a_strong_barrel_and_a_fisheye_lens():
    for name in ("plumb_bob k1=-0.3", "equidistant 120 deg"):
        camera = LENSES[name]
        costmap = _costmap(camera)
        optical = _optical(costmap, 0.0)
        reference, view = _reference_view(costmap, camera, optical)
        pinhole = camera.pinhole().project(optical[view])
        error = np.hypot(*(pinhole - reference[view]).T)
        edge = np.abs(reference[view, 0] - camera.cx) > 250  # cells seen near the image's side edges
        assert edge.sum() > 20 and np.median(error[edge]) > 20.0, name


def test_cells_beyond_the_fold_of_a_polynomial_lens_are_never_sampled():
    camera = LENSES["plumb_bob k1=-0.3"]
    costmap = _costmap(camera, max_range=15.0)
    optical = _optical(costmap, 0.0)
    _u, _v, in_view = (a.ravel() for a in costmap.projector.flat_pixels(costmap.window.geometry, POSE))
    depth = optical[:, 2]
    front = depth > MIN_DEPTH
    radius = np.hypot(optical[:, 0], optical[:, 1]) / np.where(front, depth, 1.0)
    pixels = np.full((len(optical), 2), -1e6)
    pixels[front] = _opencv_pixels(camera, optical[front])
    lands_inside = (pixels[:, 0] > 0) & (pixels[:, 0] < 639) & (pixels[:, 1] > 0) & (pixels[:, 1] < 479)
    folded = front & lands_inside & (radius > camera.max_radius)
    assert folded.sum() > 100  # OpenCV's polynomial brings them into the image from outside the view
    assert not in_view[folded].any()


def test_a_wide_fisheye_sees_cells_far_off_its_axis_but_none_behind_it():
    camera = LENSES["equidistant 120 deg"]
    costmap = _costmap(camera)
    optical = _optical(costmap, 0.0)
    _u, _v, in_view = (a.ravel() for a in costmap.projector.flat_pixels(costmap.window.geometry, POSE))
    angle = np.degrees(np.arctan2(np.hypot(optical[:, 0], optical[:, 1]), optical[:, 2]))
    assert (angle[in_view] > 55.0).sum() > 100
    assert angle[in_view].max() < 90.0 and (optical[in_view, 2] > MIN_DEPTH).all()


@pytest.mark.parametrize("name", ["plumb_bob k1=-0.3", "rational_polynomial", "equidistant 120 deg"])
def test_elevation_projection_samples_through_the_lens(name):
    camera = LENSES[name]
    costmap = _costmap(camera, base_height=0.13)
    geometry = costmap.window.geometry
    cx, cy = geometry.cell_centres()
    heights = 0.05 * np.sin(0.8 * cx) * np.cos(0.6 * cy) - 0.13
    heights[(cx - POSE[0, 3]) > 5.0] = np.nan  # unmeasured: the ground plane 0.13 m below base_link
    plane = -0.13
    optical = _optical(costmap, np.where(np.isfinite(heights), heights, plane))
    mask_u, mask_v = _coded_masks(camera)
    sampled_u, in_view = costmap.projector.on_surface(mask_u, geometry, POSE, heights)
    sampled_v, _ = costmap.projector.on_surface(mask_v, geometry, POSE, heights)
    in_view = in_view.ravel()
    assert in_view.sum() > 2000 and (optical[in_view, 2] > MIN_DEPTH).all()
    reference = _opencv_pixels(camera, optical[in_view])
    assert _coded_error(sampled_u.ravel()[in_view], reference[:, 0]).max() <= 0.5 + 1e-6
    assert _coded_error(sampled_v.ravel()[in_view], reference[:, 1]).max() <= 0.5 + 1e-6
    assert np.isnan(heights.ravel()[in_view]).sum() > 200  # the fallback plane was seen through the lens too
    radius = np.hypot(optical[in_view, 0], optical[in_view, 1]) / optical[in_view, 2]
    assert (radius <= camera.max_radius).all()


def test_a_rectified_image_with_camera_info_p_is_an_ordinary_pinhole():
    raw = LENSES["plumb_bob"]
    size = (raw.width, raw.height)
    p, _ = cv2.getOptimalNewCameraMatrix(raw.K, np.array(raw.distortion), size, 0.0)
    rectified = CameraModel.from_k(p.ravel(), raw.width, raw.height)  # P's first 3x3, no lens
    assert not rectified.is_distorted
    # The rectified masks, made by OpenCV from the raw ones (image_proc's rectify does the same).
    map_x, map_y = cv2.initUndistortRectifyMap(raw.K, np.array(raw.distortion), None, p, size, cv2.CV_32FC1)
    raw_u, raw_v = _coded_masks(raw)
    rect_u = cv2.remap(raw_u, map_x, map_y, cv2.INTER_NEAREST)
    rect_v = cv2.remap(raw_v, map_x, map_y, cv2.INTER_NEAREST)
    costmap = _costmap(rectified)
    geometry = costmap.window.geometry
    sampled_u, in_view = costmap.projector.flat(rect_u, geometry, POSE)
    sampled_v, _ = costmap.projector.flat(rect_v, geometry, POSE)
    in_view = in_view.ravel()
    assert in_view.sum() > 3000
    # Each cell reads the raw pixel its point projects to through the lens, to the two roundings
    # (the rectified pixel, the raw pixel OpenCV picked for it) and the lens's local stretch.
    reference = _opencv_pixels(raw, _optical(costmap, 0.0)[in_view])
    assert _coded_error(sampled_u.ravel()[in_view], reference[:, 0]).max() <= 1.5
    assert _coded_error(sampled_v.ravel()[in_view], reference[:, 1]).max() <= 1.5
    assert np.median(_coded_error(sampled_u.ravel()[in_view], reference[:, 0])) <= 0.5
