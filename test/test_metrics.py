"""mmseg-convention metric: hand-worked cases, absent groups, ignore pixels, torchmetrics agreement."""
import math

import pytest
import torch
from torchmetrics.classification import MulticlassAccuracy, MulticlassJaccardIndex

from ganav_core.metrics import SegmentationMetric, format_table

IGN = 255


def test_hand_worked_case_with_absent_group_and_ignore():
    # 3 groups; group 2 appears nowhere (NaN, skipped by the means); two ignore pixels.
    label = torch.tensor([[0, 0, 0, 1], [1, 1, IGN, IGN]])
    pred = torch.tensor([[0, 0, 1, 1], [1, 0, 2, 0]])  # predictions under ignore pixels do not count
    m = SegmentationMetric(3)
    m.update(pred, label)
    r = m.compute()
    # group 0: label 3, pred 3 (pixels 0, 1, 5), I = 2, U = 4; group 1: label 3, pred 3, I = 2, U = 4
    assert r.area_label == (3, 3, 0) and r.area_pred == (3, 3, 0) and r.area_intersect == (2, 2, 0)
    assert r.iou[:2] == pytest.approx((50.0, 50.0)) and math.isnan(r.iou[2])
    assert r.acc[:2] == pytest.approx((200 / 3, 200 / 3)) and math.isnan(r.acc[2])
    assert r.miou == pytest.approx(50.0) and r.macc == pytest.approx(200 / 3)
    assert r.aacc == pytest.approx(400 / 6)


def test_group_only_predicted_counts_as_zero_iou():
    label = torch.tensor([0, 0, 0, 0])
    pred = torch.tensor([0, 0, 1, 1])  # group 1 never in the label: IoU 0 (not NaN), Acc NaN
    m = SegmentationMetric(2)
    m.update(pred, label)
    r = m.compute()
    assert r.iou == pytest.approx((50.0, 0.0))
    assert r.acc[0] == pytest.approx(50.0) and math.isnan(r.acc[1])
    assert r.miou == pytest.approx(25.0) and r.macc == pytest.approx(50.0)


def test_counts_are_summed_over_the_dataset_not_averaged_per_image():
    m = SegmentationMetric(2)
    m.update(torch.tensor([0, 1]), torch.tensor([0, 0]))  # image 1: group 0 I=1 U=2
    m.update(torch.tensor([0] * 8), torch.tensor([0] * 8))  # image 2: group 0 I=8 U=8
    assert m.compute().iou[0] == pytest.approx(900 / 10)  # (1 + 8) / (2 + 8), not mean(50, 100)


def test_logits_and_batches_and_merge():
    torch.manual_seed(0)
    logits = torch.randn(2, 4, 5, 6)
    label = torch.randint(0, 4, (2, 5, 6))
    a, b, c = SegmentationMetric(4), SegmentationMetric(4), SegmentationMetric(4)
    a.update(logits, label)
    b.update(logits[:1].argmax(1), label[:1])
    c.update(logits[1:].argmax(1), label[1:])
    b.merge(c)
    assert torch.equal(a.confusion, b.confusion)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_agrees_with_torchmetrics(seed):
    g = 6
    gen = torch.Generator().manual_seed(seed)
    ours = SegmentationMetric(g)
    jaccard = MulticlassJaccardIndex(num_classes=g, average=None, ignore_index=IGN)
    recall = MulticlassAccuracy(num_classes=g, average=None, ignore_index=IGN)
    overall = MulticlassAccuracy(num_classes=g, average="micro", ignore_index=IGN)
    for _ in range(3):
        label = torch.randint(0, g, (2, 17, 23), generator=gen)
        label[torch.rand(label.shape, generator=gen) < 0.1] = IGN
        pred = torch.where(torch.rand(label.shape, generator=gen) < 0.7, label.clamp(max=g - 1),
                           torch.randint(0, g, label.shape, generator=gen))
        ours.update(pred, label)
        jaccard.update(pred, label)
        recall.update(pred, label)
        overall.update(pred, label)
    r = ours.compute()
    assert torch.allclose(torch.tensor(r.iou, dtype=torch.float64), jaccard.compute().double() * 100, atol=1e-4)
    assert torch.allclose(torch.tensor(r.acc, dtype=torch.float64), recall.compute().double() * 100, atol=1e-4)
    assert r.aacc == pytest.approx(float(overall.compute()) * 100, abs=1e-4)
    assert r.miou == pytest.approx(float(jaccard.compute().mean()) * 100, abs=1e-4)


def test_bad_values_are_rejected():
    m = SegmentationMetric(3)
    with pytest.raises(ValueError, match="label value 7"):
        m.update(torch.tensor([0, 1]), torch.tensor([0, 7]))
    with pytest.raises(ValueError, match="shape"):
        m.update(torch.tensor([0, 1]), torch.tensor([0, 1, 2]))


def test_table_has_a_column_per_group_and_dashes_for_nan():
    m = SegmentationMetric(3)
    m.update(torch.tensor([0, 1, 1, 0]), torch.tensor([0, 1, 0, 0]))
    r = m.compute()
    table = format_table({"ganav-r16": r}, ["smooth", "rough", "water"], with_acc=True)
    lines = table.splitlines()
    assert lines[0] == "|  | smooth | rough | water | mIoU | mAcc | aAcc |"
    assert lines[2] == "| ganav-r16 | 66.67 | 50.00 | - | 58.33 | 83.33 | 75.00 |"
    assert lines[3].startswith("| ganav-r16 Acc | 66.67 | 100.00 | - |")
    d = r.to_dict(["smooth", "rough", "water"])
    assert d["IoU"]["water"] is None and d["mIoU"] == pytest.approx(58.3333, abs=1e-3)


def test_absent_group_matches_torchmetrics_macro_mean():
    # torchmetrics reports 0 per class for an absent class but leaves it out of the macro mean,
    # as mmseg's NaN-skipping mean does.
    gen = torch.Generator().manual_seed(4)
    label = torch.randint(0, 3, (50,), generator=gen)  # group 3 of 4 never appears
    pred = torch.where(torch.rand(50, generator=gen) < 0.6, label, torch.randint(0, 3, (50,), generator=gen))
    m = SegmentationMetric(4)
    m.update(pred, label)
    r = m.compute()
    per_class = MulticlassJaccardIndex(num_classes=4, average=None, ignore_index=IGN)(pred, label)
    macro = MulticlassJaccardIndex(num_classes=4, average="macro", ignore_index=IGN)(pred, label)
    assert math.isnan(r.iou[3]) and float(per_class[3]) == 0.0
    assert r.iou[:3] == pytest.approx((per_class[:3] * 100).tolist(), abs=1e-4)
    assert r.miou == pytest.approx(float(macro) * 100, abs=1e-4)
