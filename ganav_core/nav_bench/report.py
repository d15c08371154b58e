"""Figures of a benchmark run: per scenario and planner, the paper's table layout, JSON and PNGs.

Aggregation (as the GA-Nav paper's navigation table): success rate = trials that reached the goal without a
collision or entering water, over all trials; roughness and selection = mean over the trials
(every trial's driven trajectory, successful or not); forbidden false positives = frames with a
false forbidden region over all frames the planner segmented (pooled over its trials).
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .config import ELEVATION, GANAV, PLANNER_LABELS, SEGFORMER, SEGMENTING, TRUTH, TrialOutcome
from .failures import cause_counts
from .runner import BenchmarkRun

# The paper's GA-Nav figures per scenario (its navigation table; real robots, >= 10 trials each).
PAPER_SCENARIOS = ("walkway", "trail", "dirt_road", "off_road")
PAPER_GANAV = {"success": (86, 77, 79, 71), "roughness": (0.098, 0.164, 0.211, 0.725),
               "selection": (98, 96, 94, 81), "forbidden_fp": (0.88, 1.23, 3.17, 7.85)}
# The paper gives SegFormer-B0's forbidden false positives only as a range over the four scenarios.
PAPER_SEGFORMER_FORBIDDEN_FP = "30.84-51.26 over the four scenarios"
METRICS = (("success", "Success rate (%)"), ("roughness", "Trajectory roughness (1/m, lower is smoother)"),
           ("selection", "Trajectory selection (% of length on the most navigable surface)"),
           ("group_selection", "Selection by terrain group (% of length on ground grouped with that surface)"),
           ("forbidden_fp", "Forbidden false positives (% of frames)"))
# Acceptance checks on the means over the scenarios, in points: GA-Nav's margins over elevation only,
# its gap to ground truth, and forbidden false positives in % of frames.
TARGETS = {"success_over_elevation": 10.0, "selection_over_elevation": 30.0, "within_truth": 10.0,
           "forbidden_fp_max": 5.0}
PATH_COLOURS = {ELEVATION: (255, 140, 0), GANAV: (230, 30, 200), TRUTH: (30, 200, 255), SEGFORMER: (255, 255, 60)}


def _mean(values) -> float | None:
    a = np.asarray([v for v in values if v is not None and math.isfinite(v)], float)
    return float(a.mean()) if a.size else None


def cell_figures(results) -> dict:
    """The figures of one (scenario, planner) cell from its trials."""
    n = len(results)
    frames = sum(r.frames for r in results)
    segmenting = any(r.planner in SEGMENTING for r in results)
    selection = _mean(r.selection for r in results)
    group_selection = _mean(r.group_selection for r in results)
    outcomes = {o: sum(r.outcome == o for r in results) for o in TrialOutcome if any(r.outcome == o for r in results)}
    return {
        "trials": n,
        "success": 100.0 * sum(r.success for r in results) / n if n else None,
        "roughness": _mean(r.roughness for r in results),
        "selection": None if selection is None else 100.0 * selection,
        "group_selection": None if group_selection is None else 100.0 * group_selection,
        "forbidden_fp": (100.0 * sum(r.false_forbidden_frames for r in results) / frames
                         if segmenting and frames else None),
        "frames": frames,
        "outcomes": outcomes,
        "path_length_m": _mean(r.path_length_m for r in results),
        "sim_time_s": _mean(r.sim_time_s for r in results),
        "wall_time_per_trial_s": _mean(r.wall_time_s for r in results),
        "recoveries": sum(r.recoveries for r in results),  # recovery behaviours run, all trials together
    }


def summarise(run: BenchmarkRun) -> dict:
    """{"cells": {scenario: {planner: figures}}, "overall": {planner: mean over scenarios}, "targets": ...}"""
    cells = {s: {p: cell_figures([r for r in run.results if r.scenario == s and r.planner == p])
                 for p in run.planners} for s in run.scenarios}
    overall = {p: {k: _mean(cells[s][p][k] for s in run.scenarios) for k, _ in METRICS} for p in run.planners}
    for p in run.planners:
        overall[p]["wall_time_per_trial_s"] = _mean(r.wall_time_s for r in run.results if r.planner == p)
    return {"cells": cells, "overall": overall, "targets": check_targets(overall)}


def check_targets(overall: dict) -> dict:
    """The acceptance checks on the means over the scenarios run; absent planners leave a check undone."""
    out = {}
    g, e, t = overall.get(GANAV), overall.get(ELEVATION), overall.get(TRUTH)

    def verdict(value, ok):
        return {"value": value, "met": bool(ok) if value is not None else None}

    if g and e and g["success"] is not None and e["success"] is not None:
        d = g["success"] - e["success"]
        out["success_over_elevation"] = verdict(d, d >= TARGETS["success_over_elevation"])
    if g and e and g["selection"] is not None and e["selection"] is not None:
        d = g["selection"] - e["selection"]
        out["selection_over_elevation"] = verdict(d, d >= TARGETS["selection_over_elevation"])
    if g and t:
        for k in ("success", "selection"):
            if g[k] is not None and t[k] is not None:
                d = t[k] - g[k]
                out[f"{k}_within_truth"] = verdict(d, d <= TARGETS["within_truth"])
    if g and g["forbidden_fp"] is not None:
        out["forbidden_fp_max"] = verdict(g["forbidden_fp"], g["forbidden_fp"] < TARGETS["forbidden_fp_max"])
    return out


def _fmt(metric: str, value) -> str:
    if value is None:
        return "-"
    return f"{value:.3f}" if metric == "roughness" else f"{value:.2f}" if metric == "forbidden_fp" else f"{value:.1f}"


def table_rows(run: BenchmarkRun, summary: dict, missing_segformer: str | None = None) -> list[tuple[str, list]]:
    """(metric title, rows) with rows = [label, value per scenario..., mean] in the paper's layout."""
    blocks = []
    columns = run.scenarios
    for metric, title in METRICS:
        rows = []
        if metric in PAPER_GANAV:  # the paper has no figure by terrain group
            paper = [PAPER_GANAV[metric][PAPER_SCENARIOS.index(s)] if s in PAPER_SCENARIOS else None for s in columns]
            rows.append(["paper: GA-Nav (real robot)"] + [_fmt(metric, v) for v in paper]
                        + [_fmt(metric, _mean(paper))])
        if metric == "forbidden_fp" and SEGFORMER in run.planners:
            rows.append(["paper: SegFormer-B0 (real robot)", PAPER_SEGFORMER_FORBIDDEN_FP])
        for p in run.planners:
            if metric == "forbidden_fp" and p not in SEGMENTING:
                continue
            values = [summary["cells"][s][p][metric] for s in columns]
            rows.append([PLANNER_LABELS[p]] + [_fmt(metric, v) for v in values]
                        + [_fmt(metric, summary["overall"][p][metric])])
        if missing_segformer:
            rows.append([PLANNER_LABELS[SEGFORMER], missing_segformer])  # a note instead of figures
        blocks.append((title, rows))
    return blocks


def format_table(run: BenchmarkRun, summary: dict, missing_segformer: str | None = None) -> str:
    header = ["planner"] + list(run.scenarios) + ["mean"]
    lines = []
    for title, rows in table_rows(run, summary, missing_segformer):
        widths = [max(len(str(r[i])) for r in rows + [header]) for i in range(1)] + [11] * (len(header) - 1)
        lines.append(title)
        lines.append("".join(f"{h:<{widths[0] + 2}}" if i == 0 else f"{h:>{widths[i]}}" for i, h in enumerate(header)))
        for r in rows:
            if len(r) == 2:
                lines.append(f"{r[0]:<{widths[0] + 2}}{r[1]}")
                continue
            lines.append("".join(f"{c:<{widths[0] + 2}}" if i == 0 else f"{c:>{widths[i]}}" for i, c in enumerate(r)))
        lines.append("")
    return "\n".join(lines)


def format_outcomes(run: BenchmarkRun, summary: dict) -> str:
    """How every cell's trials ended, e.g. `walkway  GA-Nav + elevation  reached 8, water 2`."""
    lines = ["How the trials ended"]
    for s in run.scenarios:
        for p in run.planners:
            cell = summary["cells"][s][p]
            ends = ", ".join(f"{k.replace('_', ' ')} {v}" for k, v in cell["outcomes"].items())
            if cell["recoveries"]:
                ends += f" ({cell['recoveries']} recovery behaviours)"
            lines.append(f"  {s:<10} {PLANNER_LABELS[p]:<28} {ends}")
    return "\n".join(lines)


def format_markdown(run: BenchmarkRun, summary: dict, missing_segformer: str | None = None) -> str:
    header = ["metric / planner"] + list(run.scenarios) + ["mean"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for title, rows in table_rows(run, summary, missing_segformer):
        lines.append(f"| **{title}** |" + " |" * (len(header) - 1))
        for r in rows:
            cells = r if len(r) > 2 else r + [""] * (len(header) - 2)
            lines.append("| " + " | ".join(str(c) for c in cells) + " |")
    return "\n".join(lines)


def format_targets(summary: dict) -> str:
    names = {"success_over_elevation": "GA-Nav success - elevation-only success >= 10 points",
             "selection_over_elevation": "GA-Nav selection - elevation-only selection >= 30 points",
             "success_within_truth": "ground-truth success - GA-Nav success <= 10 points",
             "selection_within_truth": "ground-truth selection - GA-Nav selection <= 10 points",
             "forbidden_fp_max": "GA-Nav forbidden false positives < 5 % of frames"}
    lines = []
    for key, label in names.items():
        if key in summary["targets"]:
            t = summary["targets"][key]
            lines.append(f"- {label}: {t['value']:.1f} ({'met' if t['met'] else 'missed'})")
    return "\n".join(lines)


def write_json(path: Path, run: BenchmarkRun, summary: dict, extra: dict | None = None) -> None:
    from ..config import config_to_dict

    doc = {"scenarios": run.scenarios, "trials": run.trials, "robot": run.robot, "planners": run.planners,
           "first_seed": run.first_seed, "workers": run.workers, "wall_time_s": run.wall_time_s,
           "config": config_to_dict(run.config),
           "checkpoints": {p: {"path": s.checkpoint, "backend": s.backend, "threads": s.threads,
                               "input_size": list(s.input_size) if s.input_size else None,
                               "variant": run.checkpoint_variants.get(p)} for p, s in run.segmenters.items()},
           "truth_grouping": run.truth_grouping.name if run.truth_grouping is not None else "rugd_6",
           "paper_ganav": {k: dict(zip(PAPER_SCENARIOS, v)) for k, v in PAPER_GANAV.items()},
           **summary, **(extra or {}),
           "failure_causes": [{"scenario": s, "planner": p, "cause": c, "trials": n}
                              for s, p, c, n in cause_counts(run.results)],
           "trial_results": [r.to_dict() for r in run.results]}
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps(_plain(doc), indent=1, allow_nan=False))


def _plain(value):
    """JSON-ready: numpy scalars as numbers, NaN and infinities as null."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, (np.integer, np.bool_)):
        return value.item()
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def write_trajectory_pngs(out_dir: Path, run: BenchmarkRun, max_worlds: int = 3,
                          pixels_per_m: float = 6.0) -> list[Path]:
    """One PNG per scenario: the first `max_worlds` trial worlds from above, each planner's path in its colour."""
    import cv2

    from ..sim.preview import top_down_map
    from ..sim.scenarios import make_world

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for scenario in run.scenarios:
        tiles = []
        for seed in sorted({r.seed for r in run.results if r.scenario == scenario})[:max_worlds]:
            world = make_world(scenario, seed)
            image = np.ascontiguousarray(top_down_map(world, None, pixels_per_m))
            x0, y1 = world.origin[0], world.extent[3]
            for r in run.results:
                if r.scenario != scenario or r.seed != seed or len(r.trajectory) < 2:
                    continue
                xy = np.asarray(r.trajectory, float)[:, 1:3]
                pts = np.stack([(xy[:, 0] - x0) * pixels_per_m, (y1 - xy[:, 1]) * pixels_per_m], 1)
                pts = np.round(pts).astype(np.int32).reshape(-1, 1, 2)
                cv2.polylines(image, [pts], False, (255, 255, 255), 4, cv2.LINE_AA)
                cv2.polylines(image, [pts], False, PATH_COLOURS[r.planner], 2, cv2.LINE_AA)
                if not r.success:  # where it ended, and how
                    cv2.drawMarker(image, tuple(int(v) for v in pts[-1, 0]), PATH_COLOURS[r.planner],
                                   cv2.MARKER_TILTED_CROSS, 12, 3)
            cv2.putText(image, f"{scenario} seed {seed}", (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 255), 2,
                        cv2.LINE_AA)
            tiles.append(image)
        if not tiles:
            continue
        width = sum(t.shape[1] for t in tiles)
        legend = np.full((22 * len(run.planners) + 30, width, 3), 255, np.uint8)
        for i, p in enumerate(run.planners):
            y = 18 + 22 * i
            cv2.line(legend, (8, y - 4), (38, y - 4), PATH_COLOURS[p], 4, cv2.LINE_AA)
            wins = sum(r.success for r in run.results if r.scenario == scenario and r.planner == p)
            total = sum(1 for r in run.results if r.scenario == scenario and r.planner == p)
            cv2.putText(legend, f"{PLANNER_LABELS[p]}: {wins}/{total} reached", (46, y), cv2.FONT_HERSHEY_SIMPLEX,
                        0.4, (0, 0, 0), 1, cv2.LINE_AA)
        cv2.putText(legend, "x: where a failed trial ended", (46, 18 + 22 * len(run.planners)),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
        picture = np.vstack([np.hstack(tiles), legend])
        path = out_dir / f"nav_{scenario}.png"
        cv2.imwrite(str(path), cv2.cvtColor(picture, cv2.COLOR_RGB2BGR))
        written.append(path)
    return written


def format_failure_causes(run: BenchmarkRun) -> str:
    """Each failed trial's cause, one line per trial."""
    lines = ["Why the failed trials failed"]
    for r in run.results:
        if not r.success and r.cause:
            lines.append(f"  {r.scenario} seed {r.seed} {r.planner}: {r.cause}")
    return "\n".join(lines if len(lines) > 1 else lines + ["  (none failed)"])


def format_failure_causes_markdown(run: BenchmarkRun) -> str:
    """The "Failure causes" table: failed trials per cause, planner and scenario."""
    rows = sorted(cause_counts(run.results), key=lambda k: (run.scenarios.index(k[0]), run.planners.index(k[1]), k[2]))
    lines = ["### Failure causes", "", "| scenario | planner | cause | trials |", "|---|---|---|---|"]
    lines += [f"| {s} | {PLANNER_LABELS[p]} | {c} | {n} |" for s, p, c, n in rows]
    if not rows:
        lines.append("| - | - | no trial failed | 0 |")
    return "\n".join(lines)


def _world_pixels(world, pixels_per_m: float):
    x0, y1 = world.origin[0], world.extent[3]
    return lambda x, y: np.stack([(np.asarray(x, float) - x0) * pixels_per_m,
                                  (y1 - np.asarray(y, float)) * pixels_per_m], -1)


def failure_picture(result, world, pixels_per_m: float = 10.0, zoom_pixels_per_m: float = 30.0) -> np.ndarray:
    """RGB picture of a failed trial: the world from above with the trajectory and the costmap window (left),
    and the window zoomed in (right): the last costmap the planner got over the world (lethal red, inflated
    orange, cost darkened), the footprint at the end pose, the obstacle hit or the place it ended."""
    import cv2

    from ..sim.preview import top_down_map

    snap = result.failure_snapshot
    colour = PATH_COLOURS[result.planner]
    panels = []
    for scale in (pixels_per_m, zoom_pixels_per_m):
        image = np.ascontiguousarray(top_down_map(world, None, scale))
        to_px = _world_pixels(world, scale)
        if snap.cost is not None:
            rows, cols = snap.cost.shape
            left, top = to_px(snap.origin_x, snap.origin_y + rows * snap.resolution)
            size = (int(round(cols * snap.resolution * scale)), int(round(rows * snap.resolution * scale)))
            if scale == zoom_pixels_per_m:
                # Costs over the world: darker is costlier, lethal red, inflated orange, unknown untouched.
                cost = snap.cost[::-1].astype(np.int16)
                tint = np.zeros((rows, cols, 4), np.float32)
                known = cost >= 0
                tint[..., 3] = np.where(known, 0.55 * np.clip(cost, 0, 100) / 100.0, 0.0)
                blocked = snap.blocked[::-1]
                tint[blocked & (cost < 100)] = (255, 150, 0, 0.45)
                tint[cost >= 100] = (230, 0, 0, 0.7)
                layer = cv2.resize(tint, size, interpolation=cv2.INTER_NEAREST)
                image = _paste_blend(image, layer, int(round(left)), int(round(top)))
            cv2.rectangle(image, (int(round(left)), int(round(top))),
                          (int(round(left)) + size[0], int(round(top)) + size[1]), (255, 255, 255), 1)
        xy = np.asarray(result.trajectory, float)[:, 1:3]
        pts = np.round(to_px(xy[:, 0], xy[:, 1])).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(image, [pts], False, (255, 255, 255), 4, cv2.LINE_AA)
        cv2.polylines(image, [pts], False, colour, 2, cv2.LINE_AA)
        x, y, yaw = snap.pose
        if snap.obstacle >= 0:
            obs = world.obstacles
            centre = tuple(int(v) for v in np.round(to_px(obs.x[snap.obstacle], obs.y[snap.obstacle])))
            i = snap.obstacle
            radius = obs.length[i] / 2 if obs.kind_name(i) == "log" else obs.radius[i]
            cv2.circle(image, centre, max(4, int(radius * scale) + 4), (255, 0, 255), 2, cv2.LINE_AA)
        else:
            end = tuple(int(v) for v in np.round(to_px(x, y)))
            cv2.drawMarker(image, end, (255, 0, 255), cv2.MARKER_TILTED_CROSS, 14, 2)
        c, s = math.cos(yaw), math.sin(yaw)
        corners = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]], float) * (snap.half_x, snap.half_y)
        foot = to_px(x + c * corners[:, 0] - s * corners[:, 1], y + s * corners[:, 0] + c * corners[:, 1])
        cv2.polylines(image, [np.round(foot).astype(np.int32).reshape(-1, 1, 2)], True, (0, 0, 0), 3, cv2.LINE_AA)
        cv2.polylines(image, [np.round(foot).astype(np.int32).reshape(-1, 1, 2)], True, (255, 255, 0), 1,
                      cv2.LINE_AA)
        goal = tuple(int(v) for v in np.round(to_px(*snap.goal)))
        cv2.drawMarker(image, goal, (255, 40, 40), cv2.MARKER_STAR, 14, 2)
        if scale == zoom_pixels_per_m and snap.cost is not None:
            image = image[max(int(round(top)), 0):max(int(round(top)) + size[1], 0),
                          max(int(round(left)), 0):max(int(round(left)) + size[0], 0)]
        panels.append(image)
    height = panels[0].shape[0]
    if panels[1].size == 0:
        panels[1] = np.zeros((height, height, 3), np.uint8)
    zoom = panels[1]
    panels[1] = cv2.resize(zoom, (max(1, int(round(zoom.shape[1] * height / zoom.shape[0]))), height),
                           interpolation=cv2.INTER_AREA)
    picture = np.hstack(panels)
    title = np.full((44, picture.shape[1], 3), 255, np.uint8)
    cv2.putText(title, f"{result.scenario} seed {result.seed} {PLANNER_LABELS[result.planner]}: {result.outcome}",
                (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(title, result.cause[:170], (6, 36), cv2.FONT_HERSHEY_SIMPLEX, 0.36, (0, 0, 0), 1, cv2.LINE_AA)
    return np.vstack([title, picture])


def _paste_blend(image: np.ndarray, layer: np.ndarray, left: int, top: int) -> np.ndarray:
    """Blend an RGBA float layer onto the image with its top-left corner at (left, top), clipped to the image."""
    h, w = image.shape[:2]
    lh, lw = layer.shape[:2]
    x0, y0, x1, y1 = max(left, 0), max(top, 0), min(left + lw, w), min(top + lh, h)
    if x0 >= x1 or y0 >= y1:
        return image
    part = layer[y0 - top:y1 - top, x0 - left:x1 - left]
    alpha = part[..., 3:4]
    region = image[y0:y1, x0:x1].astype(np.float32)
    image[y0:y1, x0:x1] = np.round(region * (1 - alpha) + part[..., :3] * alpha).astype(np.uint8)
    return image


def write_failure_pngs(out_dir: Path, run: BenchmarkRun) -> list[Path]:
    """One picture per failed trial: OUT/failures/<scenario>_seed<N>_<planner>.png."""
    import cv2

    from ..sim.scenarios import make_world

    written = []
    worlds = {}
    for r in run.results:
        if r.success or r.failure_snapshot is None or len(r.trajectory) < 1:
            continue
        world = worlds.setdefault((r.scenario, r.seed), make_world(r.scenario, r.seed))
        path = Path(out_dir) / "failures" / f"{r.scenario}_seed{r.seed}_{r.planner}.png"
        path.parent.mkdir(parents=True, exist_ok=True)
        cv2.imwrite(str(path), cv2.cvtColor(failure_picture(r, world), cv2.COLOR_RGB2BGR))
        written.append(path)
    return written
