"""`ganav eval` and `ganav predict` on a tiny RUGD-layout fixture, and their refusals."""
import json

import cv2
import numpy as np
import pytest
import torch
from fixtures import make_rugd_tree

from ganav_core.checkpoint import save_checkpoint
from ganav_core.cli import main
from ganav_core.data import RugdDataset
from ganav_core.groups.grouping import load_grouping
from ganav_core.inference import Segmenter
from ganav_core.metrics import SegmentationMetric
from ganav_core.model import build_model


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("eval")
    root = make_rugd_tree(tmp / "rugd", frames=3, size=(48, 64))
    torch.manual_seed(0)
    model = build_model(variant="ganav-r32", aux_heads=False).eval()
    meta = {"grouping": load_grouping("rugd_6").to_metadata(), "input_size": [48, 64],
            "normalization": {"mean": [123.675, 116.28, 103.53], "std": [58.395, 57.12, 57.375]}}
    ck = save_checkpoint(tmp / "ck.pt", model, meta)
    return tmp, root, ck, model


def test_eval_scores_what_the_model_predicts(setup, capsys):
    tmp, root, ck, _model = setup
    out = tmp / "eval.json"
    assert main(["eval", "--checkpoint", str(ck), "--dataset", "rugd", "--root", str(root), "--split", "all",
                 "--workers", "0", "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "| ganav-r32 |" in printed and "background" in printed and "mIoU" in printed
    figures = json.loads(out.read_text())
    # Independent path: the Segmenter's masks at the label resolution, scored by the metric.
    seg = Segmenter(ck)
    data = RugdDataset(root, "all", "rugd_6")
    metric = SegmentationMetric(6)
    for i in range(len(data)):
        raw = data.load_raw(i)
        metric.update(torch.from_numpy(seg(raw.image)), torch.from_numpy(raw.label.astype(np.int64)))
    assert figures["images"] == 6
    assert figures["mIoU"] == pytest.approx(metric.compute().miou, abs=1e-3)


def test_eval_rejects_a_checkpoint_from_another_grouping(setup, capsys):
    _tmp, root, ck, _ = setup
    assert main(["eval", "--checkpoint", str(ck), "--dataset", "rugd", "--root", str(root), "--split", "all",
                 "--grouping", "rugd_6_paper"]) == 2
    err = capsys.readouterr().err.strip()
    assert "class 'bush' is obstacle in rugd_6 but forbidden in rugd_6_paper" in err and "\n" not in err
    assert main(["eval", "--checkpoint", str(ck), "--dataset", "rugd", "--root", str(root), "--split", "all",
                 "--grouping", "rugd_4"]) == 2
    assert "checkpoint grouping rugd_6 does not match rugd_4: groups background, smooth" in capsys.readouterr().err


def test_predict_writes_masks_and_overlays(setup, capsys):
    tmp, root, ck, _ = setup
    image = next((root / "RUGD_frames-with-annotations" / "seq-a").glob("*.png"))
    out = tmp / "pred"
    assert main(["predict", "--checkpoint", str(ck), str(image), "--out", str(out)]) == 0
    mask = cv2.imread(str(out / f"{image.stem}_groups.png"), cv2.IMREAD_UNCHANGED)
    rgb = cv2.cvtColor(cv2.imread(str(image)), cv2.COLOR_BGR2RGB)
    assert mask.shape == rgb.shape[:2] and mask.max() < 6
    assert np.array_equal(mask, Segmenter(ck)(rgb))
    assert cv2.imread(str(out / f"{image.stem}_overlay.png")).shape == rgb.shape


def test_segmenter_rejects_bad_images(setup):
    from ganav_core.errors import GanavError

    seg = Segmenter(setup[2])
    with pytest.raises(GanavError, match="expected an H x W x 3 uint8 RGB image"):
        seg(np.zeros((10, 10), np.uint8))
    with pytest.raises(GanavError, match="empty image"):
        seg(np.zeros((0, 10, 3), np.uint8))
    with pytest.raises(GanavError, match="does not match"):
        Segmenter(setup[2], expected_grouping=load_grouping("rugd_6_paper"))
