"""segmentation_node over real DDS (localhost only): replay, overload, robustness, bad parameters."""
import re
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

pytest.importorskip("rclpy")

from ros_helpers import Peer, lines_until, node_process, pin_domain, unique_domain, wait_for, wait_for_line

from ganav_core.bags.io import read_messages
from ganav_core.checkpoint import save_checkpoint
from ganav_core.groups.grouping import load_grouping
from ganav_core.inference import Segmenter
from ganav_core.model import build_model
from ganav_ros.conversions import compressed_to_rgb, image_to_mask

SAMPLE_BAG = Path(__file__).resolve().parents[1] / "bags" / "sample_trail"


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    """Random weights: these tests check plumbing, not accuracy (test_segmentation_accuracy does that)."""
    path = tmp_path_factory.mktemp("ck") / "r32.pt"
    save_checkpoint(path, build_model(variant="ganav-r32", aux_heads=False),
                    {"grouping": load_grouping("rugd_6").to_metadata(), "input_size": [120, 160],
                     "variant": "ganav-r32"})
    return path


def test_replayed_bag_gives_one_mask_per_frame_equal_to_the_segmenter(checkpoint, tmp_path, monkeypatch):
    domain = unique_domain()
    pin_domain(monkeypatch, domain)
    from ganav_ros.replay import replay

    params = {"checkpoint": str(checkpoint), "compressed": True, "backend": "onnxruntime", "threads": 1,
              "input_size": [120, 160]}
    params_file = Path(__file__).resolve().parents[1] / "params" / "segmentation.yaml"
    with node_process("ganav_ros.segmentation_node", params, domain,
                      ["--ros-args", "--params-file", str(params_file)]) as proc:
        wait_for_line(proc, "segmenting")
        report = replay(SAMPLE_BAG, rate=1.0, record=tmp_path / "rec", record_topics=["/ganav/groups"],
                        progress=False, settle=1.5)
    frames = {m.header.stamp.sec * 10**9 + m.header.stamp.nanosec: m
              for _, _, _, m in read_messages(SAMPLE_BAG, ["/camera/image_raw/compressed"])}
    masks = {m.header.stamp.sec * 10**9 + m.header.stamp.nanosec: m
             for _, _, _, m in read_messages(tmp_path / "rec", ["/ganav/groups"])}
    assert report.published["/camera/image_raw/compressed"] == len(frames) == 30
    assert sorted(masks) == sorted(frames)  # one mask per frame, with the frame's stamp
    segmenter = Segmenter(checkpoint, backend="onnxruntime", threads=1)
    for stamp, frame in frames.items():
        rgb = compressed_to_rgb(frame)
        mask = image_to_mask(masks[stamp])
        assert mask.shape == rgb.shape[:2]
        assert np.array_equal(mask, segmenter(rgb))


def _image(array, stamp_ns, encoding="rgb8"):
    from sensor_msgs.msg import Image

    msg = Image()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 10**9)
    msg.header.frame_id = "camera_optical"
    msg.height, msg.width = array.shape[:2]
    msg.encoding = encoding
    msg.step = array.strides[0]
    msg.data = array.tobytes()
    return msg


class _Listener:
    def __init__(self, peer):
        from diagnostic_msgs.msg import DiagnosticArray
        from sensor_msgs.msg import Image

        self.masks, self.diagnostics = [], []
        peer.node.create_subscription(Image, "/ganav/groups", self._mask, 50)
        peer.node.create_subscription(DiagnosticArray, "/diagnostics", self.diagnostics.append, 50)

    def _mask(self, msg):
        self.masks.append((msg, time.monotonic()))

    def last_values(self):
        from ganav_ros.diagnostics import diagnostics_values

        segs = [d for d in self.diagnostics if d.status and d.status[0].name == "ganav/segmentation_node"]
        return diagnostics_values(segs[-1]) if segs else {}


def test_overload_keeps_the_newest_frame_and_counts_drops(checkpoint):
    domain = unique_domain()
    rng = np.random.default_rng(0)
    # Under one DDS fragment (64 KB): a burst of fragmented frames can stall Fast DDS's reassembly on a
    # loaded 2-core host for many seconds, which would test the transport rather than the node.
    frame = rng.integers(0, 256, (120, 160, 3), dtype=np.uint8)
    # The network runs at 480 x 640 (frames are resized up): about 4x the work of 240 x 320, which a
    # fast machine segments at more than 30 frames/s on one thread; the burst must overload the node.
    params = {"checkpoint": str(checkpoint), "backend": "torch", "threads": 1, "input_size": [480, 640],
              "diagnostics_rate": 5.0}
    with node_process("ganav_ros.segmentation_node", params, domain) as proc, Peer(domain) as peer:
        wait_for_line(proc, "segmenting")
        from sensor_msgs.msg import Image

        listener = _Listener(peer)
        # A camera driver's sensor-data QoS: best effort, so no writer ever waits on this reader.
        from rclpy.qos import qos_profile_sensor_data

        pub = peer.node.create_publisher(Image, "/camera/image_raw", qos_profile_sensor_data)
        stamp = lambda: peer.node.get_clock().now().nanoseconds  # noqa: E731
        assert wait_for(lambda: pub.get_subscription_count() > 0, 10)
        # Warm up until frames arrive (DDS may lose the first ones while discovery settles), then count
        # everything from a quiet baseline.
        while not wait_for(lambda: int(listener.last_values().get("processed", 0)) > 0, 1.0):
            pub.publish(_image(frame, stamp()))
        time.sleep(1.0)
        base = listener.last_values()
        masks_before = len(listener.masks)
        sent = 0
        start = time.monotonic()
        while time.monotonic() - start < 4.0:  # 30 Hz
            pub.publish(_image(frame, stamp()))
            sent += 1
            time.sleep(max(0.0, start + sent / 30.0 - time.monotonic()))
        delta = lambda key: int(listener.last_values().get(key, 0)) - int(base.get(key, 0))  # noqa: E731
        # Slow frames after the burst reveal losses at its very end (a lost frame shows as a sequence gap
        # only once a later one arrives; under load even one of these may be lost).
        ok = False
        for _ in range(10):
            time.sleep(0.5)
            pub.publish(_image(frame, stamp()))
            sent += 1
            if wait_for(lambda sent=sent: delta("received") + delta("lost") == sent, 1.5):
                ok = wait_for(lambda: delta("processed") == len(listener.masks) - masks_before, 5)
                break
        time.sleep(0.5)
        values = listener.last_values()
        assert ok, (sent, base, values)
    received, processed, dropped, lost = (delta(k) for k in ("received", "processed", "dropped", "lost"))
    assert processed < sent - 10  # the node cannot keep up with 30 Hz here...
    # ...and every frame it did not segment is counted: replaced while waiting, or lost before arrival.
    assert received == processed + dropped and received + lost == sent
    inference = float(values["inference.median_ms"])
    assert float(values["end_to_end.median_ms"]) < 2.5 * inference + 20.0  # no queue builds up


def test_bad_frames_are_counted_and_valid_ones_still_segmented(checkpoint):
    domain = unique_domain()
    params = {"checkpoint": str(checkpoint), "backend": "torch", "threads": 1, "diagnostics_rate": 5.0}
    good = np.random.default_rng(1).integers(0, 256, (60, 80, 3), dtype=np.uint8)
    padded = np.zeros((60, 80 * 3 + 16), np.uint8)
    padded[:, :240] = good.reshape(60, 240)
    with node_process("ganav_ros.segmentation_node", params, domain) as proc, Peer(domain) as peer:
        wait_for_line(proc, "segmenting")
        from sensor_msgs.msg import Image

        listener = _Listener(peer)
        pub = peer.node.create_publisher(Image, "/camera/image_raw", 10)
        assert wait_for(lambda: pub.get_subscription_count() > 0, 10)
        now = lambda: peer.node.get_clock().now().nanoseconds  # noqa: E731
        wrong_encoding = _image(good, now(), "32FC1")  # a depth image: not a camera frame
        zero = _image(good, now())
        zero.height = 0
        short_step = _image(good, now())
        short_step.step = 100
        truncated = _image(good, now())
        truncated.data = truncated.data[:1000]
        row_padded = _image(good, now())
        row_padded.step, row_padded.data = padded.shape[1], padded.tobytes()
        # Warm up until a mask comes back (DDS may lose the first frames while discovery settles).
        while not wait_for(lambda: len(listener.masks) > 0, 1.0):
            pub.publish(_image(good, now()))
        time.sleep(0.5)
        listener.masks.clear()
        stream = [_image(good, now()), wrong_encoding, zero, row_padded, short_step, truncated,
                  _image(cv2.cvtColor(good, cv2.COLOR_RGB2BGR), now(), "bgr8")]
        for msg in stream:
            pub.publish(msg)
            time.sleep(0.4)  # slower than the node: no frame is dropped for load
        assert wait_for(lambda: int(listener.last_values().get("bad_messages", -1)) == 4, 5)
        assert wait_for(lambda: len(listener.masks) == 3, 10)  # the last one may still be in flight
        assert proc.poll() is None  # still running
        values = listener.last_values()
    assert len(listener.masks) == 3 and int(values["dropped"]) == 0
    assert {k: int(v) for k, v in values.items() if k.startswith("bad.")} == {
        "bad.encoding": 1, "bad.size": 1, "bad.step": 1, "bad.truncated": 1}
    masks = [image_to_mask(m) for m, _ in listener.masks]
    assert np.array_equal(masks[0], masks[1]) and np.array_equal(masks[0], masks[2])  # padding, bgr8 honoured


def test_bad_parameters_stop_the_node_with_one_line():
    domain = unique_domain()
    with node_process("ganav_ros.segmentation_node", {"backend": "tensorrt"}, domain) as proc:
        out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 2
    assert out.strip().splitlines()[-1] == ("segmentation_node: error: segmentation_node.backend: 'tensorrt' is not "
                                            "allowed; use one of 'torch', 'onnxruntime'")



def test_an_unknown_parameter_is_warned_about_with_the_closest_name_and_ignored(checkpoint):
    """A shared bringup file's `/**:` keys or a typo: ROS nodes warn and go on, and so does this one."""
    with node_process("ganav_ros.segmentation_node", {"treads": 1, "checkpoint": str(checkpoint),
                                                      "robot": "husky"}, unique_domain()) as proc:
        lines = lines_until(proc, "ready:", timeout=90)
        time.sleep(0.5)
        assert proc.poll() is None  # still running
    text = "".join(lines)
    assert "unknown parameter 'treads' ignored; did you mean 'threads'?" in text
    assert "unknown parameter 'robot' ignored" in text
    assert "segmenting /camera/image_raw" in lines[-1]


def test_the_parameter_file_loads_and_matches_the_defaults():
    from ganav_ros.segmentation_node import SegmentationNodeConfig

    path = Path(__file__).resolve().parents[1] / "params" / "segmentation.yaml"
    import yaml

    doc = yaml.safe_load(path.read_text())["/**/segmentation_node"]["ros__parameters"]
    doc = {k: (None if v in ("", []) else v) for k, v in doc.items()}  # ROS has no null: "" / [] mean default
    from ganav_core.config import load_config

    cfg = load_config(SegmentationNodeConfig, doc, where="segmentation_node")
    assert cfg.backend == "onnxruntime" and cfg.input_size is None  # the checkpoint's
    commented = set(re.findall(r"^    # (\w+):", path.read_text(), re.M))  # shown, left at their default
    assert set(doc) | commented == set(SegmentationNodeConfig.__dataclass_fields__)
    assert "input_size" in commented


# The shipped checkpoint scores 75.3 on the sample bag (trail, JPEG frames) at its 480 x 640 input, 74.5
# on the worst 24 of the 30 frames; 62.0 at 240 x 320 (docs/segmentation.md), which this floor would catch.
ACCURACY_FLOOR_MIOU = 68.0


def test_shipped_checkpoint_on_the_sample_bag_clears_the_accuracy_floor(tmp_path, monkeypatch):
    import torch

    from ganav_core.checkpoint import load_checkpoint
    from ganav_core.groups import Grouping
    from ganav_core.inference import SHIPPED_CHECKPOINT
    from ganav_core.metrics import SegmentationMetric

    domain = unique_domain()
    pin_domain(monkeypatch, domain)
    from ganav_ros.replay import replay

    with node_process("ganav_ros.segmentation_node", {"compressed": True, "threads": 2}, domain) as proc:
        wait_for_line(proc, "segmenting")
        # A fifth of real time (2 Hz frames): the default 480 x 640 input takes ~150 ms a frame on two
        # cores, and this test grades accuracy, not keeping up (the node's dropping has its own test).
        replay(SAMPLE_BAG, rate=0.2, topics=["/camera/image_raw/compressed"], record=tmp_path / "rec",
               record_topics=["/ganav/groups"], progress=False, settle=1.5)
    # The bag's /ganav/groups_gt is rugd_6; the checkpoint's own grouping groups the class truth.
    grouping = Grouping.from_metadata(load_checkpoint(SHIPPED_CHECKPOINT).meta["grouping"])
    truth = {m.header.stamp.sec * 10**9 + m.header.stamp.nanosec: grouping.apply(image_to_mask(m))
             for _, _, _, m in read_messages(SAMPLE_BAG, ["/ganav/classes_gt"])}
    metric = SegmentationMetric(6)
    masks = list(read_messages(tmp_path / "rec", ["/ganav/groups"]))
    # One mask per frame is the replay test's; here a loaded machine may drop a frame (newest wins).
    assert len(masks) >= 0.8 * len(truth)
    for _, _, _, msg in masks:
        stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        metric.update(torch.from_numpy(image_to_mask(msg)), torch.from_numpy(truth[stamp]))
    miou = metric.compute().miou
    print(f"sample bag mIoU {miou:.2f} over {len(masks)} masks")
    assert miou >= ACCURACY_FLOOR_MIOU
