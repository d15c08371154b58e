"""A bag as a Clearpath Jazzy robot records it (no ROS): its namespace, sensor topic names, frames and
a Velodyne's point layout.

Names (clearpathrobotics/clearpath_config sensors/types: `<ns>/sensors/camera_0/color/image`,
`color/camera_info`, the compress republisher's `color/compressed`, a RealSense's `depth/image`,
`depth/camera_info` and `points`, `<ns>/sensors/lidar3d_0/points` in frame `lidar3d_0_laser`;
clearpath_common clearpath_control/launch/localization.launch.py: the EKF on
`<ns>/platform/odom/filtered`, TF on `<ns>/tf` and `<ns>/tf_static`).

Velodyne clouds as velodyne_pointcloud's PointcloudXYZIRT writes them (ros-drivers/velodyne, ros2
branch: fields x, y, z, intensity FLOAT32, ring UINT16, time FLOAT32, laid out back to back by
sensor_msgs' addPointField, so `time` sits unaligned at 18 and point_step is 22).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from ganav_core.bags import messages as m
from ganav_core.bags.io import BagWriter
from ganav_core.geometry import base_from_lidar
from ganav_core.robots import load_robot, robot_file
from ganav_core.sim.camera import camera_intrinsics
from ganav_core.sim.frames import static_transforms
from ganav_core.sim.robot import Odometry
from ganav_core.sim.transforms import Pose3D

NS = "/j100_0000"
START = 1_750_000_000 * 10**9
CAMERA_FRAME = "camera_0_color_optical_frame"
DEPTH_FRAME = "camera_0_depth_optical_frame"
LIDAR_FRAME = "lidar3d_0_laser"
BOX = (3.8, 4.2, -0.3, 0.3, 0.6)  # x0, x1, y0, y1, height: a box 4 m ahead of the robot
VELODYNE_DTYPE = np.dtype({"names": ["x", "y", "z", "intensity", "ring", "time"],
                           "formats": ["<f4", "<f4", "<f4", "<f4", "<u2", "<f4"],
                           "offsets": [0, 4, 8, 12, 16, 18], "itemsize": 22})
VELODYNE_FIELDS = (("x", 0, 7), ("y", 4, 7), ("z", 8, 7), ("intensity", 12, 7), ("ring", 16, 4), ("time", 18, 7))
TF_STAMPS_S = (0.0, 0.1, 0.3, 0.6)  # irregular: /tf's rate is (4 - 1) / 0.6 s = 5 Hz


def robot_profile(path: Path) -> Path:
    """jackal_j100 with the Clearpath drivers' frames: the RealSense's colour optical frame, the Velodyne's."""
    document = yaml.safe_load(robot_file("jackal_j100").read_text())
    document["camera_mount"]["frame"] = CAMERA_FRAME
    document["lidar_mount"]["frame"] = LIDAR_FRAME
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


def velodyne_scan(robot, beams: int = 16, azimuth_step_deg: float = 0.4, max_range: float = 30.0):
    """(N, 6) x, y, z, intensity, ring, time in the LiDAR frame: a VLP-16 over flat ground with BOX on it."""
    base_T_lidar = base_from_lidar(robot.lidar_mount)
    ground = -robot.base_height
    elevation = np.radians(np.linspace(-15.0, 15.0, beams))
    azimuth = np.radians(np.arange(0.0, 360.0, azimuth_step_deg))
    az, el = np.meshgrid(azimuth, elevation, indexing="ij")
    ring = np.broadcast_to(np.arange(beams), az.shape).reshape(-1)
    local = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], -1).reshape(-1, 3)
    d, o = local @ base_T_lidar[:3, :3].T, base_T_lidar[:3, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(d[:, 2] < 0, (ground - o[2]) / d[:, 2], np.inf)
        x_lo, x_hi, y_lo, y_hi, height = BOX
        lo = (np.array([x_lo, y_lo, ground]) - o) / d
        hi = (np.array([x_hi, y_hi, ground + height]) - o) / d
        near, far = np.minimum(lo, hi).max(1), np.maximum(lo, hi).min(1)
        t = np.where((far >= np.maximum(near, 0.0)) & (near > 0), np.minimum(t, near), t)
    keep = t <= max_range
    points = local[keep] * t[keep, None]
    time = az.reshape(-1)[keep] / (2 * np.pi) * 0.1  # s into the 10 Hz revolution
    return np.column_stack([points, np.full(len(points), 40.0), ring[keep], time]).astype(np.float64)


def velodyne_msg(scan: np.ndarray, stamp: int, frame_id: str = LIDAR_FRAME):
    """sensor_msgs/PointCloud2 in the Velodyne driver's layout (point_step 22)."""
    t = m.typestore().types
    packed = np.zeros(len(scan), VELODYNE_DTYPE)
    for k, name in enumerate(VELODYNE_DTYPE.names):
        packed[name] = scan[:, k]
    fields = [t["sensor_msgs/msg/PointField"](name=n, offset=o, datatype=d, count=1) for n, o, d in VELODYNE_FIELDS]
    return t[m.POINT_CLOUD2](header=m.header(stamp, frame_id), height=1, width=len(scan), fields=fields,
                             is_bigendian=False, point_step=22, row_step=22 * len(scan),
                             data=packed.view(np.uint8).reshape(-1), is_dense=True)


def _xyz_rgb_cloud(n: int, stamp: int, frame_id: str):
    """A depth camera's cloud: x, y, z, rgb FLOAT32, point_step 16."""
    t = m.typestore().types
    data = np.zeros((n, 4), np.float32)
    data[:, 2] = np.linspace(0.5, 3.0, n)
    fields = [t["sensor_msgs/msg/PointField"](name=k, offset=4 * i, datatype=7, count=1)
              for i, k in enumerate(("x", "y", "z", "rgb"))]
    return t[m.POINT_CLOUD2](header=m.header(stamp, frame_id), height=1, width=n, fields=fields, is_bigendian=False,
                             point_step=16, row_step=16 * n, data=data.view(np.uint8).reshape(-1), is_dense=True)


def _odometry(stamp_s: float, x: float, z: float):
    diag = tuple(float(v) for v in np.diag([0.01] * 6).ravel())
    return Odometry(stamp_s, Pose3D(x, 0.0, z), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), diag, diag)


def write_bag(path: Path, robot_path: Path, seconds: float = 2.0, full: bool = True, rgb: np.ndarray | None = None):
    """The bag, all stamps on exact grids from START: colour JPEG `color/compressed` and CameraInfo at
    10 Hz, the Velodyne at 10 Hz 40 ms later, `platform/odom/filtered` at 50 Hz, `platform/odom` at
    25 Hz, `/j100_0000/tf_static` once. `full`: also the raw colour image, the depth image and
    CameraInfo (10 Hz), the RealSense cloud (5 Hz) and `/j100_0000/tf` at TF_STAMPS_S. The robot
    stands still at the odom origin; `rgb` is the camera frame (default: a plain two-tone scene)."""
    robot = load_robot(robot_path)
    intrinsics = camera_intrinsics(robot.camera)
    if rgb is None:
        rgb = np.zeros((intrinsics.height, intrinsics.width, 3), np.uint8)
        rgb[: intrinsics.height // 2] = (120, 160, 230)
        rgb[intrinsics.height // 2:] = (90, 140, 60)
    scan = velodyne_scan(robot)
    cam = f"{NS}/sensors/camera_0"
    with BagWriter(path) as bag:
        bag.write(f"{NS}/tf_static", m.TF_MESSAGE, m.tf_message(static_transforms(robot), START), START,
                  latched=True)
        for k in range(int(round(seconds * 50))):
            stamp = START + k * 20_000_000
            bag.write(f"{NS}/platform/odom/filtered", m.ODOMETRY, m.odometry_msg(_odometry(0.0, 0.0, 0.0), stamp),
                      stamp)
            if k % 5 == 0:
                bag.write(f"{cam}/color/compressed", m.COMPRESSED_IMAGE, m.compressed_image_msg(rgb, stamp,
                                                                                              CAMERA_FRAME), stamp)
                bag.write(f"{cam}/color/camera_info", m.CAMERA_INFO, m.camera_info_msg(intrinsics, stamp,
                                                                                      CAMERA_FRAME), stamp)
                if full:
                    bag.write(f"{cam}/color/image", m.IMAGE, m.image_msg(rgb[::10, ::10], stamp, CAMERA_FRAME),
                              stamp)
                    depth = np.full((rgb.shape[0] // 10, rgb.shape[1] // 10), 1500, np.uint16)
                    bag.write(f"{cam}/depth/image", m.IMAGE, _depth_msg(depth, stamp), stamp)
                    bag.write(f"{cam}/depth/camera_info", m.CAMERA_INFO,
                              m.camera_info_msg(intrinsics, stamp, DEPTH_FRAME), stamp)
            if k % 5 == 2:
                bag.write(f"{NS}/sensors/lidar3d_0/points", m.POINT_CLOUD2, velodyne_msg(scan, stamp), stamp)
            if k % 10 == 1 and full:
                bag.write(f"{cam}/points", m.POINT_CLOUD2, _xyz_rgb_cloud(500, stamp, DEPTH_FRAME), stamp)
            if k % 2 == 0:  # 25 Hz
                bag.write(f"{NS}/platform/odom", m.ODOMETRY, m.odometry_msg(_odometry(0.0, 0.0, 0.0), stamp), stamp)
        if full:
            transform = [t for t in static_transforms(robot) if t.child == "base_footprint"]
            for s in TF_STAMPS_S:
                stamp = START + round(s * 1e9)
                msg = m.tf_message(transform, stamp)
                msg.transforms[0].header.frame_id, msg.transforms[0].child_frame_id = "odom", "base_link"
                bag.write(f"{NS}/tf", m.TF_MESSAGE, msg, stamp)
    return scan


def _depth_msg(depth: np.ndarray, stamp: int):
    t = m.typestore().types
    return t[m.IMAGE](header=m.header(stamp, DEPTH_FRAME), height=depth.shape[0], width=depth.shape[1],
                      encoding="16UC1", is_bigendian=0, step=depth.shape[1] * 2,
                      data=depth.view(np.uint8).reshape(-1))
