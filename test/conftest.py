"""Test-wide set-up: DDS stays on this host, in a domain of its own, before anything imports rclpy."""
import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", "73")
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
# Keep CPU tests predictable on the 2-core machines.
os.environ.setdefault("OMP_NUM_THREADS", "2")
