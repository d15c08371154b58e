"""rosbag2 MCAP bags (version 9, ROS 2 Jazzy types) written and read with `rosbags`, no rclpy."""
from .io import BagSummary, BagWriter, bag_origin, read_messages, summarize_bag  # noqa: F401
from .messages import (  # noqa: F401
    camera_info_msg,
    compressed_image_msg,
    compressed_to_numpy,
    image_msg,
    image_to_numpy,
    odometry_msg,
    pointcloud_msg,
    pointcloud_to_numpy,
    pose_stamped_msg,
    stamp_ns,
    typestore,
)
