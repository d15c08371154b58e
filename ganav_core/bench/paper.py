"""`ganav bench paper train|report`: the paper's comparison tables, reproduced from one plan.

`train` trains every (row, seed) of the plan that has no final.pt (resuming a stopped run).
`report` scores every trained run with `ganav eval`'s code on each held-out set of the plan,
measures each row's network (parameters, GMACs, onnxruntime img/s interleaved, peak memory), asks
each run what it calls a real outdoor photo (scikit-image's `rocket`), and writes the tables as
markdown and JSON, the paper's figures beside ours and the spread over seeds.
"""
from __future__ import annotations

import json
import statistics
from pathlib import Path

from ..errors import GanavError
from .paper_plan import ROWS, PaperPlan, load_plan, run_dir, selected, train_plan
from .paper_record import load_record, sha256, write_record

DEFAULT_PLAN = "params/paper/synthetic.yaml"
RUNTIME_SIZE = (300, 375)  # the paper's RUGD crop (H, W); its runtime table's own input is 688 x 550
PAPER_SIZE = (550, 688)
# The paper's runtime table (RTX 2080, 688 x 550): params M, GFLOPs (mmcv multiply-adds), MiB, img/s.
PAPER_RUNTIME = {"r8": (6.94, 18.69, 1415, 65.53), "r16": (6.57, 7.7, 1121, 76.20),
                 "r32": (6.21, 4.54, 1131, 76.74), "segformer": (3.72, 9.29, 1143, 73.49)}

TABLES = {
    "Multi-scale fusion": ("single", "linear", "r8"),
    "GA head ablation (bottleneck 1/16)": ("linear_r16", "r16_no_ga", "r16"),
    "Spatial reduction": ("r8", "r16", "r32", "linear", "linear_r16", "linear_r32"),
}
SEGFORMER_TABLE = ("segformer", "r8", "r16", "r32")


def add_arguments(p) -> None:
    p.add_argument("action", choices=["train", "report"], help="train the plan's missing runs, or tabulate them")
    p.add_argument("--plan", default=DEFAULT_PLAN, help=f"plan file (default {DEFAULT_PLAN})")
    p.add_argument("--rows", nargs="+", metavar="ROW", help=f"only these rows (of {', '.join(ROWS)})")
    p.add_argument("--seeds", nargs="+", type=int, metavar="N", help="only these seeds")
    p.add_argument("--iterations", type=int, help="train: override the plan's iteration count (a quick trial)")
    p.add_argument("--out", default="docs/paper_tables.md", help="report: markdown file (JSON beside it, .json)")
    p.add_argument("--max-images", type=int, help="report: score N images per set, evenly spaced")
    p.add_argument("--workers", type=int, default=2, help="report: loader processes (default 2)")
    p.add_argument("--device", default="cpu", help="cpu or cuda (default cpu)")
    p.add_argument("--rounds", type=int, default=5, help="report: interleaved timing rounds (default 5; 0: no "
                   "runtime table)")
    p.add_argument("--runtime-size", nargs=2, type=int, default=list(RUNTIME_SIZE), metavar=("H", "W"),
                   help="report: input of the img/s and memory figures (default 300 375)")
    p.add_argument("--threads", type=int, default=2, help="report: onnxruntime threads (default 2)")


def run(args) -> int:
    plan = load_plan(args.plan)
    if args.action == "train":
        train_plan(plan, args.rows, args.seeds, args.iterations)
        if plan.results_dir is not None and args.iterations is None:
            record_runs(plan, args.rows, args.seeds, args.max_images, args.workers, args.device)
        return 0
    report = build_report(plan, args.rows, args.seeds, max_images=args.max_images, workers=args.workers,
                          device=args.device, rounds=args.rounds, runtime_size=tuple(args.runtime_size),
                          threads=args.threads)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(render_markdown(report))
    json_path = Path(args.json) if args.json else out.with_suffix(".json")
    json_path.write_text(json.dumps(report, indent=1))
    print(f"wrote {out} and {json_path}: {sum(len(r['runs']) for r in report['rows'].values())} runs, "
          f"{len(report['missing'])} missing")
    return 0


# ----------------------------------------------------------------------------------------- scoring

def _scored(plan: PaperPlan, row: str, seed: int, set_name: str, max_images, workers, device) -> dict:
    """`ganav eval` of one run on one set, cached beside the run (redone when the checkpoint changes)."""
    from ..evaluate import evaluate_checkpoint

    final = run_dir(plan, row, seed) / "final.pt"
    test = plan.test_sets[set_name]
    key = {"checkpoint_mtime_ns": final.stat().st_mtime_ns, "dataset": test.dataset, "root": str(test.root),
           "split": test.split, "max_images": max_images}
    cache = final.parent / f"eval_{set_name}.json"
    if cache.is_file():
        try:
            cached = json.loads(cache.read_text())
            if cached.get("key") == key:
                return cached["result"]
        except ValueError:
            pass
    scored = evaluate_checkpoint(final, test.dataset, test.root, test.split, None, max_images, workers, device)
    result = {"images": scored.images, "grouping": scored.trained_grouping,
              **scored.result.to_dict(scored.grouping.group_names)}
    cache.write_text(json.dumps({"key": key, "result": result}, indent=1))
    return result


def score_run(plan: PaperPlan, row: str, seed: int, max_images, workers, device) -> dict:
    """A trained run's scores on every held-out set of the plan and its rocket shares, recorded in the
    plan's results_dir when it has one."""
    final = run_dir(plan, row, seed) / "final.pt"
    sets = {name: _scored(plan, row, seed, name, max_images, workers, device) for name in plan.test_sets}
    rocket = rocket_shares(final)
    write_record(plan, row, seed, sets, rocket, max_images)
    return {"checkpoint": str(final), "sets": sets, "rocket": rocket}


def record_runs(plan: PaperPlan, rows, seeds, max_images, workers, device, log=print) -> None:
    """After training: score and record every trained run whose record is missing or stale, when the
    held-out sets are on this machine (otherwise `report` does it later)."""
    absent = [name for name, test in plan.test_sets.items() if not Path(test.root).exists()]
    if absent:
        roots = ", ".join(str(plan.test_sets[n].root) for n in absent)
        log(f"held-out set(s) {', '.join(absent)} not found ({roots}): runs are scored and recorded by "
            "`ganav bench paper report`")
        return
    for row, seed in selected(plan, rows, seeds):
        if (run_dir(plan, row, seed) / "final.pt").is_file() and load_record(plan, row, seed, max_images)[0] is None:
            log(f"scoring {row} seed {seed}")
            score_run(plan, row, seed, max_images, workers, device)


def rocket_shares(checkpoint: Path) -> dict:
    """Share of scikit-image's `rocket` photo (a launch pad under a clear, dark blue sky) given each group."""
    import numpy as np
    from skimage import data

    from ..inference import Segmenter

    segmenter = Segmenter(checkpoint, backend="torch")
    mask = segmenter(data.rocket())
    counts = np.bincount(mask.ravel(), minlength=len(segmenter.grouping.group_names))
    return {name: round(100.0 * float(c) / mask.size, 2) for name, c in zip(segmenter.grouping.group_names, counts)}


def spread(values: list[float]) -> dict:
    """Mean, sample standard deviation (None for one value), min, max and count."""
    values = [v for v in values if v is not None]
    if not values:
        return {"mean": None, "std": None, "min": None, "max": None, "n": 0}
    return {"mean": statistics.fmean(values), "std": statistics.stdev(values) if len(values) > 1 else None,
            "min": min(values), "max": max(values), "n": len(values)}


def _aggregate(runs: dict[int, dict], set_name: str) -> dict:
    scores = [run["sets"][set_name] for run in runs.values()]
    groups = list(scores[0]["IoU"])
    return {"mIoU": spread([s["mIoU"] for s in scores]), "mAcc": spread([s["mAcc"] for s in scores]),
            "aAcc": spread([s["aAcc"] for s in scores]),
            "IoU": {g: spread([s["IoU"][g] for s in scores]) for g in groups}}


def _runtime(rows: list[str], rounds: int, size, threads: int) -> dict:
    """Per row's network (random weights; speed does not depend on them): parameters and GMACs at the
    paper's 688 x 550, onnxruntime img/s interleaved over `rounds` and peak memory at `size`."""
    import tempfile

    import torch

    from ..export import export_onnx, onnx_session, run_onnx
    from ..model import build_model
    from ..model.complexity import count_complexity
    from .memory import measure_peak_memory
    from .timing import interleaved_rates

    torch.set_num_threads(threads)
    array = torch.randn(1, 3, *size).numpy()
    figures, candidates = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for row in rows:
            torch.manual_seed(0)
            model = build_model(aux_heads=False, **ROWS[row].model).eval()
            c = count_complexity(model, *PAPER_SIZE, row)
            figures[row] = {"params_m": c.params / 1e6, "gmacs_modules": c.gmacs_modules, "gmacs_total": c.gmacs_total}
            graph = export_onnx(model, Path(tmp) / f"{row}.onnx", *size)
            session = onnx_session(graph, threads)
            candidates[row] = lambda session=session: run_onnx(session, array)
            memory = measure_peak_memory(ROWS[row].model["variant"], "onnxruntime", size, onnx=str(graph),
                                         threads=threads)
            figures[row]["peak_mib"] = memory.get("over_base_mib")
        rates = interleaved_rates(candidates, rounds, 3)
    for row in rows:
        figures[row]["img_per_s"] = rates[row]["median"]
        figures[row]["img_per_s_range"] = [rates[row]["min"], rates[row]["max"]]
    return figures


def build_report(plan: PaperPlan, rows=None, seeds=None, max_images=None, workers: int = 2, device: str = "cpu",
                 rounds: int = 5, runtime_size=RUNTIME_SIZE, threads: int = 2, log=print) -> dict:
    report = {"plan": str(plan.path), "name": plan.name, "base_recipe": str(plan.base_recipe),
              "iterations": plan.iterations, "test_sets": {k: vars(v) for k, v in plan.test_sets.items()},
              "max_images": max_images, "rows": {}, "missing": [],
              "notes": plan.notes.read_text().strip() if plan.notes else None}
    for row, seed in selected(plan, rows, seeds):
        final = run_dir(plan, row, seed) / "final.pt"
        record, why = load_record(plan, row, seed, max_images)
        if final.is_file() and (record is None or record["checkpoint_sha256"] != sha256(final)):
            log(f"scoring {row} seed {seed}")
            run = score_run(plan, row, seed, max_images, workers, device)
        elif final.is_file():  # its record is this checkpoint's: kept as it is, date included
            log(f"{row} seed {seed}: from its record")
            run = {"checkpoint": str(final), "sets": {n: record["sets"][n]["result"] for n in plan.test_sets},
                   "rocket": record["rocket"], "recorded_utc": record["recorded_utc"]}
        else:
            if record is None:
                report["missing"].append({"row": row, "seed": seed, "checkpoint": str(final),
                                          **({"why": why} if why else {})})
                continue
            log(f"{row} seed {seed}: from its record (no {final} here)")
            run = {"checkpoint": f"sha256:{record['checkpoint_sha256']}", "sets": {n: record["sets"][n]["result"]
                   for n in plan.test_sets}, "rocket": record["rocket"], "recorded_utc": record["recorded_utc"]}
        entry = report["rows"].setdefault(row, {"title": ROWS[row].title, "paper_rugd_miou": ROWS[row].paper_rugd_miou,
                                                "runs": {}})
        entry["runs"][seed] = run
    if not report["rows"]:
        refused = next((m["why"] for m in report["missing"] if m.get("why")), None)
        raise GanavError(f"{plan.path}: no trained run to report; train first: "
                         f"ganav bench paper train --plan {plan.path}"
                         + (f" (records not used, for example {refused})" if refused else ""))
    for entry in report["rows"].values():
        entry["summary"] = {name: _aggregate(entry["runs"], name) for name in plan.test_sets}
        entry["rocket_summary"] = {g: spread([r["rocket"][g] for r in entry["runs"].values()])
                                   for g in next(iter(entry["runs"].values()))["rocket"]}
    if rounds > 0:
        log("timing the networks")
        report["runtime"] = {"size": list(runtime_size), "threads": threads, "rounds": rounds,
                             # every selected row, trained or not: speed does not depend on the weights
                             "rows": _runtime(list(dict.fromkeys(r for r, _ in selected(plan, rows, seeds))), rounds,
                                              runtime_size, threads)}
    report["comparisons"] = comparisons(report, next(iter(plan.test_sets)))
    return report


def comparisons(report: dict, set_name: str) -> list[dict]:
    """The paper's claims as differences of mean mIoU, each beside the spread that bounds noise: a
    difference is 'within noise' unless it exceeds twice the larger seed standard deviation of the two
    rows (one seed: unknown noise, not judged)."""
    claims = [("r8", "linear", "GA head over linear fusion at 1/8", 89.08 - 77.64),
              ("linear", "single", "multi-scale over single scale", 77.64 - 74.32),
              ("r16", "linear_r16", "GA head over linear fusion at 1/16", 87.07 - 79.61),
              ("r32", "linear_r32", "GA head over linear fusion at 1/32", 84.90 - 76.81),
              ("r16", "r16_no_ga", "GA loss on over off (r16)", None),
              ("r8", "r16", "1/8 over 1/16 bottleneck", 89.08 - 87.07),
              ("r8", "r32", "1/8 over 1/32 bottleneck", 89.08 - 84.90),
              ("r16", "r32", "1/16 over 1/32 bottleneck", 87.07 - 84.90),
              ("r16", "segformer", "GA-Nav-r16 over SegFormer-B0", 87.07 - 86.83),
              ("r8", "segformer", "GA-Nav-r8 over SegFormer-B0", 89.08 - 86.83)]
    rows = report["rows"]
    out = []
    for a, b, claim, paper in claims:
        if a not in rows or b not in rows:
            continue
        for set_name_ in rows[a]["summary"]:
            sa, sb = rows[a]["summary"][set_name_]["mIoU"], rows[b]["summary"][set_name_]["mIoU"]
            diff = sa["mean"] - sb["mean"]
            stds = [s for s in (sa["std"], sb["std"]) if s is not None]
            verdict = ("noise unknown (one seed)" if len(stds) < 2 else
                       "within noise" if abs(diff) <= 2 * max(stds) else
                       "agrees with the paper" if paper is None or diff * paper > 0 else "contradicts the paper")
            out.append({"claim": claim, "rows": [a, b], "set": set_name_, "difference": diff, "paper": paper,
                        "std": [sa["std"], sb["std"]], "verdict": verdict, "main_set": set_name_ == set_name})
    return out


# ---------------------------------------------------------------------------------------- markdown

def _cell(s: dict | None) -> str:
    if not s or s["mean"] is None:
        return "-"
    if s["std"] is None:
        return f"{s['mean']:.2f}" + (" (1 seed)" if s["n"] == 1 else "")
    return f"{s['mean']:.2f} ± {s['std']:.2f} ({s['n']} seeds)"


def _paper(value) -> str:
    return "-" if value is None else f"{value:.2f}"


def render_markdown(report: dict) -> str:
    rows = report["rows"]
    sets = list(report["test_sets"])
    lines = [f"# The paper's comparisons: {report['name']}", "",
             f"Every row trains with one recipe, `{report['base_recipe']}`"
             + (f" at {report['iterations']} iterations" if report["iterations"] else "")
             + ", only the network (or the GA loss) changed; every run is scored by `ganav eval`'s code on the "
             "same frames. Cells: mean ± sample standard deviation over seeds. The paper's figures are RUGD's "
             "(real images); ours come from the sets below.", "",
             "| set | dataset | root | split |", "|---|---|---|---|"]
    lines += [f"| {name} | {s['dataset']} | `{s['root']}` | {s['split']} |" for name, s in report["test_sets"].items()]
    lines += ["", f"Regenerate: `ganav bench paper train --plan {report['plan']}` then "
              f"`ganav bench paper report --plan {report['plan']}`.", ""]
    if report.get("notes"):
        lines += [report["notes"], ""]
    header = "| row | " + " | ".join(f"mIoU {s}" for s in sets) + " | paper mIoU (RUGD) |"
    rule = "|---|" + "---|" * (len(sets) + 1)
    for title, names in TABLES.items():
        present = [n for n in names if n in rows]
        if not present:
            continue
        lines += [f"## {title}", "", header, rule]
        for n in present:
            cells = " | ".join(_cell(rows[n]["summary"][s]["mIoU"]) for s in sets)
            lines.append(f"| {rows[n]['title']} | {cells} | {_paper(rows[n]['paper_rugd_miou'])} |")
        lines.append("")
    present = [n for n in SEGFORMER_TABLE if n in rows]
    if present:
        for s in sets:
            groups = list(rows[present[0]]["summary"][s]["IoU"])
            lines += [f"## SegFormer-B0 against GA-Nav: {s}", "",
                      "| row | " + " | ".join(groups) + " | mIoU | mAcc | aAcc | paper mIoU (RUGD) |",
                      "|---|" + "---|" * (len(groups) + 4)]
            for n in present:
                summary = rows[n]["summary"][s]
                cells = " | ".join(_cell(summary["IoU"][g]) for g in groups)
                lines.append(f"| {rows[n]['title']} | {cells} | {_cell(summary['mIoU'])} | {_cell(summary['mAcc'])} "
                             f"| {_cell(summary['aAcc'])} | {_paper(rows[n]['paper_rugd_miou'])} |")
            lines.append("")
    if "runtime" in report:
        rt = report["runtime"]
        h, w = rt["size"]
        lines += ["## Runtime", "",
                  f"This CPU, onnxruntime, {rt['threads']} threads, batch 1, {h} x {w}, median of {rt['rounds']} "
                  "interleaved rounds; parameters and GMACs (mmcv's count, the paper's \"GFLOPs\") at 688 x 550. "
                  "Peak memory: RSS a fresh process adds to segment 3 images. The paper: one RTX 2080 at 688 x 550.",
                  "", "| row | params M | GMACs | img/s | peak MiB | paper params M | paper GFLOPs | paper MiB | "
                  "paper img/s |", "|---|---|---|---|---|---|---|---|---|"]
        for n, f in rt["rows"].items():
            paper = PAPER_RUNTIME.get(n, ("-",) * 4)
            mib = f"{f['peak_mib']:.0f}" if f.get("peak_mib") is not None else "-"
            lines.append(f"| {ROWS[n].title} | {f['params_m']:.2f} | {f['gmacs_modules']:.2f} | "
                         f"{f['img_per_s']:.1f} | {mib} | " + " | ".join(str(v) for v in paper) + " |")
        lines.append("")
    lines += ["## A real photo", "",
              "Share of scikit-image's `rocket` (a launch pad under a clear, dark blue sky, 640 x 427) each run gives "
              "each group (%): outside every training world, it shows what a real sky becomes.",
              ""]
    groups = list(next(iter(rows.values()))["rocket_summary"])
    lines += ["| row | " + " | ".join(groups) + " |", "|---|" + "---|" * len(groups)]
    for entry in rows.values():
        lines.append(f"| {entry['title']} | " + " | ".join(_cell(entry["rocket_summary"][g]) for g in groups) + " |")
    lines += ["", "## What the differences say", "",
              "Differences of mean mIoU; \"within noise\" unless a difference exceeds twice the larger seed "
              "standard deviation of its two rows.", "",
              "| claim | set | ours | paper | verdict |", "|---|---|---|---|---|"]
    for c in report["comparisons"]:
        paper = "-" if c["paper"] is None else f"{c['paper']:+.2f}"
        lines.append(f"| {c['claim']} | {c['set']} | {c['difference']:+.2f} | {paper} | {c['verdict']} |")
    if report["missing"]:
        lines += ["", "Not trained yet: " + ", ".join(f"{m['row']} seed {m['seed']}" for m in report["missing"]) + "."]
        lines += [f"- {m['row']} seed {m['seed']}: its record is not used: {m['why']}" for m in report["missing"]
                  if "why" in m]
    return "\n".join(lines) + "\n"
