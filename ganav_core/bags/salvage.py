"""Reading what a damaged rosbag2 folder still holds, and `ganav-ros bag recover` / `bag reindex`.

A bag whose recorder died has an MCAP file without its summary or footer (maybe cut inside a chunk)
and no `metadata.yaml` (rosbag2 writes it at the end), or a stale one; a sqlite3 bag may lack its
`metadata.yaml`. `SalvagedBag` reads every complete message of every storage file in the folder (or
of one `.mcap` / `.db3` file) without the summary or the metadata, with the same interface the
player uses for intact bags (connections with topic / msgtype / msgcount / QoS, messages in order).
"""
from __future__ import annotations

import re
import sqlite3
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace

from ..errors import GanavError
from .mcap_file import Channel, McapStream, Message, Schema
from .recording import BagRecording, FileInfo, RecordingConfig, TopicInfo, message_definition, write_metadata


def storage_files(path: Path) -> list[Path]:
    """The storage files of a bag folder in recording order (`name_0.mcap`, `name_1.mcap`, ...)."""
    if path.is_file():
        return [path]
    files = [p for p in path.iterdir() if p.suffix in (".mcap", ".db3") and p.is_file()]

    def order(p: Path):
        match = re.search(r"_(\d+)$", p.stem)
        return (int(match.group(1)) if match else -1, p.name)
    return sorted(files, key=order)


@dataclass
class FileState:
    """How one storage file ended."""

    name: str
    messages: int = 0
    complete: bool = True
    detail: str = ""  # why reading stopped early ("" if the file is whole)
    skipped_chunks: int = 0


@dataclass
class SalvagedBag:
    """Every complete message of a (possibly damaged) bag. Scans the files once on open."""

    path: Path
    topics: dict[str, TopicInfo] = field(default_factory=dict)
    file_states: list[FileState] = field(default_factory=list)
    start_time: int = 0
    end_time: int = 0

    def __post_init__(self) -> None:
        self.path = Path(self.path)
        if not self.path.exists():
            raise GanavError(f"{self.path}: bag not found")
        self.files = storage_files(self.path)
        if not self.files:
            raise GanavError(f"{self.path}: no .mcap or .db3 storage file in the bag folder")
        start, end = 2**63 - 1, 0
        for _, topic, log_time, _ in self._stream(scan=True):
            info = self.topics[topic]
            info.count += 1
            start, end = min(start, log_time), max(end, log_time)
        self.start_time, self.end_time = (start, end) if end else (0, 0)
        self.connections = [SimpleNamespace(id=k + 1, topic=t.name, msgtype=t.type, msgcount=t.count,
                                            digest=t.type_hash, msgdef=SimpleNamespace(data=t.schema_data.decode(
                                                "utf-8", "replace")),
                                            ext=SimpleNamespace(offered_qos_profiles=_parse_qos(t.qos_yaml)))
                            for k, t in enumerate(self.topics.values())]

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics.values())

    @property
    def damaged(self) -> bool:
        return any(not s.complete or s.skipped_chunks for s in self.file_states)

    def describe(self) -> str:
        """One line: what is there, up to when, and what was wrong."""
        problems = [f"{s.name}: {s.detail}" + (f", {s.skipped_chunks} unreadable chunk(s) skipped"
                                              if s.skipped_chunks else "")
                    for s in self.file_states if not s.complete or s.skipped_chunks]
        counts = ", ".join(f"{t.name} {t.count}" for t in self.topics.values())
        return (f"{self.message_count} complete messages, the first {(self.end_time - self.start_time) * 1e-9:.2f} s "
                f"of the bag (to log time {self.end_time * 1e-9:.3f} s; {counts})"
                + (f"; {'; '.join(problems)}" if problems else ""))

    def messages(self, connections=None) -> Iterator[tuple[object, int, bytes]]:
        """(connection, log time ns, CDR bytes) in file order (rosbag2 writes in arrival order)."""
        wanted = {c.topic for c in (connections if connections is not None else self.connections)}
        by_topic = {c.topic: c for c in self.connections}
        for _, topic, log_time, data in self._stream(scan=False):
            if topic in wanted:
                yield by_topic[topic], log_time, data

    def close(self) -> None:  # the player's reader interface
        pass

    def _stream(self, scan: bool) -> Iterator[tuple[str, str, int, bytes]]:
        for path in self.files:
            state = FileState(path.name)
            if scan:
                self.file_states.append(state)
            reader = self._sqlite if path.suffix == ".db3" else self._mcap
            for topic, log_time, data in reader(path, state, scan):
                state.messages += 1
                yield path.name, topic, log_time, data

    def _register(self, name: str, msgtype: str, **kw) -> None:
        if name not in self.topics:
            self.topics[name] = TopicInfo(name, msgtype, **kw)

    def _mcap(self, path: Path, state: FileState, scan: bool) -> Iterator[tuple[str, int, bytes]]:
        stream, schemas, channels = McapStream(path), {}, {}
        for record in stream.records():
            if isinstance(record, Message):
                topic = channels.get(record.channel_id)
                if topic is not None:
                    yield topic, record.log_time, record.data
            elif isinstance(record, Channel):
                schema = schemas.get(record.schema_id)
                msgtype = schema.name if schema else ""
                channels[record.id] = record.topic
                if scan and record.topic not in self.topics:
                    # rosbags writes no topic_type_hash into the channel: computed for the Jazzy types.
                    encoding, definition, known_hash = message_definition(msgtype)
                    self._register(record.topic, msgtype,
                                   qos_yaml=record.metadata.get("offered_qos_profiles", "[]"),
                                   type_hash=record.metadata.get("topic_type_hash") or known_hash,
                                   schema_encoding=schema.encoding if schema and schema.data else encoding,
                                   schema_data=schema.data if schema and schema.data else definition,
                                   serialization_format=record.message_encoding)
            elif isinstance(record, Schema):
                schemas[record.id] = record
        s = stream.state
        state.complete, state.skipped_chunks = s.complete, s.skipped_chunks
        state.detail = "" if s.complete else f"{s.stop_reason} of {s.size} bytes"

    def _sqlite(self, path: Path, state: FileState, scan: bool) -> Iterator[tuple[str, int, bytes]]:
        try:
            db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
            columns = {row[1] for row in db.execute("PRAGMA table_info(topics)")}
            hash_column = "type_description_hash" if "type_description_hash" in columns else "''"
            topics = {row[0]: row[1:] for row in db.execute(
                f"SELECT id, name, type, serialization_format, offered_qos_profiles, {hash_column} FROM topics")}
            if scan:
                for name, msgtype, fmt, qos, type_hash in topics.values():
                    encoding, data, known_hash = message_definition(msgtype)
                    self._register(name, msgtype, qos_yaml=qos or "[]", type_hash=type_hash or known_hash,
                                   schema_encoding=encoding, schema_data=data, serialization_format=fmt)
            for topic_id, log_time, data in db.execute("SELECT topic_id, timestamp, data FROM messages ORDER BY id"):
                if topic_id in topics:
                    yield topics[topic_id][0], int(log_time), bytes(data)
        except sqlite3.DatabaseError as exc:
            state.complete, state.detail = False, f"sqlite3: {exc}"


def _parse_qos(qos_yaml: str) -> list:
    from rosbags.rosbag2.metadata import parse_qos

    try:
        return parse_qos(qos_yaml)
    except Exception:  # an unreadable QoS string means "not recorded", as rosbag2 treats it
        return []


@dataclass
class RecoveryReport:
    kept: dict[str, int]
    start_ns: int
    end_ns: int
    files: list[FileState]
    out: Path

    def lines(self) -> list[str]:
        out = [f"kept {n:7d}  {topic}" for topic, n in self.kept.items()]
        for s in self.files:
            out.append(f"{s.name}: " + ("complete" if s.complete else s.detail)
                       + (f"; {s.skipped_chunks} unreadable chunk(s) skipped" if s.skipped_chunks else ""))
        out.append(f"{sum(self.kept.values())} messages, the first {(self.end_ns - self.start_ns) * 1e-9:.2f} s of "
                   f"the bag (to log time {self.end_ns * 1e-9:.3f} s), written to {self.out}")
        return out


def recover_bag(src: str | Path, dst: str | Path, config: RecordingConfig | None = None) -> RecoveryReport:
    """Write every complete message of `src` (a bag folder or one storage file) into a new, indexed
    MCAP bag `dst` with a matching metadata.yaml."""
    bag = SalvagedBag(Path(src))
    if not bag.message_count:
        reasons = "; ".join(f"{s.name}: {s.detail or 'no messages'}" for s in bag.file_states)
        raise GanavError(f"{src}: no complete message to recover ({reasons})")
    config = config or RecordingConfig(chunk_age=3600.0, fsync=False)
    out = BagRecording(Path(dst), config)
    try:
        for topic in bag.topics.values():
            out.add_topic(topic.name, topic.type, topic.qos_yaml,
                          schema=(topic.schema_encoding, topic.schema_data, topic.type_hash),
                          serialization_format=topic.serialization_format)
        for conn, log_time, data in bag.messages():
            out.write(conn.topic, log_time, data)
    finally:
        out.close()
    return RecoveryReport({t.name: t.count for t in bag.topics.values()}, bag.start_time, bag.end_time,
                          bag.file_states, Path(dst))


def reindex_bag(path: str | Path) -> SalvagedBag:
    """Regenerate a bag folder's metadata.yaml from its storage files, as `ros2 bag reindex` does."""
    path = Path(path)
    if not path.is_dir():
        raise GanavError(f"{path}: not a bag folder")
    bag = SalvagedBag(path)
    files = []
    for state, storage in zip(bag.file_states, bag.files, strict=True):
        files.append(FileInfo(storage.name, count=state.messages))
    # Per-file times need a second look only where there are several files.
    if len(files) == 1:
        files[0].start, files[0].end = bag.start_time, bag.end_time
    else:
        times: dict[str, list[int]] = {}
        for file_name, _, log_time, _ in bag._stream(scan=False):
            span = times.setdefault(file_name, [log_time, log_time])
            span[0], span[1] = min(span[0], log_time), max(span[1], log_time)
        for f in files:
            f.start, f.end = times.get(f.path, [0, 0])
    storage = "sqlite3" if all(p.suffix == ".db3" for p in bag.files) else "mcap"
    write_metadata(path, list(bag.topics.values()), files, storage=storage)
    return bag
