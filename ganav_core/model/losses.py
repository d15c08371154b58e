"""Cross-entropy, the GA loss on the attention diagonals, and the combined training loss."""
from __future__ import annotations

from dataclasses import dataclass, field

import torch
import torch.nn.functional as F

from ..groups import IGNORE_INDEX
from .blocks import resize
from .segmentor import TrainOutput


@dataclass(frozen=True)
class LossConfig:
    """The GA-Nav paper's loss weights: main CE 1.0, each FCN aux head 0.4, GA loss 1.0."""

    main_weight: float = field(default=1.0, metadata={"min": 0.0})
    aux_weight: float = field(default=0.4, metadata={"min": 0.0})
    ga_weight: float = field(default=1.0, metadata={"min": 0.0})
    ignore_index: int = IGNORE_INDEX


def segmentation_ce(logits: torch.Tensor, labels: torch.Tensor, ignore_index: int = IGNORE_INDEX) -> torch.Tensor:
    """Cross-entropy over groups at the label resolution; ignore pixels do not count."""
    logits = resize(logits, tuple(labels.shape[-2:]))
    if not (labels != ignore_index).any():
        return logits.sum() * 0.0  # keeps the graph; an all-ignore crop teaches nothing
    return F.cross_entropy(logits, labels, ignore_index=ignore_index)


def ga_loss(diagonal: torch.Tensor, labels: torch.Tensor, ignore_index: int = IGNORE_INDEX) -> torch.Tensor:
    """Group-wise attention loss: head g's diagonal s scores the mask (label == g).

    The reference's two-way softmax over [1 - s, s] is binary cross-entropy with logit 2s - 1. Averaged
    over the valid pixels, summed over groups. Unlike the reference, ignore pixels are skipped instead of
    counting as negatives for every group.
    """
    scores = resize(diagonal, tuple(labels.shape[-2:]))  # (B, G, H, W)
    num_groups = scores.shape[1]
    valid = labels != ignore_index
    if not valid.any():
        return scores.sum() * 0.0
    targets = (labels.unsqueeze(1) == torch.arange(num_groups, device=labels.device).view(1, -1, 1, 1))
    per_pixel = F.binary_cross_entropy_with_logits(2.0 * scores - 1.0, targets.to(scores.dtype), reduction="none")
    weight = valid.unsqueeze(1).to(scores.dtype)
    return ((per_pixel * weight).sum(dim=(0, 2, 3)) / weight.sum()).sum()


def combined_loss(output: TrainOutput, labels: torch.Tensor,
                  cfg: LossConfig = LossConfig()) -> tuple[torch.Tensor, dict[str, float]]:
    """main CE + 0.4 x each aux CE + GA loss (where the head has attention). Returns (total, parts)."""
    parts: dict[str, torch.Tensor] = {"ce": segmentation_ce(output.logits, labels, cfg.ignore_index) * cfg.main_weight}
    for i, aux in enumerate(output.aux_logits):
        parts[f"aux{i}"] = segmentation_ce(aux, labels, cfg.ignore_index) * cfg.aux_weight
    if output.attention_diagonal is not None and cfg.ga_weight > 0:
        parts["ga"] = ga_loss(output.attention_diagonal, labels, cfg.ignore_index) * cfg.ga_weight
    total = sum(parts.values())
    return total, {k: float(v.detach()) for k, v in parts.items()}
