"""ROS 2 Jazzy messages as `rosbags` objects, built from numpy and decoded back (no rclpy).

Point clouds carry x, y, z, intensity as FLOAT32 and ring as UINT16 (the Velodyne layout),
point_step 20 with two padding bytes; `pointcloud_to_numpy` reads any FLOAT32/UINT16/... layout.
"""
from __future__ import annotations

import functools

import cv2
import numpy as np

from ..errors import GanavError

IMAGE = "sensor_msgs/msg/Image"
COMPRESSED_IMAGE = "sensor_msgs/msg/CompressedImage"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
POINT_CLOUD2 = "sensor_msgs/msg/PointCloud2"
ODOMETRY = "nav_msgs/msg/Odometry"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"

# PointField datatypes -> numpy
_FIELD_DTYPES = {1: np.int8, 2: np.uint8, 3: np.int16, 4: np.uint16, 5: np.int32, 6: np.uint32, 7: np.float32,
                 8: np.float64}
POINT_DTYPE = np.dtype({"names": ["x", "y", "z", "intensity", "ring"],
                        "formats": [np.float32, np.float32, np.float32, np.float32, np.uint16],
                        "offsets": [0, 4, 8, 12, 16], "itemsize": 20})


@functools.lru_cache(maxsize=1)
def typestore():
    """The rosbags typestore with the ROS 2 Jazzy message definitions."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def _types():
    return typestore().types


def header(stamp_ns: int, frame_id: str):
    t = _types()
    stamp = t["builtin_interfaces/msg/Time"](sec=int(stamp_ns // 1_000_000_000), nanosec=int(stamp_ns % 1_000_000_000))
    return t["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)


def stamp_ns(msg) -> int:
    """Nanoseconds of a message's header stamp."""
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def image_msg(array: np.ndarray, stamp: int, frame_id: str, encoding: str | None = None):
    """sensor_msgs/Image from HxW (mono8) or HxWx3 (rgb8) uint8."""
    array = np.ascontiguousarray(array, np.uint8)
    if encoding is None:
        encoding = "mono8" if array.ndim == 2 else "rgb8"
    channels = 1 if array.ndim == 2 else array.shape[2]
    height, width = array.shape[:2]
    return _types()[IMAGE](header=header(stamp, frame_id), height=height, width=width, encoding=encoding,
                           is_bigendian=0, step=width * channels, data=array.reshape(-1))


def compressed_image_msg(rgb: np.ndarray, stamp: int, frame_id: str, quality: int = 90):
    """sensor_msgs/CompressedImage (JPEG) of an RGB image, image_transport's format string."""
    ok, data = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise GanavError("JPEG encoding failed")
    return _types()[COMPRESSED_IMAGE](header=header(stamp, frame_id), format="rgb8; jpeg compressed bgr8",
                                      data=np.asarray(data, np.uint8).reshape(-1))


def camera_info_msg(intrinsics, stamp: int, frame_id: str):
    """sensor_msgs/CameraInfo of a CameraModel: its lens's distortion_model and D (a pinhole: plumb_bob
    with zero D, as camera drivers write it), K, R = I, P = [K | 0]."""
    t = _types()
    roi = t["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
    if intrinsics.is_distorted:
        model, d = intrinsics.distortion_model, np.asarray(intrinsics.distortion, np.float64)
    else:
        model, d = "plumb_bob", np.zeros(5)
    return t[CAMERA_INFO](
        header=header(stamp, frame_id), height=intrinsics.height, width=intrinsics.width,
        distortion_model=model, d=d, k=intrinsics.K.reshape(-1).astype(np.float64),
        r=np.eye(3).reshape(-1), p=intrinsics.P.reshape(-1).astype(np.float64), binning_x=0, binning_y=0, roi=roi,
    )


def pointcloud_msg(points: np.ndarray, stamp: int, frame_id: str):
    """sensor_msgs/PointCloud2 (unorganised, height 1) from (N, 5) x, y, z, intensity, ring."""
    t = _types()
    field = t["sensor_msgs/msg/PointField"]
    points = np.asarray(points, np.float32).reshape(-1, 5)
    packed = np.zeros(len(points), POINT_DTYPE)
    for k, name in enumerate(("x", "y", "z", "intensity")):
        packed[name] = points[:, k]
    packed["ring"] = points[:, 4].astype(np.uint16)
    fields = [field(name=n, offset=o, datatype=d, count=1) for n, o, d in
              (("x", 0, 7), ("y", 4, 7), ("z", 8, 7), ("intensity", 12, 7), ("ring", 16, 4))]
    return t[POINT_CLOUD2](
        header=header(stamp, frame_id), height=1, width=len(points), fields=fields, is_bigendian=False,
        point_step=POINT_DTYPE.itemsize, row_step=POINT_DTYPE.itemsize * len(points),
        data=packed.view(np.uint8).reshape(-1), is_dense=True,
    )


def _pose(t, position, quaternion):
    return t["geometry_msgs/msg/Pose"](
        position=t["geometry_msgs/msg/Point"](x=float(position[0]), y=float(position[1]), z=float(position[2])),
        orientation=t["geometry_msgs/msg/Quaternion"](
            x=quaternion[0], y=quaternion[1], z=quaternion[2], w=quaternion[3]),
    )


def odometry_msg(odom, stamp: int, frame_id: str = "odom", child_frame_id: str = "base_link"):
    """nav_msgs/Odometry from a sim Odometry (pose in odom, twist in base_link)."""
    from ..sim.transforms import quaternion_from_rotation

    t = _types()
    vec = t["geometry_msgs/msg/Vector3"]
    pose = odom.pose
    return t[ODOMETRY](
        header=header(stamp, frame_id), child_frame_id=child_frame_id,
        pose=t["geometry_msgs/msg/PoseWithCovariance"](
            pose=_pose(t, pose.position, quaternion_from_rotation(pose.rotation)),
            covariance=np.asarray(odom.pose_covariance, np.float64)),
        twist=t["geometry_msgs/msg/TwistWithCovariance"](
            twist=t["geometry_msgs/msg/Twist"](linear=vec(x=odom.linear[0], y=odom.linear[1], z=odom.linear[2]),
                                              angular=vec(x=odom.angular[0], y=odom.angular[1], z=odom.angular[2])),
            covariance=np.asarray(odom.twist_covariance, np.float64)),
    )


def tf_message(transforms, stamp: int):
    """tf2_msgs/TFMessage of StaticTransforms (ganav_core.sim.frames): one TransformStamped each, the
    parent in the header, as robot_state_publisher sends them on /tf_static."""
    from ..sim.transforms import quaternion_from_rotation

    t = _types()
    vec, quat = t["geometry_msgs/msg/Vector3"], t["geometry_msgs/msg/Quaternion"]
    stamped = []
    for transform in transforms:
        m = np.asarray(transform.matrix, np.float64)
        x, y, z, w = quaternion_from_rotation(m[:3, :3])
        stamped.append(t["geometry_msgs/msg/TransformStamped"](
            header=header(stamp, transform.parent), child_frame_id=transform.child,
            transform=t["geometry_msgs/msg/Transform"](
                translation=vec(x=float(m[0, 3]), y=float(m[1, 3]), z=float(m[2, 3])),
                rotation=quat(x=x, y=y, z=z, w=w))))
    return t[TF_MESSAGE](transforms=stamped)


def pose_stamped_msg(x: float, y: float, z: float, yaw: float, stamp: int, frame_id: str = "odom"):
    from ..sim.transforms import quaternion_from_yaw

    t = _types()
    return t[POSE_STAMPED](header=header(stamp, frame_id), pose=_pose(t, (x, y, z), quaternion_from_yaw(yaw)))


# -- decoding ---------------------------------------------------------------------------------------
def image_to_numpy(msg) -> np.ndarray:
    """HxW or HxWxC uint8 array of a mono8/rgb8/bgr8 Image (bgr8 comes back as RGB)."""
    channels = {"mono8": 1, "rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4}.get(msg.encoding)
    if channels is None:
        raise GanavError(f"unsupported image encoding {msg.encoding!r}")
    data = np.asarray(msg.data, np.uint8).reshape(msg.height, msg.step)[:, : msg.width * channels]
    image = data.reshape(msg.height, msg.width, channels)
    if msg.encoding.startswith("bgr"):
        image = image[..., [2, 1, 0] + ([3] if channels == 4 else [])]
    return image[..., 0].copy() if channels == 1 else np.ascontiguousarray(image[..., :3])


def compressed_to_numpy(msg) -> np.ndarray:
    """RGB uint8 array of a JPEG/PNG CompressedImage."""
    image = cv2.imdecode(np.asarray(msg.data, np.uint8), cv2.IMREAD_COLOR)
    if image is None:
        raise GanavError("could not decode a compressed image")
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def pointcloud_to_numpy(msg, names=("x", "y", "z", "intensity", "ring")) -> np.ndarray:
    """(N, len(names)) float32 of the named PointCloud2 fields (a missing field reads as 0)."""
    fields = {f.name: f for f in msg.fields}
    formats, offsets, picked = [], [], []
    for name in names:
        if name in fields:
            f = fields[name]
            dtype = np.dtype(_FIELD_DTYPES[f.datatype]).newbyteorder(">" if msg.is_bigendian else "<")
            formats.append(dtype)
            offsets.append(f.offset)
            picked.append(name)
    count = msg.width * msg.height
    dtype = np.dtype({"names": picked, "formats": formats, "offsets": offsets, "itemsize": msg.point_step})
    rows = np.asarray(msg.data, np.uint8).reshape(msg.height, msg.row_step)[:, : msg.width * msg.point_step]
    records = np.ascontiguousarray(rows).view(dtype).reshape(count)
    out = np.zeros((count, len(names)), np.float32)
    for k, name in enumerate(names):
        if name in picked:
            out[:, k] = records[name]
    return out
