"""`ganav-ros replay BAG`: play a rosbag2 bag (MCAP or sqlite3) into the ROS graph, optionally recording.

Messages are published as the bag's serialised CDR bytes (no conversion), on the recorded timing
scaled by `rate`, or back to back with `max_speed` (after waiting for subscribers; reliable readers
acknowledge each message before the next). DDS: the user's settings, LOCALHOST discovery where the
range is unset, the shipped large-frames Fast DDS profile where none is set. Chosen topics are
recorded into a new rosbag2 bag (MCAP storage) that rosbags and mcap read; an error or Ctrl-C
closes it properly, readable up to there.
"""
from __future__ import annotations

import importlib
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from ganav_core.errors import GanavError

from .dds import prepare_node_environment


@dataclass
class ReplayReport:
    published: dict[str, int] = field(default_factory=dict)
    recorded: dict[str, int] = field(default_factory=dict)
    bag_duration_s: float = 0.0
    wall_s: float = 0.0
    interrupted: bool = False


def message_class(msgtype: str):
    """`sensor_msgs/msg/Image` -> the rclpy message class; a clear error for an unknown type."""
    try:
        package, kind, name = msgtype.split("/")
        return getattr(importlib.import_module(f"{package}.{kind}"), name)
    except (ValueError, ImportError, AttributeError) as exc:
        raise GanavError(f"message type {msgtype!r} is unknown to this ROS install") from exc


def installed(msgtype: str) -> bool:
    """Whether this ROS install has the message type (the PyPI wheels lack tf2_msgs, for one)."""
    try:
        message_class(msgtype)
    except GanavError:
        return False
    return True


def recorded_latched(connection) -> bool:
    """Whether a bag connection was recorded from a transient-local (latched) publisher."""
    profiles = getattr(getattr(connection, "ext", None), "offered_qos_profiles", None) or []
    return any(getattr(getattr(q, "durability", None), "name", "") == "TRANSIENT_LOCAL" for q in profiles)


def _open(bag: Path):
    from rosbags.highlevel import AnyReader

    if not bag.exists():
        raise GanavError(f"{bag}: bag not found")
    try:
        reader = AnyReader([bag])
        reader.open()
    except Exception as exc:
        raise GanavError(f"{bag}: cannot open bag ({type(exc).__name__}: {str(exc).splitlines()[0][:200]})") from exc
    return reader


class Recorder:
    """Raw subscriptions written straight into a rosbag2 MCAP bag; thread safe; close() always leaves
    a readable bag."""

    def __init__(self, node, path: Path, topics: dict[str, str], compress: bool = False,
                 best_effort: set[str] | frozenset = frozenset()) -> None:
        """`best_effort`: topics to record best effort even if no best-effort publisher is up yet."""
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore

        if path.exists():
            raise GanavError(f"{path}: already exists; choose a new recording path")
        self._lock = threading.Lock()
        self._writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        if compress:  # zstd-compressed MCAP chunks
            from rosbags.rosbag2.enums import CompressionFormat, CompressionMode

            self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self._writer.open()
        store = get_typestore(Stores.ROS2_JAZZY)
        self.counts = dict.fromkeys(topics, 0)
        self._subs = []
        for topic, msgtype in topics.items():
            conn = self._writer.add_connection(topic, msgtype, typestore=store)
            lossy = topic in best_effort or any(str(i.qos_profile.reliability).endswith("BEST_EFFORT")
                                                 for i in node.get_publishers_info_by_topic(topic))
            # Reliable + keep-all: DDS flow control holds the publisher back instead of overwriting
            # samples the recorder has not written yet.
            qos = (QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT)
                   if lossy else
                   QoSProfile(depth=1000, history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE))
            self._subs.append(node.create_subscription(message_class(msgtype), topic,
                                                       self._callback(topic, conn, node), qos, raw=True))

    def _callback(self, topic, conn, node):
        def write(data: bytes) -> None:
            with self._lock:
                if self._writer is not None:
                    self._writer.write(conn, node.get_clock().now().nanoseconds, data)
                    self.counts[topic] += 1
        return write

    def close(self) -> None:
        with self._lock:
            writer, self._writer = self._writer, None
        if writer is not None:
            writer.close()


def _topic_types(node, reader, topics: list[str], timeout: float) -> dict[str, str]:
    """Types of the topics to record: from the bag when it has them, else from the live graph."""
    known = {c.topic: c.msgtype for c in reader.connections}
    types, deadline = {}, time.monotonic() + timeout
    for topic in topics:
        while topic not in known:
            graph = {name: kinds[0] for name, kinds in node.get_topic_names_and_types() if kinds}
            if topic in graph:
                known[topic] = graph[topic]
                break
            if time.monotonic() > deadline:
                raise GanavError(f"cannot record {topic}: no publisher appeared within {timeout:.0f} s "
                                 "to tell its type")
            time.sleep(0.05)
        types[topic] = known[topic]
    return types


def replay(bag: str | Path, rate: float = 1.0, max_speed: bool = False, topics: list[str] | None = None,
           record: str | Path | None = None, record_topics: list[str] | None = None, wait: float = 3.0,
           settle: float = 1.0, progress: bool = True, clock: bool = False, log=print) -> ReplayReport:
    """Play `bag`; see the module docstring. Returns what was published and recorded."""
    if not max_speed and rate <= 0:
        raise GanavError(f"--rate must be positive, got {rate}")
    bag = Path(bag)
    reader = _open(bag)
    log(prepare_node_environment(default_profile=True).describe())
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    report = ReplayReport()
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("ganav_replay", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    recorder = None
    bar = None
    try:
        bag_topics = {c.topic for c in reader.connections}
        chosen = [c for c in reader.connections if not topics or c.topic in topics]
        missing = sorted(set(topics or []) - bag_topics)
        if missing:
            raise GanavError(f"{bag}: topic {missing[0]} is not in the bag; it has {', '.join(sorted(bag_topics))}")
        qos = QoSProfile(depth=100, history=HistoryPolicy.KEEP_ALL if max_speed else HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
        # Recorded as latched (/tf_static): late subscribers still get the last message, as from the driver.
        latched_qos = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
        publishers = {}
        for conn in list(chosen):
            if conn.topic in publishers:
                continue
            if not topics and not installed(conn.msgtype):  # asked for by name: message_class refuses
                log(f"replay: skipping {conn.topic}: its type {conn.msgtype} is not installed here")
                chosen = [c for c in chosen if c.topic != conn.topic]
                continue
            publishers[conn.topic] = node.create_publisher(message_class(conn.msgtype), conn.topic,
                                                           latched_qos if recorded_latched(conn) else qos)
        clock_pub = None
        if clock:
            from rosgraph_msgs.msg import Clock

            clock_pub = node.create_publisher(Clock, "/clock", 10)
        if record:
            recorder = Recorder(node, Path(record), _topic_types(node, reader, list(record_topics or []), wait))
        _wait_for_subscribers(publishers, wait)
        total = sum(c.msgcount for c in chosen)
        report.bag_duration_s = (reader.end_time - reader.start_time) * 1e-9 if total else 0.0
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=total, desc=f"replay {bag.name}", unit="msg", dynamic_ncols=True)
        wall0, bag0 = time.monotonic(), None
        try:
            for conn, timestamp, data in reader.messages(connections=chosen):
                bag0 = timestamp if bag0 is None else bag0
                if not max_speed:
                    delay = wall0 + (timestamp - bag0) * 1e-9 / rate - time.monotonic()
                    if delay > 0:
                        time.sleep(delay)
                if clock_pub is not None:
                    clock_pub.publish(_clock_msg(timestamp))
                pub = publishers[conn.topic]
                pub.publish(bytes(data))
                if max_speed:
                    pub.wait_for_all_acked(rclpy.duration.Duration(seconds=5.0))
                report.published[conn.topic] = report.published.get(conn.topic, 0) + 1
                if bar is not None:
                    bar.update(1)
        except GanavError:
            raise
        except Exception as exc:  # truncated or corrupt data part-way through
            raise GanavError(f"{bag}: bag is truncated or corrupt after {sum(report.published.values())} messages "
                             f"({type(exc).__name__}: {str(exc).splitlines()[0][:160]})") from exc
        time.sleep(settle)  # let the last outputs arrive before the recording closes
        report.wall_s = time.monotonic() - wall0
    except KeyboardInterrupt:
        report.interrupted = True
    finally:
        if bar is not None:
            bar.close()
        if recorder is not None:
            recorder.close()
            report.recorded = dict(recorder.counts)
        reader.close()
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
    return report


def _wait_for_subscribers(publishers: dict, timeout: float) -> None:
    """Until the matched-subscription count stops changing for 0.5 s (or `timeout`)."""
    deadline = time.monotonic() + timeout
    last, stable_since = -1, time.monotonic()
    while time.monotonic() < deadline:
        count = sum(p.get_subscription_count() for p in publishers.values())
        if count != last:
            last, stable_since = count, time.monotonic()
        elif count > 0 and time.monotonic() - stable_since > 0.5:
            return
        time.sleep(0.05)


def _clock_msg(timestamp_ns: int):
    from rosgraph_msgs.msg import Clock

    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = divmod(int(timestamp_ns), 1_000_000_000)
    return msg
