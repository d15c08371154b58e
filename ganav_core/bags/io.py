"""rosbag2 bags with `rosbags`: storage MCAP, bag format version 9, Jazzy types; no rclpy.

`BagWriter` writes into a hidden sibling folder and moves it into place only when the bag is
complete, so a failed or interrupted run leaves nothing half-written behind.
"""
from __future__ import annotations

import contextlib
import json
import os
import shutil
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import GanavError
from .messages import typestore

GANAV_KEY = "ganav.make"  # custom_data key recording how a bag was made


def latched_qos():
    """rosbag2's record of a latched publisher: keep last 1, reliable, transient local."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    never = QosTime(0, 0)  # rosbag2 writes 0 for "no deadline / lifespan / lease"
    return Qos(QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL, never, never,
               QosLiveliness.AUTOMATIC, never, False)


class BagWriter:
    """Context manager: `with BagWriter(out) as bag: bag.write(topic, msgtype, msg, stamp_ns)`."""

    def __init__(self, path: str | Path, compress: bool = True, custom_data: dict[str, str] | None = None):
        self.path = Path(path)
        self.compress = compress
        self.custom_data = dict(custom_data or {})
        # Written as <parent>/.<name>.partial-<pid>/<name>, so every name inside the bag is final.
        self._staging = self.path.parent / f".{self.path.name}.partial-{os.getpid()}"
        self._tmp = self._staging / self.path.name
        self._writer = None
        self._connections: dict[str, object] = {}
        self.counts: dict[str, int] = {}

    def __enter__(self) -> BagWriter:
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.rosbag2.enums import CompressionFormat, CompressionMode

        self.path.parent.mkdir(parents=True, exist_ok=True)
        shutil.rmtree(self._staging, ignore_errors=True)
        self._staging.mkdir()
        writer = Writer(self._tmp, version=9, storage_plugin=StoragePlugin.MCAP)
        if self.compress:  # zstd-compressed MCAP chunks
            writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        for key, value in self.custom_data.items():
            writer.set_custom_data(key, value)
        writer.open()
        self._writer = writer
        return self

    def write(self, topic: str, msgtype: str, msg, stamp_ns: int, latched: bool = False) -> None:
        """Add a message; `latched` records the topic's publisher as transient local (/tf_static), so
        players republish it latched."""
        conn = self._connections.get(topic)
        if conn is None:
            qos = (latched_qos(),) if latched else ()
            conn = self._writer.add_connection(topic, msgtype, typestore=typestore(), offered_qos_profiles=qos)
            self._connections[topic] = conn
            self.counts[topic] = 0
        self._writer.write(conn, int(stamp_ns), typestore().serialize_cdr(msg, msgtype))
        self.counts[topic] += 1

    def __exit__(self, exc_type, exc, tb) -> None:
        writer, self._writer = self._writer, None
        if exc_type is None:
            writer.close()
            if self.path.exists():  # an empty folder the caller allowed
                self.path.rmdir()
            self._tmp.rename(self.path)
            self._staging.rmdir()
            return
        with contextlib.suppress(Exception):  # the original error matters, not this one
            writer.close()
        shutil.rmtree(self._staging, ignore_errors=True)


def bag_origin(path: str | Path) -> dict | None:
    """The `ganav bag make` parameters recorded in a bag's metadata, or None."""
    meta = Path(path) / "metadata.yaml"
    if not meta.is_file():
        return None
    import yaml

    try:
        info = yaml.safe_load(meta.read_text()) or {}
        raw = info["rosbag2_bagfile_information"].get("custom_data", {}) or {}
        return json.loads(raw[GANAV_KEY]) if GANAV_KEY in raw else {}
    except (KeyError, TypeError, ValueError, yaml.YAMLError):
        return {}


@dataclass
class BagSummary:
    """What a bag holds: per topic its type and message count; start and end stamps."""

    path: Path
    topics: dict[str, str] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)
    start_ns: int = 0
    end_ns: int = 0
    custom_data: dict[str, str] = field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) / 1e9


def _open_reader(path: Path):
    from rosbags.rosbag2 import Reader

    if not (path / "metadata.yaml").is_file():
        raise GanavError(f"{path}: not a rosbag2 bag (no metadata.yaml)")
    try:
        reader = Reader(path)
        reader.open()
    except Exception as exc:  # rosbags raises its own error types
        raise GanavError(f"{path}: cannot read the bag ({exc})") from exc
    return reader


def summarize_bag(path: str | Path) -> BagSummary:
    path = Path(path)
    reader = _open_reader(path)
    try:
        summary = BagSummary(path=path, start_ns=reader.start_time, end_ns=reader.end_time,
                             custom_data=dict(getattr(reader, "custom_data", {}) or {}))
        for conn in reader.connections:
            summary.topics[conn.topic] = conn.msgtype
            summary.counts[conn.topic] = summary.counts.get(conn.topic, 0) + conn.msgcount
        return summary
    finally:
        reader.close()


def read_messages(path: str | Path, topics: list[str] | None = None) -> Iterator[tuple[str, str, int, object]]:
    """Yield (topic, msgtype, log time ns, deserialised message) in log-time order."""
    path = Path(path)
    reader = _open_reader(path)
    store = typestore()
    try:
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        for conn, log_time, raw in reader.messages(connections=conns):
            yield conn.topic, conn.msgtype, log_time, store.deserialize_cdr(raw, conn.msgtype)
    finally:
        reader.close()
