"""Failure causes of navigation trials: the classifier on hand-built facts, and one short real failure."""
import json

from ganav_core.nav_bench import TrialConfig, run_trial
from ganav_core.nav_bench.failures import Cause, FailureFacts, cause_counts, classify
from ganav_core.nav_bench.report import format_failure_causes_markdown, write_failure_pngs, write_json
from ganav_core.nav_bench.runner import BenchmarkRun

ROCK = dict(obstacle="rock 12", obstacle_height_m=0.07, ground_clearance_m=0.065, step_limit_m=0.08,
            obstacle_limit_m=0.065, decay_time_s=10.0)
ROCK_TEXT = "rock 12 (0.07 m high; ground clearance 0.065 m, lethal from 0.065 m)"


def test_collision_causes():
    never = FailureFacts("collision", **ROCK)
    assert classify(never) == Cause("collision: obstacle never in the costmap",
                                    f"collision with {ROCK_TEXT}: never lethal in any costmap the planner got")
    seen = dict(ROCK, obstacle_ever_lethal=True)
    forgotten = "collision: obstacle seen but forgotten"
    earlier = f"collision with {ROCK_TEXT}: lethal in an earlier costmap, not at the collision"
    assert classify(FailureFacts("collision", **seen)) == Cause(forgotten, f"{earlier} (it left the costmap window)")
    assert classify(FailureFacts("collision", **seen, obstacle_in_window=True, obstacle_age_s=12.0)) == Cause(
        forgotten, f"{earlier} (decayed: not seen by the LiDAR for over 10 s)")
    assert classify(FailureFacts("collision", **seen, obstacle_in_window=True, obstacle_age_s=0.3)) == Cause(
        forgotten, f"{earlier} (re-observed as passable (LiDAR saw it 0.3 s before))")
    known = FailureFacts("collision", **seen, obstacle_in_window=True, obstacle_lethal_at_end=True)
    assert classify(known) == Cause("collision: obstacle in the costmap at the time",
                                    f"collision with {ROCK_TEXT}: lethal in the costmap at the time; the controller "
                                    "drove into a known lethal cell")
    hit_in_lethal = FailureFacts("collision", **seen, obstacle_in_window=True, obstacle_lethal_at_end=True,
                                 contact_cells=6, contact_lethal_cells=2, contact_lethal_gap_m=0.0)
    assert classify(hit_in_lethal).key == "collision: obstacle in the costmap at the time"
    # Mapped, but its part under the footprint was not lethal: the map fell short of the obstacle.
    short = FailureFacts("collision", **seen, obstacle_in_window=True, obstacle_lethal_at_end=True,
                         contact_cells=5, contact_lethal_cells=0, contact_lethal_gap_m=0.283)
    assert classify(short) == Cause(
        "collision: obstacle mapped short of where it was hit",
        f"collision with {ROCK_TEXT}: lethal in the costmap at the time, but none of its 5 cells under the "
        "footprint (the nearest lethal cell 0.28 m from them): the costmap did not reach as far as the obstacle")


def test_water_causes():
    wet = "drove into water (3 of 9 footprint points wet)"
    assert classify(FailureFacts("water", wet_points=3)) == Cause(
        "water: never forbidden in the costmap",
        f"{wet}: those cells were never lethal in any costmap the planner got (the water was not segmented)")
    assert classify(FailureFacts("water", wet_points=3, water_ever_lethal=True)) == Cause(
        "water: forbidden earlier, not at the time",
        f"{wet}: those cells were lethal in an earlier costmap, not when the robot drove in")
    assert classify(FailureFacts("water", wet_points=3, water_ever_lethal=True, water_lethal_at_end=True)) == Cause(
        "water: forbidden in the costmap at the time",
        f"{wet}: those cells were lethal in the costmap at the time; the robot crossed a known forbidden cell")


def test_no_path_causes():
    base = dict(no_path_limit_s=10.0, goal_distance_m=12.34, inflation_radius_m=0.383, plan_status="no_path")
    head = "no path for 10 s, 12.3 m from the goal"
    assert classify(FailureFacts("no_path", **dict(base, plan_status="start_outside"))) == Cause(
        "no path: robot outside the costmap", f"{head}: the robot is outside the costmap")
    assert classify(FailureFacts("no_path", **base, robot_blocked=True, planner_detail="x")) == Cause(
        "no path: robot's cell blocked", f"{head}: the robot's cell is inflated (within 0.38 m of a lethal cell) (x)")
    assert classify(FailureFacts("no_path", **base, robot_blocked=True, robot_lethal=True)).text == (
        f"{head}: the robot's cell is lethal")
    assert classify(FailureFacts("no_path", **base, goal_in_window=True, goal_blocked=True, goal_lethal=True)) == Cause(
        "no path: goal blocked", f"{head}: the goal cell is lethal")
    assert classify(FailureFacts("no_path", **base, goal_in_window=True, open_without_inflation=True)) == Cause(
        "no path: inflation closed every gap",
        f"{head}: a way through non-lethal cells exists, inflation by 0.38 m closes every gap")
    assert classify(FailureFacts("no_path", **base, goal_in_window=True)) == Cause(
        "no path: walled off by lethal cells", f"{head}: lethal cells close every way to the goal")


def test_stuck_causes():
    base = dict(window_s=30.0, moved_m=0.31, goal_distance_m=20.0, reach_m=0.63, commanded_m=0.5,
                state_share={"driving": 0.25, "blocked": 0.75})
    head = "stuck: moved 0.31 m in 30 s, 20.0 m from the goal"
    assert classify(FailureFacts("stuck", **base, lethal_sectors=8, turn_flips=20)) == Cause(
        "stuck: wedged in clutter", f"{head}; wedged in clutter: lethal cells within 0.63 m in 8 of 8 directions")
    assert classify(FailureFacts("stuck", **base, lethal_sectors=3, turn_flips=7, plan_flips=1)) == Cause(
        "stuck: oscillation",
        f"{head}; oscillating: the turn command changed sign 7 times, the plan's heading reversed 1 times")
    assert classify(FailureFacts("stuck", **dict(base, commanded_m=5.0), plan_flips=3)).key == "stuck: oscillation"
    assert classify(FailureFacts("stuck", **dict(base, commanded_m=5.0))) == Cause(
        "stuck: pushing against something", f"{head}; pushing: 5.0 m commanded, 0.31 m moved")
    assert classify(FailureFacts("stuck", **base, lethal_sectors=5)) == Cause(
        "stuck: controller blocked",
        f"{head}; every rollout unsafe in 75 % of the commands (lethal cells within 0.63 m in 5 of 8 directions)")
    rotating = dict(base, state_share={"rotating": 0.6, "driving": 0.4})
    assert classify(FailureFacts("stuck", **rotating)) == Cause("stuck: rotating",
                                                               f"{head}; rotating 60 %, driving 40 %")


def test_gave_up_causes():
    base = dict(window_s=90.0, moved_m=2.7, goal_distance_m=34.9, reach_m=0.62, commanded_m=3.0,
                state_share={"driving": 0.83, "recovering": 0.17})
    boxed = FailureFacts("recovery_failed", **base, plan_status="ok",
                         recoveries="clear, backup (blocked), spin (blocked), wait, clear, backup (blocked)")
    cause = classify(boxed)
    assert cause.key == "gave up: boxed in"
    assert cause.text.startswith("gave up after the recovery behaviours (clear, backup (blocked), spin (blocked), "
                                 "wait, clear, backup (blocked)), 34.9 m from the goal; moved 2.70 m in the last 90 s")
    one_clear = FailureFacts("recovery_failed", **base, plan_status="ok", turn_flips=9,
                             recoveries="clear, backup, spin (blocked), wait")
    assert classify(one_clear).key == "gave up: oscillation"  # a back-up ran: not boxed in; the stuck analysis
    lost = FailureFacts("recovery_failed", **base, plan_status="no_path", planner_detail="the goal is walled off",
                        recoveries="clear, wait")
    assert classify(lost) == Cause("gave up: no path", classify(lost).text)
    assert classify(lost).text.endswith("; no path (the goal is walled off)")


def test_timeout_and_stopped_short_causes():
    timeout = FailureFacts("timeout", time_limit_s=275.4, goal_distance_m=8.26, planner_state="driving",
                           planner_detail="12/189 rollouts safe", window_s=30.0, moved_m=3.04,
                           state_share={"driving": 0.9, "rotating": 0.1})
    assert classify(timeout) == Cause(
        "timeout: driving", "timeout after 275 s, 8.3 m from the goal, planner driving (12/189 rollouts safe); "
                            "last 30 s: moved 3.0 m, driving 90 %, rotating 10 %")
    short = dict(goal_distance_m=1.234, goal_tolerance_m=0.3, planner_state="goal_reached",
                 planner_detail="at the nearest free cell to the blocked goal")
    head = "stopped short: goal declared reached 1.23 m from it (tolerance 0.3 m)"
    assert classify(FailureFacts("stopped_short", **short, goal_blocked=True)) == Cause(
        "stopped short: goal blocked",
        f"{head}; the goal cell is inflated, planner goal_reached (at the nearest free cell to the blocked goal)")
    assert classify(FailureFacts("stopped_short", **short)).key == "stopped short: goal free"
    # Lethal in the elevation layer alone with no obstacle near: bare ground read as a step.
    ground = dict(short, goal_blocked=True, goal_lethal=True, goal_lethal_layers="elevation", goal_step_m=0.0912,
                  step_limit_m=0.08, obstacle_limit_m=0.065, goal_slope_deg=13.6, goal_obstacle_m=3.18)
    assert classify(FailureFacts("stopped_short", **ground)) == Cause(
        "stopped short: ground at the goal read as a step",
        f"{head}; the goal cell is lethal in the elevation layer only (step 0.091 m, limits 0.065 m above the ground, "
        "0.08 m between cells; slope 14 deg), "
        "no obstacle within 3.2 m: bare ground reads as a step there, planner goal_reached (at the nearest free "
        "cell to the blocked goal)")
    # A rock at the goal, or the segmentation calling it forbidden, is a goal blocked as it should be.
    assert classify(FailureFacts("stopped_short", **dict(ground, goal_obstacle_m=0.2))).key == \
        "stopped short: goal blocked"
    semantic = classify(FailureFacts("stopped_short", **dict(ground, goal_lethal_layers="semantic")))
    assert semantic.key == "stopped short: goal blocked" and "the goal cell is lethal (semantic)" in semantic.text
    assert classify(FailureFacts("reached")) == Cause("", "")


def test_a_forced_stuck_trial_gets_its_cause_picture_and_table(tmp_path):
    # Stuck after 2 s unless 10 m were covered: a failure known in advance, a few seconds long.
    config = TrialConfig(stuck_time=2.0, stuck_distance=10.0)
    r = run_trial("walkway", 1, "jackal", "elevation", config=config)
    assert r.outcome == "stuck" and not r.success
    facts = r.failure_facts
    assert facts["outcome"] == "stuck" and facts["window_s"] == 2.0 and 0.0 < facts["moved_m"] < 10.0
    assert facts["odom_drift_m"] == 0.0  # the costmap's odom frame is the world frame
    assert r.cause == classify(FailureFacts(**facts)).text and r.cause.startswith("stuck: moved ")
    assert r.cause_key.startswith("stuck: ")
    run = BenchmarkRun(["walkway"], 1, "jackal", ["elevation"], 1, config, results=[r])
    (path,) = write_failure_pngs(tmp_path, run)
    assert path == tmp_path / "failures" / "walkway_seed1_elevation.png" and path.stat().st_size > 10_000
    assert cause_counts(run.results) == [("walkway", "elevation", r.cause_key, 1)]
    md = format_failure_causes_markdown(run).splitlines()
    assert md[0] == "### Failure causes" and md[-1] == f"| walkway | elevation only (TERP-like) | {r.cause_key} | 1 |"
    write_json(tmp_path / "nav.json", run, {"cells": {}, "overall": {}, "targets": {}})
    doc = json.loads((tmp_path / "nav.json").read_text())
    record = doc["trial_results"][0]
    assert record["cause"] == r.cause and record["failure_facts"]["outcome"] == "stuck"
    assert "failure_snapshot" not in record
    assert doc["failure_causes"] == [{"scenario": "walkway", "planner": "elevation", "cause": r.cause_key, "trials": 1}]


def test_a_reached_trial_has_no_cause():
    from ganav_core.nav_bench import TrialResult

    r = TrialResult("walkway", 1, "jackal", "truth", outcome="reached", success=True)
    assert r.to_dict()["cause"] == "" and cause_counts([r]) == []
