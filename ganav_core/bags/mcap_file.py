"""MCAP files at the record level: the format's records, and a reader that gets every complete message
out of a cut-off or torn file (the writer, whose chunks are bounded in size and age so that a crash
loses little, is mcap_writer.py).

Written from the MCAP format specification (major version 0): a file is the magic, a Header record,
a data section (Schema, Channel, Message, Chunk, MessageIndex, Metadata, ... records), DataEnd, an
optional summary section, a Footer and the magic again. Every record is `opcode u8, length u64,
content`, little-endian. A Chunk holds (optionally compressed) Schema, Channel and Message records.

The reader streams records from the start and never needs the footer or the summary: it stops at the
first record whose bytes are not all there (a crash mid-write), and skips a chunk whose data does not
decompress or fails its CRC (a torn or overwritten chunk) while its framing still holds.
"""
from __future__ import annotations

import mmap
import os
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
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
