"""`ganav-ros record` over localhost DDS: SIGKILL mid-run loses at most the last chunk's age, SIGTERM
closes the bag cleanly, and `ganav-ros replay` plays a cut-off bag with one warning."""
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

from ros_helpers import Peer, pin_domain, ros_env, unique_domain

from ganav_core.bags.io import read_messages, summarize_bag
from ganav_core.bags.salvage import SalvagedBag, recover_bag

SAMPLE_BAG = Path(__file__).resolve().parents[1] / "bags" / "sample_trail"
CHUNK_AGE = 0.5


@pytest.fixture
def domain(monkeypatch):
    d = unique_domain()
    pin_domain(monkeypatch, d)
    return d


def _start_recorder(domain: int, out: Path, *extra: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "ganav_ros.cli", "record", "/chatter", "--out", str(out),
           "--chunk-age", str(CHUNK_AGE), *extra]
    return subprocess.Popen(cmd, env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _publish_until(peer: Peer, stop, rate: float = 50.0) -> list[float]:
    """Publish std_msgs/String "i" at `rate` until stop() is true; returns each message's wall time."""
    from std_msgs.msg import String

    pub = peer.node.create_publisher(String, "/chatter", 100)
    deadline = time.monotonic() + 20
    while pub.get_subscription_count() == 0:
        assert time.monotonic() < deadline, "the recorder never subscribed"
        time.sleep(0.05)
    time.sleep(0.5)
    sent = []
    while not stop():
        sent.append(time.monotonic())
        pub.publish(String(data=str(len(sent) - 1)))
        time.sleep(1.0 / rate)
    return sent


def _recovered_indices(bag: Path) -> list[int]:
    return [int(msg.data) for _, _, _, msg in read_messages(bag, ["/chatter"])]


def test_sigkill_mid_run_loses_at_most_the_last_chunk_age(domain, tmp_path):
    out = tmp_path / "killed"
    proc = _start_recorder(domain, out)
    peer = Peer(domain)
    try:
        start = []
        sent = _publish_until(peer, lambda: start.append(time.monotonic()) or start[-1] - start[0] > 4.0)
        killed_at = time.monotonic()
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
    finally:
        peer.close()
        if proc.poll() is None:
            proc.kill()
    assert not (out / "metadata.yaml").exists()  # the recorder had no chance to finish the bag
    report = recover_bag(out, tmp_path / "recovered")
    got = set(_recovered_indices(tmp_path / "recovered"))
    assert report.kept == {"/chatter": len(got)}
    lost = [i for i in range(len(sent)) if i not in got]
    assert got == set(range(len(got))), "everything before the last chunk is there, in order"
    window = killed_at - sent[lost[0]] if lost else 0.0
    print(f"sent {len(sent)}, recovered {len(got)}, lost the last {window:.2f} s (chunk age {CHUNK_AGE} s)")
    # The open chunk's oldest message is at most chunk_age old, plus one timer period (chunk_age / 2).
    assert window <= CHUNK_AGE * 1.5 + 0.3 and len(got) > 0.7 * len(sent)


def test_sigterm_closes_the_bag_and_splits_by_duration(domain, tmp_path):
    out = tmp_path / "stopped"
    proc = _start_recorder(domain, out, "--max-bag-duration", "1.0")
    peer = Peer(domain)
    try:
        start = []
        sent = _publish_until(peer, lambda: start.append(time.monotonic()) or start[-1] - start[0] > 2.5)
        time.sleep(0.5)
        proc.send_signal(signal.SIGTERM)
        output, _ = proc.communicate(timeout=20)
    finally:
        peer.close()
    assert proc.returncode == 0, output
    assert f"recorded {len(sent):6d} /chatter" in output
    assert summarize_bag(out).counts == {"/chatter": len(sent)}  # metadata.yaml written, nothing lost
    assert len(list(out.glob("*.mcap"))) >= 3
    assert _recovered_indices(out) == list(range(len(sent)))


def test_replay_plays_a_cut_off_bag_with_one_warning(domain, tmp_path):
    from ganav_ros.replay import replay

    cut = tmp_path / "cut"
    cut.mkdir()
    data = next(SAMPLE_BAG.glob("*.mcap")).read_bytes()
    (cut / "cut.mcap").write_bytes(data[:1_500_000])  # no summary, no footer, no metadata.yaml
    lines = []
    report = replay(cut, max_speed=True, topics=["/odom", "/goal_pose"], progress=False, settle=0.1, wait=0.5,
                    log=lines.append)
    warnings = [line for line in lines if "cut off" in line]
    assert len(warnings) == 1 and "118 complete messages" in warnings[0], lines
    assert report.published == {"/odom": 56, "/goal_pose": 2}
    shutil.rmtree(cut)


def test_replay_of_a_bag_cut_anywhere_plays_what_recover_keeps_or_says_why_not(domain, tmp_path, capsys):
    from test_bag_recovery import cut_offsets, streaming_count

    from ganav_ros.cli import main as ros_main

    data = next(SAMPLE_BAG.glob("*.mcap")).read_bytes()
    offsets = cut_offsets(data)
    chosen = sorted({offsets[0], offsets[3], offsets[len(offsets) // 3], offsets[len(offsets) // 2], offsets[-3]})
    for k, offset in enumerate(chosen):
        cut = tmp_path / f"cut{k}"
        cut.mkdir()
        (cut / "c.mcap").write_bytes(data[:offset])
        code = ros_main(["replay", str(cut), "--max", "--quiet", "--topics", "/goal_pose", "--wait", "0.3",
                         "--settle", "0"])
        out, err = capsys.readouterr()
        if streaming_count(data[:offset]) == 0:
            assert code == 2 and err.count("\n") == 1 and "cannot open bag" in err, (offset, err)
            continue
        goal_poses = sum(1 for _ in SalvagedBag(cut).messages([c for c in SalvagedBag(cut).connections
                                                               if c.topic == "/goal_pose"]))
        assert code == 0, (offset, err)
        assert f"published {goal_poses:6d} /goal_pose" in out if goal_poses else "published" not in out
