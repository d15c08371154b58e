"""Writing indexed MCAP files whose chunks are bounded in size and age (see mcap_file.py for the
format and the reader)."""
from __future__ import annotations

import contextlib
import os
import time
import zlib
from dataclasses import dataclass, field
from pathlib import Path

from .mcap_file import (
    _U16,
    _U32,
    _U64,
    MAGIC,
    OP_CHANNEL,
    OP_CHUNK,
    OP_CHUNK_INDEX,
    OP_DATA_END,
    OP_FOOTER,
    OP_HEADER,
    OP_MESSAGE,
    OP_MESSAGE_INDEX,
    OP_METADATA,
    OP_METADATA_INDEX,
    OP_SCHEMA,
    OP_STATISTICS,
    OP_SUMMARY_OFFSET,
    Channel,
    Schema,
)


def _string(value: str) -> bytes:
    raw = value.encode("utf-8")
    return _U32.pack(len(raw)) + raw


def _string_map(values: dict[str, str]) -> bytes:
    body = b"".join(_string(k) + _string(v) for k, v in sorted(values.items()))
    return _U32.pack(len(body)) + body


def _record(opcode: int, content: bytes) -> bytes:
    return bytes([opcode]) + _U64.pack(len(content)) + content


def schema_record(schema: Schema) -> bytes:
    return _record(OP_SCHEMA, _U16.pack(schema.id) + _string(schema.name) + _string(schema.encoding)
                   + _U32.pack(len(schema.data)) + schema.data)


def channel_record(channel: Channel) -> bytes:
    return _record(OP_CHANNEL, _U16.pack(channel.id) + _U16.pack(channel.schema_id) + _string(channel.topic)
                   + _string(channel.message_encoding) + _string_map(channel.metadata))


@dataclass
class _OpenChunk:
    data: bytearray = field(default_factory=bytearray)
    start: int = 2**64 - 1
    end: int = 0
    opened_at: float = 0.0  # monotonic time of the chunk's first message
    index: dict[int, list[tuple[int, int]]] = field(default_factory=dict)  # channel -> (log time, offset)


class McapWriter:
    """Writes an indexed MCAP file; a chunk is written out (and flushed to the OS) when it holds
    `chunk_size` bytes or its first message is `chunk_age` seconds old, so a killed process loses at
    most that. Schemas and channels are written outside chunks as soon as they are added, so every
    written chunk can be read back without them being repeated.

    Any OSError of the file (a full disk) reaches the caller; `abort()` then closes the file as it is.
    """

    def __init__(self, path: str | Path, profile: str = "ros2", library: str = "ganav",
                 compression: str = "zstd", chunk_size: int = 1 << 20, chunk_age: float = 1.0,
                 fsync: bool = False, clock=time.monotonic) -> None:
        if compression not in ("", "zstd"):
            raise ValueError(f"compression must be '' or 'zstd', got {compression!r}")
        self.path = Path(path)
        self.compression, self.chunk_size, self.chunk_age = compression, int(chunk_size), float(chunk_age)
        self.fsync, self._clock = fsync, clock
        self._file = self.path.open("xb")
        self._pos = 0
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._chunk_indexes: list[bytes] = []
        self._counts: dict[int, int] = {}
        self.message_start, self.message_end, self.message_count = 2**64 - 1, 0, 0
        self._chunk = _OpenChunk()
        self._compressor = None
        if compression == "zstd":
            import zstandard

            self._compressor = zstandard.ZstdCompressor(level=3)
        self._write(MAGIC + _record(OP_HEADER, _string(profile) + _string(library)))
        self._file.flush()

    @property
    def bytes_written(self) -> int:
        return self._pos + len(self._chunk.data)

    def _write(self, data: bytes) -> None:
        self._file.write(data)
        self._pos += len(data)

    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema = Schema(len(self._schemas) + 1, name, encoding, bytes(data))
        self._schemas.append(schema)
        self._write(schema_record(schema))
        self._file.flush()
        return schema.id

    def add_channel(self, topic: str, schema_id: int, message_encoding: str = "cdr",
                    metadata: dict[str, str] | None = None) -> int:
        channel = Channel(len(self._channels) + 1, schema_id, topic, message_encoding, dict(metadata or {}))
        self._channels.append(channel)
        self._counts[channel.id] = 0
        self._write(channel_record(channel))
        self._file.flush()
        return channel.id

    def write_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int | None = None,
                      sequence: int = 0) -> None:
        chunk = self._chunk
        if not chunk.data:
            chunk.opened_at = self._clock()
        chunk.index.setdefault(channel_id, []).append((log_time, len(chunk.data)))
        chunk.data += _record(OP_MESSAGE, _U16.pack(channel_id) + _U32.pack(sequence) + _U64.pack(log_time)
                              + _U64.pack(log_time if publish_time is None else publish_time) + bytes(data))
        chunk.start, chunk.end = min(chunk.start, log_time), max(chunk.end, log_time)
        self._counts[channel_id] += 1
        self.message_count += 1
        self.message_start, self.message_end = min(self.message_start, log_time), max(self.message_end, log_time)
        if len(chunk.data) >= self.chunk_size or self._clock() - chunk.opened_at >= self.chunk_age:
            self.flush_chunk()

    def flush_if_old(self) -> bool:
        """Write the open chunk out if its oldest message is `chunk_age` old (for a periodic timer)."""
        if self._chunk.data and self._clock() - self._chunk.opened_at >= self.chunk_age:
            self.flush_chunk()
            return True
        return False

    def flush_chunk(self) -> None:
        chunk = self._chunk
        if not chunk.data:
            return
        raw = bytes(chunk.data)
        packed = self._compressor.compress(raw) if self._compressor else raw
        content = (_U64.pack(chunk.start) + _U64.pack(chunk.end) + _U64.pack(len(raw)) + _U32.pack(zlib.crc32(raw))
                   + _string(self.compression) + _U64.pack(len(packed)) + packed)
        chunk_start = self._pos
        self._write(_record(OP_CHUNK, content))
        chunk_end = self._pos
        offsets = {}
        for channel_id, entries in chunk.index.items():
            offsets[channel_id] = self._pos
            body = b"".join(_U64.pack(t) + _U64.pack(o) for t, o in entries)
            self._write(_record(OP_MESSAGE_INDEX, _U16.pack(channel_id) + _U32.pack(len(body)) + body))
        offset_map = b"".join(_U16.pack(c) + _U64.pack(o) for c, o in offsets.items())
        self._chunk_indexes.append(_record(OP_CHUNK_INDEX, _U64.pack(chunk.start) + _U64.pack(chunk.end)
                                           + _U64.pack(chunk_start) + _U64.pack(chunk_end - chunk_start)
                                           + _U32.pack(len(offset_map)) + offset_map
                                           + _U64.pack(self._pos - chunk_end) + _string(self.compression)
                                           + _U64.pack(len(packed)) + _U64.pack(len(raw))))
        self._chunk = _OpenChunk()
        self._file.flush()
        if self.fsync:
            os.fsync(self._file.fileno())

    def close(self, metadata: dict[str, dict[str, str]] | None = None) -> None:
        """Write the last chunk, `metadata` records (name -> key/value map), DataEnd, the summary
        (schemas, channels, statistics, chunk indexes, metadata index, summary offsets) and the footer."""
        self.flush_chunk()
        metadata_indexes = []
        for name, values in (metadata or {}).items():
            start = self._pos
            self._write(_record(OP_METADATA, _string(name) + _string_map(values)))
            metadata_indexes.append(_record(OP_METADATA_INDEX, _U64.pack(start) + _U64.pack(self._pos - start)
                                            + _string(name)))
        self._write(_record(OP_DATA_END, _U32.pack(0)))
        summary_start = self._pos
        counts = b"".join(_U16.pack(c) + _U64.pack(n) for c, n in self._counts.items())
        start = self.message_start if self.message_count else 0
        statistics = _record(OP_STATISTICS, _U64.pack(self.message_count) + _U16.pack(len(self._schemas))
                             + _U32.pack(len(self._channels)) + _U32.pack(0) + _U32.pack(len(metadata_indexes))
                             + _U32.pack(len(self._chunk_indexes)) + _U64.pack(start) + _U64.pack(self.message_end)
                             + _U32.pack(len(counts)) + counts)
        groups = [(OP_SCHEMA, [schema_record(s) for s in self._schemas]),
                  (OP_CHANNEL, [channel_record(c) for c in self._channels]),
                  (OP_STATISTICS, [statistics]), (OP_CHUNK_INDEX, self._chunk_indexes),
                  (OP_METADATA_INDEX, metadata_indexes)]
        summary = bytearray()
        offsets = bytearray()
        for opcode, records in groups:
            if records:
                body = b"".join(records)
                offsets += _record(OP_SUMMARY_OFFSET, bytes([opcode]) + _U64.pack(summary_start + len(summary))
                                   + _U64.pack(len(body)))
                summary += body
        summary_offset_start = summary_start + len(summary)
        footer_head = bytes([OP_FOOTER]) + _U64.pack(20) + _U64.pack(summary_start) + _U64.pack(summary_offset_start)
        crc = zlib.crc32(bytes(summary) + bytes(offsets) + footer_head)
        self._write(bytes(summary) + bytes(offsets) + footer_head + _U32.pack(crc) + MAGIC)
        self._file.flush()
        if self.fsync:
            os.fsync(self._file.fileno())
        self._file.close()

    def abort(self) -> None:
        """Close the file as it is (after an error), without the open chunk or a summary."""
        with contextlib.suppress(OSError):
            self._file.close()
