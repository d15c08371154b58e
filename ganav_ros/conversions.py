"""sensor_msgs <-> numpy, for rclpy messages and rosbags-deserialised ones alike (same field names).

A malformed message raises BadMessage with a short `kind` (for counting on /diagnostics) and a detail.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class ImageEncoding:
    """How one sensor_msgs/Image encoding is laid out and turned into RGB.

    `samples` is the number of 8- or 16-bit samples per pixel as stored (2 for packed YUV 4:2:2, where each
    pixel carries Y plus one of U/V); `conversion` is the OpenCV code from the stored 8-bit layout to RGB.
    """

    name: str  # spelling of sensor_msgs/image_encodings.hpp
    samples: int
    sample_bytes: int = 1
    conversion: int | None = None
    mono: bool = False
    even_width: bool = False
    even_height: bool = False


def _encodings(*specs: ImageEncoding) -> dict[str, ImageEncoding]:
    return {spec.name.lower(): spec for spec in specs}


# OpenCV names a Bayer code after the second and third pixels of the second row, ROS after the first 2x2 block,
# so ROS's bayer_rggb8 (row 0 = R G, row 1 = G B) is OpenCV's BayerBG; cv_bridge maps them the same way
# (ros-perception/vision_opencv, cv_bridge/src/cv_bridge.cpp, getConversionCodes).
_BAYER_TO_RGB = {
    "rggb": cv2.COLOR_BayerBG2RGB,
    "bggr": cv2.COLOR_BayerRG2RGB,
    "gbrg": cv2.COLOR_BayerGR2RGB,
    "grbg": cv2.COLOR_BayerGB2RGB,
}

# Keys are lower case: encoding names are matched case-insensitively. The untyped OpenCV names (8UC1, 8UC3,
# 8UC4, 16UC1) follow the cv_bridge convention of grey, BGR and BGRA channel order.
IMAGE_ENCODINGS: dict[str, ImageEncoding] = _encodings(
    ImageEncoding("rgb8", 3),
    ImageEncoding("bgr8", 3, conversion=cv2.COLOR_BGR2RGB),
    ImageEncoding("rgba8", 4, conversion=cv2.COLOR_RGBA2RGB),
    ImageEncoding("bgra8", 4, conversion=cv2.COLOR_BGRA2RGB),
    ImageEncoding("mono8", 1, conversion=cv2.COLOR_GRAY2RGB, mono=True),
    ImageEncoding("8UC1", 1, conversion=cv2.COLOR_GRAY2RGB, mono=True),
    ImageEncoding("8UC3", 3, conversion=cv2.COLOR_BGR2RGB),
    ImageEncoding("8UC4", 4, conversion=cv2.COLOR_BGRA2RGB),
    ImageEncoding("rgb16", 3, 2),
    ImageEncoding("bgr16", 3, 2, conversion=cv2.COLOR_BGR2RGB),
    ImageEncoding("rgba16", 4, 2, conversion=cv2.COLOR_RGBA2RGB),
    ImageEncoding("bgra16", 4, 2, conversion=cv2.COLOR_BGRA2RGB),
    ImageEncoding("mono16", 1, 2, conversion=cv2.COLOR_GRAY2RGB, mono=True),
    ImageEncoding("16UC1", 1, 2, conversion=cv2.COLOR_GRAY2RGB, mono=True),
    *(ImageEncoding(f"bayer_{pattern}{bits}", 1, bits // 8, conversion=code, even_width=True, even_height=True)
      for bits in (8, 16) for pattern, code in _BAYER_TO_RGB.items()),
    # Packed YUV 4:2:2; "uyvy"/"yuyv" are the current names, "yuv422"/"yuv422_yuy2" the older ones.
    ImageEncoding("uyvy", 2, conversion=cv2.COLOR_YUV2RGB_UYVY, even_width=True),
    ImageEncoding("yuv422", 2, conversion=cv2.COLOR_YUV2RGB_UYVY, even_width=True),
    ImageEncoding("yuyv", 2, conversion=cv2.COLOR_YUV2RGB_YUYV, even_width=True),
    ImageEncoding("yuv422_yuy2", 2, conversion=cv2.COLOR_YUV2RGB_YUYV, even_width=True),
)


class BadMessage(ValueError):
    def __init__(self, kind: str, detail: str) -> None:
        super().__init__(f"{kind}: {detail}")
        self.kind = kind
        self.detail = detail


def _buffer(data) -> np.ndarray:
    if isinstance(data, np.ndarray):
        return data.reshape(-1).view(np.uint8)
    return np.frombuffer(memoryview(data), dtype=np.uint8)


def is_mono_encoding(encoding: str) -> bool:
    """True for the single-channel grey encodings image_to_rgb accepts (mono8, mono16, 8UC1, 16UC1)."""
    spec = IMAGE_ENCODINGS.get(str(encoding).lower())
    return spec is not None and spec.mono


def _encoding_of(msg) -> ImageEncoding:
    spec = IMAGE_ENCODINGS.get(str(msg.encoding).lower())
    if spec is None:
        names = ", ".join(known.name for known in IMAGE_ENCODINGS.values())
        raise BadMessage("encoding", f"unsupported encoding {msg.encoding!r} (use {names})")
    return spec


def image_to_rgb(msg) -> np.ndarray:
    """sensor_msgs/Image in any encoding of IMAGE_ENCODINGS (any row padding in `step`) -> H x W x 3 uint8 RGB.

    16-bit samples keep their high byte (value >> 8), read from the byte order `is_bigendian` gives; Bayer
    mosaics are demosaiced and packed YUV 4:2:2 is converted (BT.601, limited range) by OpenCV.
    """
    spec = _encoding_of(msg)
    height, width, step = int(msg.height), int(msg.width), int(msg.step)
    if height <= 0 or width <= 0:
        raise BadMessage("size", f"image size {width}x{height}")
    if (spec.even_width and width % 2) or (spec.even_height and height % 2):
        need = "width and height" if spec.even_height else "width"
        raise BadMessage("size", f"{spec.name} needs an even {need}, got {width}x{height}")
    row = width * spec.samples * spec.sample_bytes
    if step < row:
        raise BadMessage("step", f"step {step} is shorter than a row of {row} bytes ({width} x {spec.name})")
    data = _buffer(msg.data)
    needed = (height - 1) * step + row
    if data.size < needed:
        raise BadMessage("truncated", f"{data.size} bytes of data, {needed} needed for {width}x{height} step {step}")
    rows = np.lib.stride_tricks.as_strided(data, shape=(height, row), strides=(step, 1))
    if spec.sample_bytes == 2:
        # Keep the most significant byte of each sample: the first one when big-endian, else the second.
        high = 0 if bool(getattr(msg, "is_bigendian", 0)) else 1
        rows = rows[:, high::2]
    pixels = np.ascontiguousarray(rows).reshape(height, width, spec.samples)
    if spec.conversion is None:
        return pixels
    if spec.samples == 1:
        pixels = pixels[:, :, 0]
    return cv2.cvtColor(pixels, spec.conversion)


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
