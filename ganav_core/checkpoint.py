"""Checkpoints: plain tensors plus metadata, saved with torch.save and read with weights_only=True.

Layout: {"format": "ganav-checkpoint", "version": 1, "model": ModelConfig as a dict,
         "state_dict": {name: tensor}, "meta": {...}} where meta carries what later users need (grouping
names and palette, input size, normalisation, training recipe, metrics).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch

from .config import config_to_dict, load_config
from .errors import ConfigError, GanavError
from .model import ModelConfig, Segmentor, build_model

FORMAT = "ganav-checkpoint"
VERSION = 1


@dataclass
class Checkpoint:
    model_config: ModelConfig
    state_dict: dict[str, torch.Tensor]
    meta: dict[str, Any] = field(default_factory=dict)

    def build(self) -> Segmentor:
        """The model with these weights, in eval mode, float32."""
        model = build_model(self.model_config)
        from .model.weights import check_and_load

        check_and_load(model, {k: v.float() if v.is_floating_point() else v for k, v in self.state_dict.items()},
                       "checkpoint")
        return model.eval()


def save_checkpoint(path: str | Path, model: Segmentor, meta: dict[str, Any] | None = None,
                    half: bool = False, include_aux: bool = True) -> Path:
    """Write `model` and `meta`; `half` stores floating tensors as fp16 (halves the file)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {}
    fp16_max = torch.finfo(torch.float16).max
    for name, tensor in model.state_dict().items():
        if not include_aux and name.startswith("aux_heads."):
            continue
        tensor = tensor.detach().cpu()
        if not tensor.is_floating_point() or tensor.numel() == 0:
            state[name] = tensor.clone()
            continue
        if not torch.isfinite(tensor).all():
            raise GanavError(f"{path}: not written: {name} holds non-finite values (the weights diverged)")
        # A tensor beyond fp16's range stays fp32: fp16 would turn it into inf and the model into NaN.
        fits_half = tensor.abs().max().item() <= fp16_max
        state[name] = tensor.half() if half and fits_half else tensor.clone()
    cfg = model.cfg if include_aux else load_config(ModelConfig, {**config_to_dict(model.cfg), "aux_heads": False})
    payload = {"format": FORMAT, "version": VERSION, "model": config_to_dict(cfg), "state_dict": state,
               "meta": meta or {}}
    tmp = path.with_name(path.name + ".partial")
    torch.save(payload, tmp)
    tmp.replace(path)
    return path


def load_checkpoint(path: str | Path) -> Checkpoint:
    """Read a checkpoint; a missing, corrupt or foreign file is one GanavError naming it."""
    path = Path(path)
    if not path.is_file():
        raise GanavError(f"{path}: checkpoint not found")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise GanavError(f"{path}: not a readable checkpoint ({type(exc).__name__}: "
                         f"{str(exc).splitlines()[0][:160]})") from exc
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise GanavError(f"{path}: not a GA-Nav checkpoint (no '{FORMAT}' header)")
    if payload.get("version") != VERSION:
        raise GanavError(f"{path}: checkpoint version {payload.get('version')} is not supported (expected {VERSION})")
    try:
        cfg = load_config(ModelConfig, payload["model"], where="model")
    except ConfigError as exc:
        raise GanavError(f"{path}: bad model configuration: {exc}") from exc
    return Checkpoint(cfg, dict(payload["state_dict"]), dict(payload.get("meta") or {}))
