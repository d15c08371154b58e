"""Reduced-precision ONNX graphs of a segmentation network: int8 (QDQ, static, calibrated on frames)
and fp16, each written as a new ONNX file beside an fp32 one. Their speed and accuracy against the
fp32 graph are measured by `ganav bench precision` (docs/segmentation.md#reduced-precision)."""
from __future__ import annotations

import contextlib
import hashlib
import io
import logging
import os
from collections.abc import Iterable, Iterator
from pathlib import Path

import cv2
import numpy as np

from .errors import GanavError
from .export import INPUT_NAME

# The op sets tried: the convolutions alone (the GA head's and the patch embeddings' work), and
# every matrix product as well (the backbone's linear layers and attention).
INT8_OP_SETS: dict[str, tuple[str, ...]] = {
    "int8-conv": ("Conv",),
    "int8-all": ("Conv", "MatMul", "Gemm"),
}


class _Frames:
    """onnxruntime's CalibrationDataReader protocol over normalised (1, 3, H, W) float32 arrays."""

    def __init__(self, inputs: Iterable[np.ndarray]) -> None:
        self._inputs: Iterator[np.ndarray] = iter(inputs)

    def get_next(self) -> dict | None:
        x = next(self._inputs, None)
        return None if x is None else {INPUT_NAME: np.ascontiguousarray(x, dtype=np.float32)}


def quantize_int8(fp32: str | Path, out: str | Path, calibration: Iterable[np.ndarray],
                  op_types: tuple[str, ...] = INT8_OP_SETS["int8-conv"]) -> Path:
    """Static int8 quantization in QDQ form: weights int8 per output channel, activations uint8 with
    ranges from the calibration inputs (min/max), only the `op_types` nodes quantized."""
    from onnxruntime.quantization import QuantFormat, QuantType, quantize_static
    from onnxruntime.quantization.shape_inference import quant_pre_process

    fp32, out = Path(fp32), Path(out)
    prepared = out.with_name(out.stem + ".prepared.onnx")
    reader = _Frames(calibration)
    try:
        # Shape inference and graph cleanup first, as onnxruntime recommends; its logging is chatty.
        with contextlib.redirect_stdout(io.StringIO()), _quiet("onnxruntime", "root"):
            quant_pre_process(str(fp32), str(prepared))
            quantize_static(str(prepared), str(out), reader, quant_format=QuantFormat.QDQ,
                            activation_type=QuantType.QUInt8, weight_type=QuantType.QInt8, per_channel=True,
                            op_types_to_quantize=list(op_types))
    except Exception as exc:
        out.unlink(missing_ok=True)
        raise GanavError(f"{fp32}: int8 quantization failed ({type(exc).__name__}: "
                         f"{str(exc).splitlines()[0][:200]})") from exc
    finally:
        prepared.unlink(missing_ok=True)
    return out


# Synthetic calibration frames: worlds of this seed are in neither the training (1000+), the
# validation (5000+) nor the held-out (9000+) sets.
CALIBRATION_SEED = 3000
CALIBRATION_FRAMES = 32
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")


def calibration_frames(size_hw: tuple[int, int], folder: str | Path | None = None,
                       n: int = CALIBRATION_FRAMES) -> Iterator[np.ndarray]:
    """RGB uint8 frames for int8 ranges: `n` evenly spaced images of `folder` (searched recursively),
    or `n` synthetic frames of all four scenarios rendered at `size_hw`."""
    if folder is None:
        from .sim.dataset import render_frames

        h, w = size_hw
        for _scenario, _frame, rgb, _classes in render_frames(n, CALIBRATION_SEED, width=w, height=h,
                                                              frames_per_world=8):
            yield rgb
        return
    for path in _calibration_files(Path(folder), n):
        bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if bgr is None:
            raise GanavError(f"{path}: not a readable image (calibration)")
        yield cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def _calibration_files(folder: Path, n: int) -> list[Path]:
    if not folder.is_dir():
        raise GanavError(f"{folder}: calibration folder not found")
    files = sorted(f for f in folder.rglob("*") if f.suffix.lower() in IMAGE_SUFFIXES and f.is_file())
    if not files:
        raise GanavError(f"{folder}: no {'/'.join(IMAGE_SUFFIXES)} images to calibrate int8 ranges on")
    return [files[i] for i in sorted(set(np.linspace(0, len(files) - 1, min(n, len(files))).round().astype(int)))]


def int8_graph_path(fp32: Path, folder: str | Path | None = None) -> Path:
    """`<fp32 graph>.int8.onnx` (synthetic calibration) or `.int8-<digest of the calibration files>.onnx`."""
    if folder is None:
        return fp32.with_name(fp32.stem + ".int8.onnx")
    folder = Path(folder)
    listing = "\n".join(f"{f.relative_to(folder)}:{f.stat().st_size}"
                         for f in _calibration_files(folder, CALIBRATION_FRAMES))
    return fp32.with_name(f"{fp32.stem}.int8-{hashlib.sha256(listing.encode()).hexdigest()[:8]}.onnx")


def ensure_int8_graph(fp32: str | Path, preprocess, size_hw: tuple[int, int],
                      folder: str | Path | None = None) -> Path:
    """The int8 graph of the fp32 one, built once (about half a minute) and kept beside it;
    `preprocess(rgb)` turns a frame into the network's input."""
    fp32 = Path(fp32)
    out = int8_graph_path(fp32, folder)
    if out.is_file():
        return out
    inputs = [np.array(preprocess(rgb), copy=True) for rgb in calibration_frames(size_hw, folder)]
    partial = out.with_name(f"{out.stem}.partial-{os.getpid()}.onnx")  # two nodes starting at once do not collide
    quantize_int8(fp32, partial, inputs)
    partial.replace(out)  # never leave a half-written graph under the final name
    return out


def convert_fp16(fp32: str | Path, out: str | Path) -> Path:
    """Weights and activations in float16, inputs and outputs kept float32."""
    import onnx
    from onnxruntime.transformers.float16 import convert_float_to_float16

    model = convert_float_to_float16(onnx.load(str(fp32)), keep_io_types=True)
    onnx.save(model, str(out))
    return Path(out)


@contextlib.contextmanager
def _quiet(*names: str):
    loggers = [logging.getLogger(n) for n in names]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.ERROR)
    try:
        yield
    finally:
        for lg, level in zip(loggers, levels):
            lg.setLevel(level)
