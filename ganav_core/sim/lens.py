"""Lens images from pinhole renders: the renderer traces a pinhole image with the lens camera's fx, fy,
large enough to hold every lens pixel's direction, and resamples it into the lens image.

Each lens pixel (u, v) has one direction, the normalised coordinates (x, y) that the lens bends onto
it (cv2.undistortPoints for plumb_bob and rational_polynomial, cv2.fisheye.undistortPoints for
equidistant, checked by bending them back through CameraModel.pixels). In the pinhole render that
direction is the point (fx x + cx', fy y + cy'); colours are read there bilinearly, class ids, depths
and ranges at the nearest render pixel (so every value is one that a traced ray saw).
"""
from __future__ import annotations

import math

import cv2
import numpy as np

from ..errors import GanavError
from ..geometry import CameraModel

_MARGIN = 2  # render pixels around the outermost direction (bilinear reads one pixel beyond)
_MAX_GROWTH = 4.0  # the render may be at most this many times the lens image's width and height
_ROUND_TRIP_PX = 1e-3  # undistorted directions must land back on their pixel this closely


def undistort_pixels(camera: CameraModel, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Normalised pinhole coordinates (x, y) of pixels (u, v) of a lens camera, with OpenCV; an error
    where the lens cannot be inverted there (its mapping folds back, or reaches past 90 degrees)."""
    u = np.asarray(u, np.float64)
    v = np.asarray(v, np.float64)
    points = np.stack([u.ravel(), v.ravel()], 1).reshape(-1, 1, 2)
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-12)
    coefficients = np.asarray(camera.distortion, np.float64)
    if camera.distortion_model == "equidistant":
        normalised = cv2.fisheye.undistortPoints(points, camera.K, coefficients, criteria=criteria)
    elif camera.is_distorted:
        normalised = cv2.undistortPoints(points, camera.K, coefficients, criteria=criteria)
    else:
        normalised = np.stack([(points[..., 0] - camera.cx) / camera.fx, (points[..., 1] - camera.cy) / camera.fy], -1)
    x = normalised[..., 0].reshape(u.shape)
    y = normalised[..., 1].reshape(u.shape)
    back_u, back_v = camera.pixels(x, y)
    error = np.hypot(back_u - u, back_v - v)
    worst = float(np.max(error, initial=0.0)) if np.all(np.isfinite(error)) else math.inf
    if worst > _ROUND_TRIP_PX:
        raise GanavError(f"the {camera.distortion_model} lens {list(camera.distortion)} cannot be inverted over the "
                         f"whole {camera.width}x{camera.height} image (a pixel is {worst:.3g} px off after a round "
                         "trip): its distortion folds back inside the image, or it sees 90 degrees or more off "
                         "its axis, where a pinhole render cannot reach")
    return x, y


class LensResampler:
    """A lens camera's image from pinhole renders: `render_camera` is the pinhole to trace (the lens's
    fx, fy, a shifted principal point and a larger size); `colour` and `nearest` resample its images
    into the lens camera's. Maps are computed once."""

    def __init__(self, camera: CameraModel):
        if not camera.is_distorted:
            raise GanavError("a lens resampler needs a camera with a lens")
        self.camera = camera
        v, u = np.mgrid[0:camera.height, 0:camera.width].astype(np.float64)
        x, y = undistort_pixels(camera, u, v)
        # The lens pixels' directions as pixels of a pinhole with the lens's K (outside 0..W where the
        # lens widens the view), then shifted by whole pixels so that they all lie inside the render.
        pu = camera.fx * x + camera.cx
        pv = camera.fy * y + camera.cy
        u0 = math.floor(float(pu.min())) - _MARGIN
        v0 = math.floor(float(pv.min())) - _MARGIN
        width = math.ceil(float(pu.max())) + _MARGIN - u0 + 1
        height = math.ceil(float(pv.max())) + _MARGIN - v0 + 1
        if width > _MAX_GROWTH * camera.width or height > _MAX_GROWTH * camera.height:
            raise GanavError(f"the {camera.distortion_model} lens {list(camera.distortion)} sees too wide for the "
                             f"pinhole renderer: it would need a {width}x{height} render for a "
                             f"{camera.width}x{camera.height} image")
        self.render_camera = CameraModel(width, height, camera.fx, camera.fy, camera.cx - u0, camera.cy - v0)
        self.map_u = (pu - u0).astype(np.float32)
        self.map_v = (pv - v0).astype(np.float32)
        nearest_u = np.rint(pu - u0).astype(np.int64)
        nearest_v = np.rint(pv - v0).astype(np.int64)
        self._nearest = nearest_v * width + nearest_u  # flat index into a render image

    def colour(self, image: np.ndarray) -> np.ndarray:
        """The lens image of a render (HrxWr or HrxWrxC), read bilinearly."""
        return cv2.remap(image, self.map_u, self.map_v, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)

    def nearest(self, image: np.ndarray) -> np.ndarray:
        """The lens image of a render, each pixel the nearest render pixel's value (labels, depths)."""
        flat = image.reshape((-1,) + image.shape[2:])
        return np.take(flat, self._nearest, axis=0)
