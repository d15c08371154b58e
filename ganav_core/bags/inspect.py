"""What a bag holds, topic by topic, and how to wire it into the stack (no ROS): `ganav-ros bag info`.

`inspect_bag(path)` reads the bag once, in log-time order: per topic its type, message count, first
and last log time and rate ((count - 1) / (last - first)); from the first SAMPLE_MESSAGES messages
of each topic the frame ids their headers carry (read straight from the CDR bytes of any type whose
first field is a std_msgs/Header, so large images and clouds are never decoded), Odometry's
child_frame_id and TFMessage's parent -> child pairs; from the first message of each sensor type
what the stack needs to know (image encoding and size, compressed format, CameraInfo calibration,
point cloud fields). `ganav_core.bags.wiring` then picks the topics the stack can use.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import GanavError
from .io import _open_reader
from .messages import CAMERA_INFO, COMPRESSED_IMAGE, IMAGE, ODOMETRY, POINT_CLOUD2, TF_MESSAGE, typestore

SAMPLE_MESSAGES = 50  # per topic, for frame ids
HEADER = "std_msgs/msg/Header"
POINT_FIELD_NAMES = {1: "int8", 2: "uint8", 3: "int16", 4: "uint16", 5: "int32", 6: "uint32", 7: "float32",
                     8: "float64"}


@dataclass
class TopicInfo:
    topic: str
    msgtype: str
    count: int = 0
    first_ns: int | None = None
    last_ns: int | None = None
    frame_ids: list[str] = field(default_factory=list)  # as first seen, each once
    child_frame_ids: list[str] = field(default_factory=list)  # Odometry
    transforms: list[str] = field(default_factory=list)  # TFMessage: "parent -> child"
    detail: dict = field(default_factory=dict)  # what the first message says (per type)

    @property
    def rate_hz(self) -> float | None:
        """(count - 1) over the span of log times; None for fewer than two messages or no span."""
        if self.count < 2 or self.first_ns is None or self.last_ns <= self.first_ns:
            return None
        return (self.count - 1) / ((self.last_ns - self.first_ns) * 1e-9)

    def to_dict(self) -> dict:
        rate = self.rate_hz
        out = {"type": self.msgtype, "count": self.count,
               "rate_hz": None if rate is None else round(rate, 3),
               "first_s": None if self.first_ns is None else round(self.first_ns * 1e-9, 6),
               "last_s": None if self.last_ns is None else round(self.last_ns * 1e-9, 6),
               "frame_ids": list(self.frame_ids)}
        if self.child_frame_ids:
            out["child_frame_ids"] = list(self.child_frame_ids)
        if self.transforms:
            out["transforms"] = list(self.transforms)
        if self.detail:
            out["detail"] = dict(self.detail)
        return out


@dataclass
class BagInspection:
    path: Path
    storage: str
    start_ns: int
    end_ns: int
    topics: dict[str, TopicInfo]
    wiring: object = None  # ganav_core.bags.wiring.Wiring

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) * 1e-9

    def to_dict(self) -> dict:
        """JSON-ready; `bag`, `duration_s` and `topics` -> {type, count} as `ganav bag info` always printed."""
        return {"bag": str(self.path), "storage": self.storage, "duration_s": round(self.duration_s, 3),
                "start_s": round(self.start_ns * 1e-9, 6), "end_s": round(self.end_ns * 1e-9, 6),
                "messages": sum(t.count for t in self.topics.values()),
                "topics": {name: info.to_dict() for name, info in self.topics.items()},
                "wiring": self.wiring.to_dict(self.path) if self.wiring is not None else None}


def _layout(conn) -> str | None:
    """How to read a connection's headers: 'tf', 'odometry', 'header' (first field a Header) or None."""
    if conn.msgtype == TF_MESSAGE:
        return "tf"
    if conn.msgtype == ODOMETRY:
        return "odometry"
    fields = typestore().fielddefs.get(conn.msgtype)
    if fields is not None:
        first = fields[1][0] if fields[1] else None
        return "header" if first and first[1][1] == HEADER else None
    msgdef = getattr(getattr(conn, "msgdef", None), "data", "") or ""
    for line in msgdef.splitlines():  # a type this install lacks: its definition as recorded
        line = line.split("#")[0].strip()
        if line:
            return "header" if line.split()[0] in ("std_msgs/Header", "std_msgs/msg/Header", "Header") else None
    return None


def _cdr_string(raw, offset: int, endian: str) -> tuple[str, int]:
    """A CDR string at `offset` (4-aligned from the data start, after the 4-byte encapsulation)."""
    offset = 4 + ((offset - 4 + 3) & ~3)
    (length,) = struct.unpack_from(endian + "I", raw, offset)
    start = offset + 4
    return bytes(raw[start:start + max(0, length - 1)]).decode("utf-8", "replace"), start + length


def header_frame(raw, child: bool = False) -> tuple[str, str | None]:
    """(header.frame_id, the string right after the header when `child`: Odometry's child_frame_id)
    from a message's CDR bytes, without decoding the rest."""
    endian = "<" if raw[1] == 1 else ">"  # encapsulation 0x0001: CDR little endian
    frame, end = _cdr_string(raw, 12, endian)  # Header: stamp (int32 sec, uint32 nanosec) at 4, frame_id at 12
    return frame, (_cdr_string(raw, end, endian)[0] if child else None)


def _add(seen: list[str], value: str) -> None:
    if value not in seen:
        seen.append(value)


def _detail(msgtype: str, raw) -> dict:
    """What the stack needs to know of a sensor topic, from its first message."""
    msg = typestore().deserialize_cdr(raw, msgtype)
    if msgtype == IMAGE:
        return {"encoding": msg.encoding, "width": int(msg.width), "height": int(msg.height)}
    if msgtype == COMPRESSED_IMAGE:
        fmt = str(msg.format)
        return {"format": fmt, "encoding": fmt.split(";")[0].strip() if ";" in fmt else ""}
    if msgtype == CAMERA_INFO:
        return {"width": int(msg.width), "height": int(msg.height), "distortion_model": msg.distortion_model,
                "calibrated": bool(any(float(v) != 0.0 for v in msg.k))}
    if msgtype == POINT_CLOUD2:
        fields = {f.name: POINT_FIELD_NAMES.get(int(f.datatype), str(f.datatype)) for f in msg.fields}
        offsets = {f.name: int(f.offset) for f in msg.fields}
        return {"fields": fields, "offsets": offsets, "point_step": int(msg.point_step),
                "points": int(msg.width) * int(msg.height),
                "xyz": all(n in fields for n in "xyz"),
                "xyz_float32": all(fields.get(n) == "float32" for n in "xyz")}
    return {}


DETAILED = (IMAGE, COMPRESSED_IMAGE, CAMERA_INFO, POINT_CLOUD2)


def inspect_bag(path: str | Path, sample: int = SAMPLE_MESSAGES, wiring: bool = True) -> BagInspection:
    """Read the bag at `path` once; see the module docstring. GanavError for what is not a readable bag."""
    path = Path(path)
    try:
        reader, storage = _open_reader(path), _storage(path)
    except GanavError:  # a recorder that died leaves no summary or metadata.yaml: read what is there
        from .salvage import SalvagedBag

        reader = SalvagedBag(path)
        kinds = sorted({p.suffix.lstrip(".").replace("db3", "sqlite3") for p in reader.files})
        storage = f"{', '.join(kinds)}, damaged or unfinished (`ganav-ros bag recover` writes a repaired copy)"
    try:
        topics: dict[str, TopicInfo] = {}
        layouts, sampled = {}, {}
        for conn in reader.connections:
            topics.setdefault(conn.topic, TopicInfo(conn.topic, conn.msgtype))
            layouts[conn.id] = _layout(conn)
            sampled[conn.topic] = 0
        for conn, stamp, raw in reader.messages(connections=reader.connections):
            info = topics[conn.topic]
            info.count += 1
            if info.first_ns is None:
                info.first_ns = stamp
            info.last_ns = stamp
            if sampled[conn.topic] >= sample:
                continue
            sampled[conn.topic] += 1
            _sample(info, layouts[conn.id], raw, first=sampled[conn.topic] == 1)
        stamps = [t.first_ns for t in topics.values() if t.count] + [t.last_ns for t in topics.values() if t.count]
        start, end = (min(stamps), max(stamps)) if stamps else (reader.start_time, reader.start_time)
        inspection = BagInspection(path, storage, start, end, dict(sorted(topics.items())))
    finally:
        reader.close()
    if wiring:
        from .wiring import suggest_wiring

        inspection.wiring = suggest_wiring(inspection)
    return inspection


def _sample(info: TopicInfo, layout: str | None, raw, first: bool) -> None:
    try:
        if layout == "tf":
            for t in typestore().deserialize_cdr(raw, TF_MESSAGE).transforms:
                _add(info.transforms, f"{t.header.frame_id} -> {t.child_frame_id}")
        elif layout in ("header", "odometry"):
            frame, child = header_frame(raw, child=layout == "odometry")
            _add(info.frame_ids, frame)
            if child is not None:
                _add(info.child_frame_ids, child)
        if first and info.msgtype in DETAILED:
            info.detail = _detail(info.msgtype, raw)
    except Exception as exc:  # a malformed message: say so, keep inspecting the rest
        info.detail.setdefault("error", f"{type(exc).__name__}: {str(exc)[:120]}")


def _storage(path: Path) -> str:
    import yaml

    try:
        meta = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        storage = str(meta.get("storage_identifier") or "?")
        compression = meta.get("compression_format") or ""
        return f"{storage}, {compression}-compressed files" if compression else storage
    except (OSError, KeyError, TypeError, yaml.YAMLError):
        return "?"


def _frames_text(info: TopicInfo) -> str:
    if info.transforms:
        return ", ".join(info.transforms)
    text = ", ".join(f or "''" for f in info.frame_ids)
    return text + (f" -> {', '.join(info.child_frame_ids)}" if info.child_frame_ids else "")


def format_inspection(inspection: BagInspection) -> str:
    """A readable table of the topics, then the wiring suggestions and the replay command."""
    rows = [("topic", "type", "count", "rate Hz", "frames")]
    for info in inspection.topics.values():
        rate = info.rate_hz
        rows.append((info.topic, info.msgtype, str(info.count), "-" if rate is None else f"{rate:.2f}",
                     _frames_text(info)))
    widths = [max(len(r[k]) for r in rows) for k in range(4)]
    lines = [f"{inspection.path}: {inspection.storage}, {inspection.duration_s:.3f} s "
             f"({inspection.start_ns * 1e-9:.3f} to {inspection.end_ns * 1e-9:.3f}), "
             f"{sum(t.count for t in inspection.topics.values())} messages on {len(inspection.topics)} topics", ""]
    for k, row in enumerate(rows):
        lines.append(f"{row[0]:<{widths[0]}}  {row[1]:<{widths[1]}}  {row[2]:>{widths[2]}}  "
                     f"{row[3]:>{widths[3]}}  {row[4]}".rstrip())
        if k == 0:
            lines.append("-" * (sum(widths) + 8 + len("frames")))
    if inspection.wiring is not None:
        lines += ["", *inspection.wiring.describe(inspection.path)]
    return "\n".join(lines)
