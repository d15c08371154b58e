"""`ganav model-info` and `ganav bench model` print and write the figures they promise."""
import json
import math

from ganav_core.cli import main
from ganav_core.model import build_model
from ganav_core.model.complexity import count_complexity


def test_model_info_json_matches_the_counter(capsys):
    assert main(["model-info", "--variant", "ganav-r32", "segformer-b0", "--size", "96", "128", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["variant"] for r in rows] == ["ganav-r32", "segformer-b0"]
    expected = count_complexity(build_model(variant="ganav-r32"), 96, 128, "ganav-r32").as_dict()
    reference = rows[0].pop("params_reference_widths")
    assert rows[0] == expected
    # The reference code's projection at 1/32 is 256 wide: 192 more channels into the 3x3 merge conv.
    assert reference - expected["params"] == 192 * (384 + 2) + 192 * 384 * 9
    assert "params_reference_widths" not in rows[1]  # SegFormer has no GA head
    assert "paper_gflops" not in rows[0]  # paper figures only beside the paper's input size


def test_model_info_table_shows_the_paper_column_at_the_paper_size(capsys):
    assert main(["model-info", "--variant", "ganav-r32"]) == 0
    out = capsys.readouterr().out
    assert "550 x 688 (H x W)" in out
    line = next(row for row in out.splitlines() if row.startswith("ganav-r32"))
    assert line.split()[-2:] == ["6.21", "4.54"]


def test_bench_model_writes_interleaved_figures_and_ratios(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert main(["bench", "model", "--variant", "ganav-r32", "segformer-b0", "--size", "64", "64",
                 "--rounds", "2", "--iterations", "1", "--threads", "1", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    rows = {(r["variant"], r["backend"]): r for r in data["results"]}
    assert set(rows) == {(v, b) for v in ("ganav-r32", "segformer-b0") for b in ("torch", "onnxruntime")}
    for (_variant, backend), row in rows.items():
        ref = rows[("segformer-b0", backend)]["img_per_s"]
        assert math.isclose(row["ratio_to_segformer_b0"], row["img_per_s"] / ref)
        assert row["min"] <= row["img_per_s"] <= row["max"]
    assert "x segformer-b0" in capsys.readouterr().out
