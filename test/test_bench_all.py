"""`ganav bench all`: the latency arithmetic by hand, stamps patched into CDR, and a tiny full run."""
import json

import numpy as np
import pytest

from ganav_core.bench.latency_figures import loss_figures, merge_phases, phase_figures
from ganav_core.checkpoint import save_checkpoint
from ganav_core.cli import main
from ganav_core.groups.grouping import load_grouping
from ganav_core.model import build_model
from ganav_ros.latency_bench import configuration_env
from ganav_ros.latency_probe import restamp, stamp_of

MS = 1_000_000  # ns


def test_latency_chain_by_hand():
    frames = [0, 100 * MS, 200 * MS]
    groups = [(60 * MS, 0), (270 * MS, 200 * MS), (275 * MS, 200 * MS)]  # frame 100 never answered; a duplicate
    costmaps = [(50 * MS, 0), (80 * MS, 0), (300 * MS, 0)]
    commands = [90 * MS, 150 * MS, 310 * MS, 400 * MS]
    f = phase_figures(frames, groups, costmaps, commands, 0, 200 * MS)
    # frame 0: mask 60 -> costmap 80 -> command 90; frame 200: mask 270 -> costmap 300 -> command 310
    assert f["frames"] == 3 and f["answered"] == 2 and f["unanswered_pct"] == pytest.approx(100 / 3)
    assert f["camera_to_cmd_vel"]["median_ms"] == pytest.approx(100.0)
    assert f["camera_to_groups"]["median_ms"] == pytest.approx(65.0)
    assert f["groups_to_costmap"]["median_ms"] == pytest.approx(25.0)
    assert f["costmap_to_cmd_vel"]["median_ms"] == pytest.approx(10.0)
    late = phase_figures(frames, groups, costmaps[:2], commands, 0, 200 * MS)  # no costmap after frame 200's mask
    assert late["camera_to_cmd_vel"]["median_ms"] == pytest.approx(90.0)
    merged = merge_phases([f, late])
    assert merged["frames"] == 6 and merged["unanswered_pct"] == pytest.approx(100 / 3)
    assert merged["camera_to_cmd_vel"]["median_ms"] == pytest.approx(95.0)


def test_lost_frames_from_the_node_counters_by_hand():
    # 30 frames published in a phase; the node's counters grew by 27 received (so 3 never arrived).
    before = {"received": 100, "processed": 90, "dropped": 10, "lost": 5}
    after = {"received": 127, "processed": 110, "dropped": 17, "lost": 8}
    f = loss_figures(30, before, after)
    assert f["lost"] == 3 and f["lost_pct"] == pytest.approx(10.0)
    assert f["node_counters"] == {"received": 27, "processed": 20, "dropped": 7, "lost": 3}
    phase = {"frames": 30, "answered": 20, "camera_to_cmd_vel": {"median_ms": 100.0, "p95_ms": 150.0},
             **{k: {"median_ms": None, "p95_ms": None}
                for k in ("camera_to_groups", "groups_to_costmap", "costmap_to_cmd_vel")}}
    other = {**phase, "frames": 10, "answered": 10, **loss_figures(10, after, {**after, "received": 137})}
    merged = merge_phases([{**phase, **f}, other])
    assert merged["lost"] == 3 and merged["lost_pct"] == pytest.approx(100 * 3 / 40)
    assert merged["unanswered_pct"] == pytest.approx(25.0) and merged["node_counters"]["received"] == 37


def test_each_configuration_has_the_profile_or_none_at_all():
    from ganav_ros.dds import large_frames_profile

    base = {"FASTRTPS_DEFAULT_PROFILES_FILE": "/elsewhere.xml", "ROS_DOMAIN_ID": "150"}
    assert configuration_env("with", base)["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(large_frames_profile())
    without = configuration_env("without", base)
    assert "FASTRTPS_DEFAULT_PROFILES_FILE" not in without and without["ROS_DOMAIN_ID"] == "150"


def test_report_puts_the_two_profiles_side_by_side():
    from ganav_core.bench.all_report import _stack_section

    def run(profile, lost):
        figures = {"frames": 100, "answered": 90, "unanswered_pct": 10.0, "lost": lost, "lost_pct": float(lost),
                   "camera_to_cmd_vel": {"median_ms": 250.0, "p95_ms": 300.0}}
        return {"robot": "jackal", "encoding": "rgb8", "width": 640, "height": 480, "image_bytes": 921660,
                "profile": profile, "rounds": 2, "phase_s": 8.0, "by_rate": {"10.0": figures},
                "node_params": {"backend": "onnxruntime", "device": "cpu", "threads": 2, "input_size": [240, 320]}}

    text = "\n".join(_stack_section({"stack": {"stacks": [run("with", 0), run("without", 85)]}}))
    assert "| rgb8 640 x 480 (922 kB) | 10 Hz | 0.0 | 10.0 | 250 | 300 | 85.0 | 10.0 | 250 | 300 |" in text, text


def test_report_puts_the_costmap_beside_its_baseline_and_the_segmenter():
    from ganav_core.bench.all_report import _costmap_planner_section

    def ms(median):
        return {"median_ms": median, "p90_ms": median + 1.0}

    costmap = {"width": 640, "height": 480, "points": 30000, "rows": 200, "cols": 200, "projection": "flat",
               "baseline": "/tmp/base", "segmenter": ms(30.0), "segmenter_after_update": ms(40.0),
               "segmenter_ratio": 0.3,
               "segmenter_spec": {"variant": "ganav-r16", "backend": "onnxruntime", "threads": 2,
                                  "input_size": [240, 320]}}
    for key, after, before in (("scan", 8.0, 10.0), ("mask", 1.0, 1.0), ("grid", 0.5, 0.5), ("total", 9.5, 11.5),
                               ("total_cpu", 9.4, 11.4)):
        costmap[key], costmap[f"baseline_{key}"] = ms(after), ms(before)
    text = "\n".join(_costmap_planner_section({"costmap": costmap, "planner": {"error": "skipped"}}))
    assert "| scan | 10.00 | 8.00 | 9.00 | 1.25 |" in text, text
    assert "| total | 11.50 | 9.50 | 10.50 | 1.21 |" in text
    assert "30.0 ms median back to back (and 40.0 ms on a frame right after an update" in text
    assert "an update takes **0.30x** the back-to-back inference" in text


def test_restamped_bytes_deserialise_with_the_new_stamp():
    from ganav_core.bags import messages as m

    store = m.typestore()
    template = bytes(store.serialize_cdr(m.image_msg(np.zeros((4, 6, 3), np.uint8), 0, "camera_optical"), m.IMAGE))
    stamp = 1_700_000_123_456_789_012
    data = restamp(template, stamp)
    assert stamp_of(data) == stamp and len(data) == len(template)
    msg = store.deserialize_cdr(data, m.IMAGE)
    assert m.stamp_ns(msg) == stamp and msg.width == 6 and msg.header.frame_id == "camera_optical"


@pytest.fixture(scope="module")
def tiny_checkpoint(tmp_path_factory):
    import torch

    torch.manual_seed(0)
    meta = {"grouping": load_grouping("rugd_6").to_metadata(), "input_size": [240, 320]}
    return save_checkpoint(tmp_path_factory.mktemp("ck") / "r32.pt", build_model(variant="ganav-r32", aux_heads=False),
                           meta)


def test_quick_report_has_every_part_measured(tmp_path, tiny_checkpoint, capsys):
    out = tmp_path / "report"
    assert main(["bench", "all", "--quick", "--out", str(out), "--checkpoint", str(tiny_checkpoint)]) == 0
    text = (out / "benchmarks.md").read_text()
    doc = json.loads((out / "all.json").read_text())
    assert "not measured" not in text and "failed" not in text, text
    for title in ("## Model", "## Segmenter", "## Stack latency over DDS", "## Costmap and planner",
                  "## Synthetic sensors and bag replay", "## Time per part"):
        assert title in text
    results = doc["results"]
    speed = results["model"]["speed"]
    assert set(speed) == {"300x375", "240x320"}
    segmenter = results["segmentation"]["sizes"]
    assert set(segmenter) == {"480x640", "240x320"}  # the node's default input and the 2-core alternative
    assert all(r["img_per_s"] > 0 for size in segmenter.values() for r in size["results"])
    assert all(r["img_per_s"] > 0 for size in speed.values() for r in size["results"])
    assert all(r["over_base_mib"] > 10 for r in results["memory"]["rows"])  # weights + activations show up
    stack = results["stack"]["stacks"][0]
    for rate in ("10.0", "30.0"):
        r = stack["by_rate"][rate]
        assert r["answered"] >= 1 and 0 < r["camera_to_cmd_vel"]["median_ms"] < 5000
    composed = results["stack_composed"]["runs"]  # three processes against one, each at both rates
    assert [(r["mode"], r["rate_hz"]) for r in composed] == [("separate", 10.0), ("separate", 30.0),
                                                              ("composed", 10.0), ("composed", 30.0)]
    assert all(0 < r["camera_to_cmd_vel"]["median_ms"] < 5000 for r in composed)
    assert all(r["memory_pss_mib"] > 50 for r in composed)  # the node processes' PSS, summed per run
    assert "One process or three" in text and "| composed | 10 Hz |" in text
    replay = results["stack"]["replay"]
    assert replay["messages"] > 0 and replay["recorded"] >= 0.9 * replay["messages"] and replay["x_real_time"] > 0
    assert doc["meta"]["cores"] >= 1 and doc["meta"]["started"]


def test_the_stack_before_and_after_runs_each_checkouts_own_nodes(tmp_path, tiny_checkpoint, monkeypatch):
    import shutil
    from pathlib import Path

    from ganav_core.bench.all import stack_before_after_part
    from ganav_core.bench.all_report import _before_after_stack_lines
    from ganav_core.errors import GanavError

    with pytest.raises(GanavError, match=r"no ganav_ros/segmentation_node\.py"):
        stack_before_after_part(str(tiny_checkpoint), True, tmp_path, str(tmp_path))
    repo = Path(__file__).resolve().parents[1]
    base = tmp_path / "base"  # a copy of this checkout stands in for an earlier commit
    for folder in ("ganav_core", "ganav_ros", "params"):
        shutil.copytree(repo / folder, base / folder, ignore=shutil.ignore_patterns("*.pt", "*.onnx", "__pycache__"))
    node = base / "ganav_ros" / "segmentation_node.py"  # the copy's node says where it runs from
    text = node.read_text()
    assert "snap = self.health.snapshot()" in text
    marked = 'snap = {**self.health.snapshot(), "checkout": "base"}'
    node.write_text(text.replace("snap = self.health.snapshot()", marked))
    (tmp_path / "parts").mkdir()
    monkeypatch.chdir(tmp_path)  # a relative report folder, as `--out out/bench_all` gives
    part = stack_before_after_part(str(tiny_checkpoint), True, Path("parts"), str(base))
    assert [r["which"] for r in part["runs"]] == ["before", "after"]
    before, after = part["runs"]
    assert before["nodes_from"] == str(base.resolve()) and after["nodes_from"] == ""
    assert before["segmentation_node"].get("checkout") == "base"  # the baseline's own node code ran
    assert "checkout" not in after["segmentation_node"]
    assert all(0 < r["camera_to_cmd_vel"]["median_ms"] < 5000 for r in part["runs"])
    text = "\n".join(_before_after_stack_lines(part))
    assert "| 1 | before |" in text and "| 2 | after |" in text


def test_the_latency_budget_splits_the_measured_legs_by_the_nodes_own_timings():
    from ganav_core.bench.latency_figures import latency_budget

    figures = {"camera_to_groups": {"median_ms": 200.0}, "groups_to_costmap": {"median_ms": 30.0},
               "costmap_to_cmd_vel": {"median_ms": 9.0}, "camera_to_cmd_vel": {"median_ms": 240.0}}
    segmentation = {"inference.median_ms": "120", "in_node.median_ms": "190", "wait.median_ms": "50",
                    "decode.median_ms": "15", "publish.median_ms": "0.5"}  # the mask publish, timed in the node
    budget = latency_budget(figures, segmentation, {"mask_update.median_ms": "4", "publish.median_ms": "6"},
                            {"control.median_ms": "2"})
    assert budget["stages_ms"] == {"camera and mask transport": 10.0, "wait for the segmenter": 50.0,
                                   "decode": 15.0, "inference": 120.0, "mask publish": 0.5,
                                   "projection and fusion": 4.0, "costmap publish": 6.0,
                                   "mask and costmap transport": 20.0, "control": 2.0, "command transport": 7.0}
    assert budget["ratio_to_inference"] == 2.0
    missing = latency_budget(figures, {"inference.median_ms": "120"}, {}, {})
    assert missing["stages_ms"]["control"] is None and missing["stages_ms"]["command transport"] is None
    assert missing["stages_ms"]["mask publish"] is None


def test_latency_drift_by_hand():
    from ganav_core.bench.latency_figures import latency_drift

    stamps = np.arange(60) * 1000 * MS  # one frame a second for a minute
    growing = latency_drift(stamps, (200 + 10 * np.arange(60)) * MS)  # a queue: +10 ms per frame
    assert growing["slope_ms_per_s"] == pytest.approx(10.0)
    assert growing["first_third_median_ms"] == pytest.approx(295.0)  # frames 0-19: 200..390
    assert growing["last_third_median_ms"] == pytest.approx(695.0)  # frames 40-59: 600..790
    steady = latency_drift(stamps, np.where(np.arange(60) % 2, 250, 210) * MS)
    assert steady["slope_ms_per_s"] == pytest.approx(0.0, abs=0.05)
    assert latency_drift(stamps[:4], stamps[:4])["slope_ms_per_s"] is None  # too few frames to tell


def test_model_and_segmenter_benchmarks_time_a_baseline_checkout_beside_this_one(tmp_path):
    from pathlib import Path

    import ganav_core

    repo = Path(ganav_core.__file__).resolve().parents[1]  # this checkout, imported a second time as the baseline
    for name, extra in (("model", []), ("segmentation", ["--backend", "onnxruntime", "--frame", "48", "64"])):
        out = tmp_path / f"{name}.json"
        argv = ["bench", name, "--variant", "ganav-r32", "segformer-b0", "--size", "64", "64", "--rounds", "1",
                "--iterations", "1", "--baseline", str(repo), "--json", str(out), *extra]
        assert main(argv) == 0
        rows = json.loads(out.read_text())["results"]
        assert {r["code"] for r in rows} == {"current", "baseline"}
        for r in rows:
            twin = next(b for b in rows if b["code"] == "baseline" and (b["variant"], b["backend"]) ==
                        (r["variant"], r["backend"]))
            assert r["speedup_over_baseline"] == pytest.approx(r["img_per_s"] / twin["img_per_s"])


def test_cpu_after_a_frame_counts_threads_that_busy_wait():
    import threading
    import time

    from ganav_core.bench.segmentation import IDLE_GAP_S, cpu_after_frame

    def spins_after(_frame):  # like a thread pool that spins for the next job: burns CPU after returning
        def spin():
            end = time.perf_counter() + IDLE_GAP_S * 0.8
            while time.perf_counter() < end:
                pass
        threading.Thread(target=spin, daemon=True).start()

    def sleeps_after(_frame):
        return None

    assert cpu_after_frame(sleeps_after, None) < 0.1 * IDLE_GAP_S * 1e3
    assert cpu_after_frame(spins_after, None) > 0.3 * IDLE_GAP_S * 1e3


def test_an_arrival_is_the_readers_receipt_time_where_the_rmw_gives_one():
    import time

    from ganav_ros.latency_probe import arrival_ns

    now = time.time_ns()
    assert arrival_ns({"received_timestamp": now - 5_000_000}) == now - 5_000_000  # before the callback ran
    for info in ({}, {"received_timestamp": 0}, {"received_timestamp": now - 10_000_000_000}, None):
        assert abs(arrival_ns(info) - time.time_ns()) < 50_000_000  # no (or no believable) receipt time: now
