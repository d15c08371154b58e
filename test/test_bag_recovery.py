"""Cut-off and torn bags: `recover_bag` and `reindex_bag` against the `mcap` package's own readers and
rosbags, and `BagRecording`'s chunk, split and full-disk behaviour."""
import errno
import io
import shutil
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Message as McapMessage
from mcap.stream_reader import StreamReader

from ganav_core.bags import messages as m
from ganav_core.bags.io import read_messages, summarize_bag
from ganav_core.bags.mcap_writer import McapWriter
from ganav_core.bags.recording import BagRecording, RecordingConfig
from ganav_core.bags.salvage import SalvagedBag, recover_bag, reindex_bag
from ganav_core.errors import ConfigError, GanavError

SAMPLE_BAG = Path(__file__).resolve().parents[1] / "bags" / "sample_trail"
SAMPLE_MCAP = next(SAMPLE_BAG.glob("*.mcap"))


def streaming_count(data: bytes, skip_magic: bool = False) -> int:
    """What the mcap package's streaming reader gets out of these bytes before they end."""
    n = 0
    try:
        for record in StreamReader(io.BytesIO(data), skip_magic=skip_magic, emit_chunks=False).records:
            n += isinstance(record, McapMessage)
    except Exception:  # the reader stops at the cut with its own error
        pass
    return n


def cut_offsets(data: bytes) -> list[int]:
    """Offsets inside the header, inside and between chunks, inside the summary and the footer."""
    summary = make_reader(io.BytesIO(data)).get_summary()
    chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    summary_start = int.from_bytes(data[-8 - 20:-8 - 12], "little")
    offsets = {0, 5, 8, 12, 30, len(data) - 1, len(data) - 9, summary_start, summary_start + 40}
    for c in chunks[:6] + chunks[-2:]:
        start, end = c.chunk_start_offset, c.chunk_start_offset + c.chunk_length
        offsets |= {start, start + 5, start + 60, (start + end) // 2, end - 1, end, end + 3}
    offsets |= set(np.linspace(0, len(data), 25).astype(int).tolist())
    return sorted(o for o in offsets if 0 <= o <= len(data))


def test_recovered_count_equals_the_mcap_streaming_reader_at_every_cut(tmp_path):
    data = SAMPLE_MCAP.read_bytes()
    offsets = cut_offsets(data)
    assert len(offsets) > 60
    counts = []
    for i, offset in enumerate(offsets):
        cut = tmp_path / f"cut{i}"
        cut.mkdir()
        (cut / "cut.mcap").write_bytes(data[:offset])
        expected = streaming_count(data[:offset])
        if expected == 0:  # nothing to recover: one clear error, no output
            with pytest.raises(GanavError, match="no complete message"):
                recover_bag(cut, tmp_path / f"out{i}")
            assert not (tmp_path / f"out{i}").exists()
            counts.append(0)
            continue
        report = recover_bag(cut, tmp_path / f"out{i}")
        got = sum(report.kept.values())
        assert got == expected, f"cut at {offset}"
        if got:  # the output is a complete bag: rosbags and the mcap indexed reader agree with it
            assert sum(summarize_bag(tmp_path / f"out{i}").counts.values()) == got
            out_file = next((tmp_path / f"out{i}").glob("*.mcap"))
            with out_file.open("rb") as f:
                reader = make_reader(f, validate_crcs=True)
                assert reader.get_summary().statistics.message_count == got
                assert sum(1 for _ in reader.iter_messages()) == got
        counts.append(got)
        shutil.rmtree(cut)
    assert counts[-1] == 304 and 0 in counts and len(set(counts)) > 15


def test_recovered_messages_are_the_original_bytes_in_order(tmp_path):
    data = SAMPLE_MCAP.read_bytes()
    (tmp_path / "cut").mkdir()
    (tmp_path / "cut" / "x.mcap").write_bytes(data[: len(data) * 2 // 3])
    report = recover_bag(tmp_path / "cut", tmp_path / "out")
    with SAMPLE_MCAP.open("rb") as f:
        original = [(ch.topic, msg.log_time, msg.data)
                    for _, ch, msg in make_reader(f).iter_messages(log_time_order=False)]
    recovered = [(c.topic, t, bytes(d)) for c, t, d in SalvagedBag(tmp_path / "out").messages()]
    assert recovered == original[: len(recovered)] and 150 < len(recovered) < 304
    assert report.end_ns == recovered[-1][1] if recovered[-1][1] == max(t for _, t, _ in recovered) else True
    # Type, QoS (the latched /tf_static) and definitions survive: rosbags deserialises every message.
    assert sum(1 for _ in read_messages(tmp_path / "out")) == len(recovered)
    latched = next(c for c in SalvagedBag(tmp_path / "out").connections if c.topic == "/tf_static")
    assert latched.ext.offered_qos_profiles[0].durability.name == "TRANSIENT_LOCAL"


def _messages_in_chunk(data: bytes, k: int) -> int:
    """Messages of the k-th chunk, by the mcap package's stream reader and zstandard."""
    import zstandard
    from mcap.records import Chunk

    chunk = [r for r in StreamReader(io.BytesIO(data), skip_magic=False, emit_chunks=True).records
             if isinstance(r, Chunk)][k]
    raw = zstandard.ZstdDecompressor().decompress(chunk.data, max_output_size=chunk.uncompressed_size) \
        if chunk.compression == "zstd" else chunk.data
    return streaming_count(raw, skip_magic=True)


def test_a_torn_chunk_in_the_middle_is_skipped_and_the_rest_kept(tmp_path):
    data = bytearray(SAMPLE_MCAP.read_bytes())
    reader = make_reader(io.BytesIO(bytes(data)))
    chunks = sorted(reader.get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    victim = chunks[len(chunks) // 2]
    in_victim = _messages_in_chunk(bytes(data), chunks.index(victim))
    middle = victim.chunk_start_offset + victim.chunk_length // 2
    data[middle:middle + 2048] = bytes(2048)  # overwritten data, framing intact
    (tmp_path / "torn").mkdir()
    (tmp_path / "torn" / "t.mcap").write_bytes(bytes(data))
    report = recover_bag(tmp_path / "torn", tmp_path / "out")
    assert sum(report.kept.values()) == 304 - in_victim and in_victim > 0
    assert report.files[0].skipped_chunks == 1
    assert any("1 unreadable chunk(s) skipped" in line for line in report.lines())


def _sqlite_copy(dst: Path) -> dict[str, int]:
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import StoragePlugin, Writer

    with AnyReader([SAMPLE_BAG]) as reader, Writer(dst, version=9, storage_plugin=StoragePlugin.SQLITE3) as writer:
        conns = {c.id: writer.add_connection(c.topic, c.msgtype, msgdef=c.msgdef.data, rihs01=c.digest,
                                             offered_qos_profiles=c.ext.offered_qos_profiles)
                 for c in reader.connections}
        for c, t, data in reader.messages():
            writer.write(conns[c.id], t, data)
    return {c.topic: c.msgcount for c in AnyReader([dst]).__enter__().connections}


def test_reindex_regenerates_a_sqlite3_bags_metadata(tmp_path):
    bag = tmp_path / "db"
    expected = _sqlite_copy(bag)
    original_meta = (bag / "metadata.yaml").read_text()
    (bag / "metadata.yaml").unlink()
    with pytest.raises(GanavError, match=r"no metadata\.yaml"):
        summarize_bag(bag)
    reindex_bag(bag)
    summary = summarize_bag(bag)
    assert summary.counts == expected and sum(expected.values()) == 304
    import yaml

    before = yaml.safe_load(original_meta)["rosbag2_bagfile_information"]
    after = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert after["storage_identifier"] == "sqlite3" and after["relative_file_paths"] == before["relative_file_paths"]
    assert after["starting_time"] == before["starting_time"] and after["duration"] == before["duration"]
    hashes = {t["topic_metadata"]["name"]: t["topic_metadata"]["type_description_hash"]
              for t in before["topics_with_message_count"]}
    assert {t["topic_metadata"]["name"]: t["topic_metadata"]["type_description_hash"]
            for t in after["topics_with_message_count"]} == hashes
    odom = [msg for _, _, _, msg in read_messages(bag, ["/odom"])]
    assert [o.pose.pose.position.x for o in odom] == [o.pose.pose.position.x for _, _, _, o in
                                                      read_messages(SAMPLE_BAG, ["/odom"])]


def test_reindex_makes_an_mcap_bag_without_metadata_readable(tmp_path):
    bag = tmp_path / "nometa"
    shutil.copytree(SAMPLE_BAG, bag)
    (bag / "metadata.yaml").unlink()
    reindex_bag(bag)
    assert summarize_bag(bag).counts == summarize_bag(SAMPLE_BAG).counts


def _pose(i: int, size: int = 0) -> bytes:
    """A PoseStamped's CDR, padded to about `size` bytes by its frame_id."""
    msg = m.pose_stamped_msg(float(i), 0.0, 0.0, 0.0, 1_000 + i, frame_id="odom" + "x" * max(0, size - 80))
    return bytes(m.typestore().serialize_cdr(msg, m.POSE_STAMPED))


class FakeClock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_a_chunk_is_written_out_once_its_oldest_message_is_chunk_age_old(tmp_path):
    clock = FakeClock()
    path = tmp_path / "live.mcap"
    writer = McapWriter(path, chunk_size=1 << 30, chunk_age=1.0, clock=clock)
    channel = writer.add_channel("/pose", writer.add_schema(m.POSE_STAMPED, "ros2msg", b""))
    for i in range(25):  # 8 Hz for 3 s (exact binary times): chunks close at t = 1.0 and 2.125
        clock.t = i * 0.125
        writer.write_message(channel, 1_000_000_000 + i * 125_000_000, _pose(i))
    on_disk = streaming_count(path.read_bytes())  # what a SIGKILL now would leave
    assert on_disk == 18  # messages 0..17; 18..24 (t = 2.25..3.0, younger than chunk_age) in memory
    clock.t = 3.2
    assert not writer.flush_if_old()  # the open chunk's oldest message is 0.95 s old
    clock.t = 3.25
    assert writer.flush_if_old()
    assert streaming_count(path.read_bytes()) == 25
    writer.close()
    assert sum(1 for _ in make_reader(path.open("rb"), validate_crcs=True).iter_messages()) == 25


def test_recording_splits_by_size_and_duration_and_reads_as_one_bag(tmp_path):
    by_size = RecordingConfig(max_bag_size=65536, chunk_size=8192, compression="none", fsync=False)
    for name, config, files in [("by_size", by_size, None),
                                ("by_time", RecordingConfig(max_bag_duration=2.0, fsync=False), 3)]:
        rec = BagRecording(tmp_path / name, config)
        rec.add_topic("/pose", m.POSE_STAMPED)
        for i in range(250):  # 50 Hz, 5 s
            rec.write("/pose", 1_000_000_000 + i * 20_000_000, _pose(i, 480))
        rec.close()
        mcaps = sorted((tmp_path / name).glob("*.mcap"))
        if files:
            assert len(mcaps) == files
        else:
            assert len(mcaps) >= 2 and all(p.stat().st_size < 65536 + 16384 for p in mcaps)
        assert [p.name for p in mcaps] == [f"{name}_{i}.mcap" for i in range(len(mcaps))]
        per_file = [make_reader(p.open("rb"), validate_crcs=True).get_summary().statistics.message_count for p in mcaps]
        assert sum(per_file) == 250 and summarize_bag(tmp_path / name).counts == {"/pose": 250}
        xs = [msg.pose.position.x for _, _, _, msg in read_messages(tmp_path / name)]
        assert xs == [float(i) for i in range(250)]


class DiskFull(io.RawIOBase):
    """A file that takes `budget` bytes, then fails as a full disk does."""

    def __init__(self, real, budget: int) -> None:
        self.real, self.budget = real, budget

    def write(self, data) -> int:
        if self.budget < len(data):
            self.real.write(bytes(data[: self.budget]))
            self.real.flush()
            self.budget = 0
            raise OSError(errno.ENOSPC, "No space left on device")
        self.budget -= len(data)
        return self.real.write(data)

    def flush(self) -> None:
        self.real.flush()

    def fileno(self) -> int:
        return self.real.fileno()

    def close(self) -> None:
        self.real.close()


def test_a_full_disk_stops_with_one_error_and_leaves_a_readable_bag(tmp_path, monkeypatch):
    import ganav_core.bags.mcap_writer as mcap_file

    real_open = Path.open

    def tiny_disk(self, mode="r", *args, **kwargs):
        f = real_open(self, mode, *args, **kwargs)
        return DiskFull(f, 40_000) if self.suffix == ".mcap" and "x" in mode else f

    monkeypatch.setattr(mcap_file.Path, "open", tiny_disk)
    rec = BagRecording(tmp_path / "full", RecordingConfig(chunk_size=4096, compression="none", fsync=False))
    rec.add_topic("/pose", m.POSE_STAMPED)
    with pytest.raises(GanavError) as err:
        for i in range(1000):
            rec.write("/pose", 1_000_000_000 + i * 20_000_000, _pose(i, 280))
    assert "No space left on device" in str(err.value) and "bag recover" in str(err.value)
    assert "\n" not in str(err.value)
    with pytest.raises(GanavError, match="No space left"):
        rec.write("/pose", 0, b"")
    monkeypatch.undo()
    data = next((tmp_path / "full").glob("*.mcap")).read_bytes()
    report = recover_bag(tmp_path / "full", tmp_path / "out")
    assert 0 < sum(report.kept.values()) == streaming_count(data) < 1000


@pytest.mark.parametrize("key, value, match", [
    ("chunk_age", 0.0, "recording.chunk_age must be 0.01..3600 s"),
    ("compression", "lz4", "recording.compression must be one of zstd, none"),
    ("max_bag_size", 100, "recording.max_bag_size must be 0"),
    ("max_bag_duration", -1.0, "recording.max_bag_duration must be 0"),
    ("chunk_size", 10, "recording.chunk_size must be an integer of at least 1024"),
])
def test_bad_recording_settings_name_the_key(key, value, match):
    with pytest.raises(ConfigError, match=match):
        RecordingConfig(**{key: value}).validate()


def test_recover_ignores_a_stale_metadata_yaml_and_reads_every_split_file(tmp_path):
    rec = BagRecording(tmp_path / "split", RecordingConfig(max_bag_duration=1.0, fsync=False))
    rec.add_topic("/pose", m.POSE_STAMPED)
    for i in range(100):  # 50 Hz, 2 s: two files
        rec.write("/pose", 1_000_000_000 + i * 20_000_000, _pose(i))
    rec.close()
    meta = tmp_path / "split" / "metadata.yaml"
    import yaml

    info = yaml.safe_load(meta.read_text())
    info["rosbag2_bagfile_information"]["relative_file_paths"] = ["split_0.mcap"]  # as if written before a split
    info["rosbag2_bagfile_information"]["files"] = info["rosbag2_bagfile_information"]["files"][:1]
    meta.write_text(yaml.safe_dump(info))
    assert len(list((tmp_path / "split").glob("*.mcap"))) == 2
    report = recover_bag(tmp_path / "split", tmp_path / "out")
    assert report.kept == {"/pose": 100}
    xs = [msg.pose.position.x for _, _, _, msg in read_messages(tmp_path / "out")]
    assert xs == [float(i) for i in range(100)]
