"""The stack latency benchmark's figures from arrival times (pure numpy; `ganav_ros.latency_bench`
measures them over DDS).

All times are integer nanoseconds. A camera frame's latency is the first /cmd_vel after the first
costmap that arrived after its group mask, minus the frame's stamp.
"""
from __future__ import annotations

import math

import numpy as np

COUNTERS = ("received", "processed", "dropped", "lost")  # segmentation_node's /diagnostics counters


def _first_after(times: np.ndarray, t: np.ndarray) -> np.ndarray:
    """For each t, the first of the sorted `times` strictly after it (NaN when none)."""
    i = np.searchsorted(times, t, side="right")
    out = np.full(len(t), np.nan)
    ok = i < len(times)
    out[ok] = times[i[ok]]
    return out


def _stats(values_ns) -> dict:
    ms = np.asarray(values_ns, float) / 1e6
    if not ms.size:
        return {"median_ms": None, "p95_ms": None}
    return {"median_ms": float(np.median(ms)), "p95_ms": float(np.percentile(ms, 95))}


def phase_figures(frames, groups, costmaps, commands, first: int, last: int) -> dict:
    """Latency figures of the camera frames stamped in [first, last] (all times in ns)."""
    frames = np.asarray([f for f in frames if first <= f <= last], np.int64)
    answered = {}
    for arrival, stamp in groups:
        if first <= stamp <= last and stamp not in answered:
            answered[stamp] = arrival
    stamps = np.asarray(sorted(answered), np.int64)
    g = np.asarray([answered[s] for s in stamps], float)
    k = _first_after(np.asarray(sorted(a for a, _ in costmaps), float), g)
    c = _first_after(np.asarray(sorted(commands), float), k)
    done = np.isfinite(c)
    published = int(frames.size)
    return {"frames": published, "answered": int(stamps.size),
            "unanswered_pct": 100.0 * (1 - stamps.size / published) if published else None,
            "camera_to_cmd_vel": _stats(c[done] - stamps[done]), "camera_to_groups": _stats(g - stamps),
            "groups_to_costmap": _stats((k - g)[np.isfinite(k)]), "costmap_to_cmd_vel": _stats((c - k)[done]),
            "drift": latency_drift(stamps[done], c[done] - stamps[done])}


def latency_drift(stamps_ns: np.ndarray, latency_ns: np.ndarray) -> dict:
    """Whether latency grows over a phase (a queue filling up): the median of its first and last third
    of frames and the least-squares slope, ms of latency per second of the phase."""
    stamps, ms = np.asarray(stamps_ns, float), np.asarray(latency_ns, float) / 1e6
    if ms.size < 6:
        return {"first_third_median_ms": None, "last_third_median_ms": None, "slope_ms_per_s": None}
    third = ms.size // 3
    slope = np.polyfit((stamps - stamps[0]) / 1e9, ms, 1)[0]
    return {"first_third_median_ms": float(np.median(ms[:third])),
            "last_third_median_ms": float(np.median(ms[-third:])),
            "slope_ms_per_s": float(slope), "seconds": float((stamps[-1] - stamps[0]) / 1e9)}


def loss_figures(published: int, before: dict[str, int], after: dict[str, int]) -> dict:
    """Frames of one phase that never reached the node, from its counters before and after the phase."""
    delta = {key: after[key] - before[key] for key in COUNTERS}
    not_received = max(published - delta["received"], 0)
    return {"lost": not_received, "lost_pct": 100.0 * not_received / published if published else None,
            "node_counters": delta}


def merge_phases(phases: list[dict]) -> dict:
    """Phases of one rate together: counts summed, medians and p95 as the frame-weighted mean of the phases."""
    frames = sum(p["frames"] for p in phases)
    answered = sum(p["answered"] for p in phases)
    out = {"frames": frames, "answered": answered,
           "unanswered_pct": 100.0 * (1 - answered / frames) if frames else None}
    if all("lost" in p for p in phases):
        lost = sum(p["lost"] for p in phases)
        out["lost"] = lost
        out["lost_pct"] = 100.0 * lost / frames if frames else None
        out["node_counters"] = {key: sum(p["node_counters"][key] for p in phases) for key in COUNTERS}
    for key in ("camera_to_cmd_vel", "camera_to_groups", "groups_to_costmap", "costmap_to_cmd_vel"):
        out[key] = {}
        for stat in ("median_ms", "p95_ms"):
            values = [(p[key][stat], p["answered"]) for p in phases if p[key][stat] is not None]
            weight = sum(w for _, w in values)
            out[key][stat] = sum(v * w for v, w in values) / weight if weight else None
    out["drift"] = [p["drift"] for p in phases if "drift" in p]
    return out


def side_by_side(stacks: list[dict], label) -> list[tuple[str, str, dict, dict]]:
    """(camera label, rate, figures with the profile, figures without) per camera and rate, {} where
    not measured; `label(stack)` names a stack's camera."""
    rows: dict[tuple[str, str], dict[str, dict]] = {}
    for s in stacks:
        for rate, figures in s["by_rate"].items():
            rows.setdefault((label(s), rate), {})[s["profile"]] = figures
    return [(camera, rate, got.get("with", {}), got.get("without", {})) for (camera, rate), got in rows.items()]


def _number(values: dict, key: str) -> float | None:
    try:
        value = float(values[key])
    except (KeyError, TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def latency_budget(figures: dict, segmentation: dict, costmap: dict, planner: dict) -> dict:
    """Where a frame's time goes, in median ms: the probe's arrival times (camera stamp -> group mask ->
    costmap -> /cmd_vel) split by the nodes' own timings from their /diagnostics (the segmentation
    node's wait for the frame before, decode, inference, mask publish and its whole in-node time, the
    mask's projection and fusion, the costmap's publish, the controller).
    Medians of separate stages need not add up exactly; a stage a node did not report is None."""
    inference = _number(segmentation, "inference.median_ms")
    in_node = _number(segmentation, "in_node.median_ms")
    wait, decode = _number(segmentation, "wait.median_ms"), _number(segmentation, "decode.median_ms")
    mask_publish = _number(segmentation, "publish.median_ms")  # None from a node that does not time it
    mask_update = _number(costmap, "mask_update.median_ms")
    publish = _number(costmap, "publish.median_ms")
    control = _number(planner, "control.median_ms")
    to_groups, to_costmap, to_command, total = (figures.get(k, {}).get("median_ms") for k in (
        "camera_to_groups", "groups_to_costmap", "costmap_to_cmd_vel", "camera_to_cmd_vel"))

    def minus(a, *b):
        return None if a is None or any(x is None for x in b) else a - sum(b)

    stages = {"camera and mask transport": minus(to_groups, in_node),
              "wait for the segmenter": wait,
              "decode": decode,
              "inference": inference,
              "mask publish": mask_publish,
              "projection and fusion": mask_update,
              "costmap publish": publish,
              "mask and costmap transport": minus(to_costmap, mask_update, publish),
              "control": control,
              "command transport": minus(to_command, control)}
    ratio = total / inference if total is not None and inference else None
    return {"stages_ms": stages, "camera_to_cmd_vel_ms": total, "inference_ms": inference,
            "ratio_to_inference": ratio}
