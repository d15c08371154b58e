"""SegFormer's all-MLP decode head (the paper's main peer), as 1x1 convs.

Module names follow HuggingFace's decode head (`linear_projections.{i}.proj`, `linear_fuse`,
`batch_norm`, `classifier`) so its weights load by name; `weights.py` reshapes HF's Linear weights
(out, in) to conv weights (out, in, 1, 1) and maps transformers-4 `linear_c` to `linear_projections`.
"""
from __future__ import annotations

import torch
from torch import nn

from .blocks import resize


class _Projection(nn.Module):
    def __init__(self, in_ch: int, out_ch: int) -> None:
        super().__init__()
        self.proj = nn.Conv2d(in_ch, out_ch, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.proj(x)


class SegFormerHead(nn.Module):
    """Project each stage to D channels, upsample to 1/4, concat (deepest first), fuse, classify."""

    def __init__(self, in_channels: tuple[int, ...], num_classes: int, channels: int = 256,
                 dropout: float = 0.1) -> None:
        super().__init__()
        self.linear_projections = nn.ModuleList(_Projection(c, channels) for c in in_channels)
        self.linear_fuse = nn.Conv2d(channels * len(in_channels), channels, 1, bias=False)
        self.batch_norm = nn.BatchNorm2d(channels)
        self.activation = nn.ReLU(inplace=True)
        self.dropout = nn.Dropout(dropout)
        self.classifier = nn.Conv2d(channels, num_classes, 1)

    def forward(self, features: list[torch.Tensor], with_diagonal: bool = False):
        size = tuple(features[0].shape[-2:])
        projected = [resize(p(f), size) for p, f in zip(self.linear_projections, features)]
        x = self.activation(self.batch_norm(self.linear_fuse(torch.cat(projected[::-1], dim=1))))
        return self.classifier(self.dropout(x)), None
