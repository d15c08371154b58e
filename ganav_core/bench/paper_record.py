"""What each trained run of a comparison plan scored, kept where git keeps it.

A plan's runs (weights, optimizer states) live in its ignored `out_dir`; a plan with `results_dir`
also writes one small JSON per run there: the run's full recipe, its training curve (loss every
100 iterations, every validation), the checkpoint's SHA-256, its `ganav eval` result on each
held-out set and its rocket-photo shares. `ganav bench paper report` tabulates a run from its
record when the checkpoint is not on this machine, so a plan can be trained over several sessions
or machines and its table regenerated anywhere; a record whose recipe or held-out set differs from
the plan's is not used (the report names it as missing and says why), and neither is one trained
on a synthetic folder that has been made again with another recipe since (its manifest differs).
"""
from __future__ import annotations

import json
import platform
import time
from pathlib import Path

from .machine import cpu_model, usable_cores
from .paper_plan import PaperPlan, run_config, run_dir

RECORD_VERSION = 1
CURVE_EVERY = 100  # iterations between the training-loss points a record keeps


def record_path(plan: PaperPlan, row: str, seed: int) -> Path | None:
    return None if plan.results_dir is None else plan.results_dir / f"{row}_seed{seed}.json"


def recipe_of(plan: PaperPlan, row: str, seed: int) -> dict:
    """The run's training recipe as plain JSON (what a record must match to stand for the run)."""
    from ..config import config_to_dict

    return json.loads(json.dumps(config_to_dict(run_config(plan, row, seed))))


def set_spec(plan: PaperPlan, set_name: str, max_images) -> dict:
    test = plan.test_sets[set_name]
    return {"dataset": test.dataset, "root": str(test.root), "split": test.split, "max_images": max_images}


def sha256(path: Path) -> str:
    from ..inference import file_digest

    return file_digest(path, length=64)


def training_curve(metrics_path: Path) -> dict:
    """Loss every CURVE_EVERY iterations (and the last), each validation, and the training time."""
    from ..train.curves import MetricsLog

    entries = MetricsLog(metrics_path).read()
    loss = [[e["iter"], round(e["loss"], 4), e.get("s_per_iter")] for e in entries if e.get("kind") == "train"]
    val = [{"iter": e["iter"], "mIoU": e.get("mIoU")} for e in entries if e.get("kind") == "val"]
    kept = [p for i, p in enumerate(loss) if p[0] % CURVE_EVERY == 0 or i == len(loss) - 1]
    # s_per_iter is measured over each logging window: the time is their sum over the windows.
    previous, total = 0, 0.0
    for it, _, s in loss:
        total += (s or 0.0) * (it - previous)
        previous = it
    return {"loss": [p[:2] for p in kept], "val": val, "train_seconds": round(total, 1)}


def training_data(recipe: dict) -> dict:
    """The training (and validation) folders of a recipe with the recipe each synthetic one was made
    with (its `ganav sim dataset` manifest; None for a folder without one, such as a real dataset)."""
    from ..sim.dataset import made_with

    data = recipe.get("data") or {}
    return {key: {"path": data[key], "made_with": made_with(data[key])}
            for key in ("root", "val_root") if data.get(key)}


def write_record(plan: PaperPlan, row: str, seed: int, sets: dict, rocket: dict, max_images) -> Path | None:
    """Record a scored run (no-op for a plan without results_dir); returns the file written."""
    path = record_path(plan, row, seed)
    if path is None:
        return None
    from ..checkpoint import load_checkpoint

    final = run_dir(plan, row, seed) / "final.pt"
    # The recipe the checkpoint says it was trained with (a quick trial's --iterations shows here).
    recipe = json.loads(json.dumps(load_checkpoint(final).meta.get("recipe")))
    record = {
        "version": RECORD_VERSION, "row": row, "seed": seed, "recipe": recipe,
        "checkpoint_sha256": sha256(final), "recorded_utc": time.strftime("%Y-%m-%d %H:%M", time.gmtime()),
        "machine": {"cpu": cpu_model(), "cores": usable_cores(), "python": platform.python_version()},
        "training": training_curve(final.parent / "metrics.jsonl"),
        # Recorded right after training: the folders then are the ones trained on.
        "training_data": training_data(recipe or {}),
        "sets": {name: {"spec": set_spec(plan, name, max_images), "result": result} for name, result in sets.items()},
        "rocket": rocket,
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=1) + "\n")
    return path


def load_record(plan: PaperPlan, row: str, seed: int, max_images) -> tuple[dict | None, str | None]:
    """(record, None) when the run's record matches the plan's recipe and held-out sets; (None, why
    not) otherwise, why being None where there is simply no record."""
    path = record_path(plan, row, seed)
    if path is None or not path.is_file():
        return None, None
    try:
        record = json.loads(path.read_text())
    except ValueError as exc:
        return None, f"{path}: not JSON ({exc})"
    if record.get("version") != RECORD_VERSION:
        return None, f"{path}: record version {record.get('version')!r}, this code reads {RECORD_VERSION}"
    if record.get("recipe") != recipe_of(plan, row, seed):
        return None, f"{path}: trained with a different recipe than the plan's"
    # A folder regenerated with other looks keeps its path: a record made on the old one is not
    # the run this folder would train (a record without the entry, or a folder absent here: unknown).
    here = training_data(record["recipe"])
    for key, then in (record.get("training_data") or {}).items():
        now = here.get(key, {}).get("made_with")
        if now is not None and then.get("made_with") != now:
            return None, (f"{path}: trained on {then.get('path')} as made with {then.get('made_with')}; "
                          f"that folder now holds {now}")
    for name in plan.test_sets:
        if record.get("sets", {}).get(name, {}).get("spec") != set_spec(plan, name, max_images):
            return None, f"{path}: not scored on the plan's {name} set (or with another --max-images)"
    return record, None
