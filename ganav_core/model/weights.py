"""Load pretrained MiT encoder weights (and SegFormer decode heads) from local files in common namings.

Accepted namings, detected from the keys (any `module.`, `model.`, `segformer.`, `backbone.` prefix and
a `state_dict`/`model` wrapper are stripped):
- HuggingFace transformers 4 (`encoder.block.{i}.{j}...`, the names in published checkpoints),
- HuggingFace transformers 5 (`stages.{i}.blocks.{j}...`),
- NVlabs SegFormer (`patch_embed1`, `block1.{j}.attn.kv`, `norm1`; kv is split into k and v),
- mmsegmentation 1.x (`layers.{i}.0.projection`, `layers.{i}.1.{j}.attn.attn.in_proj_weight`, ffn convs),
- this project's own names.
A file whose keys or shapes do not fit is rejected with a GanavError naming the first mismatches.
"""
from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path

import torch
from torch import nn

from ..errors import GanavError

_PREFIXES = ("module.", "model.", "segformer.", "backbone.")
# Keys published files carry that are not encoder weights (ImageNet classifier, num_batches_tracked).
_IGNORED = re.compile(r"^(head\.|decode_head\.|auxiliary_head\.|classifier\.)|num_batches_tracked$")


def read_state_dict(path: str | Path) -> dict[str, torch.Tensor]:
    """Tensors from a .safetensors or torch file (read with weights_only=True), unwrapped."""
    path = Path(path)
    if not path.is_file():
        raise GanavError(f"{path}: weights file not found")
    try:
        if path.suffix == ".safetensors":
            from safetensors.torch import load_file

            data = load_file(str(path))
        else:
            data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # corrupt or foreign file: one line, not a traceback
        first_line = str(exc).splitlines()[0][:160]
        raise GanavError(f"{path}: cannot read weights ({type(exc).__name__}: {first_line})") from exc
    for wrapper in ("state_dict", "model", "module"):
        if isinstance(data, Mapping) and wrapper in data and isinstance(data[wrapper], Mapping):
            data = data[wrapper]
    if not isinstance(data, Mapping) or not all(isinstance(v, torch.Tensor) for v in data.values()):
        raise GanavError(f"{path}: not a state dict of tensors")
    return dict(data)


def _strip_prefixes(sd: Mapping[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    out = {}
    for key, value in sd.items():
        changed = True
        while changed:
            changed = False
            for prefix in _PREFIXES:
                if key.startswith(prefix):
                    key, changed = key[len(prefix):], True
        out[key] = value
    return out


def _convert(sd: Mapping[str, torch.Tensor], stage_rules: list[tuple[str, str]], block_re: str,
             block_modules: Mapping[str, str], stage_offset: int = 0) -> dict[str, torch.Tensor]:
    """Rename keys: `stage_rules` are (regex with the stage number as group 1, our module) pairs for
    per-stage modules; `block_re` matches a block key with groups (stage, block, module path, param)."""
    out = {}
    for key, value in sd.items():
        new = key
        match = re.match(block_re, key)
        if match:
            stage, block, module, param = match.groups()
            new = f"stages.{int(stage) - stage_offset}.blocks.{block}.{block_modules.get(module, module)}.{param}"
        else:
            for pattern, ours in stage_rules:
                match = re.match(pattern, key)
                if match:
                    new = f"stages.{int(match[1]) - stage_offset}.{ours}.{key[match.end():]}"
                    break
        out[new] = value
    return out


def _from_hf4(sd):
    return _convert(sd, [(r"encoder\.patch_embeddings\.(\d+)\.layer_norm\.", "patch_embed.norm"),
                         (r"encoder\.patch_embeddings\.(\d+)\.proj\.", "patch_embed.proj"),
                         (r"encoder\.layer_norm\.(\d+)\.", "norm")],
                    r"encoder\.block\.(\d+)\.(\d+)\.(.+)\.(\w+)$",
                    {"layer_norm_1": "norm1", "layer_norm_2": "norm2", "attention.self.query": "attn.q",
                     "attention.self.key": "attn.k", "attention.self.value": "attn.v",
                     "attention.self.sr": "attn.sr", "attention.self.layer_norm": "attn.sr_norm",
                     "attention.output.dense": "attn.proj", "mlp.dense1": "mlp.fc1", "mlp.dense2": "mlp.fc2",
                     "mlp.dwconv.dwconv": "mlp.dwconv"})


def _from_hf5(sd):
    return _convert(sd, [(r"stages\.(\d+)\.patch_embeddings\.layer_norm\.", "patch_embed.norm"),
                         (r"stages\.(\d+)\.patch_embeddings\.proj\.", "patch_embed.proj"),
                         (r"stages\.(\d+)\.layer_norm\.", "norm")],
                    r"stages\.(\d+)\.blocks\.(\d+)\.(.+)\.(\w+)$",
                    {"layernorm_before": "norm1", "layernorm_after": "norm2", "attention.q_proj": "attn.q",
                     "attention.k_proj": "attn.k", "attention.v_proj": "attn.v", "attention.o_proj": "attn.proj",
                     "attention.sequence_reduction.sequence_reduction": "attn.sr",
                     "attention.sequence_reduction.layer_norm": "attn.sr_norm", "mlp.dwconv.dwconv": "mlp.dwconv"})


def _from_nvlabs(sd):
    renamed = _convert(sd, [(r"patch_embed(\d)\.proj\.", "patch_embed.proj"),
                            (r"patch_embed(\d)\.norm\.", "patch_embed.norm"), (r"norm(\d)\.", "norm")],
                       r"block(\d)\.(\d+)\.(.+)\.(\w+)$",
                       {"attn.norm": "attn.sr_norm", "mlp.dwconv.dwconv": "mlp.dwconv"}, stage_offset=1)
    out = {}
    for key, value in renamed.items():
        if ".attn.kv." in key:  # fused (2C, C) -> k (C, C), v (C, C)
            base, param = key.split(".attn.kv.")
            out[f"{base}.attn.k.{param}"], out[f"{base}.attn.v.{param}"] = value.chunk(2, dim=0)
        else:
            out[key] = value
    return out


def _from_mmseg(sd):
    renamed = _convert(sd, [(r"layers\.(\d+)\.0\.projection\.", "patch_embed.proj"),
                            (r"layers\.(\d+)\.0\.norm\.", "patch_embed.norm"), (r"layers\.(\d+)\.2\.", "norm")],
                       r"layers\.(\d+)\.1\.(\d+)\.(.+)\.(\w+)$",
                       {"attn.norm": "attn.sr_norm", "attn.attn.out_proj": "attn.proj", "attn.attn": "attn",
                        "ffn.layers.0": "mlp.fc1", "ffn.layers.1": "mlp.dwconv", "ffn.layers.4": "mlp.fc2"})
    out = {}
    for key, value in renamed.items():
        if key.endswith((".attn.in_proj_weight", ".attn.in_proj_bias")):  # fused (3C, C) -> q, k, v
            base, param = key.rsplit(".attn.in_proj_", 1)
            for name, part in zip("qkv", value.chunk(3, dim=0)):
                out[f"{base}.attn.{name}.{param}"] = part
        elif re.search(r"\.mlp\.fc[12]\.weight$", key) and value.dim() == 4:
            out[key] = value.flatten(1)  # 1x1 conv (out, in, 1, 1) -> Linear (out, in)
        else:
            out[key] = value
    return out


def detect_naming(keys) -> str:
    keys = list(keys)
    if any(k.startswith("encoder.block.") for k in keys):
        return "hf4"
    if any(re.match(r"stages\.\d+\.blocks\.\d+\.layernorm_before", k) for k in keys):
        return "hf5"
    if any(re.match(r"block\d\.\d+\.", k) for k in keys):
        return "nvlabs"
    if any(re.match(r"layers\.\d+\.1\.\d+\.", k) for k in keys):
        return "mmseg"
    if any(re.match(r"stages\.\d+\.blocks\.\d+\.norm1", k) for k in keys):
        return "ganav"
    return "unknown"


_CONVERTERS = {"hf4": _from_hf4, "hf5": _from_hf5, "nvlabs": _from_nvlabs, "mmseg": _from_mmseg, "ganav": dict}


def convert_encoder_state_dict(sd: Mapping[str, torch.Tensor], source: str = "weights") -> dict[str, torch.Tensor]:
    """Any supported naming -> this project's MiT names (encoder keys only)."""
    stripped = {k: v for k, v in _strip_prefixes(sd).items() if not _IGNORED.search(k)}
    naming = detect_naming(stripped)
    if naming == "unknown":
        sample = ", ".join(list(stripped)[:3]) or "no keys"
        raise GanavError(f"{source}: not MiT encoder weights in a known naming "
                         f"(HuggingFace 4/5, NVlabs, mmseg, GA-Nav); first keys: {sample}")
    return _CONVERTERS[naming](stripped)


def check_and_load(module: nn.Module, sd: Mapping[str, torch.Tensor], source: str) -> None:
    """load_state_dict(strict) with one error naming the first missing, unexpected or mis-shaped keys."""
    own = module.state_dict()
    missing = [k for k in own if k not in sd]
    unexpected = [k for k in sd if k not in own]
    shapes = [f"{k} {tuple(sd[k].shape)} vs {tuple(own[k].shape)}" for k in own
              if k in sd and tuple(sd[k].shape) != tuple(own[k].shape)]
    problems = []
    if missing:
        problems.append(f"missing {len(missing)} keys ({', '.join(missing[:3])})")
    if unexpected:
        problems.append(f"unexpected {len(unexpected)} keys ({', '.join(unexpected[:3])})")
    if shapes:
        problems.append(f"{len(shapes)} shape mismatches ({'; '.join(shapes[:3])})")
    if problems:
        raise GanavError(f"{source}: weights do not fit this model: " + "; ".join(problems))
    module.load_state_dict({k: v.to(own[k].dtype) for k, v in sd.items()})


def load_encoder_weights(backbone: nn.Module, source: str | Path | Mapping[str, torch.Tensor]) -> str:
    """Load pretrained MiT weights into `backbone` from a file or state dict; returns the naming found."""
    name = str(source) if not isinstance(source, Mapping) else "state dict"
    sd = read_state_dict(source) if not isinstance(source, Mapping) else dict(source)
    converted = convert_encoder_state_dict(sd, name)
    check_and_load(backbone, converted, name)
    return detect_naming(_strip_prefixes(sd))


def convert_segformer_head_state_dict(sd: Mapping[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """HuggingFace decode-head keys (transformers 4 `linear_c` or 5 `linear_projections`) -> our head."""
    out = {}
    for key, value in sd.items():
        if not key.startswith("decode_head.") or key.endswith("num_batches_tracked"):
            continue
        key = key[len("decode_head."):].replace("linear_c.", "linear_projections.")
        if re.match(r"linear_projections\.\d+\.proj\.weight$", key) and value.dim() == 2:
            value = value[:, :, None, None]  # Linear (out, in) -> 1x1 conv
        out[key] = value
    return out


def load_hf_segformer(model: nn.Module, sd: Mapping[str, torch.Tensor], source: str = "state dict") -> None:
    """Load a HuggingFace SegformerForSemanticSegmentation state dict into a `segformer-b0` Segmentor."""
    encoder = {k: v for k, v in sd.items() if not k.startswith("decode_head.")}
    check_and_load(model.backbone, convert_encoder_state_dict(encoder, source), source)
    head = convert_segformer_head_state_dict(sd)
    own = model.decode_head.state_dict()
    head.update({k: own[k] for k in own if k.endswith("num_batches_tracked")})
    check_and_load(model.decode_head, head, source)
