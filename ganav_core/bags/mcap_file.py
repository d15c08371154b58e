"""MCAP files at the record level: a reader that gets every complete message out of a cut-off or torn
file, and a writer whose chunks are bounded in size and age so that a crash loses little.

Written from the MCAP format specification (major version 0): a file is the magic, a Header record,
a data section (Schema, Channel, Message, Chunk, MessageIndex, Metadata, ... records), DataEnd, an
optional summary section, a Footer and the magic again. Every record is `opcode u8, length u64,
content`, little-endian. A Chunk holds (optionally compressed) Schema, Channel and Message records.

The reader streams records from the start and never needs the footer or the summary: it stops at the
first record whose bytes are not all there (a crash mid-write), and skips a chunk whose data does not
decompress or fails its CRC (a torn or overwritten chunk) while its framing still holds.
"""
from __future__ import annotations

import contextlib
import mmap
import os
import struct
import time
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_STATISTICS, OP_METADATA = 0x07, 0x08, 0x0B, 0x0C
OP_METADATA_INDEX, OP_SUMMARY_OFFSET, OP_DATA_END = 0x0D, 0x0E, 0x0F
RECORD_PREFIX = 9  # opcode u8 + content length u64
_U16, _U32, _U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")


@dataclass(frozen=True)
class Schema:
    id: int
    name: str
    encoding: str
    data: bytes


@dataclass(frozen=True)
class Channel:
    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict[str, str]


@dataclass(frozen=True)
class Message:
    channel_id: int
    sequence: int
    log_time: int
    publish_time: int
    data: bytes


class _Fields:
    """Reads the fields of one record's content; raises ValueError when a field runs past the end."""

    def __init__(self, buf: memoryview) -> None:
        self.buf, self.pos = buf, 0

    def _take(self, n: int) -> memoryview:
        if n < 0 or self.pos + n > len(self.buf):
            raise ValueError("field runs past the end of its record")
        out = self.buf[self.pos:self.pos + n]
        self.pos += n
        return out

    def u16(self) -> int:
        return _U16.unpack(self._take(2))[0]

    def u32(self) -> int:
        return _U32.unpack(self._take(4))[0]

    def u64(self) -> int:
        return _U64.unpack(self._take(8))[0]

    def string(self) -> str:
        return bytes(self._take(self.u32())).decode("utf-8")

    def blob(self, length_bytes: int = 4) -> bytes:
        n = self.u32() if length_bytes == 4 else self.u64()
        return bytes(self._take(n))

    def string_map(self) -> dict[str, str]:
        inner = _Fields(self._take(self.u32()))
        out = {}
        while inner.pos < len(inner.buf):
            key = inner.string()
            out[key] = inner.string()
        return out

    def rest(self) -> bytes:
        return bytes(self._take(len(self.buf) - self.pos))


def _decompress(data: bytes, compression: str, size: int) -> bytes:
    if compression == "":
        return data
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(data)
    raise ValueError(f"unknown chunk compression {compression!r}")


@dataclass
class ReadState:
    """How far a read got: set while `MCapStream.records()` runs, final when it ends."""

    size: int = 0  # bytes in the file
    good_bytes: int = 0  # bytes up to the end of the last complete record
    complete: bool = False  # reached DataEnd (the data section is whole)
    has_footer: bool = False
    stop_reason: str = ""  # why reading stopped before DataEnd ("" if it did not)
    skipped_chunks: int = 0  # complete chunks whose data was unreadable
    messages: int = 0


class McapStream:
    """Every Schema, Channel and Message of an MCAP file in file order, however the file ends.

    `records()` yields Schema / Channel / Message objects; `state` says where and why it stopped.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.state = ReadState()

    def records(self) -> Iterator[Schema | Channel | Message]:
        self.state = state = ReadState()
        with self.path.open("rb") as f:
            state.size = os.fstat(f.fileno()).st_size
            if state.size < len(MAGIC):
                state.stop_reason = "file shorter than the MCAP magic"
                return
            with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as mm:
                view = memoryview(mm)
                try:
                    yield from self._top_level(view, state)
                finally:
                    view.release()

    def _top_level(self, view: memoryview, state: ReadState) -> Iterator[Schema | Channel | Message]:
        if bytes(view[:len(MAGIC)]) != MAGIC:
            state.stop_reason = "not an MCAP file (no magic)"
            return
        pos = state.good_bytes = len(MAGIC)
        size = len(view)
        while True:
            if pos + RECORD_PREFIX > size:
                state.stop_reason = (f"ends at byte {pos} without a DataEnd record" if pos == size else
                                     f"cut off inside a record header at byte {pos}")
                return
            opcode = view[pos]
            length = _U64.unpack(view[pos + 1:pos + RECORD_PREFIX])[0]
            end = pos + RECORD_PREFIX + length
            if opcode == 0:
                state.stop_reason = f"invalid record (opcode 0) at byte {pos}"
                return
            if end > size:
                state.stop_reason = f"cut off inside a record (opcode 0x{opcode:02x}) that starts at byte {pos}"
                return
            content = view[pos + RECORD_PREFIX:end]
            if opcode == OP_DATA_END:
                state.good_bytes, state.complete = end, True
                state.has_footer = self._footer_follows(view, end)
                return
            if opcode == OP_CHUNK:
                items = self._chunk(content, state)
            else:
                items = self._parse(opcode, content)
                if items is None and opcode in (OP_SCHEMA, OP_CHANNEL, OP_MESSAGE):
                    state.stop_reason = f"malformed record (opcode 0x{opcode:02x}) at byte {pos}"
                    return
            for item in items or ():
                if isinstance(item, Message):
                    state.messages += 1
                yield item
            pos = state.good_bytes = end

    @staticmethod
    def _footer_follows(view: memoryview, data_end: int) -> bool:
        footer = len(view) - len(MAGIC) - RECORD_PREFIX - 20  # the footer's content is 20 bytes
        return footer >= data_end and view[footer] == OP_FOOTER and bytes(view[-len(MAGIC):]) == MAGIC

    def _chunk(self, content: memoryview, state: ReadState) -> list | None:
        try:
            fields = _Fields(content)
            fields.u64(), fields.u64()  # message start / end time
            uncompressed_size, crc = fields.u64(), fields.u32()
            compression = fields.string()
            data = _decompress(fields.blob(length_bytes=8), compression, uncompressed_size)
            if len(data) != uncompressed_size or (crc and zlib.crc32(data) != crc):
                raise ValueError("chunk size or CRC mismatch")
        except Exception:  # any codec's error means the same: this chunk's data is lost
            state.skipped_chunks += 1
            return None
        inner, pos, items = memoryview(data), 0, []
        while pos + RECORD_PREFIX <= len(inner):
            opcode = inner[pos]
            end = pos + RECORD_PREFIX + _U64.unpack(inner[pos + 1:pos + RECORD_PREFIX])[0]
            if end > len(inner):
                break
            item = self._parse(opcode, inner[pos + RECORD_PREFIX:end])
            if item:
                items.extend(item)
            pos = end
        return items

    @staticmethod
    def _parse(opcode: int, content: memoryview) -> list | None:
        """The record as a one-item list; [] for records of no interest; None if malformed."""
        try:
            f = _Fields(content)
            if opcode == OP_MESSAGE:
                return [Message(f.u16(), f.u32(), f.u64(), f.u64(), f.rest())]
            if opcode == OP_CHANNEL:
                return [Channel(f.u16(), f.u16(), f.string(), f.string(), f.string_map())]
            if opcode == OP_SCHEMA:
                return [Schema(f.u16(), f.string(), f.string(), f.blob())]
        except (ValueError, UnicodeDecodeError, struct.error):
            return None
        return []


# --- writing ------------------------------------------------------------------------------------------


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
