"""Reduced-precision ONNX graphs of a segmentation network: int8 (QDQ, static, calibrated on frames)
and fp16, each written as a new ONNX file beside an fp32 one. Their speed and accuracy against the
fp32 graph are measured by `ganav bench precision` (docs/segmentation.md#reduced-precision)."""
from __future__ import annotations

import contextlib
import io
import logging
from collections.abc import Iterable, Iterator
from pathlib import Path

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
