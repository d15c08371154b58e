"""PointCloud2 and CameraInfo conversions of the costmap node (rclpy messages and rosbags ones)."""
import re

import numpy as np
import pytest

pytest.importorskip("sensor_msgs")

from sensor_msgs.msg import CameraInfo, PointCloud2, PointField

from ganav_core.bags.messages import camera_info_msg, pointcloud_msg, pointcloud_to_numpy
from ganav_core.geometry import CameraModel
from ganav_core.robots import CameraSpec
from ganav_core.sim.camera import camera_intrinsics
from ganav_ros.cloud_conversions import camera_info_to_model, pointcloud2_to_array
from ganav_ros.conversions import BadMessage


def _packed_cloud(points, layout, point_step, width, height=1, row_pad=0, big_endian=False):
    """An rclpy PointCloud2 packing `points` (N, k) by `layout` [(name, offset, numpy type, datatype)]."""
    order = ">" if big_endian else "<"
    record = np.dtype({"names": [n for n, *_ in layout], "formats": [np.dtype(t).newbyteorder(order)
                                                                   for _, _, t, _ in layout],
                       "offsets": [o for _, o, _, _ in layout], "itemsize": point_step})
    packed = np.zeros(len(points), record)
    for k, (name, *_rest) in enumerate(layout):
        packed[name] = points[:, k]
    rows = packed.view(np.uint8).reshape(height, width * point_step)
    data = np.concatenate([rows, np.full((height, row_pad), 0xAB, np.uint8)], 1)
    msg = PointCloud2()
    msg.height, msg.width = height, width
    msg.fields = [PointField(name=n, offset=o, datatype=d, count=1) for n, o, _, d in layout]
    msg.is_bigendian = big_endian
    msg.point_step, msg.row_step = point_step, width * point_step + row_pad
    msg.data = data.tobytes()
    return msg


def test_the_velodyne_layout_reads_like_the_bag_reader():
    rng = np.random.default_rng(0)
    points = np.c_[rng.normal(0, 5, (300, 4)), rng.integers(0, 16, 300)].astype(np.float32)
    msg = pointcloud_msg(points, 1, "lidar")  # a rosbags message: numpy data
    out = pointcloud2_to_array(msg, ("x", "y", "z", "intensity", "ring"))
    np.testing.assert_array_equal(out, pointcloud_to_numpy(msg))
    np.testing.assert_array_equal(out, points)


@pytest.mark.parametrize("big_endian", [False, True])
def test_any_layout_padding_type_and_byte_order_is_read_by_field_name(big_endian):
    rng = np.random.default_rng(1)
    points = rng.normal(0, 3, (24, 3))
    # z first, float64 x, uint16 y (integers), padding between and at the end of each point and row.
    layout = [("z", 0, np.float32, 7), ("x", 8, np.float64, 8), ("y", 18, np.int16, 3)]
    values = np.c_[points[:, 2], points[:, 0], np.round(points[:, 1] * 100)]
    msg = _packed_cloud(values, layout, point_step=24, width=6, height=4, row_pad=5, big_endian=big_endian)
    out = pointcloud2_to_array(msg)
    assert out.shape == (24, 3) and out.dtype == np.float32
    np.testing.assert_allclose(out[:, 0], points[:, 0], rtol=1e-6)
    np.testing.assert_allclose(out[:, 1], np.round(points[:, 1] * 100))
    np.testing.assert_allclose(out[:, 2], points[:, 2], rtol=1e-6)


def test_malformed_clouds_raise_bad_message_with_a_kind():
    layout = [("x", 0, np.float32, 7), ("y", 4, np.float32, 7), ("z", 8, np.float32, 7)]
    good = _packed_cloud(np.ones((10, 3)), layout, 12, 10)
    assert pointcloud2_to_array(good).shape == (10, 3)
    no_z = _packed_cloud(np.ones((10, 2)), layout[:2], 8, 10)
    truncated = _packed_cloud(np.ones((10, 3)), layout, 12, 10)
    truncated.data = truncated.data[:100]
    outside = _packed_cloud(np.ones((10, 3)), layout, 12, 10)
    outside.fields[2].offset = 10
    strange = _packed_cloud(np.ones((10, 3)), layout, 12, 10)
    strange.fields[1].datatype = 42
    short_rows = _packed_cloud(np.ones((10, 3)), layout, 12, 10)
    short_rows.row_step = 50
    for msg, kind in [(no_z, "fields"), (truncated, "truncated"), (outside, "layout"), (strange, "datatype"),
                      (short_rows, "layout")]:
        with pytest.raises(BadMessage) as err:
            pointcloud2_to_array(msg)
        assert err.value.kind == kind
    with pytest.raises(BadMessage, match=re.escape("no z field (it has x, y)")):
        pointcloud2_to_array(no_z)
    empty = _packed_cloud(np.zeros((0, 3)), layout, 12, 0)
    assert pointcloud2_to_array(empty).shape == (0, 3)


def test_camera_info_gives_the_camera_model_and_bad_k_is_a_bad_message():
    spec = CameraSpec(width=320, height=240, horizontal_fov_deg=80.0)
    bag_msg = camera_info_msg(camera_intrinsics(spec), 1, "camera_optical")
    assert camera_info_to_model(bag_msg) == CameraModel.from_spec(spec)
    msg = CameraInfo()
    msg.width, msg.height = 640, 480
    msg.k = [500.0, 0.0, 319.5, 0.0, 510.0, 239.5, 0.0, 0.0, 1.0]
    assert camera_info_to_model(msg) == CameraModel(640, 480, 500.0, 510.0, 319.5, 239.5)
    msg.k = [0.0] * 9  # an uncalibrated camera publishes zeros
    with pytest.raises(BadMessage) as err:
        camera_info_to_model(msg)
    assert err.value.kind == "uncalibrated" and "not calibrated" in err.value.detail


@pytest.mark.parametrize("k,size,words", [
    ([500.0, 0.0, 319.5, 0.0, 510.0, 239.5, 0.0, 0.0, 0.0], (640, 480), "K must be"),  # K[2][2] not 1
    ([500.0, 2.0, 319.5, 0.0, 510.0, 239.5, 0.0, 0.0, 1.0], (640, 480), "K must be"),  # skew
    ([-500.0, 0.0, 319.5, 0.0, 510.0, 239.5, 0.0, 0.0, 1.0], (640, 480), "not valid"),  # negative fx
    ([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0], (640, 480), "not valid"),  # zeros but K[2][2]: not all zero
    ([500.0, 0.0, 319.5, 0.0, 510.0, 239.5, 0.0, 0.0, 1.0], (0, 480), "must be positive"),
])
def test_other_unusable_intrinsics_are_a_distinct_kind(k, size, words):
    msg = CameraInfo()
    msg.width, msg.height = size
    msg.k = k
    with pytest.raises(BadMessage) as err:
        camera_info_to_model(msg)
    assert err.value.kind == "intrinsics" and words in err.value.detail
