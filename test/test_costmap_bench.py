"""`ganav bench costmap` prints and writes the figures it promises (speed itself is never asserted)."""
import json
from pathlib import Path

import pytest

import ganav_core
from ganav_core.cli import main


def test_bench_costmap_writes_its_figures(tmp_path, capsys):
    out = tmp_path / "costmap.json"
    assert main(["bench", "costmap", "--updates", "3", "--points", "2000", "--size", "5", "--width", "160",
                 "--height", "120", "--segmenter", "none", "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "160x120 mask + 2000 points into 50x50 cells" in printed and "total (cpu)" in printed
    figures = json.loads(out.read_text())
    assert (figures["rows"], figures["cols"], figures["points"]) == (50, 50, 2000)
    parts = sum(figures[k]["median_ms"] for k in ("scan", "mask", "grid"))
    assert 0 < figures["total"]["median_ms"] <= parts * 1.5 + 1.0
    # The mask update through a lens, measured beside the one without, and their ratio.
    assert "mask (lens)" in printed and "plumb_bob lens (k1 = -0.3)" in printed
    assert figures["lens"] == {"distortion_model": "plumb_bob", "distortion": [-0.3, 0.0, 0.0, 0.0, 0.0]}
    assert figures["mask_lens"]["median_ms"] > 0
    assert figures["lens_ratio"] == figures["mask_lens"]["median_ms"] / figures["mask"]["median_ms"]


def test_bench_costmap_times_the_segmenter_and_a_baseline_checkout_beside_the_update(tmp_path, capsys):
    out = tmp_path / "costmap.json"
    repo = Path(ganav_core.__file__).resolve().parents[1]  # this checkout, imported a second time as the baseline
    assert main(["bench", "costmap", "--updates", "3", "--points", "2000", "--size", "5", "--width", "160",
                 "--height", "120", "--segmenter", "torch", "--segmenter-size", "64", "96", "--segmenter-threads", "1",
                 "--baseline", str(repo), "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    figures = json.loads(out.read_text())
    assert figures["segmenter_spec"] == {"variant": "ganav-r16", "backend": "torch", "input_size": [64, 96],
                                         "threads": 1}
    assert figures["segmenter_ratio"] == pytest.approx(figures["total"]["median_ms"]
                                                       / figures["segmenter"]["median_ms"])
    assert figures["segmenter_after_update"]["median_ms"] > 0  # the first frame after an update, timed apart
    assert "the update takes" in printed and "target <= 0.5x" in printed
    assert figures["baseline"] == str(repo)
    assert figures["speedup"] == pytest.approx(figures["baseline_total"]["median_ms"] / figures["total"]["median_ms"])
    assert {"baseline_scan", "baseline_mask", "baseline_grid"} <= figures.keys()


def test_bench_costmap_refuses_bad_counts(capsys):
    assert main(["bench", "costmap", "--updates", "0"]) == 2
    assert "--points and --updates must be positive" in capsys.readouterr().err
    assert main(["bench", "costmap", "--segmenter-size", "0", "320"]) == 2
    assert "--segmenter-size and --segmenter-threads must be positive" in capsys.readouterr().err
