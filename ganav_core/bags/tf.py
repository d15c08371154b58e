"""The transform tree a bag recorded: /tf_static (and /tf when asked), read with `rosbags`, no rclpy.

Topics are found by type (tf2_msgs/msg/TFMessage) and name: `tf_static` (and `tf`) at the end of
the name, so a namespaced robot's `/j100_0001/tf_static` counts (Clearpath's Jazzy robots publish
TF under their namespace). Transforms are added in log-time order; a later one for the same child
replaces the earlier, as in tf2. /tf holds moving joints and odometry: with it the tree holds the
poses at the end of the bag.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..errors import GanavError
from ..tf_tree import TransformError, TransformTree
from .io import read_messages, summarize_bag

TF_MESSAGE = "tf2_msgs/msg/TFMessage"


@dataclass
class BagTransforms:
    tree: TransformTree
    topics: list[str] = field(default_factory=list)  # the topics read
    transforms: int = 0  # TransformStamped entries read


def tf_topics(topics: dict[str, str], dynamic: bool = False) -> list[str]:
    """The TF topics among a bag's {topic: type}: `.../tf_static`, and `.../tf` with `dynamic`."""
    names = ("tf_static", "tf") if dynamic else ("tf_static",)
    return sorted(t for t, msgtype in topics.items() if msgtype == TF_MESSAGE and t.rsplit("/", 1)[-1] in names)


def read_bag_transforms(path: str | Path, dynamic: bool = False) -> BagTransforms:
    """The bag's transform tree; GanavError naming the bag when it has no TF topic or a bad transform."""
    path = Path(path)
    summary = summarize_bag(path)
    topics = tf_topics(summary.topics, dynamic)
    if not topics:
        wanted = "/tf_static or /tf" if dynamic else "/tf_static"
        have = ", ".join(sorted(summary.topics)) or "none"
        raise GanavError(f"{path}: no {wanted} topic of type {TF_MESSAGE} (the bag has {have}); record "
                         f"{wanted} with the sensors (`ros2 bag record /tf_static ...`)")
    result = BagTransforms(TransformTree(), topics)
    for topic, _, log_time, msg in read_messages(path, topics):
        for transform in msg.transforms:
            try:
                result.tree.add_message(transform)
            except TransformError as exc:
                raise GanavError(f"{path}: {topic} at {log_time * 1e-9:.3f} s: {exc}") from exc
            result.transforms += 1
    if result.transforms == 0:
        raise GanavError(f"{path}: {', '.join(topics)} holds no transforms")
    return result
