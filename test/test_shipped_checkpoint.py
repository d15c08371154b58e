"""The shipped checkpoint: its metadata, and a floor on a small held-out synthetic set (CI-sized).

The full figure (docs/training.md) comes from `ganav eval` on 200 held-out frames; here 8 frames of worlds the
training never saw (seeds 9100+) must still clear a floor well under it.
"""
import json

import numpy as np
import pytest
import torch

from ganav_core.checkpoint import load_checkpoint
from ganav_core.cli import main
from ganav_core.inference import SHIPPED_CHECKPOINT, Segmenter

# These 8 frames score 74.1 (bumpy ground is rare in them: 26 IoU); the 200-frame figure is 88.6.
FLOOR_MIOU = 60.0


def test_shipped_checkpoint_metadata():
    ck = load_checkpoint(SHIPPED_CHECKPOINT)
    assert ck.model_config.variant == "ganav-r16" and ck.meta["input_size"] == [480, 640]
    # rugd_6 with void ignored (undefined ground) and packed dirt smooth (docs/training.md, the shipped checkpoint)
    assert ck.meta["grouping"]["name"] == "rugd_6_sim_dirt_smooth"
    assert ck.meta["recipe"]["name"] == "synthetic_r16_dirt_smooth_640"  # stage 3 (docs/training.md)
    assert all(v.dtype == torch.float16 for v in ck.state_dict.values() if v.is_floating_point())


@pytest.fixture(scope="module")
def held_out(tmp_path_factory):
    root = tmp_path_factory.mktemp("held_out") / "sim"
    assert main(["sim", "dataset", "--out", str(root), "--n", "8", "--seed", "9100", "--width", "640",
                 "--height", "480"]) == 0
    return root


def test_held_out_floor(held_out, tmp_path, capsys):
    out = tmp_path / "eval.json"
    assert main(["eval", "--dataset", "rugd", "--root", str(held_out), "--split", "all", "--workers", "0",
                 "--json", str(out)]) == 0
    figures = json.loads(out.read_text())
    assert figures["images"] == 8
    assert figures["mIoU"] >= FLOOR_MIOU, figures


def test_torch_and_onnxruntime_agree_on_rendered_frames(held_out):
    from ganav_core.data import RugdDataset

    data = RugdDataset(held_out, "all", "rugd_6")
    torch_seg = Segmenter(backend="torch", threads=2)
    onnx_seg = Segmenter(backend="onnxruntime", threads=2)
    agree = [np.mean(torch_seg(data.load_raw(i).image) == onnx_seg(data.load_raw(i).image)) for i in range(4)]
    assert min(agree) >= 0.999
