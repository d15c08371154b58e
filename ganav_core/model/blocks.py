"""Small NCHW building blocks shared by the heads."""
from __future__ import annotations

from contextlib import contextmanager
from functools import lru_cache

import numpy as np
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


_sampling = [True]


@contextmanager
def plain_resizes():
    """Within: `sampled_pointwise_resize` declines, so the network runs as defined (every pixel through
    the per-stage convs, then a resize): what complexity counts and parity checks compare against."""
    _sampling.append(False)
    try:
        yield
    finally:
        _sampling.pop()


@lru_cache(maxsize=64)
def bilinear_taps(in_size: int, out_size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each output index of a bilinear resize along one axis (align_corners=False, as
    `F.interpolate` computes it): the two input indices it reads and the weight of the second."""
    # float32 arithmetic, as torch's kernel does, so the weights match it to the last bit.
    scale = np.float32(in_size / out_size)
    src = np.maximum((np.arange(out_size, dtype=np.float32) + np.float32(0.5)) * scale - np.float32(0.5), 0)
    first = np.minimum(np.floor(src).astype(np.int64), in_size - 1)
    second = np.minimum(first + 1, in_size - 1)
    return first, second, (src - first).astype(np.float32)


@lru_cache(maxsize=64)
def _sampled_taps(in_hw: tuple[int, int], out_hw: tuple[int, int]):
    """Per axis: the input indices the resize reads, and the (out x kept) matrix of its weights over
    them; None when the kept rows times columns are over half the input."""
    per_axis = []
    for n_in, n_out in zip(in_hw, out_hw):
        first, second, weight = bilinear_taps(n_in, n_out)
        kept = np.unique(np.concatenate([first, second]))
        matrix = np.zeros((n_out, len(kept)), np.float32)
        np.add.at(matrix, (np.arange(n_out), np.searchsorted(kept, first)), 1 - weight)
        np.add.at(matrix, (np.arange(n_out), np.searchsorted(kept, second)), weight)
        per_axis.append((kept, matrix))
    if len(per_axis[0][0]) * len(per_axis[1][0]) > 0.5 * in_hw[0] * in_hw[1]:
        return None
    return per_axis


def sampled_pointwise_resize(pointwise: nn.Module, x: torch.Tensor, size: tuple[int, int]) -> torch.Tensor | None:
    """`resize(pointwise(x), size)` for a per-pixel module (1x1 conv, eval-mode BN, ReLU) that runs it
    only on the input rows and columns the bilinear resize reads: a quarter of them when shrinking
    4x. The resize of those is then two small matrix products (rows, then columns; two non-zero
    weights per output, as the resize's), which onnxruntime runs faster than gathers. Equal to the
    plain form up to float rounding; None when that saves less than half the pixels. The indices are
    constants of the input size (numpy, so an ONNX trace keeps them as such)."""
    taps = _sampled_taps(tuple(int(n) for n in x.shape[-2:]), tuple(int(n) for n in size)) if _sampling[-1] else None
    if taps is None:
        return None
    (rows, row_weights), (cols, col_weights) = taps
    out = pointwise(x.index_select(2, torch.from_numpy(rows).to(x.device))
                    .index_select(3, torch.from_numpy(cols).to(x.device)))
    row_weights = torch.from_numpy(row_weights).to(out.device, out.dtype)  # (out_h, kept rows)
    col_weights = torch.from_numpy(col_weights).to(out.device, out.dtype)  # (out_w, kept columns)
    return torch.matmul(torch.matmul(row_weights, out), col_weights.T)


class FCNHead(nn.Module):
    """Auxiliary deep-supervision head (training only): 3x3 conv -> 32, BN, ReLU, dropout, 1x1 classifier."""

    def __init__(self, in_ch: int, num_classes: int, channels: int = 32, dropout: float = 0.1) -> None:
        super().__init__()
        self.conv = ConvBNReLU(in_ch, channels, 3)
        self.dropout = nn.Dropout2d(dropout)
        self.classifier = nn.Conv2d(channels, num_classes, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.classifier(self.dropout(self.conv(x)))
