"""sensor_msgs <-> numpy, for rclpy messages and rosbags-deserialised ones alike (same field names).

A malformed message raises BadMessage with a short `kind` (for counting on /diagnostics) and a detail.
"""
from __future__ import annotations

import cv2
import numpy as np

# encoding -> (channels, OpenCV conversion to RGB or None)
IMAGE_ENCODINGS = {
    "rgb8": (3, None),
    "bgr8": (3, cv2.COLOR_BGR2RGB),
    "rgba8": (4, cv2.COLOR_RGBA2RGB),
    "bgra8": (4, cv2.COLOR_BGRA2RGB),
    "mono8": (1, cv2.COLOR_GRAY2RGB),
}


class BadMessage(ValueError):
    def __init__(self, kind: str, detail: str) -> None:
        super().__init__(f"{kind}: {detail}")
        self.kind = kind
        self.detail = detail


def _buffer(data) -> np.ndarray:
    if isinstance(data, np.ndarray):
        return data.reshape(-1).view(np.uint8)
    return np.frombuffer(memoryview(data), dtype=np.uint8)


def image_to_rgb(msg) -> np.ndarray:
    """sensor_msgs/Image (rgb8, bgr8, rgba8, bgra8, mono8; any row padding in `step`) -> H x W x 3 RGB."""
    encoding = str(msg.encoding).lower()
    if encoding not in IMAGE_ENCODINGS:
        raise BadMessage("encoding", f"unsupported encoding {msg.encoding!r} (use {', '.join(IMAGE_ENCODINGS)})")
    channels, conversion = IMAGE_ENCODINGS[encoding]
    height, width, step = int(msg.height), int(msg.width), int(msg.step)
    if height <= 0 or width <= 0:
        raise BadMessage("size", f"image size {width}x{height}")
    row = width * channels
    if step < row:
        raise BadMessage("step", f"step {step} is shorter than a row of {row} bytes ({width} x {encoding})")
    data = _buffer(msg.data)
    needed = (height - 1) * step + row
    if data.size < needed:
        raise BadMessage("truncated", f"{data.size} bytes of data, {needed} needed for {width}x{height} step {step}")
    rows = np.lib.stride_tricks.as_strided(data, shape=(height, row), strides=(step, 1))
    pixels = rows.reshape(height, width, channels)
    if conversion is None:
        return np.ascontiguousarray(pixels)
    return cv2.cvtColor(np.ascontiguousarray(pixels), conversion)


def compressed_to_rgb(msg) -> np.ndarray:
    """sensor_msgs/CompressedImage (JPEG or PNG) -> H x W x 3 RGB."""
    data = _buffer(msg.data)
    if data.size == 0:
        raise BadMessage("size", "empty compressed image")
    decoded = cv2.imdecode(data, cv2.IMREAD_COLOR)
    if decoded is None:
        raise BadMessage("decode", f"cannot decode {data.size} bytes of {msg.format or 'unknown format'!s}")
    return cv2.cvtColor(decoded, cv2.COLOR_BGR2RGB)


def fill_image(msg, array: np.ndarray, encoding: str, header=None):
    """Fill a sensor_msgs/Image from a uint8 H x W (mono8) or H x W x 3 (rgb8) array; returns msg."""
    array = np.ascontiguousarray(array, dtype=np.uint8)
    if header is not None:
        msg.header = header
    msg.height, msg.width = int(array.shape[0]), int(array.shape[1])
    msg.encoding = encoding
    msg.is_bigendian = 0
    msg.step = int(array.strides[0])
    msg.data = array.tobytes()
    return msg


def mask_to_image(mask: np.ndarray, header=None):
    from sensor_msgs.msg import Image

    return fill_image(Image(), mask, "mono8", header)


def rgb_to_image(rgb: np.ndarray, header=None):
    from sensor_msgs.msg import Image

    return fill_image(Image(), rgb, "rgb8", header)


def image_to_mask(msg) -> np.ndarray:
    """A mono8 group mask message -> H x W uint8 (rejects other encodings)."""
    if str(msg.encoding).lower() != "mono8":
        raise BadMessage("encoding", f"group mask must be mono8, got {msg.encoding!r}")
    height, width, step = int(msg.height), int(msg.width), int(msg.step)
    if height <= 0 or width <= 0:
        raise BadMessage("size", f"mask size {width}x{height}")
    if step < width:
        raise BadMessage("step", f"step {step} is shorter than a row of {width} bytes")
    data = _buffer(msg.data)
    if data.size < (height - 1) * step + width:
        raise BadMessage("truncated", f"{data.size} bytes of data for a {width}x{height} mask")
    return np.ascontiguousarray(np.lib.stride_tricks.as_strided(data, shape=(height, width), strides=(step, 1)))


def stamp_to_seconds(stamp) -> float:
    return int(stamp.sec) + int(stamp.nanosec) * 1e-9
