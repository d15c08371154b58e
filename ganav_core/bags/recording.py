"""A crash-tolerant rosbag2 recording (MCAP storage): bounded chunks, split files, metadata.yaml.

`BagRecording` is what `ganav-ros record`, `ganav-ros replay --record`, the demo and `ganav-ros bag
recover` write with. Every chunk is written out once it holds `chunk_size` bytes or its oldest message is
`chunk_age` seconds old, so a killed process loses at most the last `chunk_age` of messages (and
`ganav-ros bag recover` gets the rest back). Files split by size or by bag time as `ros2 bag record
--max-bag-size / --max-bag-duration` do, named `<bag>_<index>.mcap`. A full disk (any OSError) stops the
recording with one GanavError; the bytes written before it stay readable.
"""
from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from ..errors import ConfigError, GanavError
from .mcap_writer import McapWriter

ROSBAG2_VERSION = 9


@dataclass(frozen=True)
class RecordingConfig:
    """How a recording is written (`ganav-ros record` flags of the same names)."""

    chunk_size: int = 4 << 20  # bytes of messages per chunk at most
    chunk_age: float = 1.0  # seconds: a chunk is written out once its oldest message is this old
    compression: str = "zstd"  # or "none"
    max_bag_size: int = 0  # bytes per file before a split; 0: no split by size
    max_bag_duration: float = 0.0  # seconds of bag time per file; 0: no split by time
    fsync: bool = True  # each written chunk reaches the disk (a power cut loses no more than a crash)

    def validate(self) -> RecordingConfig:
        if not isinstance(self.chunk_size, int) or self.chunk_size < 1024:
            raise ConfigError("recording.chunk_size must be an integer of at least 1024 bytes, "
                              f"got {self.chunk_size!r}")
        if not (isinstance(self.chunk_age, (int, float)) and math.isfinite(self.chunk_age)) or not \
                0.01 <= self.chunk_age <= 3600:
            raise ConfigError(f"recording.chunk_age must be 0.01..3600 s, got {self.chunk_age!r}")
        if self.compression not in ("zstd", "none"):
            raise ConfigError(f"recording.compression must be one of zstd, none; got {self.compression!r}")
        if not isinstance(self.max_bag_size, int) or self.max_bag_size < 0 or 0 < self.max_bag_size < 65536:
            raise ConfigError(f"recording.max_bag_size must be 0 (no split) or at least 65536 bytes, "
                              f"got {self.max_bag_size!r}")
        if not (isinstance(self.max_bag_duration, (int, float)) and math.isfinite(self.max_bag_duration)) or \
                self.max_bag_duration < 0:
            raise ConfigError(f"recording.max_bag_duration must be 0 (no split) or positive seconds, "
                              f"got {self.max_bag_duration!r}")
        return self


@dataclass
class TopicInfo:
    """One topic of a bag as metadata.yaml lists it."""

    name: str
    type: str
    qos_yaml: str = "[]"  # the offered QoS profiles as rosbag2 writes them in the MCAP channel
    type_hash: str = ""  # RIHS01_...
    schema_encoding: str = "ros2msg"
    schema_data: bytes = b""
    serialization_format: str = "cdr"
    count: int = 0


@dataclass
class FileInfo:
    path: str
    start: int = 2**63 - 1
    end: int = 0
    count: int = 0


def message_definition(msgtype: str) -> tuple[str, bytes, str]:
    """(schema encoding, definition, RIHS01 hash) of a Jazzy type, as rosbag2 stores them; an unknown
    type gets an empty definition (the bag is still playable, not self-describing)."""
    from .messages import typestore

    store = typestore()
    if msgtype not in store.types:
        return "ros2msg", b"", ""
    text, _ = store.generate_msgdef(msgtype, ros_version=2)
    return "ros2msg", text.encode(), store.hash_rihs01(msgtype)


def _qos_list(qos_yaml: str) -> list:
    try:
        value = yaml.safe_load(qos_yaml) if qos_yaml else []
    except yaml.YAMLError:
        return []
    return value if isinstance(value, list) else []


def write_metadata(folder: Path, topics: list[TopicInfo], files: list[FileInfo], custom_data=None,
                   storage: str = "mcap") -> None:
    """metadata.yaml (rosbag2 bag format version 9), written atomically."""
    counted = [f for f in files if f.count]
    start = min((f.start for f in counted), default=0)
    end = max((f.end for f in counted), default=start)
    info = {
        "version": ROSBAG2_VERSION,
        "storage_identifier": storage,
        "duration": {"nanoseconds": int(end - start)},
        "starting_time": {"nanoseconds_since_epoch": int(start)},
        "message_count": sum(t.count for t in topics),
        "topics_with_message_count": [
            {"topic_metadata": {"name": t.name, "type": t.type, "serialization_format": t.serialization_format,
                                "offered_qos_profiles": _qos_list(t.qos_yaml), "type_description_hash": t.type_hash},
             "message_count": t.count} for t in topics],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f.path for f in files],
        "files": [{"path": f.path, "starting_time": {"nanoseconds_since_epoch": int(f.start if f.count else start)},
                   "duration": {"nanoseconds": int(f.end - f.start) if f.count else 0}, "message_count": f.count}
                  for f in files],
        "custom_data": dict(custom_data or {}),
        "ros_distro": "jazzy",
    }
    tmp = folder / "metadata.yaml.tmp"
    tmp.write_text(yaml.safe_dump({"rosbag2_bagfile_information": info}, sort_keys=False))
    tmp.replace(folder / "metadata.yaml")


@dataclass
class BagRecording:
    """`rec = BagRecording(folder, config); rec.add_topic(...); rec.write(topic, t_ns, cdr); rec.close()`.

    The folder must not exist. Not thread safe: callers hold their own lock.
    """

    folder: Path
    config: RecordingConfig = field(default_factory=RecordingConfig)
    custom_data: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.folder = Path(self.folder)
        self.config.validate()
        if self.folder.exists():
            raise GanavError(f"{self.folder}: already exists; choose a new bag folder")
        self.folder.mkdir(parents=True)
        self.topics: dict[str, TopicInfo] = {}
        self.files: list[FileInfo] = []
        self._writer: McapWriter | None = None
        self._channels: dict[str, int] = {}
        self.error: str = ""
        self._open_file()

    @property
    def counts(self) -> dict[str, int]:
        return {name: t.count for name, t in self.topics.items()}

    def _open_file(self) -> None:
        name = f"{self.folder.name}_{len(self.files)}.mcap"
        cfg = self.config

        def open_writer() -> None:
            self._writer = McapWriter(self.folder / name, library="ganav_ros", chunk_size=cfg.chunk_size,
                                      compression="" if cfg.compression == "none" else "zstd",
                                      chunk_age=cfg.chunk_age, fsync=cfg.fsync)
        self._guard(open_writer)
        self.files.append(FileInfo(name))
        self._channels = {}
        for topic in self.topics.values():
            self._add_channel(topic)

    def _add_channel(self, topic: TopicInfo) -> None:
        writer = self._writer
        schema = writer.add_schema(topic.type, topic.schema_encoding, topic.schema_data)
        metadata = {"offered_qos_profiles": topic.qos_yaml}
        if topic.type_hash:
            metadata["topic_type_hash"] = topic.type_hash
        self._channels[topic.name] = writer.add_channel(topic.name, schema, topic.serialization_format, metadata)

    def add_topic(self, name: str, msgtype: str, qos_yaml: str = "[]", schema: tuple[str, bytes, str] | None = None,
                  serialization_format: str = "cdr") -> None:
        """Register a topic; `schema` (encoding, definition, hash) defaults to the Jazzy definition."""
        if name in self.topics:
            return
        encoding, data, type_hash = schema if schema is not None else message_definition(msgtype)
        topic = TopicInfo(name, msgtype, qos_yaml, type_hash, encoding, data, serialization_format)
        self.topics[name] = topic
        self._guard(lambda: self._add_channel(topic))

    def write(self, topic: str, log_time: int, data: bytes) -> None:
        if self._writer is None:
            raise GanavError(self.error or f"{self.folder}: the recording is closed")
        self._split_if_due(log_time)
        self._guard(lambda: self._writer.write_message(self._channels[topic], int(log_time), data))
        info, file = self.topics[topic], self.files[-1]
        info.count += 1
        file.count += 1
        file.start, file.end = min(file.start, log_time), max(file.end, log_time)

    def _split_if_due(self, log_time: int) -> None:
        file, cfg = self.files[-1], self.config
        if not file.count:
            return
        too_big = cfg.max_bag_size and self._writer.bytes_written >= cfg.max_bag_size
        too_long = cfg.max_bag_duration and (log_time - file.start) >= cfg.max_bag_duration * 1e9
        if too_big or too_long:
            self._guard(self._writer.close)
            self._open_file()

    def tick(self) -> None:
        """Write out a chunk that has waited `chunk_age` (call it periodically: a quiet topic's last
        messages would otherwise wait for the next message)."""
        if self._writer is not None:
            self._guard(self._writer.flush_if_old)

    def _guard(self, action) -> None:
        """Run a file operation; on an OSError (a full disk, a removed drive) stop the recording with
        one clear error and keep what is on disk readable."""
        try:
            action()
        except OSError as exc:
            writer, self._writer = self._writer, None
            if writer is not None:
                writer.abort()
            kept = sum(f.count for f in self.files)
            self.error = (f"{self.folder}: recording stopped: {exc.strerror or exc} after {kept} messages; "
                          f"what was written is readable with `ganav-ros bag recover {self.folder} OUT`")
            with contextlib.suppress(OSError):
                write_metadata(self.folder, list(self.topics.values()), self.files, self.custom_data)
            raise GanavError(self.error) from exc

    def close(self) -> None:
        """Write the last chunk, each file's summary and metadata.yaml. Safe to call twice."""
        writer, self._writer = self._writer, None
        if writer is None:
            return
        try:
            writer.close()
            write_metadata(self.folder, list(self.topics.values()), self.files, self.custom_data)
        except OSError as exc:
            writer.abort()
            raise GanavError(f"{self.folder}: closing the recording failed: {exc.strerror or exc}; "
                             f"what was written is readable with `ganav-ros bag recover {self.folder} OUT`") from exc
