"""Mix Transformer (MiT) encoder of SegFormer, the GA-Nav backbone (Xie et al., SegFormer, NeurIPS 2021).

Token layout (B, N, C) inside the stages, as the original: LayerNorm runs over channels, and the
depthwise 3x3 conv of the Mix-FFN supplies position, so there is no positional embedding and any
input size works. Stage outputs are NCHW at 1/4, 1/8, 1/16, 1/32 of the input.

Parameter names (ours): stages.{i}.patch_embed.{proj,norm}, stages.{i}.blocks.{j}.{norm1,attn.{q,k,v,
sr,sr_norm,proj},norm2,mlp.{fc1,dwconv,fc2}}, stages.{i}.norm. `weights.py` converts the published
namings to these.
"""
from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn


@dataclass(frozen=True)
class MiTSpec:
    embed_dims: tuple[int, int, int, int]
    depths: tuple[int, int, int, int]
    num_heads: tuple[int, int, int, int] = (1, 2, 5, 8)
    sr_ratios: tuple[int, int, int, int] = (8, 4, 2, 1)
    mlp_ratio: int = 4


# The published MiT sizes (SegFormer paper, table 6).
MIT_SPECS: dict[str, MiTSpec] = {
    "mit-b0": MiTSpec((32, 64, 160, 256), (2, 2, 2, 2)),
    "mit-b1": MiTSpec((64, 128, 320, 512), (2, 2, 2, 2)),
    "mit-b2": MiTSpec((64, 128, 320, 512), (3, 4, 6, 3)),
    "mit-b3": MiTSpec((64, 128, 320, 512), (3, 4, 18, 3)),
    "mit-b4": MiTSpec((64, 128, 320, 512), (3, 8, 27, 3)),
    "mit-b5": MiTSpec((64, 128, 320, 512), (3, 6, 40, 3)),
}


class DropPath(nn.Module):
    """Stochastic depth: drop the whole residual branch per sample while training."""

    def __init__(self, p: float) -> None:
        super().__init__()
        self.p = p

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.p == 0.0 or not self.training:
            return x
        keep = 1.0 - self.p
        mask = x.new_empty((x.shape[0],) + (1,) * (x.dim() - 1)).bernoulli_(keep)
        return x * mask / keep


class OverlapPatchEmbed(nn.Module):
    """Strided conv with overlap (7/4/3 for stage 1, 3/2/1 after), then LayerNorm over channels."""

    def __init__(self, in_ch: int, dim: int, kernel: int, stride: int, eps: float) -> None:
        super().__init__()
        self.proj = nn.Conv2d(in_ch, dim, kernel, stride, kernel // 2)
        self.norm = nn.LayerNorm(dim, eps=eps)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, int, int]:
        x = self.proj(x)
        h, w = x.shape[2], x.shape[3]
        return self.norm(x.flatten(2).transpose(1, 2)), h, w


class EfficientSelfAttention(nn.Module):
    """Multi-head self-attention with keys/values spatially reduced by a strided conv (ratio R)."""

    def __init__(self, dim: int, heads: int, sr_ratio: int, eps: float) -> None:
        super().__init__()
        self.heads = heads
        self.q = nn.Linear(dim, dim)
        self.k = nn.Linear(dim, dim)
        self.v = nn.Linear(dim, dim)
        self.proj = nn.Linear(dim, dim)
        self.sr_ratio = sr_ratio
        if sr_ratio > 1:
            self.sr = nn.Conv2d(dim, dim, sr_ratio, sr_ratio)
            self.sr_norm = nn.LayerNorm(dim, eps=eps)

    def forward(self, x: torch.Tensor, h: int, w: int) -> torch.Tensor:
        b, n, c = x.shape
        head_dim = c // self.heads
        q = self.q(x).view(b, n, self.heads, head_dim).transpose(1, 2)
        kv = x
        if self.sr_ratio > 1:
            kv = self.sr(x.transpose(1, 2).reshape(b, c, h, w)).flatten(2).transpose(1, 2)
            kv = self.sr_norm(kv)
        k = self.k(kv).view(b, -1, self.heads, head_dim).transpose(1, 2)
        v = self.v(kv).view(b, -1, self.heads, head_dim).transpose(1, 2)
        out = F.scaled_dot_product_attention(q, k, v)
        return self.proj(out.transpose(1, 2).reshape(b, n, c))


class MixFFN(nn.Module):
    """fc1 -> depthwise 3x3 conv (position) -> GELU -> fc2."""

    def __init__(self, dim: int, hidden: int) -> None:
        super().__init__()
        self.fc1 = nn.Linear(dim, hidden)
        self.dwconv = nn.Conv2d(hidden, hidden, 3, 1, 1, groups=hidden)
        self.act = nn.GELU()
        self.fc2 = nn.Linear(hidden, dim)

    def forward(self, x: torch.Tensor, h: int, w: int) -> torch.Tensor:
        b, _n, _ = x.shape
        x = self.fc1(x)
        c = x.shape[2]
        x = self.dwconv(x.transpose(1, 2).reshape(b, c, h, w)).flatten(2).transpose(1, 2)
        return self.fc2(self.act(x))


class MiTBlock(nn.Module):
    def __init__(self, dim: int, heads: int, sr_ratio: int, mlp_ratio: int, drop_path: float, eps: float):
        super().__init__()
        self.norm1 = nn.LayerNorm(dim, eps=eps)
        self.attn = EfficientSelfAttention(dim, heads, sr_ratio, eps)
        self.norm2 = nn.LayerNorm(dim, eps=eps)
        self.mlp = MixFFN(dim, dim * mlp_ratio)
        self.drop_path = DropPath(drop_path)

    def forward(self, x: torch.Tensor, h: int, w: int) -> torch.Tensor:
        x = x + self.drop_path(self.attn(self.norm1(x), h, w))
        return x + self.drop_path(self.mlp(self.norm2(x), h, w))


class MiTStage(nn.Module):
    def __init__(self, in_ch: int, dim: int, depth: int, heads: int, sr_ratio: int, mlp_ratio: int,
                 first: bool, drop_paths: list[float], eps: float) -> None:
        super().__init__()
        kernel, stride = (7, 4) if first else (3, 2)
        self.patch_embed = OverlapPatchEmbed(in_ch, dim, kernel, stride, eps)
        self.blocks = nn.ModuleList(
            MiTBlock(dim, heads, sr_ratio, mlp_ratio, drop_paths[j], eps) for j in range(depth)
        )
        self.norm = nn.LayerNorm(dim, eps=eps)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        tokens, h, w = self.patch_embed(x)
        for block in self.blocks:
            tokens = block(tokens, h, w)
        tokens = self.norm(tokens)
        return tokens.transpose(1, 2).reshape(x.shape[0], -1, h, w)


class MixTransformer(nn.Module):
    """The MiT encoder; `forward` returns the four NCHW stage outputs (1/4 .. 1/32)."""

    def __init__(self, spec: MiTSpec, in_channels: int = 3, drop_path_rate: float = 0.1,
                 layer_norm_eps: float = 1e-6) -> None:
        super().__init__()
        self.spec = spec
        total = sum(spec.depths)
        # Stochastic depth grows linearly over all blocks, as in the original.
        rates = [drop_path_rate * i / max(total - 1, 1) for i in range(total)]
        stages, start, prev = [], 0, in_channels
        for i in range(4):
            depth = spec.depths[i]
            stages.append(MiTStage(prev, spec.embed_dims[i], depth, spec.num_heads[i], spec.sr_ratios[i],
                                   spec.mlp_ratio, i == 0, rates[start:start + depth], layer_norm_eps))
            start += depth
            prev = spec.embed_dims[i]
        self.stages = nn.ModuleList(stages)
        self.apply(_init_weights)

    @property
    def out_channels(self) -> tuple[int, int, int, int]:
        return self.spec.embed_dims

    def forward(self, x: torch.Tensor) -> list[torch.Tensor]:
        outs = []
        for stage in self.stages:
            x = stage(x)
            outs.append(x)
        return outs


def _init_weights(m: nn.Module) -> None:
    # The original's init: truncated normal 0.02 for Linear, fan-out normal for conv, unit LayerNorm.
    if isinstance(m, nn.Linear):
        nn.init.trunc_normal_(m.weight, std=0.02)
        if m.bias is not None:
            nn.init.zeros_(m.bias)
    elif isinstance(m, nn.LayerNorm):
        nn.init.ones_(m.weight)
        nn.init.zeros_(m.bias)
    elif isinstance(m, nn.Conv2d):
        fan_out = m.kernel_size[0] * m.kernel_size[1] * m.out_channels // m.groups
        nn.init.normal_(m.weight, 0.0, (2.0 / fan_out) ** 0.5)
        if m.bias is not None:
            nn.init.zeros_(m.bias)
