"""Small NCHW building blocks shared by the heads."""
from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


class ConvBNReLU(nn.Sequential):
    """conv (no bias: BN follows) -> BatchNorm -> ReLU, as mmseg's ConvModule."""

    def __init__(self, in_ch: int, out_ch: int, kernel: int = 1) -> None:
        super().__init__(
            nn.Conv2d(in_ch, out_ch, kernel, padding=kernel // 2, bias=False),
            nn.BatchNorm2d(out_ch),
            nn.ReLU(inplace=True),
        )


def resize(x: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
    """Bilinear resize with align_corners=False (mmseg's and HuggingFace's convention); no-op when equal."""
    if tuple(x.shape[-2:]) == tuple(size):
        return x
    return F.interpolate(x, size=size, mode="bilinear", align_corners=False)


class FCNHead(nn.Module):
    """Auxiliary deep-supervision head (training only): 3x3 conv -> 32, BN, ReLU, dropout, 1x1 classifier."""

    def __init__(self, in_ch: int, num_classes: int, channels: int = 32, dropout: float = 0.1) -> None:
        super().__init__()
        self.conv = ConvBNReLU(in_ch, channels, 3)
        self.dropout = nn.Dropout2d(dropout)
        self.classifier = nn.Conv2d(channels, num_classes, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.classifier(self.dropout(self.conv(x)))
