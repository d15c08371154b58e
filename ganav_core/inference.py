"""Segmenter: checkpoint -> preprocess -> network -> group mask at the image's resolution.

This is the torch runtime; the ROS segmentation node and `ganav predict` call it. The input is an
RGB uint8 image of any size; it is resized to the checkpoint's input size, normalised with the
checkpoint's mean/std, and the logits are upsampled back to the image before the argmax.
"""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import torch

from .checkpoint import Checkpoint, load_checkpoint
from .errors import GanavError
from .groups.grouping import Grouping
from .model.blocks import resize
from .paths import WEIGHTS_DIR

SHIPPED_CHECKPOINT = WEIGHTS_DIR / "ganav_r16_synthetic.pt"


def default_checkpoint() -> Path:
    if not SHIPPED_CHECKPOINT.is_file():
        raise GanavError(f"{SHIPPED_CHECKPOINT}: the shipped checkpoint is missing from this install")
    return SHIPPED_CHECKPOINT


class Segmenter:
    """`segmenter(rgb) -> uint8 group mask`; `segment(rgb, with_confidence=True)` adds max softmax."""

    def __init__(self, checkpoint: str | Path | Checkpoint | None = None, device: str = "cpu",
                 input_size: tuple[int, int] | None = None, threads: int | None = None,
                 expected_grouping: Grouping | None = None) -> None:
        ck = checkpoint if isinstance(checkpoint, Checkpoint) else load_checkpoint(checkpoint or default_checkpoint())
        if "grouping" not in ck.meta:
            raise GanavError("checkpoint has no grouping metadata; it cannot name its groups")
        self.grouping = Grouping.from_metadata(ck.meta["grouping"])
        if expected_grouping is not None:
            self.grouping.check_same(expected_grouping)
        if threads:
            torch.set_num_threads(threads)
        self.device = torch.device(device)
        self.model = ck.build().to(self.device)
        size = input_size or ck.meta.get("input_size")
        if not size or len(size) != 2 or min(size) <= 0:
            raise GanavError(f"input size must be two positive numbers (H, W), got {size!r}")
        self.input_size = (int(size[0]), int(size[1]))
        norm = ck.meta.get("normalization", {})
        mean = np.asarray(norm.get("mean", (123.675, 116.28, 103.53)), dtype=np.float32)
        std = np.asarray(norm.get("std", (58.395, 57.12, 57.375)), dtype=np.float32)
        self._scale = (1.0 / std).reshape(1, 1, 3)
        self._offset = (-mean / std).reshape(1, 1, 3)
        h, w = self.input_size
        # Reused per frame: the resized uint8 image and the normalised float input.
        self._resized = np.empty((h, w, 3), dtype=np.uint8)
        self._normalised = np.empty((h, w, 3), dtype=np.float32)
        self.meta = ck.meta

    def preprocess(self, rgb: np.ndarray) -> torch.Tensor:
        if not isinstance(rgb, np.ndarray) or rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
            shape = getattr(rgb, "shape", None)
            raise GanavError(f"segmenter input: expected an H x W x 3 uint8 RGB image, got {shape} "
                             f"{getattr(rgb, 'dtype', type(rgb).__name__)}")
        if rgb.shape[0] == 0 or rgb.shape[1] == 0:
            raise GanavError(f"segmenter input: empty image {rgb.shape}")
        h, w = self.input_size
        if rgb.shape[:2] == (h, w):
            np.copyto(self._resized, rgb)
        else:
            cv2.resize(rgb, (w, h), dst=self._resized, interpolation=cv2.INTER_LINEAR)
        np.multiply(self._resized, self._scale, out=self._normalised)
        self._normalised += self._offset
        return torch.from_numpy(self._normalised).permute(2, 0, 1).unsqueeze(0).to(self.device)

    @torch.inference_mode()
    def segment(self, rgb: np.ndarray, with_confidence: bool = False):
        logits = resize(self.model(self.preprocess(rgb)), rgb.shape[:2])[0]
        if with_confidence:
            probs = logits.softmax(0)
            confidence, mask = probs.max(0)
            return mask.to(torch.uint8).cpu().numpy(), confidence.cpu().numpy()
        return logits.argmax(0).to(torch.uint8).cpu().numpy()

    __call__ = segment
