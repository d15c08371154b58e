"""The group-wise attention (GA) head of GA-Nav (Guan et al., RA-L 2022, and its public reference
code), NCHW throughout.

1. each stage: 1x1 conv C_i -> 384, BN, ReLU, bilinear resize to the bottleneck (1/8, 1/16 or 1/32);
2. concat (4 x 384) -> 1x1 conv -> 384, BN, ReLU: the identity branch x;
3. self-attention over the bottleneck tokens with G heads (one per terrain group), 1x1 q/k/v without
   bias, scale head_dim^-0.5, plus 2-D relative position logits; no output projection;
4. 1x1 conv 384 -> 64, BN, ReLU on the attention output, concat with x (448) -> 3x3 conv -> 384;
5. Dropout2d, 1x1 classifier -> G.

Unlike the reference code, any input size works: the relative position tables cover
`max_tokens_per_axis` tokens per axis and each forward slices the offsets its grid needs.
"""
from __future__ import annotations

import torch
from torch import nn

from ..errors import GanavError
from .blocks import ConvBNReLU, resize, sampled_pointwise_resize


class GroupAttention(nn.Module):
    """Multi-head self-attention, one head per group, with relative position logits per axis.

    logits[g, (y,x), (y',x')] = q.k + q.R_h[y'-y] + q.R_w[x'-x], q already scaled by head_dim^-0.5.
    `forward(x, with_diagonal)` returns the attention output (B, G x head_dim, H, W) and, when asked, the
    per-head diagonal of the pre-softmax logits (B, G, H, W) that the GA loss supervises.
    """

    def __init__(self, channels: int, heads: int, max_tokens_per_axis: int) -> None:
        super().__init__()
        if heads > channels:
            raise GanavError(f"model: {heads} attention heads (groups) need at least as many channels, got {channels}")
        self.heads = heads
        self.head_dim = channels // heads
        # With G not dividing the channels (a 5-group grouping: 384 = 5 x 76 + 4) the heads use G x 76.
        self.inner_channels = heads * self.head_dim
        self.scale = self.head_dim ** -0.5
        self.max_tokens = max_tokens_per_axis
        self.q = nn.Conv2d(channels, self.inner_channels, 1, bias=False)
        self.k = nn.Conv2d(channels, self.inner_channels, 1, bias=False)
        self.v = nn.Conv2d(channels, self.inner_channels, 1, bias=False)
        # One table per axis, offsets -(M-1)..(M-1), shared by the heads.
        self.rel_h = nn.Parameter(torch.randn(2 * max_tokens_per_axis - 1, self.head_dim) * self.scale)
        self.rel_w = nn.Parameter(torch.randn(2 * max_tokens_per_axis - 1, self.head_dim) * self.scale)

    def relative_tables(self, h: int, w: int) -> tuple[torch.Tensor, torch.Tensor]:
        """Embeddings E_h[y, y'] = R_h[y' - y] (h, h, d) and E_w[x, x'] (w, w, d) for this grid."""
        if h > self.max_tokens or w > self.max_tokens:
            raise GanavError(
                f"model: bottleneck grid {h}x{w} exceeds max_tokens_per_axis={self.max_tokens}; "
                "use a smaller input or a model with a larger max_tokens_per_axis"
            )
        centre = self.max_tokens - 1
        ys = torch.arange(h, device=self.rel_h.device)
        xs = torch.arange(w, device=self.rel_w.device)
        e_h = self.rel_h[ys[None, :] - ys[:, None] + centre]
        e_w = self.rel_w[xs[None, :] - xs[:, None] + centre]
        return e_h, e_w

    def forward(self, x: torch.Tensor, with_diagonal: bool = False) -> tuple[torch.Tensor, torch.Tensor | None]:
        b, _, h, w = x.shape
        g, d, n, c = self.heads, self.head_dim, h * w, self.inner_channels
        q = (self.q(x) * self.scale).view(b, g, d, h, w)
        k = self.k(x).view(b, g, d, n)
        v = self.v(x).view(b, g, d, n)
        e_h, e_w = self.relative_tables(h, w)
        # Position logits per query and key row / key column: (B, G, H, W, H) and (B, G, H, W, W), as
        # one batched matmul per query row / column (an einsum exports to ONNX Einsum, 5x slower in ORT).
        pos_h = torch.matmul(q.permute(3, 0, 1, 4, 2).reshape(h, b * g * w, d), e_h.transpose(1, 2))
        pos_h = pos_h.view(h, b, g, w, h).permute(1, 2, 0, 3, 4)
        pos_w = torch.matmul(q.permute(4, 0, 1, 3, 2).reshape(w, b * g * h, d), e_w.transpose(1, 2))
        pos_w = pos_w.view(w, b, g, h, w).permute(1, 2, 3, 0, 4)
        q_tokens = q.reshape(b, g, d, n).transpose(2, 3)  # (B, G, N, d)
        logits = torch.matmul(q_tokens, k).view(b, g, h, w, h, w)
        # In place: the N x N logits dominate memory and time (matmul's backward does not need them).
        logits.add_(pos_h[..., :, None]).add_(pos_w[..., None, :])
        attn = logits.view(b, g, n, n).softmax(dim=-1)
        out = torch.matmul(v, attn.transpose(2, 3)).reshape(b, c, h, w)
        diagonal = None
        if with_diagonal:
            # logits at (n, n): q.k + q.R_h[0] + q.R_w[0]; cheaper than reading the N x N diagonal.
            k_own = k.view(b, g, d, h, w)
            centre = self.max_tokens - 1
            offset0 = (self.rel_h[centre] + self.rel_w[centre]).view(1, 1, d, 1, 1)
            diagonal = (q * (k_own + offset0)).sum(dim=2)
        return out, diagonal


class MultiScaleFusion(nn.Module):
    """Steps 1-2 above, shared by the GA head and `ganav-linear`: each stage 1x1 conv -> `channels`, BN, ReLU,
    bilinear resize to the bottleneck stage's size, concat, 1x1 conv -> `channels`, BN, ReLU.

    A base class rather than a submodule: `stage_convs` and `fuse` stay top-level in each head, so the
    state_dict names (`decode_head.stage_convs.{i}`, `decode_head.fuse`) match the checkpoints.
    """

    def __init__(self, in_channels: tuple[int, ...], bottleneck_stage: int, channels: int) -> None:
        super().__init__()
        self.bottleneck_stage = bottleneck_stage
        self.stage_convs = nn.ModuleList(ConvBNReLU(c, channels, 1) for c in in_channels)
        self.fuse = ConvBNReLU(channels * len(in_channels), channels, 1)

    def fuse_stages(self, features: list[torch.Tensor]) -> torch.Tensor:
        """(B, channels, h, w) at the bottleneck stage's resolution."""
        size = tuple(features[self.bottleneck_stage].shape[-2:])
        resized = []
        for conv, f in zip(self.stage_convs, features):
            # At inference the 1x1 conv, BN and ReLU are per pixel: run them only where the resize reads.
            # (Training needs every pixel: BN's batch statistics.)
            sampled = None if self.training else sampled_pointwise_resize(conv, f, size)
            resized.append(resize(conv(f), size) if sampled is None else sampled)
        return self.fuse(torch.cat(resized, dim=1))


class GAHead(MultiScaleFusion):
    """GA-Nav decode head with the bottleneck at stage `bottleneck_stage` (1: 1/8, 2: 1/16, 3: 1/32)."""

    def __init__(self, in_channels: tuple[int, ...], num_classes: int, bottleneck_stage: int,
                 channels: int = 384, attention_heads: int | None = None, attention_out: int = 64,
                 max_tokens_per_axis: int = 256, dropout: float = 0.1) -> None:
        super().__init__(in_channels, bottleneck_stage, channels)
        self.attention = GroupAttention(channels, attention_heads or num_classes, max_tokens_per_axis)
        self.attention_proj = ConvBNReLU(self.attention.inner_channels, attention_out, 1)
        self.merge = ConvBNReLU(channels + attention_out, channels, 3)
        self.dropout = nn.Dropout2d(dropout)
        self.classifier = nn.Conv2d(channels, num_classes, 1)

    def forward(self, features: list[torch.Tensor], with_diagonal: bool = False):
        x = self.fuse_stages(features)
        attended, diagonal = self.attention(x, with_diagonal)
        x = self.merge(torch.cat([x, self.attention_proj(attended)], dim=1))
        return self.classifier(self.dropout(x)), diagonal


class LinearFusionHead(MultiScaleFusion):
    """`ganav-linear`, the paper's ablation: the GA head's multi-scale concat and 1x1 fusion, no attention."""

    def __init__(self, in_channels: tuple[int, ...], num_classes: int, bottleneck_stage: int = 1,
                 channels: int = 384, dropout: float = 0.1) -> None:
        super().__init__(in_channels, bottleneck_stage, channels)
        self.dropout = nn.Dropout2d(dropout)
        self.classifier = nn.Conv2d(channels, num_classes, 1)

    def forward(self, features: list[torch.Tensor], with_diagonal: bool = False):
        return self.classifier(self.dropout(self.fuse_stages(features))), None


class SingleScaleHead(nn.Module):
    """`ganav-single`, the paper's single-scale row: one stage's features alone (the last, 1/32, by
    default), 1x1 conv -> `channels`, BN, ReLU, then the classifier; no fusion, no attention."""

    def __init__(self, in_channels: tuple[int, ...], num_classes: int, stage: int = 3, channels: int = 384,
                 dropout: float = 0.1) -> None:
        super().__init__()
        self.stage = stage
        self.conv = ConvBNReLU(in_channels[stage], channels, 1)
        self.dropout = nn.Dropout2d(dropout)
        self.classifier = nn.Conv2d(channels, num_classes, 1)

    def forward(self, features: list[torch.Tensor], with_diagonal: bool = False):
        return self.classifier(self.dropout(self.conv(features[self.stage]))), None
