"""Learning rate: mmseg's linear warm-up followed by poly decay with a floor."""
from __future__ import annotations

from .config import OptimConfig


def learning_rate(iteration: int, total: int, cfg: OptimConfig) -> float:
    """lr at `iteration` (0-based) of `total`: poly (base - min)(1 - t/T)^p + min, scaled during warm-up
    by 1 - (1 - t/warmup)(1 - warmup_ratio)."""
    progress = min(iteration, total) / total
    lr = (cfg.lr - cfg.min_lr) * (1.0 - progress) ** cfg.power + cfg.min_lr
    if iteration < cfg.warmup_iters:
        lr *= 1.0 - (1.0 - iteration / cfg.warmup_iters) * (1.0 - cfg.warmup_ratio)
    return lr
