"""sensor_msgs/PointCloud2 and CameraInfo -> numpy / the core's camera model, for rclpy and
rosbags-deserialised messages alike. Malformed input raises BadMessage (counted on /diagnostics)."""
from __future__ import annotations

import numpy as np

from ganav_core.errors import GanavError
from ganav_core.geometry import CameraModel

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


def camera_info_to_model(msg) -> CameraModel:
    """CameraInfo's K and image size as the core's camera model. BadMessage "uncalibrated" for a K
    of all zeros (what camera drivers publish before the camera is calibrated), "intrinsics" for
    any other unusable K or size."""
    k = np.asarray(msg.k, np.float64).reshape(-1)
    if k.size and not k.any():
        raise BadMessage("uncalibrated", f"K is all zero ({int(msg.width)}x{int(msg.height)} image): "
                                         "the camera is not calibrated")
    try:
        return CameraModel.from_k(k, int(msg.width), int(msg.height))
    except GanavError as exc:
        raise BadMessage("intrinsics", str(exc)) from exc
