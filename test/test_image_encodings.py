"""Camera encodings of sensor_msgs/Image against independent numpy encoders and hand-computed pixels.

The Bayer and YUV oracles build the raw camera bytes from a known RGB image by the format definitions
(sensor_msgs/image_encodings.hpp naming; BT.601 limited-range YCbCr, ITU-R BT.601), without OpenCV.
"""
import numpy as np
import pytest

from ganav_ros.conversions import IMAGE_ENCODINGS, BadMessage, image_to_rgb, is_mono_encoding

BAYER_PATTERNS = ("rggb", "bggr", "gbrg", "grbg")


class _Msg:  # the fields a sensor_msgs/Image has; conversions are duck-typed
    def __init__(self, **kw):
        self.__dict__.update(kw)


def _message(encoding, rows: np.ndarray, width: int, is_bigendian: int = 0, step: int | None = None) -> _Msg:
    """An Image message from H x row-bytes uint8 rows, optionally padded to `step` with junk bytes."""
    rows = np.asarray(rows, np.uint8).reshape(rows.shape[0], -1)
    step = rows.shape[1] if step is None else step
    padded = np.full((rows.shape[0], step), 77, np.uint8)
    padded[:, : rows.shape[1]] = rows
    return _Msg(encoding=encoding, height=rows.shape[0], width=width, step=step, is_bigendian=is_bigendian,
                data=padded.tobytes())


def _smooth_rgb(height=48, width=64) -> np.ndarray:
    """Slowly varying colours whose three channels differ everywhere (so a channel mix-up shows)."""
    y, x = np.mgrid[0:height, 0:width].astype(np.float64)
    red = 190 + 40 * np.sin(x / 9.0)
    green = 120 + 30 * np.cos(y / 11.0)
    blue = 40 + 25 * np.sin((x + y) / 13.0)
    return np.clip(np.rint(np.stack([red, green, blue], axis=2)), 0, 255).astype(np.uint8)


def _mosaic(rgb: np.ndarray, pattern: str) -> np.ndarray:
    """Bayer mosaic by the ROS definition: pattern 'rggb' means row 0 = R G R G..., row 1 = G B G B..."""
    mosaic = np.empty(rgb.shape[:2], np.uint8)
    for position, colour in enumerate(pattern):
        dy, dx = divmod(position, 2)
        mosaic[dy::2, dx::2] = rgb[dy::2, dx::2, "rgb".index(colour)]
    return mosaic


def _interior_error(decoded: np.ndarray, expected: np.ndarray, border: int = 3) -> float:
    inner = (slice(border, -border), slice(border, -border))
    return float(np.abs(decoded[inner].astype(np.int16) - expected[inner].astype(np.int16)).mean())


@pytest.mark.parametrize("pattern", BAYER_PATTERNS)
def test_bayer_demosaic_matches_the_ros_pattern_definition(pattern):
    rgb = _smooth_rgb()
    mosaic = _mosaic(rgb, pattern)
    decoded = image_to_rgb(_message(f"bayer_{pattern}8", mosaic, rgb.shape[1]))
    assert decoded.shape == rgb.shape and decoded.dtype == np.uint8
    assert _interior_error(decoded, rgb) < 0.75
    for other in BAYER_PATTERNS:
        if other != pattern:  # the same bytes read as another pattern put colours in the wrong places
            wrong = image_to_rgb(_message(f"bayer_{other}8", mosaic, rgb.shape[1]))
            assert _interior_error(wrong, rgb) > 30, other


@pytest.mark.parametrize("pattern", BAYER_PATTERNS)
@pytest.mark.parametrize("big_endian", [0, 1])
def test_bayer16_keeps_the_high_byte_in_either_byte_order(pattern, big_endian):
    rgb = _smooth_rgb(16, 20)
    mosaic8 = _mosaic(rgb, pattern)
    mosaic16 = mosaic8.astype(np.uint16) * 256 + 0x5A  # low byte is noise that must be dropped
    raw = mosaic16.astype(">u2" if big_endian else "<u2").view(np.uint8)
    decoded = image_to_rgb(_message(f"bayer_{pattern}16", raw, rgb.shape[1], is_bigendian=big_endian))
    assert np.array_equal(decoded, image_to_rgb(_message(f"bayer_{pattern}8", mosaic8, rgb.shape[1])))


# BT.601 luma weights and the limited ("studio") range OpenCV's YUV2RGB_UYVY/YUYV decode assumes:
# Y in 16..235, U/V in 16..240 centred on 128.
KR, KB = 0.299, 0.114


def _rgb_to_packed_yuv422(rgb: np.ndarray, order: str) -> np.ndarray:
    """H x W RGB -> H x (2W) bytes of packed 4:2:2, chroma averaged over each horizontal pixel pair."""
    r, g, b = (rgb[..., c].astype(np.float64) for c in range(3))
    luma = KR * r + (1 - KR - KB) * g + KB * b  # 0..255
    y = 16 + 219 / 255 * luma
    u = 128 + 224 / 255 * (b - luma) / (2 * (1 - KB))
    v = 128 + 224 / 255 * (r - luma) / (2 * (1 - KR))
    u_pair = (u[:, 0::2] + u[:, 1::2]) / 2
    v_pair = (v[:, 0::2] + v[:, 1::2]) / 2
    y0, y1 = y[:, 0::2], y[:, 1::2]
    planes = {"uyvy": (u_pair, y0, v_pair, y1), "yuyv": (y0, u_pair, y1, v_pair)}[order]
    packed = np.stack(planes, axis=2)  # H x W/2 x 4
    return np.clip(np.rint(packed), 0, 255).astype(np.uint8).reshape(rgb.shape[0], -1)


YUV_ENCODINGS = [("yuv422", "uyvy"), ("uyvy", "uyvy"), ("yuv422_yuy2", "yuyv"), ("yuyv", "yuyv")]


@pytest.mark.parametrize("encoding,order", YUV_ENCODINGS)
def test_yuv422_decodes_an_independent_bt601_encoding(encoding, order):
    rng = np.random.default_rng(3)
    # Pixel pairs of one colour lose nothing to chroma subsampling: only rounding remains.
    pairs = rng.integers(0, 256, (10, 8, 3), dtype=np.uint8)
    flat = np.repeat(pairs, 2, axis=1)
    decoded = image_to_rgb(_message(encoding, _rgb_to_packed_yuv422(flat, order), flat.shape[1]))
    assert decoded.shape == flat.shape
    assert np.abs(decoded.astype(np.int16) - flat).max() <= 2
    # A smooth image loses little to subsampling.
    smooth = _smooth_rgb(24, 32)
    decoded = image_to_rgb(_message(encoding, _rgb_to_packed_yuv422(smooth, order), smooth.shape[1]))
    assert np.abs(decoded.astype(np.int16) - smooth).mean() < 1.0
    # The same bytes in the other byte order are a different picture.
    other = {"uyvy": "yuyv", "yuyv": "uyvy"}[order]
    wrong = image_to_rgb(_message(other, _rgb_to_packed_yuv422(smooth, order), smooth.shape[1]))
    assert np.abs(wrong.astype(np.int16) - smooth).mean() > 30


@pytest.mark.parametrize("y,u,v,rgb", [
    (235, 128, 128, (255, 255, 255)),  # peak white
    (16, 128, 128, (0, 0, 0)),  # black
    (126, 128, 128, (128, 128, 128)),  # 1.164 * (126 - 16) = 128.0
    # R = 1.164*65 + 1.596*112 = 254.4; G = 75.7 - 0.813*112 + 0.391*38 = -0.5; B = 75.7 - 2.018*38 = -1.0
    (81, 90, 240, (254, 0, 0)),
])
def test_yuv422_hand_computed_pixels(y, u, v, rgb):
    expected = np.array([[rgb, rgb]], np.int16)
    uyvy = image_to_rgb(_message("yuv422", np.array([[u, y, v, y]]), 2))
    yuyv = image_to_rgb(_message("yuv422_yuy2", np.array([[y, u, y, v]]), 2))
    assert np.abs(uyvy.astype(np.int16) - expected).max() <= 1
    assert np.array_equal(uyvy, yuyv)


SIXTEEN_BIT_VALUES = np.array([[[0xABCD, 0x1234, 0xFE01, 0x80FF], [0x00FF, 0xFF00, 0x0102, 0x7F80]]], np.uint16)
SIXTEEN_BIT_HIGH = np.array([[[0xAB, 0x12, 0xFE, 0x80], [0x00, 0xFF, 0x01, 0x7F]]], np.uint8)


@pytest.mark.parametrize("encoding,channels,to_rgb", [
    ("mono16", 1, lambda a: np.repeat(a, 3, axis=2)),
    ("16UC1", 1, lambda a: np.repeat(a, 3, axis=2)),
    ("rgb16", 3, lambda a: a),
    ("bgr16", 3, lambda a: a[..., ::-1]),
    ("rgba16", 4, lambda a: a[..., :3]),
    ("bgra16", 4, lambda a: a[..., 2::-1]),
])
@pytest.mark.parametrize("big_endian", [0, 1])
def test_sixteen_bit_keeps_the_high_byte(encoding, channels, to_rgb, big_endian):
    values = SIXTEEN_BIT_VALUES[..., :channels]  # 1 x 2 pixels
    raw = values.astype(">u2" if big_endian else "<u2").view(np.uint8).reshape(1, -1)
    decoded = image_to_rgb(_message(encoding, raw, 2, is_bigendian=big_endian))
    assert np.array_equal(decoded, to_rgb(SIXTEEN_BIT_HIGH[..., :channels]))
    # Ignoring the flag would read the low bytes (0xCD for 0xABCD): the flag must be honoured.
    misread = image_to_rgb(_message(encoding, raw, 2, is_bigendian=1 - big_endian))
    assert not np.array_equal(misread, decoded)


def test_mono16_hand_computed():
    raw = np.array([[0xCD, 0xAB, 0xFF, 0x00]], np.uint8)  # little-endian 0xABCD, 0x00FF
    assert image_to_rgb(_message("mono16", raw, 2)).tolist() == [[[0xAB] * 3, [0x00] * 3]]
    raw_big = np.array([[0xAB, 0xCD, 0x00, 0xFF]], np.uint8)
    assert image_to_rgb(_message("MONO16", raw_big, 2, is_bigendian=1)).tolist() == [[[0xAB] * 3, [0x00] * 3]]


@pytest.mark.parametrize("untyped,named", [("8UC1", "mono8"), ("8UC3", "bgr8"), ("8UC4", "bgra8")])
def test_untyped_opencv_encodings_follow_cv_bridge(untyped, named):
    channels = IMAGE_ENCODINGS[named].samples
    pixels = np.random.default_rng(5).integers(0, 256, (3, 4, channels), dtype=np.uint8)
    decoded = image_to_rgb(_message(untyped, pixels.reshape(3, -1), 4))
    assert np.array_equal(decoded, image_to_rgb(_message(named, pixels.reshape(3, -1), 4)))
    expected = {1: np.repeat(pixels, 3, axis=2), 3: pixels[..., ::-1], 4: pixels[..., 2::-1]}[channels]
    assert np.array_equal(decoded, expected)


def _random_rows(encoding: str, height: int, width: int, seed: int = 7) -> np.ndarray:
    spec = IMAGE_ENCODINGS[encoding]
    row = width * spec.samples * spec.sample_bytes
    return np.random.default_rng(seed).integers(0, 256, (height, row), dtype=np.uint8)


@pytest.mark.parametrize("encoding", sorted(IMAGE_ENCODINGS))
def test_every_encoding_ignores_row_padding(encoding):
    height, width = 6, 8
    rows = _random_rows(encoding, height, width)
    tight = image_to_rgb(_message(encoding, rows, width))
    assert tight.shape == (height, width, 3) and tight.dtype == np.uint8
    for pad in (1, 2, 13):  # odd pads too: 16-bit samples are read byte-wise, alignment does not matter
        padded = image_to_rgb(_message(encoding, rows, width, step=rows.shape[1] + pad))
        assert np.array_equal(padded, tight), pad
    # The last row may omit its padding.
    step = rows.shape[1] + 4
    msg = _message(encoding, rows, width, step=step)
    msg.data = msg.data[:-4]
    assert np.array_equal(image_to_rgb(msg), tight)


def test_encoding_names_are_case_insensitive():
    rows = np.random.default_rng(9).integers(0, 256, (4, 24), dtype=np.uint8)
    for given, canonical in [("BAYER_RGGB8", "bayer_rggb8"), ("YUV422", "yuv422"), ("Mono16", "mono16"),
                             ("8uc3", "8UC3"), ("YUYV", "yuyv")]:
        spec = IMAGE_ENCODINGS[canonical.lower()]
        width = rows.shape[1] // (spec.samples * spec.sample_bytes)
        expected = image_to_rgb(_message(canonical, rows, width))
        assert np.array_equal(image_to_rgb(_message(given, rows, width)), expected), given


def test_is_mono_encoding():
    for mono in ("mono8", "MONO8", "mono16", "8UC1", "16uc1"):
        assert is_mono_encoding(mono), mono
    for colour in ("rgb8", "bgr16", "8UC3", "bayer_rggb8", "yuv422", "nonsense", ""):
        assert not is_mono_encoding(colour), colour


@pytest.mark.parametrize("encoding,height,width,step,size,kind", [
    ("yuv422", 4, 7, 14, 56, "size"),  # YUV 4:2:2 pairs pixels: odd width
    ("yuv422_yuy2", 4, 5, 10, 40, "size"),
    ("bayer_rggb8", 5, 8, 8, 40, "size"),  # Bayer: odd height
    ("bayer_grbg16", 4, 7, 14, 56, "size"),  # Bayer: odd width
    ("bayer_bggr8", 0, 8, 8, 0, "size"),
    ("mono16", 4, 8, 8, 64, "step"),  # 8 pixels of 2 bytes need 16
    ("rgb16", 2, 3, 17, 34, "step"),
    ("yuv422", 4, 8, 15, 60, "step"),
    ("bayer_gbrg8", 4, 8, 8, 31, "truncated"),
    ("bgra16", 2, 2, 16, 20, "truncated"),
    ("32FC1", 2, 2, 8, 16, "encoding"),
    ("bayer_rggb12", 2, 2, 4, 8, "encoding"),
])
def test_malformed_camera_images_name_their_kind(encoding, height, width, step, size, kind):
    msg = _Msg(encoding=encoding, height=height, width=width, step=step, is_bigendian=0, data=bytes(size))
    with pytest.raises(BadMessage) as err:
        image_to_rgb(msg)
    assert err.value.kind == kind
    if kind == "encoding":
        for name in ("rgb8", "bayer_rggb8", "yuv422", "yuyv", "mono16", "16UC1", "8UC3"):
            assert name in err.value.detail
