"""The faster inference graph computes what the plain one does: the sampled per-stage convs, the
head-resolution ONNX graph the Segmenter runs, and the int8 graph's plumbing."""
import json

import cv2
import numpy as np
import onnx
import pytest
import torch
import torch.nn.functional as F

from ganav_core.bench.profile import part_of
from ganav_core.checkpoint import save_checkpoint
from ganav_core.errors import GanavError
from ganav_core.export import export_onnx, onnx_session, run_onnx
from ganav_core.groups.grouping import load_grouping
from ganav_core.inference import Segmenter
from ganav_core.model import build_model, ga_head
from ganav_core.model.blocks import ConvBNReLU, bilinear_taps, plain_resizes, resize, sampled_pointwise_resize
from ganav_core.quantize import calibration_frames, quantize_int8


@pytest.mark.parametrize("n_in,n_out", [(120, 30), (75, 19), (94, 24), (38, 10), (7, 3), (5, 5), (4, 9)])
def test_bilinear_taps_reproduce_torch_interpolate(n_in, n_out):
    # Oracle: F.interpolate of the identity matrix gives each output's weights over the inputs.
    weights = F.interpolate(torch.eye(n_in)[None], size=n_out, mode="linear", align_corners=False)[0].T
    first, second, w = bilinear_taps(n_in, n_out)
    ours = torch.zeros(n_out, n_in)
    ours[torch.arange(n_out), torch.from_numpy(first)] += 1 - torch.from_numpy(w)
    ours[torch.arange(n_out), torch.from_numpy(second)] += torch.from_numpy(w)
    assert torch.allclose(ours, weights, atol=1e-6)


@pytest.mark.parametrize("hw,size", [((120, 160), (30, 40)), ((75, 94), (19, 24)), ((75, 94), (10, 12)),
                                     ((38, 47), (10, 12))])
def test_sampled_stage_conv_equals_conv_then_resize(hw, size):
    torch.manual_seed(0)
    conv = ConvBNReLU(32, 48).eval()
    conv[1].running_mean.normal_()
    conv[1].running_var.uniform_(0.5, 2.0)
    x = torch.randn(2, 32, *hw)
    with torch.no_grad():
        expected = resize(conv(x), size)
        got = sampled_pointwise_resize(conv, x, size)
    assert got.shape == expected.shape
    assert (got - expected).abs().max().item() < 2e-6  # float rounding of the weighted sums


def test_sampling_is_skipped_where_bilinear_reads_most_pixels():
    conv = ConvBNReLU(8, 8).eval()
    assert sampled_pointwise_resize(conv, torch.randn(1, 8, 60, 80), (30, 40)) is None  # 2x: every pixel read
    assert sampled_pointwise_resize(conv, torch.randn(1, 8, 30, 40), (30, 40)) is None


@pytest.mark.parametrize("variant", ["ganav-r16", "ganav-r32", "ganav-linear"])
def test_inference_logits_match_the_unsampled_head(variant):
    torch.manual_seed(1)
    model = build_model(variant=variant).eval()
    for m in model.modules():
        if isinstance(m, torch.nn.BatchNorm2d):  # non-trivial running statistics
            m.running_mean.normal_(0, 0.2)
            m.running_var.uniform_(0.5, 1.5)
    x = torch.randn(1, 3, 150, 190)
    with torch.no_grad():
        fast = model(x)
        with plain_resizes():
            plain = model(x)
    assert (fast - plain).abs().max().item() < 1e-4


def test_training_runs_every_pixel_for_batch_statistics(monkeypatch):
    calls = []
    monkeypatch.setattr(ga_head, "sampled_pointwise_resize", lambda *a: calls.append(1))
    model = build_model(variant="ganav-r16").train()
    model(torch.randn(2, 3, 64, 64))
    assert calls == []
    model.eval()
    with torch.no_grad():
        model(torch.randn(1, 3, 64, 64))
    assert len(calls) == 4  # asked per stage at inference


def test_head_resolution_graph_upsampled_once_matches_the_full_torch_forward(tmp_path):
    torch.manual_seed(2)
    model = build_model(variant="ganav-r16", aux_heads=False).eval()
    h, w = 240, 320
    path = export_onnx(model, tmp_path / "head.onnx", h, w, head_resolution=True)
    x = torch.randn(1, 3, h, w)
    with torch.no_grad():
        expected = model(x)[0].numpy()  # logits resized to the input in torch
    small = run_onnx(onnx_session(path, threads=2), x.numpy())[0]
    assert small.shape == (6, h // 16, w // 16)
    up = cv2.resize(np.ascontiguousarray(small.transpose(1, 2, 0)), (w, h), interpolation=cv2.INTER_LINEAR)
    diff = np.abs(up.transpose(2, 0, 1) - expected).max()
    assert diff < 1e-3, diff
    assert {n.op_type for n in onnx.load(str(path)).graph.node}.isdisjoint({"Einsum"})


def _checkpoint(tmp_path, size=(96, 128)):
    torch.manual_seed(3)
    meta = {"grouping": load_grouping("rugd_6").to_metadata(), "input_size": list(size)}
    return save_checkpoint(tmp_path / "ck.pt", build_model(variant="ganav-r32", aux_heads=False), meta)


def test_torch_and_onnxruntime_segmenters_agree_at_a_camera_size_unlike_the_input(tmp_path):
    ck = _checkpoint(tmp_path)
    frame = np.random.default_rng(0).integers(0, 256, (150, 200, 3), dtype=np.uint8)
    by_torch = Segmenter(ck, backend="torch").logits(frame)
    by_onnx = Segmenter(ck, backend="onnxruntime", threads=2).logits(frame)
    assert by_torch.shape == by_onnx.shape == (150, 200, 6)
    assert np.abs(by_torch - by_onnx).max() < 1e-3


def test_int8_graph_runs_in_the_segmenter_close_to_fp32(tmp_path):
    ck = _checkpoint(tmp_path)
    fp32 = Segmenter(ck, backend="onnxruntime", threads=2)
    rng = np.random.default_rng(4)
    frames = [rng.integers(0, 256, (96, 128, 3), dtype=np.uint8) for _ in range(6)]
    inputs = [fp32.preprocess(f).copy() for f in frames[:4]]
    out = quantize_int8(fp32.onnx_path, tmp_path / "int8.onnx", inputs)
    ops = {n.op_type for n in onnx.load(str(out)).graph.node}
    assert {"QuantizeLinear", "DequantizeLinear"} <= ops
    int8 = Segmenter(ck, backend="onnxruntime", threads=2, onnx_model=out)
    for frame in frames[4:]:  # frames the ranges never saw
        a, b = fp32.network_logits(frame), int8.network_logits(frame)
        # Untrained weights give small logits, so compare patterns, not sizes (the trained checkpoint's
        # accuracy is `ganav bench precision`'s to measure).
        assert np.corrcoef(a.ravel(), b.ravel())[0, 1] > 0.9
        assert not np.array_equal(a, b)  # it is another graph


def test_precision_int8_builds_its_graph_once_from_a_calibration_folder(tmp_path):
    ck = _checkpoint(tmp_path)
    images = tmp_path / "camera"
    (images / "run1").mkdir(parents=True)
    rng = np.random.default_rng(5)
    for i in range(5):
        cv2.imwrite(str(images / "run1" / f"{i}.png"), rng.integers(0, 256, (120, 160, 3), dtype=np.uint8))
    seg = Segmenter(ck, backend="onnxruntime", threads=2, precision="int8", calibration=images)
    assert seg.onnx_path.name.endswith(".onnx") and ".int8-" in seg.onnx_path.name
    assert {"QuantizeLinear"} <= {n.op_type for n in onnx.load(str(seg.onnx_path)).graph.node}
    built = seg.onnx_path.stat().st_mtime_ns
    again = Segmenter(ck, backend="onnxruntime", threads=2, precision="int8", calibration=images)
    assert again.onnx_path == seg.onnx_path and again.onnx_path.stat().st_mtime_ns == built  # reused
    frame = rng.integers(0, 256, (96, 128, 3), dtype=np.uint8)
    fp32 = Segmenter(ck, backend="onnxruntime", threads=2)
    assert np.corrcoef(seg.network_logits(frame).ravel(), fp32.network_logits(frame).ravel())[0, 1] > 0.9
    assert not list(seg.onnx_path.parent.glob("*partial*"))


def test_precision_errors_name_what_is_allowed(tmp_path):
    ck = _checkpoint(tmp_path)
    with pytest.raises(GanavError, match="precision: 'int4' is not allowed; use one of fp32, int8"):
        Segmenter(ck, backend="onnxruntime", precision="int4")
    with pytest.raises(GanavError, match="precision int8 runs on backend onnxruntime"):
        Segmenter(ck, backend="torch", precision="int8")
    with pytest.raises(GanavError, match="calibration folder not found"):
        Segmenter(ck, backend="onnxruntime", precision="int8", calibration=tmp_path / "nowhere")
    (tmp_path / "empty").mkdir()
    with pytest.raises(GanavError, match=r"no \.png/\.jpg/\.jpeg images"):
        Segmenter(ck, backend="onnxruntime", precision="int8", calibration=tmp_path / "empty")


def test_synthetic_calibration_frames_are_rendered_at_the_input_size_and_repeatable():
    first = list(calibration_frames((48, 64), n=2))
    second = list(calibration_frames((48, 64), n=2))
    assert [f.shape for f in first] == [(48, 64, 3)] * 2 and all(f.dtype == np.uint8 for f in first)
    assert all(np.array_equal(a, b) for a, b in zip(first, second))
    assert first[0].std() > 5  # a rendered scene, not a blank frame


def test_an_onnx_model_for_another_input_size_is_refused(tmp_path):
    ck = _checkpoint(tmp_path)
    other = export_onnx(build_model(variant="ganav-r32", aux_heads=False), tmp_path / "other.onnx", 64, 64)
    with pytest.raises(GanavError, match=r"takes input \[1, 3, 64, 64\], not \[1, 3, 96, 128\]"):
        Segmenter(ck, backend="onnxruntime", onnx_model=other)


def test_profile_parts_follow_the_exporters_node_names():
    assert part_of("/backbone/stages.0/blocks.0/mlp/fc1/MatMul/MatMulAddFusion") == "backbone"
    assert part_of("/decode_head/merge/merge.2/Relu_output_0_nchwc") == "head: merge conv"
    assert part_of("/decode_head/attention/MatMul_1/MatmulTransposeFusion/") == "head: attention"
    assert part_of("/decode_head/activation/Relu_output_0_nchwc") == "head: fusion conv"
    assert part_of("ReorderInput_token_406").startswith("other")


def test_bench_precision_scores_every_path_on_the_same_frames(tmp_path):
    from ganav_core.cli import main
    from ganav_core.sim.dataset import write_dataset

    ck = _checkpoint(tmp_path)
    write_dataset(tmp_path / "held_out", n=4, seed=9000, width=128, height=96, frames_per_world=2)
    write_dataset(tmp_path / "calib", n=4, seed=3000, width=128, height=96, frames_per_world=2)
    out = tmp_path / "precision.json"
    # int8 listed first: fp32 is still measured first, the reference of every comparison
    assert main(["bench", "precision", "--root", str(tmp_path / "held_out"), "--calibration", str(tmp_path / "calib"),
                 "--checkpoint", str(ck), "--paths", "int8-conv", "fp32", "--rounds", "1", "--iterations", "1",
                 "--json", str(out)]) == 0
    rows = {r["path"]: r for r in json.loads(out.read_text())["results"]}
    assert list(rows) == ["fp32", "int8-conv"]
    fp32, int8 = rows["fp32"], rows["int8-conv"]
    assert fp32["speedup_over_fp32"] == 1.0 and fp32["miou_change"] == 0.0 and fp32["max_abs_logit_diff"] == 0.0
    assert fp32["mask_agreement_pct"] == 100.0
    assert int8["max_abs_logit_diff"] > 0 and 0 < int8["mask_agreement_pct"] <= 100.0
    assert int8["miou_change"] == pytest.approx(int8["miou"] - fp32["miou"])
