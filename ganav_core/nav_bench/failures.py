"""Why a trial failed: one cause from facts measured during the trial (nav_bench/loop.py gathers them).

    cause = classify(facts)          # FailureFacts -> Cause(key, text)
    cause.key                        # e.g. "collision: obstacle never in the costmap" (what the table counts)
    cause.text                       # the one-line explanation with the measured figures

The costmap facts refer to the grids the planner was handed (the fused layer at the costmap rate), with
lethal as the planner reads it (cost >= lethal_cost, unknown priced at unknown_cost) and "blocked" as
lethal or within the inflation radius of a lethal cell.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..planner.states import NavigatorState, PlanStatus
from .config import TrialOutcome

# Stuck: thresholds on the last stuck_time seconds of commands and plans.
WEDGED_SECTORS = 7  # of 8 directions with a lethal cell within reach: clutter all round
OSCILLATION_TURN_FLIPS = 6  # sign changes of the commanded turn rate (|w| above TURN_DEADBAND both sides)
OSCILLATION_PLAN_FLIPS = 3  # replans whose heading turned by more than 90 degrees from the previous plan's
TURN_DEADBAND = 0.3  # rad/s
PUSHING_RATIO = 4.0  # commanded distance at least this many times the distance moved...
PUSHING_MIN_M = 1.0  # ...and at least this far
BLOCKED_SHARE = 0.5  # share of the controller's commands that were BLOCKED


@dataclass(frozen=True)
class Cause:
    key: str  # the cause's class, counted per planner and scenario
    text: str  # one line with the facts behind it


@dataclass(frozen=True)
class FailureFacts:
    """What the loop measured when a trial failed; the fields of other outcomes keep their defaults."""

    outcome: str
    goal_distance_m: float = math.nan  # true pose to the goal at the end
    planner_state: str = ""  # the navigator's last state and its detail
    planner_detail: str = ""
    plan_status: str = ""  # the last plan's status ("" when no plan was made)
    odom_drift_m: float = 0.0  # largest odometry-to-true distance (0: odom is the world frame)
    # collision
    obstacle: str = ""  # "kind index", the simulator's event detail
    obstacle_height_m: float = math.nan
    ground_clearance_m: float = math.nan
    step_limit_m: float = math.nan  # the costmap's step_critical_m: steps this high are lethal
    obstacle_limit_m: float = math.nan  # its obstacle height limit: narrow obstacles this tall are lethal
    obstacle_ever_lethal: bool = False  # some cell of the part of its footprint that was hit lethal in some costmap
    obstacle_lethal_at_end: bool = False  # ... in the last costmap the planner got
    obstacle_in_window: bool = False  # its footprint inside that costmap's window
    obstacle_age_s: float = math.nan  # seconds since the LiDAR last saw its cells (inf: never)
    contact_cells: int = -1  # its cells under the footprint at the collision (-1: not measured)
    contact_lethal_cells: int = 0  # ... lethal in the last costmap the planner got
    contact_lethal_gap_m: float = math.nan  # from those cells to the nearest lethal cell
    decay_time_s: float = math.nan
    # water
    wet_points: int = 0  # footprint sample points (of 9) on water
    water_ever_lethal: bool = False
    water_lethal_at_end: bool = False
    # no path and stopped short
    robot_lethal: bool = False
    robot_blocked: bool = False
    goal_in_window: bool = False
    goal_lethal: bool = False
    goal_blocked: bool = False
    goal_lethal_layers: str = ""  # the costmap layers lethal at the goal cell ("elevation", "semantic")
    goal_step_m: float = math.nan  # the elevation layer's step and slope at the goal cell
    goal_slope_deg: float = math.nan
    goal_obstacle_m: float = math.nan  # true distance from the goal to the nearest obstacle's edge
    open_without_inflation: bool = False  # robot reaches the goal (or the window edge) through non-lethal cells
    inflation_radius_m: float = math.nan
    goal_tolerance_m: float = math.nan
    no_path_limit_s: float = math.nan
    # stuck and timeout: the last `window_s` seconds
    window_s: float = math.nan
    moved_m: float = math.nan  # displacement over the window
    commanded_m: float = math.nan  # sum of |v| dt commanded over the window
    turn_flips: int = 0
    plan_flips: int = 0
    state_share: dict = field(default_factory=dict)  # navigator state -> share of the window's commands
    lethal_sectors: int = 0  # of 8 directions round the robot with a lethal cell within reach_m
    reach_m: float = math.nan
    time_limit_s: float = math.nan
    recoveries: str = ""  # the recovery behaviours run since the robot last made progress, in order


def _obstacle(f: FailureFacts) -> str:
    return (f"{f.obstacle or 'an obstacle'} ({f.obstacle_height_m:.2f} m high; ground clearance "
            f"{f.ground_clearance_m:.3f} m, lethal from {_obstacle_limit(f):.3f} m)")


def _obstacle_limit(f: FailureFacts) -> float:
    """The obstacle height limit (results written before it existed: the step limit)."""
    return f.step_limit_m if math.isnan(f.obstacle_limit_m) else f.obstacle_limit_m


def _dominant(f: FailureFacts) -> str:
    if not f.state_share:
        return f.planner_state or "unknown"
    return max(f.state_share.items(), key=lambda kv: (kv[1], kv[0]))[0]


def _shares(f: FailureFacts) -> str:
    items = sorted(f.state_share.items(), key=lambda kv: (-kv[1], kv[0]))
    return ", ".join(f"{k} {100 * v:.0f} %" for k, v in items) or "no commands"


def _planner(f: FailureFacts) -> str:
    return f"planner {f.planner_state}" + (f" ({f.planner_detail})" if f.planner_detail else "")


def _why_stuck(f: FailureFacts, head: str) -> tuple[str, str]:
    """(kind, text) of a robot that stopped making progress, from the last window's commands and plans."""
    blocked = f.state_share.get(NavigatorState.BLOCKED.value, 0.0)
    if f.lethal_sectors >= WEDGED_SECTORS:
        return "wedged in clutter", (f"{head}; wedged in clutter: lethal cells within {f.reach_m:.2f} m in "
                                     f"{f.lethal_sectors} of 8 directions")
    if f.turn_flips >= OSCILLATION_TURN_FLIPS or f.plan_flips >= OSCILLATION_PLAN_FLIPS:
        return "oscillation", (f"{head}; oscillating: the turn command changed sign {f.turn_flips} times, the plan's "
                               f"heading reversed {f.plan_flips} times")
    if f.commanded_m >= PUSHING_MIN_M and f.commanded_m >= PUSHING_RATIO * f.moved_m:
        return "pushing against something", f"{head}; pushing: {f.commanded_m:.1f} m commanded, {f.moved_m:.2f} m moved"
    if blocked >= BLOCKED_SHARE:
        return "controller blocked", (f"{head}; every rollout unsafe in {100 * blocked:.0f} % of the commands "
                                      f"(lethal cells within {f.reach_m:.2f} m in {f.lethal_sectors} of 8 directions)")
    return _dominant(f), f"{head}; {_shares(f)}"


def classify(f: FailureFacts) -> Cause:
    """The cause of a failed trial from its facts (a reached trial has none: key and text "")."""
    outcome = f.outcome
    if outcome == TrialOutcome.COLLISION:
        what = _obstacle(f)
        if not f.obstacle_ever_lethal:
            return Cause("collision: obstacle never in the costmap",
                         f"collision with {what}: never lethal in any costmap the planner got")
        if not f.obstacle_lethal_at_end:
            if not f.obstacle_in_window:
                why = "it left the costmap window"
            elif not math.isfinite(f.obstacle_age_s) or f.obstacle_age_s > f.decay_time_s:
                why = f"decayed: not seen by the LiDAR for over {f.decay_time_s:g} s"
            else:
                why = f"re-observed as passable (LiDAR saw it {f.obstacle_age_s:.1f} s before)"
            return Cause("collision: obstacle seen but forgotten",
                         f"collision with {what}: lethal in an earlier costmap, not at the collision ({why})")
        if f.contact_cells > 0 and f.contact_lethal_cells == 0:
            return Cause("collision: obstacle mapped short of where it was hit",
                         f"collision with {what}: lethal in the costmap at the time, but none of its "
                         f"{f.contact_cells} cells under the footprint (the nearest lethal cell "
                         f"{f.contact_lethal_gap_m:.2f} m from them): the costmap did not reach as far as the obstacle")
        return Cause("collision: obstacle in the costmap at the time",
                     f"collision with {what}: lethal in the costmap at the time; the controller drove into a "
                     "known lethal cell")
    if outcome == TrialOutcome.WATER:
        wet = f"drove into water ({f.wet_points} of 9 footprint points wet)"
        if not f.water_ever_lethal:
            return Cause("water: never forbidden in the costmap",
                         f"{wet}: those cells were never lethal in any costmap the planner got "
                         "(the water was not segmented)")
        if not f.water_lethal_at_end:
            return Cause("water: forbidden earlier, not at the time",
                         f"{wet}: those cells were lethal in an earlier costmap, not when the robot drove in")
        return Cause("water: forbidden in the costmap at the time",
                     f"{wet}: those cells were lethal in the costmap at the time; the robot crossed a known "
                     "forbidden cell")
    if outcome == TrialOutcome.NO_PATH:
        head = f"no path for {f.no_path_limit_s:g} s, {f.goal_distance_m:.1f} m from the goal"
        detail = f" ({f.planner_detail})" if f.planner_detail else ""
        if f.plan_status == PlanStatus.START_OUTSIDE:
            return Cause("no path: robot outside the costmap", f"{head}: the robot is outside the costmap{detail}")
        if f.plan_status == PlanStatus.START_BLOCKED or f.robot_blocked:
            how = "lethal" if f.robot_lethal else f"inflated (within {f.inflation_radius_m:.2f} m of a lethal cell)"
            return Cause("no path: robot's cell blocked", f"{head}: the robot's cell is {how}{detail}")
        if f.plan_status == PlanStatus.GOAL_BLOCKED or (f.goal_in_window and f.goal_blocked):
            how = "lethal" if f.goal_lethal else f"inflated (within {f.inflation_radius_m:.2f} m of a lethal cell)"
            return Cause("no path: goal blocked", f"{head}: the goal cell is {how}{detail}")
        if f.open_without_inflation:
            return Cause("no path: inflation closed every gap",
                         f"{head}: a way through non-lethal cells exists, inflation by {f.inflation_radius_m:.2f} m "
                         f"closes every gap{detail}")
        return Cause("no path: walled off by lethal cells",
                     f"{head}: lethal cells close every way{' to the goal' if f.goal_in_window else ''}{detail}")
    if outcome == TrialOutcome.STUCK:
        head = f"stuck: moved {f.moved_m:.2f} m in {f.window_s:g} s, {f.goal_distance_m:.1f} m from the goal"
        kind, text = _why_stuck(f, head)
        return Cause(f"stuck: {kind}", text)
    if outcome == TrialOutcome.RECOVERY_FAILED:
        head = (f"gave up after the recovery behaviours ({f.recoveries or 'none'}), {f.goal_distance_m:.1f} m from "
                f"the goal; moved {f.moved_m:.2f} m in the last {f.window_s:g} s")
        if f.plan_status and f.plan_status != PlanStatus.OK:
            return Cause("gave up: no path", f"{head}; no path ({f.planner_detail or f.plan_status})")
        tried = [r.strip() for r in f.recoveries.split(",") if r.strip()]
        moves = [r for r in tried if r.startswith(("backup", "spin"))]
        if moves and all(r.endswith("(blocked)") for r in moves):
            return Cause("gave up: boxed in", f"{head}; boxed in: no back-up or spin was clear of lethal cells")
        kind, text = _why_stuck(f, head)
        return Cause(f"gave up: {kind}", text)
    if outcome == TrialOutcome.TIMEOUT:
        return Cause(f"timeout: {_dominant(f)}",
                     f"timeout after {f.time_limit_s:.0f} s, {f.goal_distance_m:.1f} m from the goal, {_planner(f)}; "
                     f"last {f.window_s:g} s: moved {f.moved_m:.1f} m, {_shares(f)}")
    if outcome == TrialOutcome.STOPPED_SHORT:
        head = (f"stopped short: goal declared reached {f.goal_distance_m:.2f} m from it (tolerance "
                f"{f.goal_tolerance_m:g} m)")
        if f.goal_blocked:
            how = "lethal" if f.goal_lethal else "inflated"
            if f.goal_lethal and f.goal_lethal_layers == "elevation" and f.goal_obstacle_m > 1.0:
                return Cause("stopped short: ground at the goal read as a step",
                             f"{head}; the goal cell is lethal in the elevation layer only "
                             f"(step {f.goal_step_m:.3f} m, limits {_obstacle_limit(f):g} m above the ground, "
                             f"{f.step_limit_m:g} m between cells; "
                             f"slope {f.goal_slope_deg:.0f} deg), no obstacle within {f.goal_obstacle_m:.1f} m: "
                             f"bare ground reads as a step there, {_planner(f)}")
            layers = f" ({f.goal_lethal_layers})" if f.goal_lethal and f.goal_lethal_layers else ""
            return Cause("stopped short: goal blocked", f"{head}; the goal cell is {how}{layers}, {_planner(f)}")
        return Cause("stopped short: goal free", f"{head}; the goal cell is free, {_planner(f)}")
    return Cause("", "")


def cause_counts(results) -> list[tuple[str, str, str, int]]:
    """(scenario, planner, cause key, trials) for every failed trial's cause, in first-seen order."""
    counts: dict[tuple[str, str, str], int] = {}
    for r in results:
        if r.success or not r.cause_key:
            continue
        k = (r.scenario, r.planner, r.cause_key)
        counts[k] = counts.get(k, 0) + 1
    return [(*k, n) for k, n in counts.items()]
