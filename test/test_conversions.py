"""Image conversions against messages deserialised by rosbags from the sample bag and hand-made ones."""
from pathlib import Path

import cv2
import numpy as np
import pytest

from ganav_core.bags.io import read_messages
from ganav_ros.conversions import BadMessage, compressed_to_rgb, fill_image, image_to_mask, image_to_rgb

SAMPLE_BAG = Path(__file__).resolve().parents[1] / "bags" / "sample_trail"


class _Msg:  # the fields a sensor_msgs/Image has; conversions are duck-typed
    def __init__(self, **kw):
        self.__dict__.update(kw)


def test_sample_bag_messages_decode():
    seen = {}
    for topic, _, _, msg in read_messages(SAMPLE_BAG, ["/camera/image_raw/compressed", "/ganav/groups_gt"]):
        seen.setdefault(topic, msg)
    jpeg = seen["/camera/image_raw/compressed"]
    rgb = compressed_to_rgb(jpeg)
    expected = cv2.cvtColor(cv2.imdecode(np.frombuffer(bytes(jpeg.data), np.uint8), cv2.IMREAD_COLOR),
                            cv2.COLOR_BGR2RGB)
    assert rgb.shape == (480, 640, 3) and np.array_equal(rgb, expected)
    gt = seen["/ganav/groups_gt"]
    mask = image_to_mask(gt)
    assert mask.shape == (gt.height, gt.width)
    assert np.array_equal(mask, np.asarray(gt.data).reshape(gt.height, gt.step)[:, :gt.width])
    assert set(np.unique(mask)) <= {0, 1, 2, 3, 4, 5, 255}


@pytest.mark.parametrize("encoding,channels,to_rgb", [
    ("rgb8", 3, lambda a: a), ("bgr8", 3, lambda a: a[..., ::-1]),
    ("rgba8", 4, lambda a: a[..., :3]), ("bgra8", 4, lambda a: a[..., 2::-1]),
    ("mono8", 1, lambda a: np.repeat(a, 3, axis=2)),
])
def test_every_encoding_with_row_padding(encoding, channels, to_rgb):
    rng = np.random.default_rng(0)
    pixels = rng.integers(0, 256, (5, 7, channels), dtype=np.uint8)
    step = 7 * channels + 9  # padded rows
    rows = np.full((5, step), 77, np.uint8)
    rows[:, : 7 * channels] = pixels.reshape(5, -1)
    msg = _Msg(encoding=encoding, height=5, width=7, step=step, data=rows.tobytes())
    assert np.array_equal(image_to_rgb(msg), to_rgb(pixels))


@pytest.mark.parametrize("change,kind", [
    ({"encoding": "32FC1"}, "encoding"), ({"height": 0}, "size"), ({"width": -3}, "size"),
    ({"step": 20}, "step"), ({"data": bytes(10)}, "truncated"),
])
def test_malformed_images_name_their_kind(change, kind):
    fields = dict(encoding="rgb8", height=4, width=8, step=24, data=bytes(96))
    fields.update(change)
    with pytest.raises(BadMessage) as err:
        image_to_rgb(_Msg(**fields))
    assert err.value.kind == kind


def test_last_row_may_omit_its_padding_and_corrupt_jpeg_is_reported():
    pixels = np.arange(2 * 3 * 3, dtype=np.uint8).reshape(2, 3, 3)
    data = np.concatenate([pixels[0].reshape(-1), np.zeros(3, np.uint8), pixels[1].reshape(-1)]).tobytes()
    assert np.array_equal(image_to_rgb(_Msg(encoding="rgb8", height=2, width=3, step=12, data=data)), pixels)
    with pytest.raises(BadMessage) as err:
        compressed_to_rgb(_Msg(format="jpeg", data=b"\xff\xd8\xff\xe0garbage"))
    assert err.value.kind == "decode"


def test_fill_image_round_trips():
    mask = np.random.default_rng(1).integers(0, 6, (9, 11), dtype=np.uint8)
    msg = fill_image(_Msg(), mask, "mono8")
    assert (msg.step, msg.height, msg.width) == (11, 9, 11)
    assert np.array_equal(image_to_mask(msg), mask)
