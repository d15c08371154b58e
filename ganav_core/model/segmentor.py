"""Backbone + decode head + auxiliary heads, and the factory that builds any variant from its config."""
from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from ..errors import GanavError
from .blocks import FCNHead, resize
from .config import ModelConfig
from .ga_head import GAHead, LinearFusionHead, SingleScaleHead
from .mit import MIT_SPECS, MixTransformer
from .segformer_head import SegFormerHead


@dataclass
class TrainOutput:
    """What a model returns in training mode: everything the combined loss needs."""

    logits: torch.Tensor  # (B, G, H, W) at the input resolution
    aux_logits: list[torch.Tensor]  # (B, G, h, w) at their stage's resolution: 1/16 then 1/8
    attention_diagonal: torch.Tensor | None  # (B, G, Hf, Wf) pre-softmax, GA variants only


def check_image_tensor(x: object) -> None:
    """One clear error for inputs the network cannot take."""
    if not isinstance(x, torch.Tensor):
        raise GanavError(f"model input: expected a torch.Tensor, got {type(x).__name__}")
    if not x.is_floating_point():
        raise GanavError(f"model input: expected a floating-point tensor (normalised image), got dtype {x.dtype}")
    if x.dim() != 4:
        raise GanavError(f"model input: expected shape (batch, 3, height, width), got {tuple(x.shape)}")
    if x.shape[1] != 3:
        raise GanavError(f"model input: expected 3 colour channels, got {x.shape[1]} (shape {tuple(x.shape)})")
    if x.shape[0] == 0 or x.shape[2] == 0 or x.shape[3] == 0:
        raise GanavError(f"model input: zero-size tensor {tuple(x.shape)}")


class Segmentor(nn.Module):
    """`eval()`: per-group logits (B, G, H, W) at the input size. `train()`: a TrainOutput."""

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        self.cfg = cfg
        self.backbone = MixTransformer(MIT_SPECS[cfg.backbone], drop_path_rate=cfg.drop_path_rate,
                                       layer_norm_eps=cfg.layer_norm_eps)
        chans = self.backbone.out_channels
        if cfg.head_kind == "ga":
            attention_out = cfg.attention_out_channels or chans[cfg.bottleneck_stage]
            self.decode_head = GAHead(chans, cfg.num_classes, cfg.bottleneck_stage, cfg.head_channels,
                                      cfg.attention_heads, attention_out, cfg.max_tokens_per_axis, cfg.dropout)
        elif cfg.head_kind == "linear":
            self.decode_head = LinearFusionHead(chans, cfg.num_classes, cfg.bottleneck_stage,
                                                cfg.head_channels, cfg.dropout)
        elif cfg.head_kind == "single":
            self.decode_head = SingleScaleHead(chans, cfg.num_classes, cfg.bottleneck_stage, cfg.head_channels,
                                               cfg.dropout)
        else:
            self.decode_head = SegFormerHead(chans, cfg.num_classes, cfg.segformer_channels, cfg.dropout)
        # Deep supervision on the 1/16 and 1/8 stages (training only, weight 0.4 each).
        self.aux_heads = nn.ModuleList(
            [FCNHead(chans[2], cfg.num_classes, cfg.aux_channels, cfg.dropout),
             FCNHead(chans[1], cfg.num_classes, cfg.aux_channels, cfg.dropout)]
            if cfg.aux_heads else []
        )

    def forward(self, x: torch.Tensor):
        check_image_tensor(x)
        features = self.backbone(x)
        logits, diagonal = self.decode_head(features, with_diagonal=self.training)
        logits = resize(logits, tuple(x.shape[-2:]))
        if not self.training:
            return logits
        aux = [head(features[stage]) for head, stage in zip(self.aux_heads, (2, 1))]
        return TrainOutput(logits, aux, diagonal)

    def head_logits(self, x: torch.Tensor) -> torch.Tensor:
        """Inference logits at the decode head's resolution (1/4 for SegFormer, the bottleneck's for
        GA-Nav), before the upsampling `forward` does: whoever needs them at another size (a camera
        frame) resizes once, from here."""
        check_image_tensor(x)
        return self.decode_head(self.backbone(x), with_diagonal=False)[0]

    def inference_parameters(self) -> int:
        """Parameters used at inference (the auxiliary heads excluded)."""
        aux = sum(p.numel() for p in self.aux_heads.parameters())
        return sum(p.numel() for p in self.parameters()) - aux


def build_model(cfg: ModelConfig | None = None, **overrides) -> Segmentor:
    """Build any variant: `build_model(ModelConfig(variant="ganav-r8"))` or `build_model(variant="ganav-r8")`."""
    from dataclasses import replace

    from ..config import load_config

    if cfg is None:
        cfg = load_config(ModelConfig, overrides, where="model")
    elif overrides:
        cfg = replace(cfg, **overrides)
    return Segmentor(cfg)


class HeadLogits(nn.Module):
    """`model.head_logits` as a module's forward, for export."""

    def __init__(self, model: Segmentor) -> None:
        super().__init__()
        self.model = model

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.model.head_logits(x)
