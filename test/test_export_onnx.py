"""`ganav export` graphs run in onnxruntime and match torch."""
import numpy as np
import pytest
import torch

from ganav_core.checkpoint import load_checkpoint, save_checkpoint
from ganav_core.cli import main
from ganav_core.export import export_onnx, onnx_session, run_onnx
from ganav_core.model import build_model


@pytest.mark.parametrize("variant", ["ganav-r8", "ganav-r16", "ganav-r32"])
def test_onnx_matches_torch(tmp_path, variant):
    torch.manual_seed(0)
    model = build_model(variant=variant).eval()
    h, w = 240, 320
    path = export_onnx(model, tmp_path / f"{variant}.onnx", h, w)
    x = torch.randn(1, 3, h, w)
    with torch.no_grad():
        expected = model(x).numpy()
    got = run_onnx(onnx_session(path, threads=2), x.numpy())
    assert got.shape == expected.shape == (1, 6, h, w)
    assert np.abs(got - expected).max() < 1e-3
    assert (got.argmax(1) == expected.argmax(1)).mean() > 0.999


def test_export_cli_from_a_checkpoint(tmp_path, capsys):
    model = build_model(variant="ganav-r32", aux_heads=False)
    ck = save_checkpoint(tmp_path / "ck.pt", model, {"input_size": [64, 96]}, half=True)
    assert load_checkpoint(ck).state_dict["decode_head.classifier.weight"].dtype == torch.float16
    out = tmp_path / "model.onnx"
    assert main(["export", "--checkpoint", str(ck), "--onnx", str(out)]) == 0
    assert "input 1x3x64x96" in capsys.readouterr().out
    session = onnx_session(out)
    assert session.get_inputs()[0].shape == [1, 3, 64, 96]
    x = np.random.default_rng(0).standard_normal((1, 3, 64, 96)).astype(np.float32)
    with torch.no_grad():
        expected = load_checkpoint(ck).build()(torch.from_numpy(x)).numpy()
    assert np.abs(run_onnx(session, x) - expected).max() < 1e-3



@pytest.mark.parametrize("spin_wait, flag", [(False, "0"), (True, "1")])
def test_segmenter_sessions_sleep_unless_spin_wait(tmp_path, spin_wait, flag):
    # onnxruntime's own default spins; the node's Segmenter must not unless asked to.
    from ganav_core.groups.grouping import load_grouping
    from ganav_core.inference import Segmenter

    ck = save_checkpoint(tmp_path / "ck.pt", build_model(variant="ganav-r32", aux_heads=False),
                         {"grouping": load_grouping("rugd_6").to_metadata(), "input_size": [64, 96]})
    segmenter = Segmenter(ck, "onnxruntime", threads=2, spin_wait=spin_wait)
    options = segmenter._session.get_session_options()
    assert options.get_session_config_entry("session.intra_op.allow_spinning") == flag
    assert options.get_session_config_entry("session.inter_op.allow_spinning") == flag


def test_sessions_made_for_a_baseline_checkout_sleep_too(tmp_path):
    # An earlier checkout's onnx_session sets no spin policy; inside the benchmark's context its
    # sessions sleep like this checkout's, and outside it onnxruntime's own default is untouched.
    import onnxruntime as ort

    from ganav_core.bench.baseline import SPIN_KEYS, sessions_that_sleep

    path = export_onnx(build_model(variant="ganav-r32", aux_heads=False).eval(), tmp_path / "m.onnx", 64, 96)
    with sessions_that_sleep():
        inside = ort.InferenceSession(str(path), ort.SessionOptions(), providers=["CPUExecutionProvider"])
        spinning = ort.SessionOptions()
        spinning.add_session_config_entry(SPIN_KEYS[0], "1")  # a policy set explicitly is kept
        kept = ort.InferenceSession(str(path), spinning, providers=["CPUExecutionProvider"])
    outside = ort.InferenceSession(str(path), ort.SessionOptions(), providers=["CPUExecutionProvider"])
    assert [inside.get_session_options().get_session_config_entry(k) for k in SPIN_KEYS] == ["0", "0"]
    assert kept.get_session_options().get_session_config_entry(SPIN_KEYS[0]) == "1"
    with pytest.raises(RuntimeError):
        outside.get_session_options().get_session_config_entry(SPIN_KEYS[0])
