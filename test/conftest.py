"""Test-wide set-up: DDS stays on this host, in a domain of its own, before anything imports rclpy."""
import os

import pytest

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", "73")
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
# Large frames over shared memory, as `ganav-ros launch` and the demo run (unless the user set a profile).
_PROFILE = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "params", "dds",
                        "fastdds_large_frames.xml")
if os.path.isfile(_PROFILE):
    os.environ.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE", _PROFILE)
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
