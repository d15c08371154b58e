"""`ganav bench all --out DIR`: every speed figure of the stack, measured in one run, as one markdown report.

Parts (each the benchmark of its own name where one exists, called with its own arguments and its
JSON read back, so `ganav bench NAME` and this report agree): the model table (parameters, GMACs,
img/s per variant and backend at 300 x 375 and at the 2-core 240 x 320, peak memory), the Segmenter
at the node's default 480 x 640 and at 240 x 320, the stack over DDS at 10 and 30 Hz (frames lost and
unanswered, camera stamp -> /cmd_vel latency; each camera with the shipped Fast DDS profile and
without it; a subprocess: the core stays ROS-free), costmap and planner update times,
synthetic sensor times and bag replay speed. With CUDA, torch fp16 GPU figures and a GPU stack
latency are added.
Writes DIR/benchmarks.md, DIR/all.json and each part's JSON in DIR/parts/.
"""
from __future__ import annotations

import argparse
import contextlib
import importlib
import io
import json
import subprocess
import sys
import time
from pathlib import Path

from ..errors import GanavError
from ..inference import FAST_INPUT_SIZE, shipped_input_size

PARTS = ("model", "memory", "segmentation", "stack", "costmap", "planner", "sim")
INT8_VARIANTS = ("ganav-r16", "segformer-b0")  # also timed with precision int8
MODEL_SIZES = ((300, 375), FAST_INPUT_SIZE)  # the paper's training crop, the node's 2-core input size


def add_arguments(p) -> None:
    p.add_argument("--out", default="out/bench_all", help="report folder (default out/bench_all)")
    p.add_argument("--checkpoint", default="", help="checkpoint the stack latency runs ('' = the shipped one)")
    p.add_argument("--skip", nargs="+", default=[], choices=PARTS, metavar="PART",
                   help=f"parts to leave out, of {', '.join(PARTS)}")
    p.add_argument("--quick", action="store_true", help="a tiny configuration (for tests): figures are rough")
    p.add_argument("--baseline", metavar="DIR", help="a checkout of earlier code (`git worktree add DIR REV`): "
                   "the model and Segmenter parts time it interleaved with this one, and the stack alternates its "
                   "processes with this one's: before beside after")


def call_benchmark(name: str, argv: list[str], parts_dir: Path) -> tuple[dict, str]:
    """Run `ganav bench NAME argv...` in this process: (its JSON, what it printed)."""
    module = importlib.import_module(f"ganav_core.bench.{name}")
    parser = argparse.ArgumentParser(prog=f"ganav bench {name}")
    module.add_arguments(parser)
    parser.add_argument("--json")
    path = parts_dir / f"{name}_{len(list(parts_dir.glob(name + '_*.json')))}.json"
    args = parser.parse_args([*argv, "--json", str(path)])
    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        module.run(args)
    return json.loads(path.read_text()), text.getvalue()


def _part(name: str, results: dict, timings: dict, fn, *a) -> None:
    print(f"[bench all] {name} ...", flush=True)
    start = time.perf_counter()
    try:
        results[name] = fn(*a)
    except GanavError as exc:  # one part failing must not lose the others
        results[name] = {"error": str(exc)}
    timings[name] = time.perf_counter() - start
    failed = f" (failed: {results[name]['error']})" if "error" in results[name] else ""
    print(f"[bench all] {name}: {timings[name]:.0f} s{failed}", flush=True)


def model_part(variants: list[str], quick: bool, parts_dir: Path, baseline: str | None = None) -> dict:
    from ..model import build_model
    from ..model.complexity import count_complexity

    complexity = {}
    for size in MODEL_SIZES:
        for variant in variants:
            row = count_complexity(build_model(variant=variant), *size, variant).as_dict()
            complexity[f"{variant}@{size[0]}x{size[1]}"] = row
    speed = {}
    for size in MODEL_SIZES:
        argv = ["--variant", *variants, "--size", str(size[0]), str(size[1])]
        argv += ["--rounds", "1", "--iterations", "1"] if quick else ["--rounds", "3"]  # 3: the 15-minute budget
        argv += ["--baseline", baseline] if baseline else []
        data, text = call_benchmark("model", argv, parts_dir)
        speed[f"{size[0]}x{size[1]}"] = {"results": data["results"], "printed": text, "threads": data["threads"],
                                         "rounds": data["rounds"]}
    return {"complexity": complexity, "speed": speed}


def memory_part(variants: list[str], parts_dir: Path, device: str = "cpu") -> dict:
    import tempfile

    from ..export import export_onnx
    from ..model import build_model
    from .memory import measure_peak_memory

    size = MODEL_SIZES[0]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for variant in variants:
            rows.append(measure_peak_memory(variant, "torch", size, device=device))
            if device == "cpu":
                onnx = export_onnx(build_model(variant=variant, aux_heads=False).eval(), Path(tmp) / f"{variant}.onnx",
                                   *size)
                rows.append(measure_peak_memory(variant, "onnxruntime", size, onnx=str(onnx)))
    return {"size": list(size), "device": device, "rows": rows}


def segmentation_part(variants: list[str], quick: bool, parts_dir: Path, baseline: str | None = None) -> dict:
    """The Segmenter at the node's default input size and at the 2-core alternative: {"HxW": figures}."""
    sizes = {}
    for size in (shipped_input_size(), FAST_INPUT_SIZE):
        argv = ["--variant", *variants, "--size", str(size[0]), str(size[1])]
        argv += ["--rounds", "1", "--iterations", "1"] if quick else ["--rounds", "3", "--iterations", "3"]
        argv += ["--baseline", baseline] if baseline else []
        argv += ["--int8", *[v for v in INT8_VARIANTS if v in variants]]
        data, text = call_benchmark("segmentation", argv, parts_dir)
        sizes[f"{size[0]}x{size[1]}"] = {**data, "printed": text}
    return {"sizes": sizes}


def stack_part(checkpoint: str, quick: bool, parts_dir: Path, device: str = "cpu") -> dict:
    path = parts_dir / f"stack_{device}.json"
    cmd = [sys.executable, "-m", "ganav_ros.latency_bench", "--json", str(path), "--checkpoint", checkpoint,
           "--device", device]
    if device == "cuda":
        cmd += ["--backend", "torch", "--bag", ""]
    if quick:
        cmd += ["--phase", "1.5", "--rounds", "1", "--warmup", "0.5", "--cameras", "jpeg", "--profiles", "with"]
    limit = 600 if quick else 1800  # six stack runs: three cameras, with and without the profile
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=limit)
    except FileNotFoundError as exc:
        raise GanavError(f"stack latency: cannot start {sys.executable}: {exc}") from exc
    except subprocess.TimeoutExpired as exc:
        raise GanavError(f"stack latency: did not finish within {limit} s") from exc
    if done.returncode != 0 or not path.is_file():
        lines = (done.stderr or done.stdout).strip().splitlines()
        raise GanavError(f"stack latency: {lines[-1][:300] if lines else 'exited with ' + str(done.returncode)}")
    return {**json.loads(path.read_text()), "printed": done.stdout}


def _one_stack_run(cmd: list[str], path: Path, what: str) -> dict:
    """One `latency_bench` run writing `path`; its first stack's figures (GanavError naming `what`)."""
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    except subprocess.TimeoutExpired as exc:
        raise GanavError(f"{what}: did not finish within 600 s") from exc
    if done.returncode != 0 or not path.is_file():
        lines = (done.stderr or done.stdout).strip().splitlines()
        raise GanavError(f"{what}: {lines[-1][:300] if lines else 'exited with ' + str(done.returncode)}")
    return json.loads(path.read_text())["stacks"][0]


def stack_before_after_part(checkpoint: str, quick: bool, parts_dir: Path, baseline: str) -> dict:
    """JPEG frames at 10 Hz through the baseline checkout's nodes and this one's, alternating (each run
    its own processes, the nodes started from their checkout, timed by this checkout's probe):
    camera to /cmd_vel and the node's inference."""
    if not (Path(baseline) / "ganav_ros" / "segmentation_node.py").is_file():
        raise GanavError(f"--baseline {baseline}: no ganav_ros/segmentation_node.py there, so no stack to time "
                         "(give a checkout's root, e.g. `git worktree add /tmp/base HEAD`)")
    cmd = [sys.executable, "-m", "ganav_ros.latency_bench", "--checkpoint", checkpoint, "--cameras", "jpeg",
           "--profiles", "with", "--rates", "10", "--bag", ""]
    cmd += ["--phase", "1.5", "--rounds", "1", "--warmup", "0.5"] if quick else ["--phase", "10", "--rounds", "3"]
    runs = []
    for i in range(1 if quick else 2):
        for which, nodes in (("before", ["--nodes-from", str(Path(baseline).resolve())]), ("after", [])):
            path = parts_dir / f"stack_{which}_{i}.json"
            stack = _one_stack_run([*cmd, *nodes, "--json", str(path)], path, f"stack before/after ({which})")
            figures = next(iter(stack["by_rate"].values()))
            runs.append({"which": which, "nodes_from": stack.get("nodes_from") or "",
                         "segmentation_node": stack.get("segmentation_node") or {},
                         "camera_to_cmd_vel": figures["camera_to_cmd_vel"],
                         "budget": figures.get("budget"), "unanswered_pct": figures.get("unanswered_pct"),
                         "lost_pct": figures.get("lost_pct")})
    return {"baseline": str(baseline), "phase_s": float(cmd[cmd.index("--phase") + 1]),
            "rounds": int(cmd[cmd.index("--rounds") + 1]), "runs": runs}


def stack_composed_part(checkpoint: str, quick: bool, parts_dir: Path) -> dict:
    """JPEG frames at 10 and 30 Hz through the nodes as three processes and composed in one
    (`ganav-ros launch --composed`), alternating run by run: camera to /cmd_vel and the node's inference."""
    cmd = [sys.executable, "-m", "ganav_ros.latency_bench", "--checkpoint", checkpoint, "--cameras", "jpeg",
           "--profiles", "with", "--rates", "10", "30", "--bag", ""]
    cmd += ["--phase", "1.5", "--rounds", "1", "--warmup", "0.5"] if quick else ["--phase", "10", "--rounds", "2"]
    runs = []
    for i in range(1 if quick else 2):
        for mode in ("separate", "composed"):
            path = parts_dir / f"stack_{mode}_{i}.json"
            stack = _one_stack_run([*cmd, "--json", str(path), *(["--composed"] if mode == "composed" else [])],
                                   path, f"stack composed ({mode})")
            memory = list((stack.get("memory_pss_mib") or {}).values())
            for rate, figures in stack["by_rate"].items():
                runs.append({"mode": mode, "rate_hz": float(rate), "camera_to_cmd_vel": figures["camera_to_cmd_vel"],
                             "budget": figures.get("budget"), "unanswered_pct": figures.get("unanswered_pct"),
                             "lost_pct": figures.get("lost_pct"),
                             "memory_pss_mib": sum(memory) if memory and None not in memory else None})
    return {"phase_s": float(cmd[cmd.index("--phase") + 1]), "rounds": int(cmd[cmd.index("--rounds") + 1]),
            "runs": runs}


def bounded_part(checkpoint: str, quick: bool, parts_dir: Path) -> dict:
    """JPEG frames at 30 Hz, 3x what the segmenter keeps up with, for one long phase: does latency grow?"""
    path = parts_dir / "stack_bounded.json"
    seconds = "3" if quick else "60"
    cmd = [sys.executable, "-m", "ganav_ros.latency_bench", "--json", str(path), "--checkpoint", checkpoint,
           "--cameras", "jpeg", "--profiles", "with", "--rates", "30", "--phase", seconds, "--rounds", "1",
           "--bag", ""] + (["--warmup", "0.5"] if quick else [])
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    except subprocess.TimeoutExpired as exc:
        raise GanavError("bounded latency: did not finish within 600 s") from exc
    if done.returncode != 0 or not path.is_file():
        lines = (done.stderr or done.stdout).strip().splitlines()
        raise GanavError(f"bounded latency: {lines[-1][:300] if lines else 'exited with ' + str(done.returncode)}")
    return {**json.loads(path.read_text()), "printed": done.stdout}


def simple_part(name: str, argv: list[str], parts_dir: Path) -> dict:
    data, text = call_benchmark(name, argv, parts_dir)
    return {**data, "printed": text}


def gpu_model_part(variants: list[str], quick: bool) -> dict:
    """torch fp16 img/s per variant on the GPU at both sizes, interleaved, and peak GPU memory."""
    import torch

    from ..model import build_model
    from .memory import measure_peak_memory
    from .timing import interleaved_rates

    device = torch.device("cuda")
    models = {v: build_model(variant=v, aux_heads=False).eval().half().to(device) for v in variants}
    speed = {}
    for size in MODEL_SIZES:
        x = torch.randn(1, 3, *size, device=device, dtype=torch.half)

        def call(model, x=x):
            with torch.inference_mode():
                model(x)
            torch.cuda.synchronize()

        rates = interleaved_rates({v: (lambda m=m: call(m)) for v, m in models.items()},
                                  1 if quick else 5, 2 if quick else 30, warmup=3)
        speed[f"{size[0]}x{size[1]}"] = rates
    memory = [measure_peak_memory(v, "torch", MODEL_SIZES[0], device="cuda") for v in variants]
    return {"device": torch.cuda.get_device_name(0), "speed": speed, "memory": memory}


def run(args) -> int:
    from ..model import VARIANTS
    from .all_report import environment, write_report

    out = Path(args.out)
    parts_dir = out / "parts"
    parts_dir.mkdir(parents=True, exist_ok=True)
    for old in parts_dir.glob("*.json"):
        old.unlink()
    quick = args.quick
    variants = ["ganav-r32"] if quick else list(VARIANTS)
    started = time.time()
    results: dict = {}
    timings: dict = {}
    skip = set(args.skip)
    # Order matters: the sensor and costmap benchmarks pin this process to one thread at the end.
    if "model" not in skip:
        _part("model", results, timings, model_part, variants, quick, parts_dir, args.baseline)
    if "memory" not in skip:
        _part("memory", results, timings, memory_part, variants, parts_dir)
    if "segmentation" not in skip:
        _part("segmentation", results, timings, segmentation_part, variants, quick, parts_dir, args.baseline)
    if "stack" not in skip:
        _part("stack", results, timings, stack_part, args.checkpoint, quick, parts_dir)
        _part("stack_bounded", results, timings, bounded_part, args.checkpoint, quick, parts_dir)
        _part("stack_composed", results, timings, stack_composed_part, args.checkpoint, quick, parts_dir)
        if args.baseline:
            _part("stack_before_after", results, timings, stack_before_after_part, args.checkpoint, quick,
                  parts_dir, args.baseline)
    cuda = _cuda_available()
    if cuda:
        _part("gpu_model", results, timings, gpu_model_part, variants, quick)
        if "stack" not in skip:
            _part("gpu_stack", results, timings, stack_part, args.checkpoint, quick, parts_dir, "cuda")
    if "costmap" not in skip:
        costmap_argv = ((["--updates", "5"] if quick else []) + (["--baseline", args.baseline] if args.baseline else [])
                        + (["--checkpoint", str(args.checkpoint)] if args.checkpoint else []))
        _part("costmap", results, timings, simple_part, "costmap", costmap_argv, parts_dir)
    if "planner" not in skip:
        _part("planner", results, timings, simple_part, "planner", ["--repeats", "2"] if quick else [], parts_dir)
    if "sim" not in skip:
        sim_argv = ["--scenario", "trail", "--frames", "2"] if quick else ["--runs", "2"]
        _part("sim", results, timings, simple_part, "sim", sim_argv, parts_dir)
    total = time.time() - started
    meta = {**environment(), "started": time.strftime("%Y-%m-%d %H:%M %Z", time.localtime(started)),
            "total_s": total, "part_s": timings, "quick": quick, "baseline": args.baseline,
            "command": "ganav bench all " + " ".join(sys.argv[3:]) if sys.argv[1:3] == ["bench", "all"] else
            "ganav bench all --out " + str(out)}
    report = write_report(out / "benchmarks.md", results, meta)
    (out / "all.json").write_text(json.dumps({"meta": meta, "results": _without_printed(results)}, indent=1,
                                             default=str))
    print(report)
    print(f"wrote {out / 'benchmarks.md'} and {out / 'all.json'} in {total:.0f} s")
    if args.json:
        Path(args.json).write_text(json.dumps({"meta": meta, "results": _without_printed(results)}, indent=1,
                                              default=str))
    return 0


def _without_printed(value):
    if isinstance(value, dict):
        return {k: _without_printed(v) for k, v in value.items() if k != "printed"}
    if isinstance(value, list):
        return [_without_printed(v) for v in value]
    return value


def _cuda_available() -> bool:
    import torch

    return bool(torch.cuda.is_available())
