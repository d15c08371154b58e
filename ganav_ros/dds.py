"""DDS stays on this host: set the environment before rclpy is imported anywhere in the process."""
from __future__ import annotations

import os

DEFAULT_DOMAIN_ID = 57


def localhost_dds(domain_id: int | None = None) -> dict[str, str]:
    """Force localhost-only discovery; keep a ROS_DOMAIN_ID already chosen, else use `domain_id` or ours."""
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    if domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(domain_id)
    os.environ.setdefault("ROS_DOMAIN_ID", str(DEFAULT_DOMAIN_ID))
    os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    return {k: os.environ[k] for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID", "RMW_IMPLEMENTATION")}
