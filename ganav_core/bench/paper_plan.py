"""The paper's comparisons as one training plan: every row is the same recipe (data, schedule, crops,
input size, iterations) with only the network (or the GA loss) changed, trained once per seed.

A plan file (`params/paper/*.yaml`) names the common recipe, the seeds of each row, the held-out
sets, where the runs go and where each scored run's record is kept (`paper_record.py`); `ganav
bench paper train` trains what is missing (resuming a run that stopped), `ganav bench paper report`
scores and tabulates them (`paper.py`).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

from ..config import config_to_dict, load_config, read_yaml
from ..errors import ConfigError
from ..train import TrainConfig, load_train_config


@dataclass(frozen=True)
class RowSpec:
    """One row of the paper's tables: how its network differs from the common recipe's."""

    title: str
    model: dict  # ModelConfig fields set for this row
    loss: dict = field(default_factory=dict)  # LossConfig fields set for this row
    paper_rugd_miou: float | None = None  # the paper's RUGD figure for this row


# The paper (Guan et al., RA-L 2022) on RUGD: multi-scale fusion, GA head, spatial reduction and
# SegFormer-B0 tables. Its "r32 without GA" (76.81) is the linear fusion at 1/32.
ROWS: dict[str, RowSpec] = {
    "single": RowSpec("single scale (last stage), linear head", {"variant": "ganav-single"}, {}, 74.32),
    "linear": RowSpec("multi-scale, linear fusion at 1/8", {"variant": "ganav-linear"}, {}, 77.64),
    "linear_r16": RowSpec("multi-scale, linear fusion at 1/16", {"variant": "ganav-linear", "fusion_stage": 2},
                          {}, 79.61),
    "linear_r32": RowSpec("multi-scale, linear fusion at 1/32", {"variant": "ganav-linear", "fusion_stage": 3},
                          {}, 76.81),
    "r8": RowSpec("GA-Nav-r8 (GA head at 1/8)", {"variant": "ganav-r8"}, {}, 89.08),
    "r16": RowSpec("GA-Nav-r16 (GA head at 1/16)", {"variant": "ganav-r16"}, {}, 87.07),
    "r32": RowSpec("GA-Nav-r32 (GA head at 1/32)", {"variant": "ganav-r32"}, {}, 84.90),
    "r16_no_ga": RowSpec("GA-Nav-r16, GA loss off", {"variant": "ganav-r16"}, {"ga_weight": 0.0}, None),
    "segformer": RowSpec("SegFormer-B0", {"variant": "segformer-b0"}, {}, 86.83),
}


@dataclass(frozen=True)
class TestSet:
    dataset: str  # rugd, rellis or folder, as `ganav eval --dataset`
    root: str
    split: str = "all"


@dataclass(frozen=True)
class PaperPlan:
    name: str
    base_recipe: Path  # the common training recipe (params/train/*.yaml)
    out_dir: Path  # runs go to OUT/<row>_seed<k>/
    rows: dict[str, tuple[int, ...]]  # row -> seeds, in table order
    test_sets: dict[str, TestSet]  # name -> held-out set (the first is the main one)
    iterations: int | None = None  # None: the recipe's own
    path: Path | None = None
    results_dir: Path | None = None  # one JSON record per scored run (paper_record.py); None: none kept
    notes: Path | None = None  # hand-written markdown the report puts above its tables (what they show)


def _where(path: Path, key: str) -> str:
    return f"{path}: {key}"


def load_plan(path: str | Path) -> PaperPlan:
    """Read and check a plan file; a bad key stops with one line naming it and what is allowed."""
    path = Path(path)
    doc = read_yaml(path)
    if not isinstance(doc, dict):
        raise ConfigError(f"{path}: expected a mapping with keys name, base_recipe, out_dir, rows, test_sets")
    allowed = {"name", "base_recipe", "out_dir", "results_dir", "notes", "rows", "test_sets", "iterations"}
    unknown = sorted(set(doc) - allowed)
    if unknown:
        raise ConfigError(f"{_where(path, unknown[0])}: unknown key; allowed: {', '.join(sorted(allowed))}")
    for key in ("base_recipe", "rows", "test_sets"):
        if key not in doc:
            raise ConfigError(f"{_where(path, key)}: required")
    rows = doc["rows"]
    if not isinstance(rows, dict) or not rows:
        raise ConfigError(f"{_where(path, 'rows')}: expected a mapping row -> list of seeds; rows: {', '.join(ROWS)}")
    parsed_rows = {}
    for row, seeds in rows.items():
        if row not in ROWS:
            raise ConfigError(f"{_where(path, f'rows.{row}')}: unknown row; use one of {', '.join(ROWS)}")
        if (not isinstance(seeds, list) or not seeds
                or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds)
                or len(set(seeds)) != len(seeds)):
            raise ConfigError(f"{_where(path, f'rows.{row}')}: expected a list of distinct non-negative integer "
                              f"seeds, got {seeds!r}")
        parsed_rows[row] = tuple(seeds)
    sets = doc["test_sets"]
    if not isinstance(sets, dict) or not sets:
        raise ConfigError(f"{_where(path, 'test_sets')}: expected a mapping name -> {{dataset, root, split}}")
    parsed_sets = {}
    for name, spec in sets.items():
        try:
            parsed_sets[str(name)] = load_config(TestSet, spec, where=f"test_sets.{name}")
        except ConfigError as exc:
            raise ConfigError(f"{path}: {exc}") from exc
        if parsed_sets[str(name)].dataset not in ("rugd", "rellis", "folder"):
            raise ConfigError(f"{_where(path, f'test_sets.{name}.dataset')}: {parsed_sets[str(name)].dataset!r}; "
                              "use rugd, rellis or folder")
    iterations = doc.get("iterations")
    if iterations is not None and (not isinstance(iterations, int) or isinstance(iterations, bool) or iterations < 1):
        raise ConfigError(f"{_where(path, 'iterations')}: expected a positive integer, got {iterations!r}")
    plan = PaperPlan(name=str(doc.get("name", path.stem)), base_recipe=Path(doc["base_recipe"]),
                     out_dir=Path(doc.get("out_dir", f"runs/paper_{path.stem}")), rows=parsed_rows,
                     test_sets=parsed_sets, iterations=iterations, path=path,
                     results_dir=Path(doc["results_dir"]) if doc.get("results_dir") else None,
                     notes=Path(doc["notes"]) if doc.get("notes") else None)
    if plan.notes is not None and not plan.notes.is_file():
        raise ConfigError(f"{_where(path, 'notes')}: {plan.notes} is not a file")
    base_recipe(plan)  # a bad recipe stops here, before any training
    return plan


def base_recipe(plan: PaperPlan) -> TrainConfig:
    cfg = load_train_config(plan.base_recipe)
    if cfg.init_checkpoint:
        raise ConfigError(f"{plan.base_recipe}: init_checkpoint is set; every row of a comparison trains from "
                          "the same start, so use a recipe that trains from scratch")
    return cfg


def run_dir(plan: PaperPlan, row: str, seed: int) -> Path:
    return plan.out_dir / f"{row}_seed{seed}"


def run_config(plan: PaperPlan, row: str, seed: int, iterations: int | None = None) -> TrainConfig:
    """The common recipe with this row's network and loss, this seed, its own output folder."""
    base = base_recipe(plan)
    spec = ROWS[row]
    # The row's model fields on top of the recipe's backbone and widths; variant-specific fields reset.
    model = {**config_to_dict(base.model), "fusion_stage": None, **spec.model}
    loss = {**config_to_dict(base.loss), **spec.loss}
    doc = {**config_to_dict(base), "model": model, "loss": loss, "seed": seed,
           "name": f"{plan.name}_{row}_seed{seed}", "out_dir": str(run_dir(plan, row, seed))}
    cfg = load_config(TrainConfig, doc, where=f"{plan.path or plan.name}: rows.{row}")
    count = iterations or plan.iterations
    return replace(cfg, iterations=count) if count else cfg


def selected(plan: PaperPlan, rows=None, seeds=None) -> list[tuple[str, int]]:
    """(row, seed) pairs of the plan, narrowed to `rows` / `seeds` when given."""
    for row in rows or ():
        if row not in plan.rows:
            raise ConfigError(f"--rows: {row!r} is not in {plan.path or plan.name}; its rows: {', '.join(plan.rows)}")
    return [(row, seed) for row, row_seeds in plan.rows.items() if not rows or row in rows
            for seed in row_seeds if not seeds or seed in seeds]


def train_plan(plan: PaperPlan, rows=None, seeds=None, iterations: int | None = None, log=print,
               progress: bool = True) -> list[Path]:
    """Train every selected run that has no final.pt yet (continuing from latest.pt where a run
    stopped); returns the final checkpoints, in plan order."""
    from ..train import train
    from ..train.trainer import FINAL, LATEST

    finals = []
    for row, seed in selected(plan, rows, seeds):
        cfg = run_config(plan, row, seed, iterations)
        final = cfg.output_dir / FINAL
        if final.is_file():
            log(f"{row} seed {seed}: {final} exists, skipped")
        else:
            resume = (cfg.output_dir / LATEST).is_file()
            log(f"{row} seed {seed}: {'resuming' if resume else 'training'} {cfg.iterations} iterations -> {final}")
            train(cfg, resume=resume, progress=progress, log=log)
        finals.append(final)
    return finals
