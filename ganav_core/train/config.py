"""The training configuration: one YAML file (params/train/NAME.yaml) per recipe."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from ..config import load_config, read_yaml
from ..data.transforms import TransformConfig
from ..errors import ConfigError
from ..model import LossConfig, ModelConfig


@dataclass(frozen=True)
class DataConfig:
    dataset: Literal["rugd", "rellis", "folder"] = "rugd"
    root: str = ""  # a local path; relative paths are taken from the current directory
    train_split: str = "train"
    val_split: str | None = "val"  # None: no validation
    val_root: str | None = None  # validation from another folder (default: root)
    grouping: str | None = None  # None: the dataset's default (rugd_6, rellis_6); folder: its own
    transform: TransformConfig = TransformConfig()
    workers: int = field(default=2, metadata={"min": 0, "max": 64})
    val_max_images: int | None = field(default=None, metadata={"min": 1})  # cap validation time


@dataclass(frozen=True)
class OptimConfig:
    """SGD with momentum, linear warm-up then poly decay to min_lr (the reference configs)."""

    lr: float = field(default=0.01, metadata={"min": 0.0})
    momentum: float = field(default=0.9, metadata={"min": 0.0, "max": 1.0})
    weight_decay: float = field(default=0.0005, metadata={"min": 0.0})
    power: float = field(default=0.9, metadata={"min": 0.0})
    min_lr: float = field(default=1e-4, metadata={"min": 0.0})
    warmup_iters: int = field(default=1500, metadata={"min": 0})
    warmup_ratio: float = field(default=1e-6, metadata={"min": 0.0, "max": 1.0})
    # Clip the gradient's global L2 norm to this (None: no clipping, the reference configs). From random
    # weights, a first batch with zero-padded crops can send a gradient of ~1e7 through the patch
    # embedding's LayerNorm (constant tokens have zero variance), which the momentum then carries on.
    grad_clip_norm: float | None = field(default=None, metadata={"min": 1e-6})


@dataclass(frozen=True)
class TrainConfig:
    name: str = "ganav"
    model: ModelConfig = ModelConfig()
    data: DataConfig = DataConfig()
    optim: OptimConfig = OptimConfig()
    loss: LossConfig = LossConfig()
    iterations: int = field(default=240_000, metadata={"min": 1})
    batch_size: int = field(default=8, metadata={"min": 1})  # per process
    val_interval: int = field(default=4000, metadata={"min": 1})
    checkpoint_interval: int = field(default=4000, metadata={"min": 1})
    log_interval: int = field(default=50, metadata={"min": 1})
    seed: int = 0
    device: Literal["auto", "cpu", "cuda"] = "auto"
    amp: bool = True  # mixed precision on CUDA; ignored on the CPU
    threads: int | None = field(default=None, metadata={"min": 1})  # torch CPU threads
    init_checkpoint: str | None = None  # fine-tune from a GA-Nav checkpoint
    encoder_weights: str | None = None  # pretrained MiT encoder (any supported naming)
    out_dir: str | None = None  # default runs/<name>
    input_size: tuple[int, int] | None = None  # (H, W) recorded for inference; default the test scale
    half_checkpoint: bool = False  # store the final weights as fp16

    def __post_init__(self) -> None:
        if self.data.root == "":
            raise ConfigError("data.root: required: the local path of the dataset")

    @property
    def output_dir(self) -> Path:
        return Path(self.out_dir or f"runs/{self.name}")


def load_train_config(path: str | Path, overrides: dict | None = None) -> TrainConfig:
    doc = read_yaml(path) or {}
    if overrides:
        doc = {**doc, **overrides}
    try:
        return load_config(TrainConfig, doc)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from exc
