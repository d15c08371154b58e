"""ONNX export of the inference graph (per-group logits at the input size) and an onnxruntime check."""
from __future__ import annotations

import contextlib
import io
import warnings
from pathlib import Path

import numpy as np
import torch
from torch import nn

from .errors import GanavError

INPUT_NAME = "image"
OUTPUT_NAME = "logits"
OPSET = 17


def export_onnx(model: nn.Module, path: str | Path, height: int, width: int, head_resolution: bool = False) -> Path:
    """Trace `model` (eval mode, batch 1, fixed height x width) into an ONNX file at `path`: logits at
    the input size, or with `head_resolution` (a Segmentor) at its decode head's, before upsampling."""
    if height <= 0 or width <= 0:
        raise GanavError(f"export: the input size must be positive, got {height}x{width}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    model = model.eval()
    if head_resolution:
        from .model.segmentor import HeadLogits

        model = HeadLogits(model).eval()
    dummy = torch.zeros(1, 3, height, width)
    tmp = path.with_name(path.name + ".partial")
    # The TorchScript exporter is quick and exact for this graph; its tracer warnings (Python-level
    # size checks frozen into the trace, intended: the export is for one input size) are noise here.
    with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):
        warnings.simplefilter("ignore")
        try:
            torch.onnx.export(model, (dummy,), str(tmp), input_names=[INPUT_NAME], output_names=[OUTPUT_NAME],
                              opset_version=OPSET, dynamo=False, do_constant_folding=True)
        except Exception as exc:
            tmp.unlink(missing_ok=True)
            first_line = str(exc).splitlines()[0][:200]
            raise GanavError(f"export: ONNX export failed ({type(exc).__name__}: {first_line})") from exc
    tmp.replace(path)  # never leave a half-written model under the final name
    return path


def onnx_session(path: str | Path, threads: int = 0, providers: list[str] | None = None,
                 spin_wait: bool = False):
    """An onnxruntime session; threads=0 lets onnxruntime choose.

    `spin_wait` False (here the default, onnxruntime's is True) puts idle intra-op threads to sleep
    instead of busy-waiting for the next operator: on a robot's laptop the segmenter shares the
    cores with the costmap, the planner and DDS, and spinning threads take the cycles they need
    (`ganav bench segmentation [--spin-wait]`: 40-53 against 0.1 ms of CPU in the 50 ms after a
    frame, and no fewer frames/s asleep on 2 cores)."""
    import onnxruntime as ort

    options = ort.SessionOptions()
    options.intra_op_num_threads = threads
    options.inter_op_num_threads = 1
    flag = "1" if spin_wait else "0"
    options.add_session_config_entry("session.intra_op.allow_spinning", flag)
    options.add_session_config_entry("session.inter_op.allow_spinning", flag)
    options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    options.log_severity_level = 3  # errors only: its warnings (constant folding it skipped) say nothing to act on
    try:
        return ort.InferenceSession(str(path), options, providers=providers or ["CPUExecutionProvider"])
    except Exception as exc:
        raise GanavError(f"{path}: cannot load ONNX model ({str(exc).splitlines()[0][:200]})") from exc


def run_onnx(session, image: np.ndarray) -> np.ndarray:
    """Logits for a normalised float32 (1, 3, H, W) array."""
    return session.run([OUTPUT_NAME], {INPUT_NAME: np.ascontiguousarray(image, dtype=np.float32)})[0]
