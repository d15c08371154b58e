"""Segmentation metrics in the mmseg convention (mmsegmentation's IoU, mIoU, mAcc, aAcc).

Ignore pixels are dropped; intersection, union, prediction and label counts are summed over the
whole dataset before dividing. IoU_g = I/U, Acc_g = I/Label, aAcc = sum I / sum Label. A group
absent from both prediction and label has IoU NaN (Acc is NaN wherever the label lacks the group),
and the means skip NaN. Everything is in percent.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import torch

from .groups.tables import IGNORE_INDEX


@dataclass(frozen=True)
class MetricResult:
    iou: tuple[float, ...]  # per group, percent, NaN when absent from prediction and label
    acc: tuple[float, ...]  # per group, percent, NaN when absent from the label
    miou: float
    macc: float
    aacc: float
    area_intersect: tuple[int, ...]
    area_union: tuple[int, ...]
    area_pred: tuple[int, ...]
    area_label: tuple[int, ...]

    def to_dict(self, group_names: Sequence[str] | None = None) -> dict:
        """JSON-ready (NaN becomes None)."""
        names = list(group_names) if group_names is not None else [str(i) for i in range(len(self.iou))]

        def clean(v: float) -> float | None:
            return None if math.isnan(v) else round(v, 4)

        return {
            "mIoU": clean(self.miou), "mAcc": clean(self.macc), "aAcc": clean(self.aacc),
            "IoU": {n: clean(v) for n, v in zip(names, self.iou)},
            "Acc": {n: clean(v) for n, v in zip(names, self.acc)},
            "pixels": {n: int(v) for n, v in zip(names, self.area_label)},
        }


def _nanmean(values: torch.Tensor) -> float:
    finite = values[~torch.isnan(values)]
    return float(finite.mean()) if finite.numel() else float("nan")


class SegmentationMetric:
    """Accumulates a num_groups x num_groups confusion matrix (label rows, prediction columns).

    Keep it on the predictions' device to avoid a copy per batch; under DDP all-reduce `confusion`.
    """

    def __init__(self, num_groups: int, ignore_index: int = IGNORE_INDEX, device: str | torch.device = "cpu") -> None:
        if num_groups < 1:
            raise ValueError("num_groups must be at least 1")
        self.num_groups = num_groups
        self.ignore_index = ignore_index
        self.confusion = torch.zeros(num_groups, num_groups, dtype=torch.int64, device=device)

    def reset(self) -> None:
        self.confusion.zero_()

    @torch.no_grad()
    def update(self, pred: torch.Tensor, label: torch.Tensor) -> None:
        """`pred` (group ids, or N x G x H x W logits) and `label` of one or more images, same shape."""
        pred, label = torch.as_tensor(pred), torch.as_tensor(label)
        if pred.dim() == label.dim() + 1 and pred.shape[1] == self.num_groups:
            pred = pred.argmax(1)
        if pred.shape != label.shape:
            raise ValueError(f"prediction shape {tuple(pred.shape)} differs from label shape {tuple(label.shape)}")
        keep = label != self.ignore_index
        pred, label = pred[keep].long(), label[keep].long()
        g = self.num_groups
        if label.numel():
            bad = (label < 0) | (label >= g)
            if bad.any():
                raise ValueError(f"label value {int(label[bad][0])} is not a group id 0..{g - 1} "
                                 f"nor {self.ignore_index}")
            bad = (pred < 0) | (pred >= g)
            if bad.any():
                raise ValueError(f"prediction value {int(pred[bad][0])} is not a group id 0..{g - 1}")
        counts = torch.bincount(label * g + pred, minlength=g * g)
        self.confusion += counts.reshape(g, g).to(self.confusion.device, torch.int64)

    def merge(self, other: SegmentationMetric) -> None:
        self.confusion += other.confusion.to(self.confusion.device)

    def compute(self) -> MetricResult:
        conf = self.confusion.double().cpu()
        intersect = conf.diag()
        area_pred = conf.sum(0)
        area_label = conf.sum(1)
        union = area_pred + area_label - intersect
        iou = intersect / union * 100.0  # 0/0 -> NaN: absent from both
        acc = intersect / area_label * 100.0  # NaN where the label lacks the group
        total = float(area_label.sum())
        aacc = float(intersect.sum()) / total * 100.0 if total else float("nan")
        as_ints = lambda t: tuple(int(v) for v in t.tolist())  # noqa: E731
        return MetricResult(
            iou=tuple(iou.tolist()), acc=tuple(acc.tolist()),
            miou=_nanmean(iou), macc=_nanmean(acc), aacc=aacc,
            area_intersect=as_ints(intersect), area_union=as_ints(union),
            area_pred=as_ints(area_pred), area_label=as_ints(area_label),
        )


def _cell(value: float) -> str:
    return "-" if math.isnan(value) else f"{value:.2f}"


def format_table(results: MetricResult | Mapping[str, MetricResult], group_names: Sequence[str],
                 with_acc: bool = False) -> str:
    """A Markdown table like the paper's comparison: one row per model, per-group IoU, then the means.

    `results` is one result or {row label: result}; `with_acc` adds a per-group Acc row under each.
    """
    rows = {"IoU": results} if isinstance(results, MetricResult) else dict(results)
    header = ["", *group_names, "mIoU", "mAcc", "aAcc"]
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(["---"] + ["---:"] * (len(header) - 1)) + "|"]
    for label, res in rows.items():
        if len(res.iou) != len(group_names):
            raise ValueError(f"{label}: {len(res.iou)} groups in the result, {len(group_names)} names")
        cells = [label, *map(_cell, res.iou), _cell(res.miou), _cell(res.macc), _cell(res.aacc)]
        lines.append("| " + " | ".join(cells) + " |")
        if with_acc:
            name = "Acc" if label == "IoU" else f"{label} Acc"
            lines.append("| " + " | ".join([name, *map(_cell, res.acc), "", "", ""]) + " |")
    return "\n".join(lines)
