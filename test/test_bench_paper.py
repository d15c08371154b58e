"""`ganav bench paper`: one recipe for every row, training that resumes and skips, tables whose cells are
the `ganav eval` figures of each run with their spread over seeds."""
import json
import statistics

import pytest
import yaml
from fixtures import make_rugd_tree

from ganav_core.bench.paper import comparisons, render_markdown, spread
from ganav_core.bench.paper_plan import load_plan, run_config, run_dir
from ganav_core.cli import main
from ganav_core.errors import ConfigError


def _recipe(tmp_path):
    root = make_rugd_tree(tmp_path / "rugd", frames=3, size=(48, 64))
    recipe = {
        "name": "tiny", "model": {"variant": "ganav-r16", "dropout": 0.0, "drop_path_rate": 0.0},
        "data": {"dataset": "rugd", "root": str(root), "train_split": "all", "val_split": None, "workers": 0,
                 "transform": {"image_scale_wh": [64, 48], "ratio_range": [0.9, 1.1], "crop_size_hw": [48, 64],
                               "test_scale_wh": [64, 48]}},
        "optim": {"lr": 0.02, "warmup_iters": 1},
        "iterations": 2, "batch_size": 2, "checkpoint_interval": 1, "log_interval": 1, "threads": 1,
    }
    path = tmp_path / "recipe.yaml"
    path.write_text(yaml.safe_dump(recipe))
    return path, root


def _plan(tmp_path, rows, **extra):
    recipe, root = _recipe(tmp_path)
    other = make_rugd_tree(tmp_path / "other", frames=2, size=(48, 64), seed=5)
    doc = {"name": "tiny", "base_recipe": str(recipe), "out_dir": str(tmp_path / "runs"), "rows": rows,
           "test_sets": {"held_out": {"dataset": "rugd", "root": str(root)},
                         "shifted": {"dataset": "rugd", "root": str(other)}}, **extra}
    path = tmp_path / "plan.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_every_row_is_the_common_recipe_with_only_its_network_and_seed_changed(tmp_path):
    plan = load_plan(_plan(tmp_path, {"linear_r32": [0], "r16_no_ga": [1], "segformer": [2]}))
    base = run_config(plan, "r16_no_ga", 1)
    linear = run_config(plan, "linear_r32", 0)
    segformer = run_config(plan, "segformer", 2)
    for cfg in (linear, segformer):
        assert (cfg.data, cfg.optim, cfg.iterations, cfg.batch_size) == (base.data, base.optim, 2, 2)
    assert (linear.model.variant, linear.model.bottleneck_stage) == ("ganav-linear", 3)
    assert segformer.model.variant == "segformer-b0" and segformer.seed == 2
    assert base.loss.ga_weight == 0.0 and linear.loss.ga_weight == 1.0
    assert base.output_dir == run_dir(plan, "r16_no_ga", 1) == tmp_path / "runs" / "r16_no_ga_seed1"


@pytest.mark.parametrize("rows, message", [
    ({"r17": [0]}, "rows.r17: unknown row; use one of single, linear"),
    ({"r16": [0, 0]}, "rows.r16: expected a list of distinct non-negative integer seeds"),
    ({"r16": "0"}, "rows.r16: expected a list"),
])
def test_a_bad_plan_names_the_key_and_what_is_allowed(tmp_path, rows, message):
    with pytest.raises(ConfigError, match=message):
        load_plan(_plan(tmp_path, rows))


def test_a_plan_refuses_unknown_keys_and_a_fine_tuning_recipe(tmp_path):
    with pytest.raises(ConfigError, match="seeds: unknown key; allowed: base_recipe"):
        load_plan(_plan(tmp_path, {"r16": [0]}, seeds=[0]))
    path = _plan(tmp_path, {"r16": [0]})
    recipe = tmp_path / "recipe.yaml"
    recipe.write_text(yaml.safe_dump({**yaml.safe_load(recipe.read_text()), "init_checkpoint": "x.pt"}))
    with pytest.raises(ConfigError, match="init_checkpoint is set"):
        load_plan(path)
    with pytest.raises(ConfigError, match=r"plan\.yaml: notes: .*missing\.md is not a file"):
        load_plan(_plan(tmp_path, {"r16": [0]}, notes=str(tmp_path / "missing.md")))


def test_spread_is_the_mean_and_sample_deviation():
    s = spread([80.0, 82.0, 87.0])
    assert s["mean"] == pytest.approx(83.0) and s["std"] == pytest.approx(statistics.stdev([80, 82, 87]))
    assert (s["min"], s["max"], s["n"]) == (80.0, 87.0, 3)
    assert spread([81.5])["std"] is None and spread([])["n"] == 0


def test_a_difference_is_noise_unless_it_exceeds_twice_the_larger_seed_deviation():
    def row(mean, std):
        return {"summary": {"held_out": {"mIoU": {"mean": mean, "std": std, "n": 3}}}}

    report = {"rows": {"r8": row(85.0, 0.5), "linear": row(84.2, 0.3), "segformer": row(86.5, 0.4),
                       "r16": row(80.0, None)}}
    verdicts = {c["claim"]: c["verdict"] for c in comparisons(report, "held_out")}
    assert verdicts["GA head over linear fusion at 1/8"] == "within noise"  # 0.8 <= 2 x 0.5
    assert verdicts["GA-Nav-r8 over SegFormer-B0"] == "contradicts the paper"  # -1.5, paper +2.25
    assert verdicts["GA-Nav-r16 over SegFormer-B0"] == "noise unknown (one seed)"
    assert verdicts["1/8 over 1/16 bottleneck"] == "noise unknown (one seed)"  # r16 has no spread here


def test_train_then_report_tabulates_the_eval_figures_of_every_run(tmp_path, capsys):
    plan_path = _plan(tmp_path, {"r32": [0, 1], "linear": [0], "segformer": [0]})
    assert main(["bench", "paper", "train", "--plan", str(plan_path), "--rows", "r32", "linear"]) == 0
    plan = load_plan(plan_path)
    finals = {(r, s): run_dir(plan, r, s) / "final.pt" for r, s in (("r32", 0), ("r32", 1), ("linear", 0))}
    assert all(f.is_file() for f in finals.values())
    assert not (run_dir(plan, "segformer", 0) / "final.pt").exists()
    stamps = {k: f.stat().st_mtime_ns for k, f in finals.items()}
    assert main(["bench", "paper", "train", "--plan", str(plan_path), "--rows", "r32"]) == 0
    assert {k: f.stat().st_mtime_ns for k, f in finals.items()} == stamps  # done runs are not retrained
    assert "exists, skipped" in capsys.readouterr().out

    out = tmp_path / "tables.md"
    assert main(["bench", "paper", "report", "--plan", str(plan_path), "--out", str(out), "--rounds", "1",
                 "--runtime-size", "64", "64", "--threads", "1", "--workers", "0"]) == 0
    report = json.loads(out.with_suffix(".json").read_text())
    assert report["missing"] == [{"row": "segformer", "seed": 0,
                                  "checkpoint": str(run_dir(plan, "segformer", 0) / "final.pt")}]
    # Each run's cell is what `ganav eval` prints for it; the row's is their mean and sample deviation.
    evals = []
    for seed in (0, 1):
        eval_json = tmp_path / f"eval{seed}.json"
        assert main(["eval", "--checkpoint", str(finals[("r32", seed)]), "--dataset", "rugd",
                     "--root", str(tmp_path / "other"), "--split", "all", "--workers", "0",
                     "--json", str(eval_json)]) == 0
        evals.append(json.loads(eval_json.read_text()))
        assert report["rows"]["r32"]["runs"][str(seed)]["sets"]["shifted"]["mIoU"] == evals[-1]["mIoU"]
    summary = report["rows"]["r32"]["summary"]["shifted"]
    assert summary["mIoU"]["mean"] == pytest.approx(statistics.fmean(e["mIoU"] for e in evals))
    assert summary["mIoU"]["std"] == pytest.approx(statistics.stdev(e["mIoU"] for e in evals))
    # The rocket photo: every pixel goes to some group.
    shares = report["rows"]["linear"]["runs"]["0"]["rocket"]
    assert sum(shares.values()) == pytest.approx(100.0, abs=0.1)
    assert set(report["runtime"]["rows"]) == {"r32", "linear", "segformer"}  # untrained rows are timed too
    assert report["runtime"]["rows"]["r32"]["params_m"] == pytest.approx(6.19, abs=0.01)
    assert all(f["peak_mib"] > 0 and f["img_per_s"] > 0 for f in report["runtime"]["rows"].values())
    text = out.read_text()
    assert text == render_markdown(report)
    assert "| GA-Nav-r32 (GA head at 1/32) |" in text and "84.90" in text  # the paper's figure beside ours
    assert "± " in text and "(1 seed)" in text and "Not trained yet: segformer seed 0." in text


def test_records_let_a_fresh_clone_report_runs_trained_elsewhere_and_only_for_the_same_recipe(tmp_path):
    import shutil

    from ganav_core.bench.paper_record import sha256
    from ganav_core.config import config_to_dict

    results = tmp_path / "results"
    notes = tmp_path / "notes.md"
    notes.write_text("## What the tables show\n\nHand-written.\n")
    plan_path = _plan(tmp_path, {"r32": [0], "linear": [0]}, results_dir=str(results), notes=str(notes))
    assert main(["bench", "paper", "train", "--plan", str(plan_path), "--workers", "0"]) == 0
    plan = load_plan(plan_path)
    record = json.loads((results / "r32_seed0.json").read_text())
    final = run_dir(plan, "r32", 0) / "final.pt"
    assert record["checkpoint_sha256"] == sha256(final)
    assert record["recipe"] == json.loads(json.dumps(config_to_dict(run_config(plan, "r32", 0))))
    assert record["training"]["loss"][-1][0] == 2 and record["training"]["train_seconds"] > 0
    eval_json = tmp_path / "eval.json"
    assert main(["eval", "--checkpoint", str(final), "--dataset", "rugd", "--root", str(tmp_path / "other"),
                 "--split", "all", "--workers", "0", "--json", str(eval_json)]) == 0
    assert record["sets"]["shifted"]["result"]["mIoU"] == json.loads(eval_json.read_text())["mIoU"]

    args = ["--rounds", "0", "--workers", "0"]
    here = tmp_path / "here.md"
    (results / "r32_seed0.json").write_text(json.dumps({**record, "recorded_utc": "2000-01-01 00:00"}))
    recorded = (results / "r32_seed0.json").read_bytes()
    assert main(["bench", "paper", "report", "--plan", str(plan_path), "--out", str(here), *args]) == 0
    assert (results / "r32_seed0.json").read_bytes() == recorded  # its checkpoint's record: left as it was
    # A record of another checkpoint (the run was trained again) is scored and written again.
    (results / "r32_seed0.json").write_text(json.dumps({**record, "checkpoint_sha256": "0" * 64}))
    assert main(["bench", "paper", "report", "--plan", str(plan_path), "--out", str(here), *args]) == 0
    assert json.loads((results / "r32_seed0.json").read_text())["checkpoint_sha256"] == sha256(final)
    shutil.rmtree(tmp_path / "runs")  # a fresh clone: no weights, only the records
    fresh = tmp_path / "fresh.md"
    assert main(["bench", "paper", "report", "--plan", str(plan_path), "--out", str(fresh), *args]) == 0
    a, b = (json.loads(p.with_suffix(".json").read_text()) for p in (here, fresh))
    assert b["missing"] == [] and a["rows"]["r32"]["summary"] == b["rows"]["r32"]["summary"]
    assert b["rows"]["linear"]["runs"]["0"]["rocket"] == a["rows"]["linear"]["runs"]["0"]["rocket"]
    assert "## What the tables show\n\nHand-written.\n" in fresh.read_text()

    # A record of another recipe (here: another learning rate) no longer stands for the plan's run.
    record["recipe"]["optim"]["lr"] = 0.5
    (results / "r32_seed0.json").write_text(json.dumps(record))
    assert main(["bench", "paper", "report", "--plan", str(plan_path), "--out", str(fresh), *args]) == 0
    c = json.loads(fresh.with_suffix(".json").read_text())
    assert set(c["rows"]) == {"linear"}
    assert c["missing"][0]["row"] == "r32" and "trained with a different recipe" in c["missing"][0]["why"]
    assert "r32 seed 0: its record is not used" in fresh.read_text()


def test_a_record_trained_on_a_folder_made_again_since_is_not_used(tmp_path, capsys):
    from ganav_core.sim.dataset import MANIFEST

    results = tmp_path / "results"
    plan_path = _plan(tmp_path, {"r32": [0]}, results_dir=str(results))
    manifest = tmp_path / "rugd" / MANIFEST  # the training folder, as `ganav sim dataset` leaves it
    manifest.write_text(json.dumps({"recipe": {"n": 3, "looks": "wide", "looks_version": 2}}))
    assert main(["bench", "paper", "train", "--plan", str(plan_path), "--workers", "0"]) == 0
    record = json.loads((results / "r32_seed0.json").read_text())
    assert record["training_data"]["root"]["made_with"] == {"n": 3, "looks": "wide", "looks_version": 2}
    import shutil

    shutil.rmtree(tmp_path / "runs")
    args = ["bench", "paper", "report", "--plan", str(plan_path), "--out", str(tmp_path / "t.md"),
            "--rounds", "0", "--workers", "0"]
    assert main(args) == 0
    assert json.loads((tmp_path / "t.json").read_text())["missing"] == []
    manifest.write_text(json.dumps({"recipe": {"n": 3, "looks": "wide", "looks_version": 3}}))
    assert main(args) == 2  # every run trained on the old folder: nothing left to report
    assert "that folder now holds" in capsys.readouterr().err
    manifest.unlink()  # a folder without a manifest (a real dataset) cannot tell: the record stands
    assert main(args) == 0
    assert json.loads((tmp_path / "t.json").read_text())["missing"] == []
