"""`ganav bench costmap` prints and writes the figures it promises (speed itself is never asserted)."""
import json

from ganav_core.cli import main


def test_bench_costmap_writes_its_figures(tmp_path, capsys):
    out = tmp_path / "costmap.json"
    assert main(["bench", "costmap", "--updates", "3", "--points", "2000", "--size", "5", "--width", "160",
                 "--height", "120", "--json", str(out)]) == 0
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


def test_bench_costmap_refuses_bad_counts(capsys):
    assert main(["bench", "costmap", "--updates", "0"]) == 2
    assert "--points and --updates must be positive" in capsys.readouterr().err
