"""Training and evaluation transforms (the GA-Nav paper's recipe, mmsegmentation's pipeline), vectorised and seeded.

Training, in mmseg's order: random rescale (keep ratio, `ratio_range` of `image_scale_wh`), random
crop re-drawn until no group covers `cat_max_ratio` of it (at most `crop_tries` draws), horizontal
flip, photometric distortion (brightness, contrast, saturation, hue as mmseg's
PhotoMetricDistortion), normalisation, padding to the crop size (image 0, label 255).
Every random draw comes from the `numpy.random.Generator` passed in, so a seed reproduces a sample.

Evaluation: resize to `test_scale_wh` (keep ratio) and normalise; the label stays at the file's
resolution, where mmseg scores (upsample the logits to it).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
import torch

from ..config import ConfigError
from ..groups.tables import IGNORE_INDEX

MEAN_RGB = (123.675, 116.28, 103.53)
STD_RGB = (58.395, 57.12, 57.375)


@dataclass(frozen=True)
class TransformConfig:
    """Augmentation and preprocessing; defaults are the RUGD recipe of the reference code."""

    image_scale_wh: tuple[int, int] = field(default=(688, 550), metadata={"min": 1})
    ratio_range: tuple[float, float] = field(default=(0.5, 2.0), metadata={"min": 0.05, "max": 20.0})
    crop_size_hw: tuple[int, int] = field(default=(300, 375), metadata={"min": 1})
    cat_max_ratio: float = field(default=0.75, metadata={"min": 0.0, "max": 1.0})  # 1.0: no re-draw
    crop_tries: int = field(default=10, metadata={"min": 1, "max": 100})
    flip_prob: float = field(default=0.5, metadata={"min": 0.0, "max": 1.0})
    photometric: bool = True
    brightness_delta: float = field(default=32.0, metadata={"min": 0.0, "max": 255.0})
    contrast_range: tuple[float, float] = field(default=(0.5, 1.5), metadata={"min": 0.0})
    saturation_range: tuple[float, float] = field(default=(0.5, 1.5), metadata={"min": 0.0})
    hue_delta: int = field(default=18, metadata={"min": 0, "max": 90})  # OpenCV hue units (180 = 360 deg)
    mean: tuple[float, float, float] = MEAN_RGB
    std: tuple[float, float, float] = field(default=STD_RGB, metadata={"min": 1e-6})
    # Evaluation size bound, keep ratio: long edge <= max(test_scale_wh), short edge <= min(...).
    test_scale_wh: tuple[int, int] = field(default=(375, 300), metadata={"min": 1})

    def __post_init__(self) -> None:
        for name in ("ratio_range", "contrast_range", "saturation_range"):
            low, high = getattr(self, name)
            if low > high:
                raise ConfigError(f"{name}: lower bound {low} is above upper bound {high}")


def rescale_size(width: int, height: int, scale_wh: tuple[float, float]) -> tuple[int, int]:
    """Keep-ratio size (W, H) fitting long edge <= max(scale) and short edge <= min(scale), as mmcv."""
    factor = min(max(scale_wh) / max(width, height), min(scale_wh) / min(width, height))
    return max(1, int(width * factor + 0.5)), max(1, int(height * factor + 0.5))


def to_tensor(image: np.ndarray, mean=MEAN_RGB, std=STD_RGB, out_hw: tuple[int, int] | None = None) -> torch.Tensor:
    """RGB uint8 H x W x 3 -> normalised float32 3 x H x W; `out_hw` zero-pads bottom/right."""
    h, w = image.shape[:2]
    oh, ow = out_hw or (h, w)
    out = np.zeros((3, oh, ow), dtype=np.float32)
    normalised = (image.astype(np.float32) - np.asarray(mean, np.float32)) * (1.0 / np.asarray(std, np.float32))
    out[:, :h, :w] = normalised.transpose(2, 0, 1)
    return torch.from_numpy(out)


def label_tensor(label: np.ndarray, out_hw: tuple[int, int] | None = None) -> torch.Tensor:
    """uint8 group label -> int64 tensor; `out_hw` pads bottom/right with IGNORE_INDEX."""
    h, w = label.shape
    oh, ow = out_hw or (h, w)
    out = np.full((oh, ow), IGNORE_INDEX, dtype=np.int64)
    out[:h, :w] = label
    return torch.from_numpy(out)


# -- photometric distortion (uint8 in, uint8 out; truncation as mmseg's convert) --------------------
def _convert(values: np.ndarray, alpha: float = 1.0, beta: float = 0.0) -> np.ndarray:
    return np.clip(values.astype(np.float32) * alpha + beta, 0, 255).astype(np.uint8)


def adjust_brightness(image: np.ndarray, delta: float) -> np.ndarray:
    return _convert(image, beta=delta)


def adjust_contrast(image: np.ndarray, alpha: float) -> np.ndarray:
    return _convert(image, alpha=alpha)


def adjust_saturation_hue(image: np.ndarray, saturation: float | None, hue_shift: int | None) -> np.ndarray:
    """Scale HSV saturation by `saturation` and rotate hue by `hue_shift` (OpenCV units, 180 per turn)."""
    hsv = cv2.cvtColor(image, cv2.COLOR_RGB2HSV)
    if saturation is not None:
        hsv[:, :, 1] = _convert(hsv[:, :, 1], alpha=saturation)
    if hue_shift is not None:
        hsv[:, :, 0] = ((hsv[:, :, 0].astype(np.int16) + hue_shift) % 180).astype(np.uint8)
    return cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB)


def photometric_distortion(image: np.ndarray, rng: np.random.Generator, cfg: TransformConfig) -> np.ndarray:
    """mmseg's PhotoMetricDistortion: each step with probability 1/2; contrast before or after colour."""
    if rng.integers(2):
        image = adjust_brightness(image, rng.uniform(-cfg.brightness_delta, cfg.brightness_delta))
    contrast_first = bool(rng.integers(2))
    if contrast_first and rng.integers(2):
        image = adjust_contrast(image, rng.uniform(*cfg.contrast_range))
    saturation = rng.uniform(*cfg.saturation_range) if rng.integers(2) else None
    hue_shift = int(rng.integers(-cfg.hue_delta, cfg.hue_delta)) if rng.integers(2) and cfg.hue_delta else None
    if saturation is not None or hue_shift is not None:
        image = adjust_saturation_hue(image, saturation, hue_shift)
    if not contrast_first and rng.integers(2):
        image = adjust_contrast(image, rng.uniform(*cfg.contrast_range))
    return image


def _largest_share(label: np.ndarray) -> tuple[int, float]:
    """(number of groups present, share of the largest one), ignore pixels left out."""
    counts = np.bincount(label.ravel(), minlength=256)[:IGNORE_INDEX]
    counts = counts[counts > 0]
    return len(counts), (counts.max() / counts.sum()) if len(counts) else 1.0


def random_crop(image: np.ndarray, label: np.ndarray, rng: np.random.Generator,
                crop_hw: tuple[int, int], cat_max_ratio: float, tries: int) -> tuple[np.ndarray, np.ndarray]:
    """mmseg's RandomCrop: re-draw while one group covers >= cat_max_ratio (or only one group is there)."""
    h, w = label.shape
    ch, cw = crop_hw
    for _ in range(tries):
        top = int(rng.integers(0, max(h - ch, 0) + 1))
        left = int(rng.integers(0, max(w - cw, 0) + 1))
        crop_label = label[top:top + ch, left:left + cw]
        if cat_max_ratio >= 1.0:
            break
        present, share = _largest_share(crop_label)
        if present > 1 and share < cat_max_ratio:
            break
    return image[top:top + ch, left:left + cw], crop_label


class TrainTransform:
    """(RGB uint8 image, uint8 group label, Generator) -> (float32 3 x Hc x Wc, int64 Hc x Wc)."""

    def __init__(self, cfg: TransformConfig | None = None) -> None:
        self.cfg = cfg or TransformConfig()

    def augment(self, image: np.ndarray, label: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """The geometric and photometric steps, on uint8 arrays (before normalisation and padding)."""
        cfg = self.cfg
        h, w = label.shape
        ratio = rng.uniform(*cfg.ratio_range)
        size = rescale_size(w, h, (cfg.image_scale_wh[0] * ratio, cfg.image_scale_wh[1] * ratio))
        if size != (w, h):
            image = cv2.resize(image, size, interpolation=cv2.INTER_LINEAR)
            label = cv2.resize(label, size, interpolation=cv2.INTER_NEAREST)
        image, label = random_crop(image, label, rng, cfg.crop_size_hw, cfg.cat_max_ratio, cfg.crop_tries)
        if rng.random() < cfg.flip_prob:
            image, label = image[:, ::-1], label[:, ::-1]
        image = np.ascontiguousarray(image)
        if cfg.photometric:
            image = photometric_distortion(image, rng, cfg)
        return image, np.ascontiguousarray(label)

    def __call__(self, image: np.ndarray, label: np.ndarray, rng: np.random.Generator | None = None):
        image, label = self.augment(image, label, rng if rng is not None else np.random.default_rng())
        crop = self.cfg.crop_size_hw
        return to_tensor(image, self.cfg.mean, self.cfg.std, crop), label_tensor(label, crop)


class EvalTransform:
    """Resize the image to the test scale (keep ratio) and normalise; the label keeps its resolution."""

    def __init__(self, cfg: TransformConfig | None = None) -> None:
        self.cfg = cfg or TransformConfig()

    def resize(self, image: np.ndarray) -> np.ndarray:
        h, w = image.shape[:2]
        size = rescale_size(w, h, self.cfg.test_scale_wh)
        return image if size == (w, h) else cv2.resize(image, size, interpolation=cv2.INTER_LINEAR)

    def __call__(self, image: np.ndarray, label: np.ndarray, rng: np.random.Generator | None = None):
        return to_tensor(self.resize(image), self.cfg.mean, self.cfg.std), label_tensor(label)


class NormalizeOnly:
    """Normalise at the file's resolution (the datasets' default transform)."""

    def __init__(self, mean=MEAN_RGB, std=STD_RGB) -> None:
        self.mean, self.std = mean, std

    def __call__(self, image: np.ndarray, label: np.ndarray, rng: np.random.Generator | None = None):
        return to_tensor(image, self.mean, self.std), label_tensor(label)
