"""The markdown report of `ganav bench all`: one section per part, the paper's figures beside ours."""
from __future__ import annotations

import contextlib
import math
import os
import platform
from pathlib import Path

from .latency_figures import side_by_side
from .machine import cpu_model, usable_cores

# The GA-Nav paper's complexity table (Guan et al., RA-L 2022): params (M), GFLOPs (mmcv MACs at
# 688 x 550), inference memory (MiB), img/s on one RTX 2080.
PAPER_MODEL = {"ganav-r8": (6.94, 18.69, 1415, 65.53), "ganav-r16": (6.57, 7.7, 1121, 76.20),
               "ganav-r32": (6.21, 4.54, 1131, 76.74), "segformer-b0": (3.72, 9.29, 1143, 73.49)}


def environment() -> dict:
    import cv2
    import numpy
    import torch

    try:
        import onnxruntime

        ort = onnxruntime.__version__
    except ImportError:
        ort = "not installed"
    memory_gib = None
    with contextlib.suppress(ValueError, OSError, AttributeError):
        memory_gib = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
    cuda = torch.cuda.get_device_name(0) if torch.cuda.is_available() else None
    return {"cpu": cpu_model(), "cores": usable_cores(),
            "memory_gib": memory_gib, "os": f"{platform.system()} {platform.release()}",
            "python": platform.python_version(), "torch": torch.__version__, "onnxruntime": ort,
            "opencv": cv2.__version__, "numpy": numpy.__version__, "cuda_device": cuda,
            "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None}


def _f(value, digits: int = 1) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return f"{value:.{digits}f}"


def _table(header: list[str], rows: list[list]) -> list[str]:
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + \
           ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]


def _failed(part: dict | None) -> str | None:
    if part is None:
        return "not measured (skipped)"
    return f"not measured: {part['error']}" if "error" in part else None


def _model_section(results: dict) -> list[str]:
    model, memory = results.get("model"), results.get("memory")
    lines = ["## Model", ""]
    problem = _failed(model)
    if problem:
        return lines + [problem, ""]
    speed = model["speed"]
    sizes = list(speed)
    rate = {(r["variant"], r["backend"], size): r["img_per_s"] for size in sizes for r in speed[size]["results"]
            if r.get("code", "current") == "current"}
    mem = {}
    if memory and "rows" in memory:
        mem = {(r["variant"], r["backend"]): r for r in memory["rows"]}
    variants = list(dict.fromkeys(r["variant"] for r in speed[sizes[0]]["results"]))
    any_speed = speed[sizes[0]]
    lines += [f"Batch 1, {any_speed['threads']} threads, random weights (speed does not depend on them); every "
              f"variant and backend measured interleaved in one run per size, img/s the median of "
              f"{any_speed['rounds']} rounds. GMACs as the paper's tooling counts them (conv, linear, norm, "
              "activation modules; `+ attn` adds the attention matmuls). Peak memory: a fresh process segments "
              "3 images at 300 x 375; RSS above the process before the model was built (whole-process peak "
              "RSS in brackets). The paper's figures: RTX 2080 GPU, 688 x 550.", ""]
    header = ["variant", "params M"] + [f"GMACs {s} (+ attn)" for s in sizes] + \
             [f"{b} img/s {s}" for s in sizes for b in ("torch", "onnxruntime")] + \
             ["torch MiB", "onnxruntime MiB", "paper params M", "paper GFLOPs", "paper MiB", "paper img/s"]
    rows = []
    for v in variants:
        c = [model["complexity"].get(f"{v}@{s}") for s in sizes]
        row = [v, _f(c[0]["params"] / 1e6, 2) if c[0] else "-"]
        row += [f"{_f(ci['gmacs_modules'], 2)} (+ {_f(ci['gmacs_attention'], 2)})" if ci else "-" for ci in c]
        row += [_f(rate.get((v, b, s))) for s in sizes for b in ("torch", "onnxruntime")]
        for b in ("torch", "onnxruntime"):
            m = mem.get((v, b))
            row.append(f"{_f(m['over_base_mib'], 0)} ({_f(m['peak_rss_mib'], 0)})" if m and "over_base_mib" in m
                       else ("-" if not m else "failed"))
        paper = PAPER_MODEL.get(v)
        row += [str(x) for x in paper] if paper else ["-"] * 4
        rows.append(row)
    return lines + _table(header, rows) + [""] + _before_after_model(speed)


def _before_after_model(speed: dict) -> list[str]:
    """With `--baseline`: img/s of the earlier code beside today's, and each one's ratio to SegFormer-B0."""
    found = [(size, r) for size, part in speed.items() for r in part["results"] if "code" in r]
    if not found:
        return []
    by = {(size, r["variant"], r["backend"], r["code"]): r for size, r in found}
    rows = []
    for size, r in found:
        if r["code"] != "current":
            continue
        base = by[(size, r["variant"], r["backend"], "baseline")]
        rows.append([size.replace("x", " x "), r["variant"], r["backend"], _f(base["img_per_s"]), _f(r["img_per_s"]),
                     _f(r["speedup_over_baseline"], 2), _f(base["ratio_to_segformer_b0"], 2),
                     _f(r["ratio_to_segformer_b0"], 2)])
    return ["Before and after: the same networks built by the baseline checkout's code and by this one, "
            "timed interleaved in the same run (same weights; `x segformer-b0` compares each code with its own "
            "SegFormer-B0).", ""] + _table(
        ["input", "variant", "backend", "before img/s", "after img/s", "speed-up", "before x segformer-b0",
         "after x segformer-b0"], rows) + [""]


def _segmentation_section(results: dict) -> list[str]:
    seg = results.get("segmentation")
    lines = ["## Segmenter at the node's input sizes", ""]
    problem = _failed(seg)
    if problem:
        return lines + [problem, ""]
    for _name, part in seg["sizes"].items():
        lines += [f"`Segmenter` (resize, normalise, network, bilinear upsampling, argmax) on {part['frame'][1]} x "
                  f"{part['frame'][0]} camera frames at network input {part['input_size'][0]} x "
                  f"{part['input_size'][1]}, {part['threads']} threads, every variant and backend interleaved.", ""]
        if any("code" in r for r in part["results"]):
            base = {(r["variant"], r["backend"]): r for r in part["results"] if r["code"] == "baseline"}
            base.update({(v, "onnxruntime int8"): r for (v, b), r in list(base.items()) if b == "onnxruntime"})
            rows = [[r["variant"], r["backend"], _f(base[(r["variant"], r["backend"])]["img_per_s"]),
                     _f(r["img_per_s"]), _f(r["speedup_over_baseline"], 2), _f(r["latency_median_ms"]),
                     _f(r["latency_p95_ms"]), _f(r.get("cpu_after_ms"))]
                    for r in part["results"] if r["code"] == "current"]
            lines += _table(["variant", "backend", "before img/s", "after img/s", "speed-up", "after median ms",
                             "after p95 ms", "after CPU ms idle"], rows) + [""]
            lines += ["(`before`: the baseline checkout's Segmenter, fp32, its onnxruntime threads sleeping between "
                      "operators like this checkout's, so that sessions interleaved in one process do not busy-wait "
                      "on each other's cores; an `onnxruntime int8` row's speed-up is over that fp32 onnxruntime "
                      f"Segmenter. CPU ms idle: the process's CPU time in the {_idle_gap(part)} ms after a frame, "
                      "threads waiting for the next.)", ""]
            continue
        rows = [[r["variant"], r["backend"], _f(r["img_per_s"]), _f(r["latency_median_ms"]), _f(r["latency_p95_ms"]),
                 _f(r.get("cpu_after_ms"))] for r in part["results"]]
        lines += _table(["variant", "backend", "img/s", "median ms", "p95 ms", "CPU ms idle"], rows) + [""]
        lines += [f"(CPU ms idle: the process's CPU time in the {_idle_gap(part)} ms after a frame, threads waiting "
                  "for the next.)", ""]
    return lines


def _idle_gap(part: dict) -> str:
    return _f(part.get("idle_gap_ms"), 0)


def _stack_rows(stacks: list[dict]) -> list[tuple[str, str, dict, dict]]:
    """(camera, rate, figures with the profile, figures without) per camera and rate; {} where not run."""
    return side_by_side(stacks, lambda s: f"{s['encoding']} {s['width']} x {s['height']} "
                                          f"({s['image_bytes'] / 1e3:.0f} kB)")


def _stack_cells(r: dict) -> list[str]:
    if not r:
        return ["-"] * 4
    latency = r["camera_to_cmd_vel"]
    return [_f(r.get("lost_pct")), _f(r.get("unanswered_pct")), _f(latency["median_ms"], 0), _f(latency["p95_ms"], 0)]


def _stack_section(results: dict, key: str = "stack", title: str = "Stack latency over DDS") -> list[str]:
    part = results.get(key)
    lines = [f"## {title}", ""]
    problem = _failed(part)
    if problem:
        return lines + [problem, ""]
    stacks = part.get("stacks") or []
    if not stacks:
        return lines + ["not measured", ""]
    s = stacks[0]
    p = s["node_params"]
    load = part.get("load_average")
    cameras = list(dict.fromkeys(("raw rgb8" if c["encoding"] == "rgb8" else "JPEG quality 90")
                                 + f" at {c['width']} x {c['height']}" for c in stacks))
    rounds = f"{s['rounds']} round{'s' if s['rounds'] != 1 else ''}"
    lines += [f"segmentation_node, costmap_node and planner_node as processes on localhost DDS ({s['robot']}, "
              f"segmentation {p['backend']} on {p['device']}, {p['threads']} threads, input "
              f"{p['input_size'][0]} x {p['input_size'][1]}); a probe publishes camera frames ({', '.join(cameras)}; "
              "the synthetic camera rendered at each size) with CameraInfo, a 16-beam LiDAR scan at 10 Hz, odometry "
              f"at 50 Hz and the goal, stamped as they go out; input rates interleaved, {rounds} of "
              f"{s['phase_s']:g} s per rate. Each camera runs with every process (nodes and probe) started with "
              "`FASTRTPS_DEFAULT_PROFILES_FILE` set to params/dds/fastdds_large_frames.xml (\"profile\"), and "
              "with no profile at all (Fast DDS's 512 kB shared-memory segments)."
              + (f" Load average at the start {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f}." if load else ""), "",
              "- lost: frames that never reached segmentation_node, as a % of the frames published (its "
              "/diagnostics `received` counter against the frames sent; the frames its `lost` counter, gaps in "
              "the publication sequence numbers, counts);",
              "- unanswered: frames without a /ganav/groups answer (lost ones and those the node replaced by a newer "
              "frame before segmenting them: it keeps only the newest);",
              "- latency: the first /cmd_vel after the first costmap that followed the frame's group mask, minus "
              "the frame's stamp (the costmap publishes right after a mask and the planner commands on each "
              "costmap, so no timer is waited for). Arrivals are when the probe's DDS reader received each message "
              "(the RMW's received_timestamp), not when the probe's own Python callbacks ran.", ""]
    figures = ("lost %", "unanswered %", "median ms", "p95 ms")
    header = ["camera", "rate", *(f"profile: {f}" for f in figures), *(f"no profile: {f}" for f in figures)]
    rows = [[camera, f"{float(rate):g} Hz", *_stack_cells(with_), *_stack_cells(without)]
            for camera, rate, with_, without in _stack_rows(stacks)]
    return (lines + _table(header, rows) + [""] + _budget_lines(stacks) + _bounded_lines(results.get("stack_bounded"))
            + _composed_stack_lines(results.get("stack_composed"))
            + _before_after_stack_lines(results.get("stack_before_after")))


def _composed_stack_lines(part: dict | None) -> list[str]:
    """Three processes against one (ganav_stack), alternating: one row per run and rate."""
    if part is None:
        return []
    problem = _failed(part)
    if problem:
        return [f"Composed stack: {problem}", ""]
    rows = []
    for run in part["runs"]:
        budget = run.get("budget") or {}
        latency = run["camera_to_cmd_vel"]
        stages = budget.get("stages_ms") or {}
        rows.append([run["mode"], f"{run['rate_hz']:g} Hz", _f(latency["median_ms"], 0), _f(latency["p95_ms"], 0),
                     _f(budget.get("inference_ms"), 0), _f(stages.get("mask and costmap transport"), 0),
                     _f(budget.get("ratio_to_inference"), 2), _f(run.get("unanswered_pct")), _f(run.get("lost_pct")),
                     _f(run.get("memory_pss_mib"), 0)])
    return ([f"One process or three: JPEG at 10 and 30 Hz with the profile, {part['rounds']} rounds of "
             f"{part['phase_s']:g} s per rate, the three nodes as processes of their own (`separate`) and composed "
             "in one (`composed`, `ganav-ros launch --composed`), alternating run by run; memory: the node "
             "processes' proportional set size (shared pages split among the processes sharing them) at the "
             "end of the run:", ""]
            + _table(["nodes", "rate", "camera to /cmd_vel median ms", "p95 ms", "inference median ms",
                      "mask and costmap transport ms", "x inference", "unanswered %", "lost %", "memory MiB"], rows)
            + [""])


def _before_after_stack_lines(part: dict | None) -> list[str]:
    """The baseline checkout's stack and this one's, alternating: one row per run."""
    if part is None:
        return []
    problem = _failed(part)
    if problem:
        return [f"Stack before and after: {problem}", ""]
    rows = []
    for n, run in enumerate(part["runs"], 1):
        budget = run.get("budget") or {}
        latency = run["camera_to_cmd_vel"]
        rows.append([str(n), run["which"], _f(latency["median_ms"], 0), _f(latency["p95_ms"], 0),
                     _f(budget.get("inference_ms"), 0), _f(budget.get("ratio_to_inference"), 2),
                     _f(run.get("unanswered_pct")), _f(run.get("lost_pct"))])
    return ([f"Before and after: JPEG at 10 Hz with the profile, {part['rounds']} rounds of {part['phase_s']:g} s, "
             f"through the baseline checkout's nodes (`{part['baseline']}`) and this one's, alternating run by "
             "run (each run its own processes, the nodes started from their checkout and timed by this one's "
             "probe):", ""]
            + _table(["run", "code", "camera to /cmd_vel median ms", "p95 ms", "inference median ms",
                      "x inference", "unanswered %", "lost %"], rows) + [""])


def _bounded_lines(part: dict | None) -> list[str]:
    """The long 30 Hz phase: latency at its start and end, and its trend."""
    if not part or "error" in part or not part.get("stacks"):
        return [f"30 Hz bounded run: {_failed(part) or 'not measured'}", ""] if part is not None else []
    s = part["stacks"][0]
    figures = next(iter(s["by_rate"].values()))
    drift = (figures.get("drift") or [{}])[0]
    if drift.get("slope_ms_per_s") is None:
        return ["30 Hz bounded run: too few answered frames to tell", ""]
    return [f"Bounded at 30 Hz: JPEG frames at 30 Hz (the segmenter answers about a third of them, keeping only the "
            f"newest) for {drift['seconds']:.0f} s in one phase: camera to /cmd_vel median "
            f"{_f(drift['first_third_median_ms'], 0)} ms over the first third of the answered frames and "
            f"{_f(drift['last_third_median_ms'], 0)} ms over the last, a trend of {drift['slope_ms_per_s']:+.2f} ms "
            f"per second (p95 {_f(figures['camera_to_cmd_vel']['p95_ms'], 0)} ms over the whole phase; "
            f"{_f(figures.get('unanswered_pct'))} % unanswered, {_f(figures.get('lost_pct'))} % lost).", ""]


def _budget_lines(stacks: list[dict]) -> list[str]:
    """Where a frame's time goes (with the profile), from the probe's legs and the nodes' own timings."""
    rows, stages = [], None
    for camera, rate, with_, _ in _stack_rows(stacks):
        budget = with_.get("budget") if with_ else None
        if not budget:
            continue
        stages = stages or list(budget["stages_ms"])
        rows.append([camera, f"{float(rate):g} Hz", *(_f(budget["stages_ms"].get(k), 0) for k in stages),
                     _f(budget["camera_to_cmd_vel_ms"], 0), _f(budget["ratio_to_inference"], 2)])
    if not rows:
        return []
    return (["Where a frame's time goes, with the profile (medians in ms: the probe's legs camera -> mask -> "
             "costmap -> /cmd_vel split by the nodes' own /diagnostics timings, read at the end of the rate's last "
             "phase and covering that phase's frames alone; medians of separate stages need not add up exactly):",
             ""]
            + _table(["camera", "rate", *stages, "camera to /cmd_vel", "x inference"], rows) + [""])


def _costmap_planner_section(results: dict) -> list[str]:
    lines = ["## Costmap and planner updates", ""]
    cm = results.get("costmap")
    problem = _failed(cm)
    if problem:
        lines += [f"Costmap: {problem}", ""]
    else:
        lines += [f"Costmap (`ganav bench costmap`, one thread): a {cm['width']} x {cm['height']} group mask plus a "
                  f"{cm['points']}-point scan into {cm['rows']} x {cm['cols']} cells ({cm['projection']} "
                  "projection), the window moving along the route.", ""]
        steps = [k for k in ("scan", "mask", "grid", "total", "total_cpu") if k in cm]
        if "baseline" in cm:  # the baseline checkout's costmap, interleaved update by update
            rows = [[k, _f(cm[f"baseline_{k}"]["median_ms"], 2), _f(cm[k]["median_ms"], 2), _f(cm[k]["p90_ms"], 2),
                     _f(cm[f"baseline_{k}"]["median_ms"] / max(cm[k]["median_ms"], 1e-9), 2)] for k in steps]
            lines += _table(["step", "before median ms", "after median ms", "after p90 ms", "speed-up"], rows) + [""]
            lines += [f"(`before`: the costmap of the baseline checkout `{cm['baseline']}`, the same inputs, "
                      "interleaved with this one's.)", ""]
        else:
            rows = [[k, _f(cm[k]["median_ms"], 2), _f(cm[k]["p90_ms"], 2)] for k in steps]
            lines += _table(["step", "median ms", "p90 ms"], rows) + [""]
        if "segmenter_ratio" in cm:
            seg = cm["segmenter_spec"]
            lines += [f"Beside it, interleaved update by update on every core as the node runs it, the node's "
                      f"Segmenter ({seg['variant']}, {seg['backend']}, {seg['threads']} threads, network input "
                      f"{seg['input_size'][0]} x {seg['input_size'][1]}) on the synthetic camera's frames: "
                      f"{_f(cm['segmenter']['median_ms'])} ms median back to back (and "
                      f"{_f(cm.get('segmenter_after_update', {}).get('median_ms'))} ms on a frame right after an "
                      f"update, as in the node), so an update takes **{_f(cm['segmenter_ratio'], 2)}x** the "
                      "back-to-back inference (target at most 0.5x).", ""]
    pl = results.get("planner")
    problem = _failed(pl)
    if problem:
        return lines + [f"Planner: {problem}", ""]
    lines += [f"Planner (`ganav bench planner`, one thread): replans on a {pl['size']} x {pl['size']} costmap at "
              f"{pl['resolution']} m ({pl['robot']}); controller step = one dynamic-window command "
              f"({pl['samples']} rollouts).", ""]
    rows = [[goal, _f(r["replan"]["median_ms"]), _f(r["replan"]["p90_ms"]), _f(r["prepare"]["median_ms"]),
             _f(r["search_and_smooth"]["median_ms"]), _f(r["path_length_m"])] for goal, r in pl["replan"].items()]
    rows.append(["controller step", _f(pl["controller_step"]["median_ms"], 2), _f(pl["controller_step"]["p90_ms"], 2),
                 "", "", ""])
    return lines + _table(["goal", "median ms", "p90 ms", "inflate ms", "search+smooth ms", "path m"], rows) + [""]


def _sim_replay_section(results: dict) -> list[str]:
    lines = ["## Synthetic sensors and bag replay", ""]
    sim = results.get("sim")
    problem = _failed(sim)
    if problem:
        lines += [f"Sensors: {problem}", ""]
    else:
        lines += [f"`ganav bench sim`, one thread: a {sim['width']} x {sim['height']} camera frame and a LiDAR scan "
                  "(16 beams, 0.2 degree azimuth steps) along each scenario's route; median (p90) ms.", ""]
        rows = [[r["scenario"]] + [f"{_f(r[k]['median_ms'])} ({_f(r[k]['p90_ms'], 0)})"
                                   for k in ("camera_wall", "camera_cpu", "lidar_wall", "lidar_cpu")]
                + [_f(r["points_per_scan"], 0)] for r in sim["rows"]]
        lines += _table(["scenario", "camera wall", "camera cpu", "LiDAR wall", "LiDAR cpu", "points"], rows) + [""]
    stack = results.get("stack") or {}
    replay = stack.get("replay")
    if replay:
        lines += [f"Bag replay (`ganav-ros replay {Path(replay['bag']).name} --max` into a recorder of all its "
                  f"topics): {replay['messages']} messages, {replay['bag_duration_s']:.1f} s of bag in "
                  f"{replay['wall_s']:.2f} s = **{replay['x_real_time']:.1f}x real time**, "
                  f"{replay['messages_per_s']:.0f} messages/s, {replay['mb_per_s']:.1f} MB/s.", ""]
    else:
        lines += ["Bag replay: not measured" + (f" ({stack['error']})" if "error" in stack else "") + ".", ""]
    return lines


def _gpu_section(results: dict) -> list[str]:
    gpu = results.get("gpu_model")
    if gpu is None:
        return []
    lines = ["## GPU", ""]
    problem = _failed(gpu)
    if problem:
        return lines + [problem, ""]
    lines += [f"{gpu['device']}: torch fp16, batch 1, variants interleaved; peak allocated GPU memory at "
              "300 x 375.", ""]
    sizes = list(gpu["speed"])
    mem = {m["variant"]: m for m in gpu["memory"]}
    rows = [[v] + [_f(gpu["speed"][s][v]["median"]) for s in sizes]
            + [_f(mem.get(v, {}).get("cuda_peak_allocated_mib"), 0)]
            + [str(PAPER_MODEL[v][3]) if v in PAPER_MODEL else "-"] for v in gpu["speed"][sizes[0]]]
    lines += _table(["variant"] + [f"img/s {s}" for s in sizes] + ["peak MiB", "paper img/s (RTX 2080)"], rows)
    return lines + [""] + _stack_section(results, "gpu_stack", "Stack latency over DDS, segmentation on the GPU")


def write_report(path: Path, results: dict, meta: dict) -> str:
    mem = f", {meta['memory_gib']:.0f} GiB RAM" if meta.get("memory_gib") else ""
    load = meta.get("load_average")
    lines = ["# Performance report", "",
             f"Measured {meta['started']} on {meta['cpu']} ({meta['cores']} cores{mem}, {meta['os']}); Python "
             f"{meta['python']}, torch {meta['torch']}, onnxruntime {meta['onnxruntime']}, OpenCV {meta['opencv']}; "
             + (f"GPU {meta['cuda_device']}." if meta.get("cuda_device") else "no CUDA device.")
             + (f" Load average at the start {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f}: other jobs shared "
                "the CPU, so compare figures measured side by side (interleaved), not absolute rates." if load else ""),
             "", f"Made by `{meta['command']}` in {meta['total_s'] / 60:.1f} min"
             + (" (`--quick`: a tiny configuration, rough figures)." if meta.get("quick") else "."), ""]
    for section in (_model_section, _segmentation_section, _stack_section, _costmap_planner_section,
                    _sim_replay_section, _gpu_section):
        lines += section(results)
    lines += ["## Time per part", ""]
    lines += _table(["part", "seconds"], [[k, _f(v, 0)] for k, v in meta["part_s"].items()]) + [""]
    text = "\n".join(lines)
    Path(path).write_text(text)
    return text
