"""Recording topics into a crash-tolerant rosbag2 bag: the `Recorder` of the demo and of
`ganav-ros replay --record`, and `ganav-ros record TOPIC...` for a live robot (like `ros2 bag record`).

Subscriptions are raw (the CDR bytes go to disk unconverted), stamped with the node's clock on arrival
as rosbag2 does. The bag is written by `ganav_core.bags.recording.BagRecording`: chunks of bounded size
and age, files split by size or duration, closed cleanly on Ctrl-C and SIGTERM; on a full disk the
recording stops with one line and what was written stays readable.
"""
from __future__ import annotations

import signal
import threading
import time
from pathlib import Path

import yaml

from ganav_core.bags.recording import BagRecording, RecordingConfig
from ganav_core.errors import GanavError

from .dds import prepare_node_environment


def offered_qos_yaml(infos) -> str:
    """The publishers' offered QoS profiles as rosbag2 stores them (so a player republishes a latched
    topic latched)."""
    profiles = []
    for info in infos:
        q = info.qos_profile
        zero = {"sec": 0, "nsec": 0}
        profiles.append({"history": q.history.name.lower(), "depth": int(q.depth),
                         "reliability": q.reliability.name.lower(), "durability": q.durability.name.lower(),
                         "deadline": zero, "lifespan": zero, "liveliness": q.liveliness.name.lower(),
                         "liveliness_lease_duration": zero, "avoid_ros_namespace_conventions": False})
    return yaml.safe_dump(profiles, default_flow_style=False).strip() if profiles else "[]"


class Recorder:
    """Raw subscriptions written into a `BagRecording`; thread safe; `close()` always leaves a readable
    bag. `error` holds the one-line reason if the recording stopped (a full disk)."""

    def __init__(self, node, path: Path, topics: dict[str, str], compress: bool = False,
                 best_effort: set[str] | frozenset = frozenset(), config: RecordingConfig | None = None) -> None:
        """`topics`: name -> type; `best_effort`: topics to record best effort even if no best-effort
        publisher is up yet."""
        self._node, self._lock = node, threading.Lock()
        self._best_effort = set(best_effort)
        config = config or RecordingConfig(compression="zstd" if compress else "none")
        self._recording: BagRecording | None = BagRecording(Path(path), config)
        self.error = ""
        self._final_counts: dict[str, int] = {}
        self._subs: dict[str, object] = {}
        for topic, msgtype in topics.items():
            self.add(topic, msgtype)
        self._timer = node.create_timer(min(0.25, config.chunk_age / 2), self.tick)

    @property
    def counts(self) -> dict[str, int]:
        with self._lock:
            return self._recording.counts if self._recording is not None else dict(self._final_counts)

    def add(self, topic: str, msgtype: str) -> None:
        """Subscribe to one more topic (a publisher appeared)."""
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        from .replay import message_class

        if topic in self._subs:
            return
        infos = self._node.get_publishers_info_by_topic(topic)
        lossy = topic in self._best_effort or any(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
                                                  for i in infos)
        latched = bool(infos) and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
        if lossy:
            qos = QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT)
        else:  # reliable + deep: DDS flow control holds the publisher back instead of dropping samples
            qos = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
        cls = message_class(msgtype)
        with self._lock:
            if self._recording is None:
                return
            self._recording.add_topic(topic, msgtype, offered_qos_yaml(infos))
        self._subs[topic] = self._node.create_subscription(cls, topic, self._callback(topic), qos, raw=True)

    def _callback(self, topic: str):
        def write(data: bytes) -> None:
            with self._lock:
                if self._recording is None:
                    return
                try:
                    self._recording.write(topic, self._node.get_clock().now().nanoseconds, data)
                except GanavError as exc:
                    self._stop(str(exc))
        return write

    def tick(self) -> None:
        with self._lock:
            if self._recording is not None:
                try:
                    self._recording.tick()
                except GanavError as exc:
                    self._stop(str(exc))

    def _stop(self, error: str) -> None:
        """Under the lock: the recording failed; keep its counts, drop it."""
        self.error = error
        self._final_counts = self._recording.counts
        self._recording = None

    def close(self) -> None:
        with self._lock:
            recording, self._recording = self._recording, None
            if recording is None:
                return
            self._final_counts = recording.counts
        self._timer.cancel()
        try:
            recording.close()
        except GanavError as exc:
            self.error = str(exc)


def record(out: str | Path, topics: list[str], config: RecordingConfig, duration: float = 0.0,
           log=print) -> tuple[dict[str, int], str]:
    """Record `topics` from the live graph until Ctrl-C / SIGTERM or `duration` s; topics are
    subscribed as their publishers appear. Returns (counts, error line or "")."""
    from .tool_node import SpunNode, interrupt_on

    log(prepare_node_environment(default_profile=True).describe())
    # Ours, not rclpy's: a signal must reach the finally below and close the bag.
    undo = interrupt_on(signal.SIGINT, signal.SIGTERM)
    spun = SpunNode("ganav_record", rclpy_signals=False)
    node = spun.node
    recorder = None
    try:
        recorder = Recorder(node, Path(out), {}, config=config)
        waiting = list(dict.fromkeys(topics))
        log(f"recording to {out}: {', '.join(waiting)} (Ctrl-C stops)")
        end = time.monotonic() + duration if duration > 0 else None
        while end is None or time.monotonic() < end:
            if waiting:
                graph = {name: kinds[0] for name, kinds in node.get_topic_names_and_types() if kinds}
                for topic in [t for t in waiting if t in graph]:
                    recorder.add(topic, graph[topic])
                    waiting.remove(topic)
                    log(f"subscribed to {topic} ({graph[topic]})")
            if recorder.error:
                break
            time.sleep(0.2)
    except KeyboardInterrupt:
        pass
    finally:
        if recorder is not None:
            recorder.close()
        spun.close()
        undo()
    return (recorder.counts if recorder else {}), (recorder.error if recorder else "")
