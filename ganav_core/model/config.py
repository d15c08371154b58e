"""The model configuration dataclass and the variant table."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from ..errors import ConfigError

Variant = Literal["ganav-r8", "ganav-r16", "ganav-r32", "ganav-linear", "ganav-single", "segformer-b0"]
VARIANTS: tuple[str, ...] = ("ganav-r8", "ganav-r16", "ganav-r32", "ganav-linear", "ganav-single", "segformer-b0")
Backbone = Literal["mit-b0", "mit-b1", "mit-b2", "mit-b3", "mit-b4", "mit-b5"]

# Variant -> (head kind, bottleneck stage index: 1 = 1/8, 2 = 1/16, 3 = 1/32).
VARIANT_HEADS: dict[str, tuple[str, int]] = {
    "ganav-r8": ("ga", 1),
    "ganav-r16": ("ga", 2),
    "ganav-r32": ("ga", 3),
    "ganav-linear": ("linear", 1),
    # The paper's single-scale row: the last stage (1/32) alone, 1x1 conv + classifier.
    "ganav-single": ("single", 3),
    "segformer-b0": ("segformer", 0),
}


@dataclass(frozen=True)
class ModelConfig:
    """Everything that fixes a network's shape. Defaults are the reference code's GA-Nav."""

    variant: Variant = "ganav-r16"
    num_classes: int = field(default=6, metadata={"min": 2, "max": 254})  # one per terrain group
    backbone: Backbone = "mit-b0"
    head_channels: int = field(default=384, metadata={"min": 8})
    # GA attention heads; None = one per group (the paper).
    attention_heads: int | None = field(default=None, metadata={"min": 1})
    # Width of the attention output's 1x1 projection before the 3x3 merge. 64 for every variant here;
    # None = the bottleneck stage's channel count (64 / 160 / 256 for r8 / r16 / r32), as the
    # reference code does (it adds 0.37 M parameters per step, see docs/model.md).
    attention_out_channels: int | None = field(default=64, metadata={"min": 1})
    # Largest bottleneck grid side the relative position tables cover (r8: 2048 px per side).
    max_tokens_per_axis: int = field(default=256, metadata={"min": 2, "max": 4096})
    # ganav-linear's fusion resolution (1 = 1/8, its default; 2 = 1/16; 3 = 1/32): the paper's
    # spatial-reduction table compares linear fusion and the GA head at each bottleneck.
    fusion_stage: int | None = field(default=None, metadata={"min": 1, "max": 3})
    segformer_channels: int = field(default=256, metadata={"min": 8})
    aux_heads: bool = True
    aux_channels: int = field(default=32, metadata={"min": 1})
    dropout: float = field(default=0.1, metadata={"min": 0.0, "max": 1.0})
    drop_path_rate: float = field(default=0.1, metadata={"min": 0.0, "max": 1.0})
    # The original MiT uses 1e-6; HuggingFace builds its LayerNorms with PyTorch's default 1e-5.
    layer_norm_eps: float = field(default=1e-6, metadata={"min": 0.0, "max": 1e-2})

    def __post_init__(self) -> None:
        if self.variant not in VARIANT_HEADS:
            raise ConfigError(f"model.variant: {self.variant!r} is unknown; use one of {', '.join(VARIANTS)}")
        if self.fusion_stage is not None and self.variant != "ganav-linear":
            raise ConfigError(f"model.fusion_stage: only ganav-linear takes it (variant {self.variant} fixes its "
                              "own bottleneck); remove it or use variant ganav-linear")
        heads = self.attention_heads or self.num_classes
        if VARIANT_HEADS[self.variant][0] == "ga" and heads > self.head_channels:
            raise ConfigError(f"model.head_channels: {self.head_channels} channels cannot hold {heads} attention "
                              "heads (one per group)")

    @property
    def head_kind(self) -> str:
        return VARIANT_HEADS[self.variant][0]

    @property
    def bottleneck_stage(self) -> int:
        return self.fusion_stage or VARIANT_HEADS[self.variant][1]
