"""Peak memory of one model's inference, measured in a fresh process (nothing else allocated there).

    python -m ganav_core.bench.memory --variant ganav-r16 --backend torch --size 300 375
    python -m ganav_core.bench.memory --variant ganav-r16 --backend onnxruntime --onnx FILE --size 300 375
    python -m ganav_core.bench.memory --variant ganav-r16 --backend torch --device cuda --size 300 375

Prints one JSON line: the peak resident memory (MiB) while the model is built and run, its increase
over the process just before (the libraries alone; Linux resets the peak mark through clear_refs),
and on CUDA the peak allocated GPU memory.
`measure_peak_memory(...)` runs it from another process.
"""
from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys


def _status_mib(key: str) -> float | None:
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith(key + ":"):
                    return int(line.split()[1]) / 1024.0  # kB
    except OSError:
        pass
    return None


def _reset_peak() -> float:
    """Reset the peak-RSS mark to the current RSS (Linux: clear_refs 5); returns the current RSS in MiB."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
    except OSError:
        pass
    current = _status_mib("VmRSS")
    return current if current is not None else _peak_rss_mib()


def _peak_rss_mib() -> float:
    peak = _status_mib("VmHWM")
    return peak if peak is not None else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--variant", required=True)
    p.add_argument("--backend", choices=["torch", "onnxruntime"], default="torch")
    p.add_argument("--onnx", default=None, help="the exported graph (onnxruntime)")
    p.add_argument("--size", nargs=2, type=int, default=[300, 375])
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--device", choices=["cpu", "cuda"], default="cpu")
    p.add_argument("--images", type=int, default=3)
    args = p.parse_args(argv)
    import numpy as np
    import torch

    from ..model import build_model

    torch.set_num_threads(args.threads)
    height, width = args.size
    image = np.random.default_rng(0).standard_normal((1, 3, height, width)).astype(np.float32)
    if args.backend == "onnxruntime":
        from ..export import onnx_session, run_onnx

        base = _reset_peak()
        session = onnx_session(args.onnx, args.threads)
        for _ in range(args.images):
            run_onnx(session, image)
        result = {"peak_rss_mib": _peak_rss_mib(), "over_base_mib": _peak_rss_mib() - base}
    else:
        device = torch.device(args.device)
        base = _reset_peak()
        model = build_model(variant=args.variant, aux_heads=False).eval().to(device)
        x = torch.from_numpy(image).to(device)
        if device.type == "cuda":
            model, x = model.half(), x.half()
            torch.cuda.reset_peak_memory_stats()
        with torch.inference_mode():
            for _ in range(args.images):
                model(x)
        result = {"peak_rss_mib": _peak_rss_mib(), "over_base_mib": _peak_rss_mib() - base}
        if device.type == "cuda":
            torch.cuda.synchronize()
            result["cuda_peak_allocated_mib"] = torch.cuda.max_memory_allocated() / 2**20
            result["cuda_peak_reserved_mib"] = torch.cuda.max_memory_reserved() / 2**20
    result["whole_process_peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(json.dumps({"variant": args.variant, "backend": args.backend, "device": args.device,
                      "size": [height, width], **result}))
    return 0


def measure_peak_memory(variant: str, backend: str, size, onnx: str | None = None, threads: int = 2,
                        device: str = "cpu", timeout: float = 300.0) -> dict:
    cmd = [sys.executable, "-m", "ganav_core.bench.memory", "--variant", variant, "--backend", backend,
           "--size", str(size[0]), str(size[1]), "--threads", str(threads), "--device", device]
    if onnx:
        cmd += ["--onnx", str(onnx)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    if done.returncode != 0:
        tail = (done.stderr or done.stdout).strip().splitlines()[-1:] or ["no output"]
        return {"variant": variant, "backend": backend, "device": device, "error": tail[0][:200]}
    return json.loads(done.stdout.strip().splitlines()[-1])


if __name__ == "__main__":
    sys.exit(main())
