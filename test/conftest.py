"""Test-wide set-up: DDS stays on this host, in a domain of its own, before anything imports rclpy."""
import os

import pytest

from ganav_ros.dds import DEFAULT_RMW, large_frames_profile, pin_to_localhost  # imports neither rclpy nor torch

TEST_DOMAIN_ID = 73  # the run's domain where none is set
# Localhost discovery, and large frames over shared memory as `ganav-ros launch` and the demo run (unless the
# user set a profile), on Fast DDS, which that profile configures.
pin_to_localhost(default_profile=large_frames_profile().is_file(), default_domain=TEST_DOMAIN_ID,
                 default_rmw=DEFAULT_RMW)
# Keep CPU tests predictable on the 2-core machines.
os.environ.setdefault("OMP_NUM_THREADS", "2")


def pytest_configure(config):
    """Where the ROS wheels are installed (`make test`), a broken rclpy fails the run instead of skipping."""
    if os.environ.get("GANAV_REQUIRE_ROS") == "1":
        try:
            import rclpy  # noqa: F401
            import sensor_msgs.msg  # noqa: F401
        except ImportError as exc:
            raise pytest.UsageError(f"GANAV_REQUIRE_ROS=1 but the ROS 2 Python packages do not import: {exc}") from exc
