"""OpenCV's own projection through a lens: the oracle the lens tests compare against."""
from __future__ import annotations

import cv2
import numpy as np


def opencv_pixels(points, model: str, coefficients, k, rvec=None, tvec=None) -> np.ndarray:
    """(N, 2) pixels of (N, 3) points (in the camera's optical frame, or moved into it by rvec/tvec)
    through cv2.fisheye.projectPoints for `equidistant`, cv2.projectPoints for any other model."""
    points = np.asarray(points, np.float64).reshape(-1, 1, 3)
    k = np.asarray(k, np.float64).reshape(3, 3)
    d = np.asarray(coefficients, np.float64)
    rvec = np.zeros(3) if rvec is None else np.asarray(rvec, np.float64)
    tvec = np.zeros(3) if tvec is None else np.asarray(tvec, np.float64)
    if model == "equidistant":
        pixels, _ = cv2.fisheye.projectPoints(points, rvec, tvec, k, d)
    else:
        pixels, _ = cv2.projectPoints(points, rvec, tvec, k, d if d.size else np.zeros(5))
    return pixels.reshape(-1, 2)
