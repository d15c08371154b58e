"""sensor_msgs/PointCloud2 and CameraInfo -> numpy / the core's camera model (intrinsics and lens),
for rclpy and rosbags-deserialised messages alike. Malformed input raises BadMessage (counted on
/diagnostics)."""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ganav_core.errors import GanavError
from ganav_core.geometry import CameraModel
from ganav_core.robots import LENS_MODELS

from .conversions import BadMessage, _buffer

# sensor_msgs/PointField datatypes
POINT_FIELD_TYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}


def pointcloud2_to_array(msg, names=("x", "y", "z")) -> np.ndarray:
    """(width * height, len(names)) float32 of the named fields, read in one pass through a numpy
    structured dtype built from the fields' offsets and datatypes (any layout, padding, row padding
    or byte order). An empty cloud gives (0, k); a missing field or inconsistent sizes: BadMessage."""
    fields = {f.name: f for f in msg.fields}
    missing = [n for n in names if n not in fields]
    if missing:
        have = ", ".join(fields) or "none"
        raise BadMessage("fields", f"cloud has no {', '.join(missing)} field (it has {have})")
    width, height = int(msg.width), int(msg.height)
    point_step, row_step = int(msg.point_step), int(msg.row_step)
    count = width * height
    if count == 0:
        return np.zeros((0, len(names)), np.float32)
    if point_step <= 0 or row_step < width * point_step:
        raise BadMessage("layout", f"point_step {point_step} and row_step {row_step} do not fit {width} points a row")
    order = ">" if msg.is_bigendian else "<"
    formats, offsets = [], []
    for name in names:
        f = fields[name]
        code = POINT_FIELD_TYPES.get(int(f.datatype))
        if code is None:
            raise BadMessage("datatype", f"field {name} has unknown datatype {f.datatype}")
        dtype = np.dtype(order + code)
        if int(f.offset) < 0 or int(f.offset) + dtype.itemsize > point_step:
            raise BadMessage("layout", f"field {name} at offset {f.offset} does not fit a {point_step}-byte point")
        formats.append(dtype)
        offsets.append(int(f.offset))
    data = _buffer(msg.data)
    needed = (height - 1) * row_step + width * point_step
    if data.size < needed:
        raise BadMessage("truncated", f"{data.size} bytes of data, {needed} needed for {width}x{height} points")
    record = np.dtype({"names": list(names), "formats": formats, "offsets": offsets, "itemsize": point_step})
    if row_step == width * point_step:
        records = data[: count * point_step].view(record)
    else:  # padded rows: take each row's points, then view them
        rows = np.lib.stride_tricks.as_strided(data, shape=(height, width * point_step), strides=(row_step, 1))
        records = np.ascontiguousarray(rows).reshape(-1).view(record)
    out = np.empty((count, len(names)), np.float32)
    for k, name in enumerate(names):
        out[:, k] = records[name]
    return out


def camera_info_lens(msg, on_unknown: Callable[[str], None] | None = None) -> tuple[str, tuple[float, ...]]:
    """(the core's lens model, its coefficients) of CameraInfo's `distortion_model` and D.

    plumb_bob and rational_polynomial read D as OpenCV does (k1 k2 p1 p2 k3 k4 k5 k6; a shorter D
    is padded with zeros; non-zero k4..k6 under plumb_bob are read as rational_polynomial, as
    OpenCV reads an 8-value D); equidistant is k1..k4 (OpenCV's fisheye model). Drivers pad D
    with zeros and publish "" or an all-zero D for no lens: both are "none" (but equidistant with D all
    zero is the ideal fisheye, as in OpenCV and CameraModel). An unknown model (or
    "" with a non-zero D) calls `on_unknown` with the model's name and is taken as undistorted.
    Non-finite D, or non-zero coefficients the model does not have: BadMessage "distortion"."""
    name = str(msg.distortion_model).strip().lower()
    d = np.asarray(msg.d, np.float64).reshape(-1)
    if not np.all(np.isfinite(d)):
        raise BadMessage("distortion", f"D {d.tolist()} is not finite")
    if not d.any() and name != "equidistant":  # a zero fisheye is still a fisheye (r = f theta)
        return "none", ()
    if name in ("plumb_bob", "rational_polynomial"):
        size = 8
        model = "rational_polynomial" if name == "rational_polynomial" or d[5:8].any() else "plumb_bob"
    elif name == "equidistant":
        size, model = 4, "equidistant"
    else:
        if on_unknown is not None:
            on_unknown(name or "''")
        return "none", ()
    if d[size:].any():
        raise BadMessage("distortion", f"{name} D {d.tolist()} has non-zero coefficients beyond the {size} the "
                                       "model takes")
    coefficients = np.zeros(size)
    coefficients[: min(size, d.size)] = d[:size]
    return model, tuple(float(c) for c in coefficients[: LENS_MODELS[model]])


def camera_info_to_model(msg, matrix: str = "K", on_unknown_lens: Callable[[str], None] | None = None) -> CameraModel:
    """CameraInfo as the core's camera model: K with the lens of `distortion_model` and D (see
    camera_info_lens), or with `matrix="P"` P's left 3x3 and no lens (the intrinsics of a rectified
    image: image_proc's image_rect). BadMessage "uncalibrated" for a matrix of all zeros (what camera
    drivers publish before the camera is calibrated), "intrinsics" for any other unusable matrix or
    size, "distortion" for an unusable D."""
    if matrix not in ("K", "P"):
        raise ValueError(f"matrix must be 'K' or 'P', got {matrix!r}")
    size = f"{int(msg.width)}x{int(msg.height)} image"
    if matrix == "P":
        p = np.asarray(msg.p, np.float64).reshape(-1)
        if p.size and not p.any():
            raise BadMessage("uncalibrated", f"P is all zero ({size}): the camera is not calibrated")
        if p.size != 12:
            raise BadMessage("intrinsics", f"P must have 12 values, got {p.size}")
        k, model, coefficients = p.reshape(3, 4)[:, :3].reshape(-1), "none", ()
    else:
        k = np.asarray(msg.k, np.float64).reshape(-1)
        if k.size and not k.any():
            raise BadMessage("uncalibrated", f"K is all zero ({size}): the camera is not calibrated")
        model, coefficients = camera_info_lens(msg, on_unknown_lens)
    try:
        return CameraModel.from_k(k, int(msg.width), int(msg.height), model, coefficients)
    except GanavError as exc:
        raise BadMessage("intrinsics", f"{matrix}: {exc}" if matrix == "P" else str(exc)) from exc
