"""PointCloud2 and CameraInfo conversions of the costmap node (rclpy messages and rosbags ones)."""
import re

import numpy as np
import pytest
from lens_oracle import opencv_pixels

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


# -- CameraInfo's lens ------------------------------------------------------------------------------
K640 = [520.0, 0.0, 322.5, 0.0, 515.0, 241.0, 0.0, 0.0, 1.0]
PLUMB_BOB = [-0.28, 0.09, 0.0012, -0.0007, -0.012]
RATIONAL = [0.6, -0.25, 0.0009, 0.0004, 0.02, 0.95, -0.2, 0.05]
EQUIDISTANT = [0.04, -0.012, 0.003, -0.0005]


def _info(model, d, k=K640, p=None, size=(640, 480)):
    """An rclpy CameraInfo as a driver fills it."""
    msg = CameraInfo()
    msg.header.frame_id = "camera_color_optical_frame"
    msg.width, msg.height = size
    msg.distortion_model, msg.d, msg.k = model, [float(v) for v in d], [float(v) for v in k]
    msg.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    msg.p = p if p is not None else [k[0], 0.0, k[2], 0.0, 0.0, k[4], k[5], 0.0, 0.0, 0.0, 1.0, 0.0]
    return msg


def _bag_info(model, d, k=K640):
    """The same CameraInfo as rosbags deserialises it from a bag (numpy arrays for D, K, R, P)."""
    from ganav_core.bags.messages import header, typestore

    store = typestore()
    t = store.types
    roi = t["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
    msg = t["sensor_msgs/msg/CameraInfo"](
        header=header(1, "camera_color_optical_frame"), height=480, width=640, distortion_model=model,
        d=np.asarray(d, np.float64), k=np.asarray(k, np.float64), r=np.eye(3).reshape(-1),
        p=np.asarray([k[0], 0, k[2], 0, 0, k[4], k[5], 0, 0, 0, 1, 0], np.float64), binning_x=0, binning_y=0, roi=roi)
    return store.deserialize_cdr(store.serialize_cdr(msg, "sensor_msgs/msg/CameraInfo"), "sensor_msgs/msg/CameraInfo")


def _points_in_view():
    """Optical-frame points spread over the image, out to its corners."""
    rng = np.random.default_rng(5)
    x, y = rng.uniform(-0.6, 0.6, 400), rng.uniform(-0.45, 0.45, 400)
    z = rng.uniform(1.0, 20.0, 400)
    return np.stack([x * z, y * z, z], 1)


def _opencv_pixels(model, d, points, k=K640):
    return opencv_pixels(points, model, d, k)


@pytest.mark.parametrize("make", [_info, _bag_info], ids=["rclpy", "rosbags"])
@pytest.mark.parametrize("model,d", [("plumb_bob", PLUMB_BOB), ("rational_polynomial", RATIONAL),
                                     ("equidistant", EQUIDISTANT)])
def test_the_lens_projects_as_opencv_does(make, model, d):
    camera = camera_info_to_model(make(model, d))
    assert camera.distortion_model == model and camera.distortion == tuple(d)
    assert (camera.fx, camera.fy, camera.cx, camera.cy) == (520.0, 515.0, 322.5, 241.0)
    points = _points_in_view()
    np.testing.assert_allclose(camera.project(points), _opencv_pixels(model, d, points), atol=1e-9)


@pytest.mark.parametrize("model,d,expected", [
    ("plumb_bob", PLUMB_BOB + [0.0, 0.0, 0.0], ("plumb_bob", PLUMB_BOB)),  # padded to 8
    ("rational_polynomial", RATIONAL + [0.0] * 6, ("rational_polynomial", RATIONAL)),  # padded to 14
    ("equidistant", EQUIDISTANT + [0.0], ("equidistant", EQUIDISTANT)),
    ("plumb_bob", PLUMB_BOB[:4], ("plumb_bob", PLUMB_BOB[:4] + [0.0])),  # k1 k2 p1 p2: OpenCV's 4-value D
    ("plumb_bob", RATIONAL, ("rational_polynomial", RATIONAL)),  # 8 values under plumb_bob: read as OpenCV does
    ("", [], ("none", [])),  # drivers without a lens model
    ("", [0.0] * 5, ("none", [])),
    ("plumb_bob", [0.0] * 5, ("none", [])),  # a RealSense colour stream: plumb_bob, all zero
    ("rational_polynomial", [0.0] * 8, ("none", [])),
])
def test_padded_and_empty_distortion(model, d, expected):
    unknown = []
    camera = camera_info_to_model(_info(model, d), on_unknown_lens=unknown.append)
    assert (camera.distortion_model, list(camera.distortion)) == (expected[0], list(expected[1]))
    assert unknown == []
    if expected[0] != "none":
        points = _points_in_view()
        opencv = "equidistant" if expected[0] == "equidistant" else "plumb_bob"
        oracle = _opencv_pixels(opencv, expected[1], points)  # OpenCV's fisheye takes exactly 4
        np.testing.assert_allclose(camera.project(points), oracle, atol=1e-9)


def test_an_unknown_model_is_reported_and_taken_as_undistorted():
    unknown = []
    for model, d in [("fisheye", EQUIDISTANT), ("kannala_brandt", EQUIDISTANT), ("", PLUMB_BOB)]:
        camera = camera_info_to_model(_info(model, d), on_unknown_lens=unknown.append)
        assert camera == CameraModel(640, 480, 520.0, 515.0, 322.5, 241.0)
    assert unknown == ["fisheye", "kannala_brandt", "''"]
    assert not camera_info_to_model(_info("FISHEYE", [0.0] * 4)).is_distorted  # all zero: nothing to report
    # equidistant with D all zero is the ideal fisheye (theta = r), not a pinhole: as OpenCV projects it
    ideal = camera_info_to_model(_info("equidistant", [0.0] * 4))
    assert ideal.distortion_model == "equidistant" and ideal.is_distorted
    points = np.array([[1.0, 0.5, 1.0]])
    np.testing.assert_allclose(ideal.project(points), opencv_pixels(points, "equidistant", [0.0] * 4, ideal.K),
                               atol=1e-9)


def test_unusable_distortion_is_a_bad_message():
    for model, d, words in [("plumb_bob", [float("nan"), 0, 0, 0, 0], "not finite"),
                            ("equidistant", EQUIDISTANT + [0.1], "beyond the 4 the model takes"),
                            ("rational_polynomial", RATIONAL + [0.0, 0.0, 0.01], "beyond the 8 the model takes")]:
        with pytest.raises(BadMessage) as err:
            camera_info_to_model(_info(model, d))
        assert err.value.kind == "distortion" and words in err.value.detail


def test_a_rectified_image_takes_p_without_the_lens():
    """image_proc's image_rect is undistorted; its intrinsics are P's left 3x3 (here not K)."""
    p = [498.0, 0.0, 318.0, 0.0, 0.0, 496.5, 243.5, 0.0, 0.0, 0.0, 1.0, 0.0]
    msg = _info("plumb_bob", PLUMB_BOB, p=p)
    assert camera_info_to_model(msg, "P") == CameraModel(640, 480, 498.0, 496.5, 318.0, 243.5)
    assert camera_info_to_model(msg, "K").distortion_model == "plumb_bob"  # the raw image: K and its lens
    msg.p = [0.0] * 12
    with pytest.raises(BadMessage) as err:
        camera_info_to_model(msg, "P")
    assert err.value.kind == "uncalibrated" and "P is all zero" in err.value.detail
    msg.p = [498.0, 1.0, 318.0, 0.0, 0.0, 496.5, 243.5, 0.0, 0.0, 0.0, 1.0, 0.0]  # skew
    with pytest.raises(BadMessage) as err:
        camera_info_to_model(msg, "P")
    assert err.value.kind == "intrinsics" and err.value.detail.startswith("P: K must be")
