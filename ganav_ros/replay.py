"""`ganav-ros replay BAG`: play a rosbag2 bag (MCAP or sqlite3) into the ROS graph, optionally recording.

Messages are published as the bag's serialised CDR bytes (no conversion), on the recorded timing
scaled by `rate`, or back to back with `max_speed` (after waiting for subscribers; reliable readers
acknowledge each message before the next). DDS: the user's settings, LOCALHOST discovery where the
range is unset, the shipped large-frames Fast DDS profile where none is set. Chosen topics are
recorded into a new rosbag2 bag (MCAP storage) that rosbags and mcap read; an error or Ctrl-C
closes it properly, readable up to there.

Output names: `remap` (FROM:=TO), `strip_namespace` and `namespace`, by ganav_core.bags.topic_map's
rules; the report counts per output name. `start_offset` and `duration` choose the window of bag
time played, [bag start + offset, + duration); `passes` plays it that many times (None: until
Ctrl-C or SIGTERM), each pass on its own wall schedule from its first message, so the timing within
a pass is the recorded one. With `clock`, /clock follows the bag time within a pass and goes back
to the window's start at the next pass (one log line says so).
"""
from __future__ import annotations

import importlib
import math
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path

from ganav_core.bags.topic_map import TopicMap
from ganav_core.errors import GanavError

from .dds import prepare_node_environment
from .record import Recorder
from .tool_node import SpunNode, interrupt_on


@dataclass
class ReplayReport:
    published: dict[str, int] = field(default_factory=dict)
    recorded: dict[str, int] = field(default_factory=dict)
    bag_duration_s: float = 0.0
    wall_s: float = 0.0
    interrupted: bool = False
    passes: int = 0  # passes over the window begun
    names: dict[str, str] = field(default_factory=dict)  # bag topic -> output topic, of the played topics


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
        why = f"{type(exc).__name__}: {str(exc).splitlines()[0][:200]}"
        return _salvage(bag, why)
    return reader


def _salvage(bag: Path, why: str):
    """A bag rosbags cannot open (its recorder died: no summary, no metadata.yaml): every complete
    message, with `warning` saying what is there and where it ends."""
    from ganav_core.bags.salvage import SalvagedBag

    try:
        reader = SalvagedBag(bag)
    except GanavError as exc:
        raise GanavError(f"{bag}: cannot open bag ({why}); {str(exc).removeprefix(f'{bag}: ')}") from exc
    if not reader.message_count:
        raise GanavError(f"{bag}: cannot open bag ({why}); no complete message in it")
    reader.warning = (f"replay: warning: {bag} is cut off or has no valid metadata.yaml; playing "
                      f"{reader.describe()} (`ganav-ros bag recover` writes a repaired copy)")
    return reader


def _topic_types(node, reader, topics: list[str], timeout: float,
                 names: dict[str, str] | None = None) -> dict[str, str]:
    """Types of the topics to record: from the bag when it has them (under their output `names`
    too), else from the live graph."""
    known = {c.topic: c.msgtype for c in reader.connections}
    known.update({names[c.topic]: c.msgtype for c in reader.connections if c.topic in (names or {})})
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
           settle: float = 1.0, progress: bool = True, clock: bool = False, log=print,
           remap: list[str] | tuple = (), namespace: str | None = None, strip_namespace: str | None = None,
           start_offset: float = 0.0, duration: float | None = None, passes: int | None = 1,
           record_config=None) -> ReplayReport:
    """Play `bag`; see the module docstring. Returns what was published and recorded."""
    if not max_speed and rate <= 0:
        raise GanavError(f"--rate must be positive, got {rate}")
    _check_window(start_offset, duration)
    if passes is not None and passes < 1:
        raise GanavError(f"passes must be at least 1 (None: until interrupted), got {passes}")
    bag = Path(bag)
    reader = _open(bag)
    if getattr(reader, "warning", ""):
        log(reader.warning)
    try:  # names and window first: a bad value stops before anything joins the ROS graph
        bag_topics = {c.topic for c in reader.connections}
        missing = sorted(set(topics or []) - bag_topics)
        if missing:
            raise GanavError(f"{bag}: topic {missing[0]} is not in the bag; it has {', '.join(sorted(bag_topics))}")
        chosen = [c for c in reader.connections if not topics or c.topic in topics]
        names = TopicMap.build(bag_topics, remap, namespace, strip_namespace).resolve(c.topic for c in chosen)
        window = _window(reader, start_offset, duration)
    except BaseException:
        reader.close()
        raise
    log(prepare_node_environment(default_profile=True).describe())
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    report = ReplayReport()
    spun = SpunNode("ganav_replay")
    node = spun.node
    recorder = None
    bar = None
    wall0 = time.monotonic()
    restore_sigterm = interrupt_on(signal.SIGTERM)  # as Ctrl-C: the recording is closed
    try:
        qos = QoSProfile(depth=100, history=HistoryPolicy.KEEP_ALL if max_speed else HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
        # Recorded as latched (/tf_static): late subscribers still get the last message, as from the driver.
        latched_qos = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
        publishers = {}
        for conn in list(chosen):
            if names[conn.topic] in publishers:
                continue
            if not topics and not installed(conn.msgtype):  # asked for by name: message_class refuses
                log(f"replay: skipping {conn.topic}: its type {conn.msgtype} is not installed here")
                chosen = [c for c in chosen if c.topic != conn.topic]
                continue
            publishers[names[conn.topic]] = node.create_publisher(
                message_class(conn.msgtype), names[conn.topic], latched_qos if recorded_latched(conn) else qos)
        report.names = {c.topic: names[c.topic] for c in chosen}
        clock_pub = None
        if clock:
            from rosgraph_msgs.msg import Clock

            clock_pub = node.create_publisher(Clock, "/clock", 10)
        if record:
            recorder = Recorder(node, Path(record),
                                _topic_types(node, reader, list(record_topics or []), wait, report.names),
                                config=record_config)
        _wait_for_subscribers(publishers, wait)
        total = sum(c.msgcount for c in chosen)
        end = reader.end_time if window[1] is None else min(reader.end_time, window[1])
        report.bag_duration_s = max(0, end - window[0]) * 1e-9 if total else 0.0
        if progress:
            from tqdm import tqdm

            whole = window == (reader.start_time, None) and passes == 1
            bar = tqdm(total=total if whole else None, desc=f"replay {bag.name}", unit="msg", dynamic_ncols=True)
        wall0 = time.monotonic()
        try:
            while chosen and (passes is None or report.passes < passes):
                report.passes += 1
                if report.passes > 1:
                    log(f"replay: pass {report.passes}: bag time starts again at {window[0] * 1e-9:.3f} s"
                        + (" (/clock goes back to it)" if clock_pub is not None else ""))
                played = _play_pass(reader, chosen, window, names, publishers, rate, max_speed, clock_pub,
                                    report, bar)
                if not played and (window != (reader.start_time, None) or passes != 1):
                    raise GanavError(f"{bag}: no message of the played topics lies in the window "
                                     f"{_window_text(reader, window)}")
        except GanavError:
            raise
        except Exception as exc:  # truncated or corrupt data part-way through
            raise GanavError(f"{bag}: bag is truncated or corrupt after {sum(report.published.values())} messages "
                             f"({type(exc).__name__}: {str(exc).splitlines()[0][:160]})") from exc
        time.sleep(settle)  # let the last outputs arrive before the recording closes
    except KeyboardInterrupt:
        report.interrupted = True
    finally:
        restore_sigterm()
        report.wall_s = time.monotonic() - wall0
        if bar is not None:
            bar.close()
        if recorder is not None:
            recorder.close()
            report.recorded = dict(recorder.counts)
        reader.close()
        spun.close()
    return report


def _play_pass(reader, chosen, window, names, publishers, rate, max_speed, clock_pub, report, bar) -> int:
    """One pass over the window, timed from its first message; the number of messages published."""
    import rclpy

    start, stop = window
    wall0, bag0, played = time.monotonic(), None, 0
    for conn, timestamp, data in reader.messages(connections=chosen):
        if timestamp < start:
            continue
        if stop is not None and timestamp >= stop:
            break  # log-time order: nothing later is inside
        bag0 = timestamp if bag0 is None else bag0
        if not max_speed:
            delay = wall0 + (timestamp - bag0) * 1e-9 / rate - time.monotonic()
            if delay > 0:
                time.sleep(delay)
        if clock_pub is not None:
            clock_pub.publish(_clock_msg(timestamp))
        out = names[conn.topic]
        pub = publishers[out]
        pub.publish(bytes(data))
        if max_speed:
            pub.wait_for_all_acked(rclpy.duration.Duration(seconds=5.0))
        report.published[out] = report.published.get(out, 0) + 1
        played += 1
        if bar is not None:
            bar.update(1)
    return played


def _check_window(start_offset: float, duration: float | None) -> None:
    if not math.isfinite(start_offset) or start_offset < 0:
        raise GanavError(f"--start-offset must be zero or more seconds, got {start_offset:g}")
    if duration is not None and (not math.isfinite(duration) or duration <= 0):
        raise GanavError(f"--duration must be a positive number of seconds, got {duration:g}")


def _window(reader, start_offset: float, duration: float | None) -> tuple[int, int | None]:
    """[start, stop) in bag nanoseconds (stop None: to the end); an offset past the bag's end is refused."""
    start = reader.start_time + round(start_offset * 1e9)
    if start > reader.end_time:
        raise GanavError(f"--start-offset {start_offset:g} s is past the bag's end: it holds "
                         f"{(reader.end_time - reader.start_time) * 1e-9:.3f} s")
    return start, None if duration is None else start + round(duration * 1e9)


def _window_text(reader, window) -> str:
    start, stop = ((t - reader.start_time) * 1e-9 if t is not None else None for t in window)
    return f"{start:.3f} s to {'the end' if stop is None else f'{stop:.3f} s'} of the bag"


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
