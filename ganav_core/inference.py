"""Segmenter: checkpoint -> preprocess -> torch or onnxruntime -> group mask at the image's resolution.

The input is an RGB uint8 image of any size; it is resized to the network input size (the
checkpoint's, or a parameter), normalised with the checkpoint's mean/std, and the logits are
upsampled bilinearly back to the image before the argmax, identically for both backends.

Backends: `torch` (CPU, or CUDA with fp16 weights) and `onnxruntime` (the ONNX graph is exported on
first use and cached beside the checkpoint, keyed by the checkpoint's hash and the input size; a
read-only checkpoint folder falls back to ~/.cache/ganav).
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Literal

import cv2
import numpy as np
import torch

from .checkpoint import Checkpoint, load_checkpoint
from .errors import GanavError
from .groups.grouping import Grouping
from .paths import WEIGHTS_DIR

SHIPPED_CHECKPOINT = WEIGHTS_DIR / "ganav_r16_synthetic.pt"
# SegFormer-B0 trained exactly like the shipped checkpoint (same stages, data, grouping): the
# navigation benchmark's SegFormer row.
SHIPPED_SEGFORMER_CHECKPOINT = WEIGHTS_DIR / "segformer_b0_synthetic.pt"
# (H, W): the network input for 2-core CPUs (params/segmentation.yaml's comment, the demo, the benchmarks);
# the shipped checkpoint's own input is larger (`shipped_input_size`).
FAST_INPUT_SIZE = (240, 320)
Backend = Literal["torch", "onnxruntime"]
# int8: the onnxruntime graph with its convolutions quantized (ganav_core.quantize), built on first use.
PRECISIONS = ("fp32", "int8")


def default_checkpoint() -> Path:
    if not SHIPPED_CHECKPOINT.is_file():
        raise GanavError(f"{SHIPPED_CHECKPOINT}: the shipped checkpoint is missing from this install")
    return SHIPPED_CHECKPOINT


def shipped_input_size() -> tuple[int, int]:
    """(H, W) the shipped checkpoint segments at by default."""
    h, w = load_checkpoint(default_checkpoint()).meta["input_size"]
    return int(h), int(w)


def file_digest(path: Path, length: int = 12) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()[:length]


# Bumped whenever the exported inference graph changes, so caches of an older graph are not reused.
ONNX_GRAPH_VERSION = 2


def onnx_cache_path(checkpoint: Path, height: int, width: int) -> Path:
    """`<checkpoint stem>.<sha256[:12]>.<H>x<W>.g<graph version>.onnx` beside the checkpoint, or in
    ~/.cache/ganav."""
    name = f"{checkpoint.stem}.{file_digest(checkpoint)}.{height}x{width}.g{ONNX_GRAPH_VERSION}.onnx"
    if os.access(checkpoint.parent, os.W_OK):
        return checkpoint.parent / name
    cache = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "ganav"
    return cache / name


def upsample_logits(logits_chw: np.ndarray, size_hw: tuple[int, int]) -> np.ndarray:
    """(G, h, w) logits -> (H, W, G) at `size_hw`, bilinear with half-pixel centres (torch's
    align_corners=False); OpenCV does it in a few ms where a channel-first torch argmax takes tens."""
    small = np.ascontiguousarray(np.asarray(logits_chw, np.float32).transpose(1, 2, 0))
    h, w = size_hw
    if small.shape[:2] == (h, w):
        return small
    up = cv2.resize(small, (w, h), interpolation=cv2.INTER_LINEAR)
    return up if up.ndim == 3 else up[..., None]


class Segmenter:
    """`segmenter(rgb) -> uint8 group mask`; `segment(rgb, with_confidence=True)` adds the max softmax.

    `precision="int8"` (onnxruntime) runs the graph with its convolutions in int8, calibrated on
    `calibration` (a folder of the camera's images) or, by default, on synthetic frames.
    `spin_wait`: onnxruntime's idle threads busy-wait for work (`export.onnx_session`)."""

    def __init__(self, checkpoint: str | Path | None = None, backend: Backend = "torch", device: str = "cpu",
                 input_size: tuple[int, int] | None = None, threads: int | None = None,
                 expected_grouping: Grouping | None = None, fp16: bool | None = None,
                 onnx_model: str | Path | None = None, precision: str = "fp32",
                 calibration: str | Path | None = None, spin_wait: bool = False) -> None:
        path = Path(checkpoint) if checkpoint else default_checkpoint()
        ck: Checkpoint = load_checkpoint(path)
        if "grouping" not in ck.meta:
            raise GanavError(f"{path}: checkpoint has no grouping metadata; it cannot name its groups")
        self.grouping = Grouping.from_metadata(ck.meta["grouping"])
        if expected_grouping is not None:
            self.grouping.check_same(expected_grouping)
        size = input_size or ck.meta.get("input_size")
        if not size or len(size) != 2 or min(size) <= 0:
            raise GanavError(f"input size must be two positive numbers (H, W), got {size!r}")
        self.input_size = (int(size[0]), int(size[1]))
        self.meta, self.checkpoint_path, self.backend = ck.meta, path, backend
        self.device = torch.device(device)
        if self.device.type == "cuda" and not torch.cuda.is_available():
            raise GanavError("device cuda: torch sees no CUDA device (install a CUDA build of torch)")
        if threads:
            torch.set_num_threads(threads)
        self._half = bool(fp16 if fp16 is not None else self.device.type == "cuda")
        if precision not in PRECISIONS:
            raise GanavError(f"precision: {precision!r} is not allowed; use one of {', '.join(PRECISIONS)}")
        if precision == "int8" and (backend != "onnxruntime" or onnx_model):
            raise GanavError("precision int8 runs on backend onnxruntime with the graph it builds (no onnx_model)")
        self.precision = precision
        norm = ck.meta.get("normalization", {})
        mean = np.asarray(norm.get("mean", (123.675, 116.28, 103.53)), dtype=np.float32)
        std = np.asarray(norm.get("std", (58.395, 57.12, 57.375)), dtype=np.float32)
        self._scale = (1.0 / std).reshape(1, 1, 3)
        self._offset = (-mean / std).reshape(1, 1, 3)
        h, w = self.input_size
        # Reused per frame: the resized uint8 image and the normalised float input (1, 3, H, W).
        self._resized = np.empty((h, w, 3), dtype=np.uint8)
        self._hwc = np.empty((h, w, 3), dtype=np.float32)
        self._input = np.empty((1, 3, h, w), dtype=np.float32)
        if backend == "torch":
            self.model = ck.build().to(self.device)
            if self._half:
                self.model.half()
            self._session = None
        elif backend == "onnxruntime":
            from .export import export_onnx, onnx_session

            # `onnx_model`: a graph of this checkpoint made elsewhere (an int8 one, ganav_core.quantize)
            # for the input size; its logits may be at any resolution, they are upsampled from there.
            onnx_path = Path(onnx_model) if onnx_model else onnx_cache_path(path, *self.input_size)
            if onnx_model is None and not onnx_path.is_file():
                export_onnx(ck.build(), onnx_path, *self.input_size, head_resolution=True)
            if precision == "int8":
                from .quantize import ensure_int8_graph

                onnx_path = ensure_int8_graph(onnx_path, self.preprocess, self.input_size, calibration)
            providers = ["CUDAExecutionProvider", "CPUExecutionProvider"] if self.device.type == "cuda" else None
            self._session = onnx_session(onnx_path, threads or 0, providers, spin_wait=spin_wait)
            shape = list(self._session.get_inputs()[0].shape)
            if shape != [1, 3, *self.input_size]:
                raise GanavError(f"{onnx_path}: the graph takes input {shape}, not [1, 3, {self.input_size[0]}, "
                                 f"{self.input_size[1]}] (the input size)")
            self.onnx_path = onnx_path
            self.model = None
        else:
            raise GanavError(f"backend: {backend!r} is not allowed; use 'torch' or 'onnxruntime'")

    @property
    def num_groups(self) -> int:
        return self.grouping.num_groups

    def preprocess(self, rgb: np.ndarray) -> np.ndarray:
        """Resize and normalise into the reused (1, 3, H, W) float32 buffer."""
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
        np.multiply(self._resized, self._scale, out=self._hwc)
        self._hwc += self._offset
        self._input[0] = self._hwc.transpose(2, 0, 1)
        return self._input

    def network_logits(self, rgb: np.ndarray) -> np.ndarray:
        """(G, h, w) float32 logits at the decode head's resolution (1/16 of the input for r16): one
        bilinear upsampling from here to the camera frame, not one to the input size and another."""
        x = self.preprocess(rgb)
        if self._session is not None:
            from .export import run_onnx

            return run_onnx(self._session, x)[0]
        tensor = torch.from_numpy(x).to(self.device)
        with torch.inference_mode():
            return self.model.head_logits(tensor.half() if self._half else tensor)[0].float().cpu().numpy()

    def logits(self, rgb: np.ndarray) -> np.ndarray:
        """(H, W, G) float32 logits at the image's resolution."""
        return upsample_logits(self.network_logits(rgb), rgb.shape[:2])

    def segment(self, rgb: np.ndarray, with_confidence: bool = False):
        logits = self.logits(rgb)
        mask = logits.argmax(axis=2).astype(np.uint8)
        if not with_confidence:
            return mask
        top = logits.max(axis=2, keepdims=True)
        confidence = 1.0 / np.exp(logits - top).sum(axis=2)  # the max softmax probability
        return mask, confidence.astype(np.float32)

    __call__ = segment
