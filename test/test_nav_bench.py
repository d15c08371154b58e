"""Navigation benchmark: metric oracles worked by hand, short closed-loop trials, the table's arithmetic."""
import json
import math
from pathlib import Path

import numpy as np
import pytest

from ganav_core.checkpoint import load_checkpoint
from ganav_core.cli import main
from ganav_core.errors import GanavError
from ganav_core.groups import GROUP_NAMES, RUGD_CLASS_ID, load_grouping
from ganav_core.inference import SHIPPED_CHECKPOINT
from ganav_core.nav_bench import TrialConfig, TrialOutcome, TrialResult, run_trial
from ganav_core.nav_bench.loop import TruthLabeller, trial_schedule
from ganav_core.nav_bench.report import (
    cell_figures,
    format_markdown,
    format_outcomes,
    format_table,
    summarise,
    write_json,
)
from ganav_core.nav_bench.runner import BenchmarkRun, run_benchmark
from ganav_core.sim.nav_metrics import false_forbidden_regions, forbidden_false_positive_rate, trajectory_roughness

FORBIDDEN = GROUP_NAMES.index("forbidden")
SMOOTH = GROUP_NAMES.index("smooth")
# A goal 5 % along the walkway route (about 4 m): a trial of a few seconds.
SHORT = TrialConfig(goal_route_fraction=0.05, no_path_limit=3.0, stuck_time=8.0)


# -- metrics ---------------------------------------------------------------------------------------
def test_roughness_ignores_a_constant_slope_and_counts_a_step_by_hand():
    s = np.arange(101) * 0.1  # 10 m at the 0.1 m resampling step
    slope = np.stack([s, np.zeros_like(s), 0.1 * s], 1)
    assert trajectory_roughness(slope) == pytest.approx(0.0, abs=1e-9)
    step = slope.copy()
    step[50:, 2] += 0.05  # one 5 cm step: the gradient jumps by 0.5 and falls back, 1.0 in all, over 10 m
    assert trajectory_roughness(step) == pytest.approx(0.1, rel=1e-6)
    # Standing still adds no samples; twice the driven length with the same step halves the figure.
    paused = np.concatenate([np.repeat(step[:1], 20, axis=0), step])
    assert trajectory_roughness(paused) == pytest.approx(0.1, rel=1e-6)
    longer = np.concatenate([step, step[-1] + np.stack([s[1:], 0 * s[1:], 0.1 * s[1:]], 1)])
    assert trajectory_roughness(longer) == pytest.approx(0.05, rel=1e-6)
    assert math.isnan(trajectory_roughness(step[:1]))


def test_false_forbidden_regions_by_hand():
    truth = np.full((60, 80), SMOOTH, np.uint8)
    pred = truth.copy()
    truth[0:10, 0:10] = FORBIDDEN  # real water, predicted a little larger: a true region
    pred[0:12, 0:12] = FORBIDDEN
    pred[20:30, 25:35] = FORBIDDEN  # on smooth ground: false
    pred[40:43, 40:43] = FORBIDDEN  # 9 pixels: a speck under the 25-pixel minimum
    truth[45:55, 60:70] = 255
    pred[45:55, 60:70] = FORBIDDEN  # over void ground truth only: not counted
    truth[20:30, 60:65] = 255
    pred[20:30, 60:70] = FORBIDDEN  # half void, 50 known pixels: false
    pred[12:20, 12:20] = FORBIDDEN  # touches the true region at a corner (8-connected): part of it
    assert false_forbidden_regions(pred, truth, FORBIDDEN) == 2
    assert false_forbidden_regions(pred, truth, FORBIDDEN, min_pixels=5) == 3
    assert false_forbidden_regions(truth, truth, FORBIDDEN) == 0
    assert forbidden_false_positive_rate([0, 2, 0, 1]) == 0.5
    assert math.isnan(forbidden_false_positive_rate([]))


# -- closed loop -----------------------------------------------------------------------------------
def _world_start(scenario, seed):
    from ganav_core.sim.scenarios import make_world

    w = make_world(scenario, seed)
    return w.start.x, w.start.y


class StubSegmenter:
    """All smooth, with a 20 x 20 forbidden square in the sky on every other frame: the loop must
    score exactly those frames as false positives (the sky never holds water)."""

    grouping = load_grouping("rugd_6")

    def __init__(self):
        self.calls = 0

    def __call__(self, rgb):
        mask = np.full(rgb.shape[:2], SMOOTH, np.uint8)
        if self.calls % 2 == 0:
            mask[2:22, 100:120] = FORBIDDEN
        self.calls += 1
        return mask


def test_segmenting_trial_counts_false_forbidden_frames():
    stub = StubSegmenter()
    r = run_trial("walkway", 1, "jackal", "ganav", stub, config=SHORT)
    assert isinstance(r.outcome, TrialOutcome)
    assert r.frames == stub.calls and abs(stub.calls - (r.sim_time_s * 5 + 1)) <= 1  # 5 Hz from t = 0
    assert r.false_forbidden_frames == (stub.calls + 1) // 2
    assert 0.0 <= r.selection <= r.group_selection <= 1.0  # the group holds the designed surface and more
    figures = r.to_dict(with_trajectory=False)
    assert figures["forbidden_false_positive"] == pytest.approx(r.false_forbidden_frames / r.frames)


def test_trial_schedule_takes_the_sensor_schedule_and_rejects_a_rate_off_the_physics_ticks():
    sensors, every = trial_schedule(TrialConfig())
    assert sensors.physics_rate == 50 and sensors.dt == 0.02
    assert (sensors.camera_every, sensors.lidar_every, sensors.lidar_phase) == (10, 5, 2)
    assert every == {"costmap": 10, "replan": 25, "control": 5}
    assert [t for t in range(12) if sensors.camera_due(t)] == [0, 10]
    assert [t for t in range(12) if sensors.lidar_due(t)] == [2, 7]
    for field, rate, what in (("camera_rate", 7.0, "camera"), ("lidar_rate", 3.0, "LiDAR"),
                              ("control_rate", 15.0, "control")):
        with pytest.raises(GanavError) as raised:
            trial_schedule(TrialConfig(**{field: rate}))
        assert str(raised.value) == f"nav bench: the {what} rate {rate} Hz must divide the 50 Hz physics rate"


def test_truth_labeller_groups_classes_by_the_given_grouping():
    names = ["dirt", "grass", "water", "rock", "sky", "tree"]
    classes = np.array([[RUGD_CLASS_ID[n] for n in names] + [255]], np.uint8)  # 255: void (map edge)
    g = {n: GROUP_NAMES.index(n) for n in GROUP_NAMES}
    by_hand = {  # dirt, grass, water, rock, sky, tree, void
        None: [g["rough"], g["rough"], g["forbidden"], g["bumpy"], g["background"], g["obstacle"], 255],
        "rugd_6_sim_dirt_smooth": [g["smooth"], g["rough"], g["forbidden"], g["bumpy"], g["background"],
                                   g["obstacle"], 255],
        # five groups (background smooth rough forbidden obstacle): rock is forbidden there
        "rugd_6_small_robot": [2, 2, 3, 3, 0, 4, 0],
        # another dataset's grouping: rugd_6's groups by name (RELLIS-3D has the six names)
        "rellis_6": [g["rough"], g["rough"], g["forbidden"], g["bumpy"], g["background"], g["obstacle"], 255],
    }
    for name, expected in by_hand.items():
        labeller = TruthLabeller(load_grouping(name) if name else None)
        assert labeller(classes)[0].tolist() == expected, name
    assert TruthLabeller().group_names == GROUP_NAMES


def test_workers_give_the_same_trials_as_one_process():
    pooled = run_benchmark(["walkway"], trials=2, planners=["elevation"], config=SHORT, workers=2)
    assert [(r.seed, r.planner) for r in pooled.results] == [(1, "elevation"), (2, "elevation")]
    alone = run_trial("walkway", 2, "jackal", "elevation", config=SHORT)
    assert alone.trajectory == pooled.results[1].trajectory and alone.outcome == pooled.results[1].outcome


# -- the table -------------------------------------------------------------------------------------
def _result(scenario, planner, success, selection, roughness, frames=0, fp=0):
    outcome = TrialOutcome.REACHED if success else TrialOutcome.WATER
    return TrialResult(scenario, 1, "jackal", planner, outcome=outcome, success=success,
                       selection=selection, roughness=roughness, frames=frames, false_forbidden_frames=fp)


def test_segformer_row_has_its_figures_and_the_papers_range():
    results = [_result("walkway", "segformer", True, 0.5, 0.1, 200, 50),
               _result("walkway", "ganav", True, 0.9, 0.1, 200, 2)]
    run = BenchmarkRun(["walkway"], 1, "jackal", ["segformer", "ganav"], 1, SHORT, results=results)
    s = summarise(run)
    assert s["cells"]["walkway"]["segformer"]["forbidden_fp"] == pytest.approx(25.0)  # 50 of 200 frames
    md = format_markdown(run, s)
    assert "| SegFormer-B0 + elevation | 25.00 | 25.00 |" in md
    assert "paper: SegFormer-B0 (real robot) | 30.84-51.26" in md
    ganav_only = BenchmarkRun(["walkway"], 1, "jackal", ["ganav"], 1, SHORT, results=results[1:])
    assert "SegFormer-B0 (real robot)" not in format_markdown(ganav_only, summarise(ganav_only))


def test_summary_figures_and_targets_by_hand(tmp_path):
    results = [
        _result("walkway", "elevation", False, 0.2, 0.3), _result("walkway", "elevation", True, 0.4, 0.1),
        _result("walkway", "ganav", True, 0.9, 0.1, 100, 2), _result("walkway", "ganav", True, 0.8, 0.2, 300, 2),
        _result("walkway", "truth", True, 1.0, 0.1), _result("walkway", "truth", True, 0.9, float("nan")),
        _result("trail", "elevation", False, 0.1, 0.5), _result("trail", "elevation", False, 0.1, 0.5),
        _result("trail", "ganav", False, 0.5, 0.4, 200, 20), _result("trail", "ganav", True, 0.7, 0.2, 200, 0),
        _result("trail", "truth", True, 0.7, 0.2), _result("trail", "truth", True, 0.7, 0.2),
    ]
    run = BenchmarkRun(["walkway", "trail"], 2, "jackal", ["elevation", "ganav", "truth"], 1, SHORT, results=results)
    s = summarise(run)
    walkway_ganav = s["cells"]["walkway"]["ganav"]
    assert walkway_ganav["success"] == 100.0 and walkway_ganav["selection"] == pytest.approx(85.0)
    assert walkway_ganav["forbidden_fp"] == pytest.approx(1.0)  # 4 of 400 frames, pooled
    assert s["cells"]["walkway"]["truth"]["roughness"] == pytest.approx(0.1)  # NaN left out
    assert s["cells"]["walkway"]["elevation"]["forbidden_fp"] is None
    assert s["overall"]["ganav"]["success"] == pytest.approx(75.0)  # mean of 100 and 50
    t = s["targets"]
    assert t["success_over_elevation"] == {"value": pytest.approx(50.0), "met": True}  # 75 - 25
    assert t["selection_over_elevation"]["value"] == pytest.approx(72.5 - 20.0) and t["selection_over_elevation"]["met"]
    assert t["success_within_truth"] == {"value": pytest.approx(25.0), "met": False}
    assert t["forbidden_fp_max"]["value"] == pytest.approx(3.0) and t["forbidden_fp_max"]["met"]  # mean of 1 and 5
    text = format_table(run, s, "no checkpoint")
    assert "paper: GA-Nav (real robot)" in text and "86.0" in text and "no checkpoint" in text
    md = format_markdown(run, s, "no checkpoint").splitlines()
    assert all(line.count("|") == md[0].count("|") for line in md)  # every row has every column
    write_json(tmp_path / "nav.json", run, s)
    doc = json.loads((tmp_path / "nav.json").read_text())
    assert doc["trial_results"][5]["roughness"] is None  # NaN written as null
    assert cell_figures([])["success"] is None
    results[8].recoveries, results[9].recoveries = 3, 1
    summary = summarise(run)
    assert summary["cells"]["trail"]["ganav"]["recoveries"] == 4
    assert "(4 recovery behaviours)" in format_outcomes(run, summary)


def test_elevation_only_is_scored_by_the_checkpoint_grouping(tmp_path):
    out = tmp_path / "nav.json"
    assert main(["bench", "nav", "--scenarios", "trail", "--trials", "1", "--planners", "elevation",
                 "--goal-fraction", "0.05", "--json", str(out), "--quiet"]) == 0
    doc = json.loads(out.read_text())
    # rugd_6 ranks the trail's dirt with grass, so its group figure would count the verge as trail
    assert doc["truth_grouping"] == load_checkpoint(SHIPPED_CHECKPOINT).meta["grouping"]["name"] != "rugd_6"
    r = doc["trial_results"][0]
    assert 0.0 <= r["selection"] <= r["group_selection"] <= 1.0


def test_cli_runs_one_ground_truth_trial_with_figures_in_range(tmp_path, capsys):
    out = tmp_path / "nav.json"
    assert main(["bench", "nav", "--scenarios", "walkway", "--trials", "1", "--planners", "truth",
                 "--goal-fraction", "0.05", "--json", str(out), "--quiet"]) == 0
    doc = json.loads(out.read_text())
    assert doc["cells"]["walkway"]["truth"]["success"] == 100.0
    assert doc["truth_grouping"] == load_checkpoint(SHIPPED_CHECKPOINT).meta["grouping"]["name"]
    r = doc["trial_results"][0]
    assert r["outcome"] == "reached" and r["success"] and not r["events"]
    assert r["cause"] == "" and not r["failure_facts"] and not (tmp_path / "failures").exists()
    track = np.asarray(r["trajectory"])
    assert list(track[0, 1:3]) == pytest.approx(list(_world_start("walkway", 1)), abs=1e-3)
    assert r["straight_distance_m"] - 0.35 <= r["path_length_m"] <= 1.5 * r["straight_distance_m"] + 1.0
    assert r["sim_time_s"] >= r["path_length_m"] / 0.65  # never above the cruise speed
    assert 0.9 <= r["selection"] <= 1.0  # the first metres of the walkway are concrete
    assert 0.0 <= r["roughness"] < 0.2
    assert r["frames"] == 0  # ground truth is not scored for false positives
    assert (tmp_path / "nav_walkway.png").is_file()
    assert "Trajectory roughness" in capsys.readouterr().out


def test_camera_size_sets_the_frames_and_the_segmenter_input_alike():
    from ganav_core.bench.nav import build_run_inputs
    from ganav_core.cli import build_parser

    def inputs(*argv):
        args = build_parser().parse_args(["bench", "nav", "--planners", "ganav", *argv])
        _, specs, config, _, _ = build_run_inputs(args)
        return specs["ganav"].input_size, (config.camera_width, config.camera_height)

    # The bench renders what the segmenter reads, so no frame is resized (the node's 2-core size by default).
    assert inputs() == ((240, 320), (320, 240))
    assert inputs("--camera-size", "640", "480") == ((480, 640), (640, 480))


def test_default_planners_are_the_papers_four_with_the_shipped_segformer(monkeypatch):
    from ganav_core import inference
    from ganav_core.bench.nav import NO_SEGFORMER, build_run_inputs
    from ganav_core.cli import build_parser

    def run_inputs(*argv):
        planners, specs, _, missing, _ = build_run_inputs(build_parser().parse_args(["bench", "nav", *argv]))
        return planners, {p: Path(s.checkpoint).name for p, s in specs.items()}, missing

    planners, checkpoints, missing = run_inputs()
    assert sorted(planners) == ["elevation", "ganav", "segformer", "truth"] and missing is None
    assert checkpoints == {"ganav": "ganav_r16_synthetic.pt", "segformer": "segformer_b0_synthetic.pt"}
    # An install without the SegFormer weights drops that row with a note, or refuses it when asked for.
    monkeypatch.setattr(inference, "SHIPPED_SEGFORMER_CHECKPOINT", Path("/no/segformer.pt"))
    planners, _, missing = run_inputs()
    assert "segformer" not in planners and missing == NO_SEGFORMER
    with pytest.raises(GanavError, match="no trained segformer-b0 checkpoint"):
        run_inputs("--planners", "segformer")


def test_cli_rejects_bad_input_in_one_line(capsys):
    for argv, words in ((["--trials", "0"], "at least 1"), (["--scenarios", "moon"], "moon"),
                        (["--camera-size", "8", "480"], "camera_width"),
                        (["--planners", "segformer", "--segformer-checkpoint", "/no/such.pt"], "/no/such.pt"),
                        (["--truth-grouping", "rellis_6"], "render RUGD classes"),
                        (["--truth-grouping", "no_such_grouping"], "no_such_grouping")):
        assert main(["bench", "nav", *argv]) == 2
        err = capsys.readouterr().err
        assert words in err and len(err.strip().splitlines()) == 1
