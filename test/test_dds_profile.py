"""The shipped Fast DDS profile (params/dds/fastdds_large_frames.xml): what it names, and 1280 x 720 rgb8
frames over real DDS with it, between two processes.

Fast DDS reads FASTRTPS_DEFAULT_PROFILES_FILE once per process, so the publisher and the subscriber
are both subprocesses (this file run as a script) with their own environments. The subscriber checks
every frame's bytes against the pattern the publisher wrote, and lists the shared-memory segments it
has mapped (/proc/self/maps): a segment of the publisher's size there means the frames came over
shared memory, not UDP.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import threading
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

PROFILE = Path(__file__).resolve().parent.parent / "params" / "dds" / "fastdds_large_frames.xml"
NS = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
WIDTH, HEIGHT = 1280, 720
FRAME_BYTES = WIDTH * HEIGHT * 3  # 2 764 800
DOMAIN = 153  # this test's own ROS_DOMAIN_ID
TOPIC = "ganav_dds_profile_test/image"


# ---------------------------------------------------------------------------------------------------------
# The XML itself


def _descriptors(root) -> dict[str, ET.Element]:
    return {d.findtext("f:transport_id", namespaces=NS): d for d in root.iterfind(".//f:transport_descriptor", NS)}


def test_profile_names_a_large_segment_and_loopback_only_udp():
    root = ET.parse(PROFILE).getroot()
    descriptors = _descriptors(root)
    default = [p for p in root.iterfind(".//f:participant", NS) if p.get("is_default_profile") == "true"]
    assert len(default) == 1, "exactly one default participant profile"
    rtps = default[0].find("f:rtps", NS)
    assert rtps.findtext("f:useBuiltinTransports", namespaces=NS).strip() == "false"
    # Announcements every second: a missed first discovery exchange costs ~1 s, under the 3 s that
    # the replay's recorder waits for a publisher to show its type (ganav_ros/replay.py).
    announce = rtps.find("f:builtin/f:discovery_config/f:leaseAnnouncement", NS)
    assert int(announce.findtext("f:sec", namespaces=NS)) <= 1
    used = [t.text.strip() for t in rtps.iterfind("f:userTransports/f:transport_id", NS)]
    assert sorted(descriptors[t].findtext("f:type", namespaces=NS) for t in used) == ["SHM", "UDPv4"]
    for transport_id in used:
        d = descriptors[transport_id]
        kind = d.findtext("f:type", namespaces=NS)
        if kind == "SHM":
            segment = int(d.findtext("f:segment_size", namespaces=NS))
            message = int(d.findtext("f:maxMessageSize", namespaces=NS))
            queue = int(d.findtext("f:port_queue_capacity", namespaces=NS))
            assert segment >= 2 * FRAME_BYTES, "room for at least two 1280 x 720 rgb8 frames in flight"
            assert message <= segment, "Fast DDS refuses a shared-memory message larger than the segment"
            # A frame travels as fragments of the UDP fallback's 65500 bytes: a queue for several frames.
            assert queue >= 4 * -(-FRAME_BYTES // 65500)
        else:
            allowed = [a.text.strip() for a in d.iterfind("f:interfaceWhiteList/f:address", NS)]
            assert allowed == ["127.0.0.1"], "UDP must stay on the loopback interface"
            assert int(d.findtext("f:maxMessageSize", namespaces=NS)) <= 65500  # one UDP datagram


def test_dds_helpers_point_at_the_shipped_profile():
    from ganav_ros.dds import large_frames_profile, pinned_environment

    assert large_frames_profile() == PROFILE
    add, settings = pinned_environment({}, 155)
    assert add["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(PROFILE) and settings.discovery_range == "LOCALHOST"


# ---------------------------------------------------------------------------------------------------------
# Frames over DDS: two processes running this file


def _pattern_base(nbytes: int = FRAME_BYTES) -> np.ndarray:
    return (np.arange(nbytes, dtype=np.uint32) * 7 % 251).astype(np.uint16)


def _frame(base: np.ndarray, index: int) -> np.ndarray:
    """Frame `index`'s bytes: a ramp shifted by the index, so a swapped or torn frame shows."""
    return ((base + index * 13) % 251).astype(np.uint8)


def _qos():
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST)


def _publish(frames: int, rate_hz: float, match_timeout: float, width: int = WIDTH, height: int = HEIGHT) -> dict:
    import rclpy
    from sensor_msgs.msg import Image

    rclpy.init()
    node = rclpy.create_node("dds_profile_test_publisher")
    pub = node.create_publisher(Image, TOPIC, _qos())
    deadline = time.monotonic() + match_timeout
    while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.05)
    matched = pub.get_subscription_count() >= 1
    time.sleep(0.5)  # the reader's locators settle after matching
    base = _pattern_base(width * height * 3)
    msg = Image(height=height, width=width, encoding="rgb8", step=width * 3)
    start = time.monotonic()
    publish_s = []
    for index in range(frames if matched else 0):
        msg.header.stamp.sec = index
        msg.data = _frame(base, index).tobytes()
        delay = start + index / rate_hz - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        before = time.perf_counter()
        pub.publish(msg)
        publish_s.append(time.perf_counter() - before)
    time.sleep(1.0)  # let the last frames be taken before the segment goes away
    return {"matched": matched, "sent": len(publish_s),
            "publish_ms_median": 1e3 * float(np.median(publish_s)) if publish_s else None}


def _mapped_segments() -> dict[str, int]:
    """Fast DDS shared-memory files this process has mapped, with the mapped size in bytes."""
    sizes: dict[str, int] = {}
    for line in Path("/proc/self/maps").read_text().splitlines():
        parts = line.split()
        if len(parts) >= 6 and parts[5].startswith("/dev/shm/fastrtps_") and "port" not in parts[5]:
            lo, hi = (int(x, 16) for x in parts[0].split("-"))
            sizes[parts[5]] = sizes.get(parts[5], 0) + hi - lo
    return sizes


def _subscribe(frames: int, timeout: float, quiet_after: float, width: int = WIDTH, height: int = HEIGHT) -> dict:
    import rclpy
    from sensor_msgs.msg import Image

    rclpy.init()
    node = rclpy.create_node("dds_profile_test_subscriber")
    own = set(_mapped_segments())  # this participant's own segment
    base = _pattern_base(width * height * 3)
    got: dict[int, bool] = {}
    last = [time.monotonic()]

    def on_image(msg) -> None:
        data = np.frombuffer(msg.data, np.uint8)
        index = msg.header.stamp.sec
        intact = (msg.width, msg.height, data.size) == (width, height, width * height * 3) and \
            np.array_equal(data, _frame(base, index))
        got[index] = got.get(index, True) and intact
        last[0] = time.monotonic()

    node.create_subscription(Image, TOPIC, on_image, _qos())
    print("ready", flush=True)
    deadline = time.monotonic() + timeout
    segments: dict[str, int] = {}
    while time.monotonic() < deadline and len(got) < frames:
        rclpy.spin_once(node, timeout_sec=0.1)
        segments.update(_mapped_segments())
        if got and time.monotonic() - last[0] > quiet_after:
            break
    remote = sorted(size for name, size in segments.items() if name not in own)
    return {"received": len(got), "intact": sum(got.values()), "publisher_segments": remote}


def _worker(argv: list[str]) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("role", choices=["pub", "sub"])
    p.add_argument("--frames", type=int, default=30)
    p.add_argument("--rate", type=float, default=10.0)
    p.add_argument("--timeout", type=float, default=15.0)
    p.add_argument("--size", type=int, nargs=2, default=[WIDTH, HEIGHT], metavar=("W", "H"))
    args = p.parse_args(argv)
    if args.role == "pub":
        result = _publish(args.frames, args.rate, args.timeout, *args.size)
    else:
        result = _subscribe(args.frames, args.timeout, 2.0, *args.size)
    print("RESULT " + json.dumps(result), flush=True)  # before shutting down: the test needs no more
    import rclpy

    rclpy.shutdown()
    return 0


def _env(profile: bool) -> dict[str, str]:
    from ganav_ros.dds import pinned_environment, profile_environment

    add, _ = pinned_environment(os.environ, DOMAIN, default_profile=False)
    env = profile_environment({**os.environ, **add}, with_profile=profile)
    # Fast DDS whatever the run's RMW: the profile under test is its.
    env.update(RMW_IMPLEMENTATION="rmw_fastrtps_cpp", PYTHONUNBUFFERED="1")
    env.pop("RMW_FASTRTPS_PUBLICATION_MODE", None)
    return env


def _check_console(out: str) -> None:
    """Fast DDS reports a profile it cannot use ("[XMLPARSER Error] ...") on the console and goes on
    with its defaults, so any error line fails the test."""
    plain = re.sub(r"\x1b\[[0-9;]*m", "", out)  # Fast DDS colours its console log
    errors = [line.strip() for line in plain.splitlines() if " Error]" in line]
    assert not errors, "Fast DDS complained: " + " | ".join(errors[:3])


def _result(proc: subprocess.Popen, before: str = "") -> dict:
    """The worker's RESULT line (its shutdown afterwards is not waited for long)."""
    out = before
    watchdog = threading.Timer(60.0, proc.kill)  # a worker stuck in DDS must not hang the test run
    watchdog.start()
    try:
        for line in proc.stdout:
            out += line
            if line.startswith("RESULT "):
                break
    finally:
        watchdog.cancel()
    _check_console(out)
    try:
        proc.wait(timeout=5)
    except subprocess.TimeoutExpired:
        proc.kill()
    for line in out.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[len("RESULT "):])
    raise AssertionError(f"no result (exit {proc.poll()}): {out[-2000:]}")


def run_pair(publisher_profile: bool, subscriber_profile: bool, frames: int = 30, rate_hz: float = 10.0,
             size: tuple[int, int] = (WIDTH, HEIGHT)) -> tuple:
    """Subscriber first (it waits), then the publisher: both results. `size`: rgb8 frames (W, H)."""
    me = [sys.executable, str(Path(__file__).resolve())]
    wh = ["--size", str(size[0]), str(size[1])]
    sub = subprocess.Popen(me + ["sub", "--frames", str(frames), "--timeout", "25", *wh], env=_env(subscriber_profile),
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        started = ""
        while not started.endswith("ready\n"):
            line = sub.stdout.readline()
            if not line:
                _check_console(started)
                raise AssertionError(f"subscriber exited: {started[-2000:]}")
            started += line
        _check_console(started)
        pub = subprocess.Popen(me + ["pub", "--frames", str(frames), "--rate", str(rate_hz), "--timeout", "10", *wh],
                               env=_env(publisher_profile), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               text=True)
        try:
            sent = _result(pub)
        finally:
            if pub.poll() is None:
                pub.kill()
        return sent, _result(sub, started)
    finally:
        if sub.poll() is None:
            sub.kill()


def test_1280x720_rgb8_frames_arrive_intact_over_shared_memory_with_the_profile():
    sent, got = run_pair(publisher_profile=True, subscriber_profile=True, frames=30, rate_hz=10.0)
    assert sent["matched"] and sent["sent"] == 30
    assert got["intact"] == got["received"], got  # no torn or mixed-up frame
    assert got["received"] >= 27, got  # at least 90 % of them
    # The publisher's 32 MiB segment, mapped here: the frames came over shared memory, in one segment.
    assert max(got["publisher_segments"], default=0) >= 2 * FRAME_BYTES, got


def test_a_publisher_without_the_profile_still_reaches_a_subscriber_with_it():
    """A driver without the profile (Fast DDS's defaults) and a node with it find each other and
    exchange frames that the default 512 kB segment holds (320 x 240 rgb8, 230 kB)."""
    sent, got = run_pair(publisher_profile=False, subscriber_profile=True, frames=20, rate_hz=10.0, size=(320, 240))
    assert sent["matched"], "discovery between the two configurations failed"
    assert got["received"] >= 10 and got["intact"] == got["received"], got


def test_large_frames_from_a_publisher_without_the_profile_come_intact_or_not_at_all():
    """1280 x 720 rgb8 frames (2.76 MB) from a publisher on Fast DDS's defaults: its own 512 kB segment
    carries them (the segment is the sender's), so most are lost, and on some hosts every one (seen on
    a 2-core VM); whatever arrives is whole. docs/robot.md and the profile's comment say so."""
    sent, got = run_pair(publisher_profile=False, subscriber_profile=True, frames=20, rate_hz=10.0)
    assert sent["matched"] and sent["sent"] == 20, sent
    assert got["intact"] == got["received"], got  # no torn frame
    if got["received"]:  # the segment that carried them is Fast DDS's default one, under one frame
        assert got["publisher_segments"] and max(got["publisher_segments"]) < FRAME_BYTES, got


if __name__ == "__main__":
    sys.exit(_worker(sys.argv[1:]))
