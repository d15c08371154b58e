"""Recovery when progress stops, as Nav2's behaviour server and its default behaviour tree do it.

    recovery = Recovery(config.recovery, profile)
    recovery.watch(stalled, pose, now)      # every control tick: True when a recovery should start
    step = recovery.step(pgrid, pose, now)  # while recovery.active: a RecoveryStep (v, w, clear radius, detail)

A progress checker (Nav2's SimpleProgressChecker: the robot must move `progress_radius` within
`progress_time`) and a slower one (`slow_progress_radius` within `slow_progress_time`, which a robot
swinging between two plans fails) watch the robot while it tries to drive; no path, or every rollout
blocked, for `stalled_time` counts as no progress too. Then one behaviour runs, in turn (Nav2's RoundRobin):
clear the costmap except round the robot, back up (its footprint checked against the costmap behind
it), spin in place (checked the same way), wait. A behaviour that cannot run safely is skipped (not
counted) and the next one starts at once. After each one the caller replans. `max_attempts`
behaviours without the robot getting `reset_distance` nearer the goal (in a straight line) than
where the first of them began -> `exhausted`: the navigator stops and reports it, until a new goal.
Distance from that place does not count: a robot swinging between two plans covers metres and gets
nowhere. Without a goal distance (a caller that gives none) the distance moved counts instead.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ConfigError
from ..robots import RobotProfile

if TYPE_CHECKING:  # costs imports config, which imports this module
    from .costs import PlanningGrid

BEHAVIOURS = ("clear", "backup", "spin", "wait")


@dataclass(frozen=True)
class RecoveryConfig:
    """The `planner: recovery:` section of a robot file (Nav2's defaults where Nav2 has one)."""

    enabled: bool = True
    progress_radius: float = field(default=0.5, metadata={"min": 0.01, "max": 10.0})  # m (Nav2: 0.5)
    progress_time: float = field(default=10.0, metadata={"min": 0.5, "max": 600.0})  # s (Nav2: 10)
    # A second, slower check: the robot must also get slow_progress_radius from where it was within
    # slow_progress_time. A robot swinging back and forth over more than progress_radius between
    # two plans keeps Nav2's checker happy for ever; it never gets this far.
    slow_progress_radius: float = field(default=2.0, metadata={"min": 0.01, "max": 100.0})  # m
    slow_progress_time: float = field(default=30.0, metadata={"min": 0.5, "max": 6000.0})  # s
    # A third: the robot must get goal_progress_distance nearer the goal than its best so far within
    # goal_progress_time, in a straight line or along the plan (so a long detour the plan takes is
    # progress). A robot swinging over metres between two plans passes both checks above while it
    # comes no nearer the goal either way.
    goal_progress_distance: float = field(default=1.0, metadata={"min": 0.01, "max": 100.0})  # m
    goal_progress_time: float = field(default=40.0, metadata={"min": 0.5, "max": 6000.0})  # s
    # When a recovery starts, the narrowest point of the path within avoid_lookahead m ahead (where the
    # robot did not get through) is kept off by the search, a disc of avoid_radius, for the rest of the
    # goal; the newest avoid_spots are kept. avoid_spots 0 turns it off.
    avoid_radius: float = field(default=0.3, metadata={"min": 0.0, "max": 5.0})  # m
    avoid_lookahead: float = field(default=2.0, metadata={"min": 0.0, "max": 20.0})  # m
    avoid_spots: int = field(default=10, metadata={"min": 0, "max": 1000})
    # No path or every rollout blocked for this long counts as no progress at once.
    stalled_time: float = field(default=2.0, metadata={"min": 0.1, "max": 600.0})  # s
    behaviours: tuple[str, ...] = BEHAVIOURS  # run in turn, one per recovery
    clear_radius: float = field(default=3.0, metadata={"min": 0.0, "max": 100.0})  # m kept round the robot
    # m (Nav2's tree: 0.30); None: one footprint length, so that a robot nosed into a pocket gets out
    backup_distance: float | None = field(default=None, metadata={"min": 0.01, "max": 5.0})
    backup_speed: float = field(default=0.15, metadata={"min": 0.01, "max": 2.0})  # m/s (Nav2's tree: 0.15)
    spin_angle: float = field(default=1.57, metadata={"min": 0.1, "max": 6.3})  # rad (Nav2: 1.57)
    spin_speed: float = field(default=0.6, metadata={"min": 0.05, "max": 5.0})  # rad/s
    wait_time: float = field(default=5.0, metadata={"min": 0.0, "max": 600.0})  # s (Nav2's tree: 5)
    max_attempts: int = field(default=6, metadata={"min": 1, "max": 1000})  # Nav2's number_of_retries: 6
    # Attempts start again from zero once the robot is this much nearer the goal than where they began.
    reset_distance: float = field(default=2.0, metadata={"min": 0.1, "max": 100.0})  # m

    def __post_init__(self) -> None:
        unknown = [b for b in self.behaviours if b not in BEHAVIOURS]
        if unknown or not self.behaviours:
            raise ConfigError(f"recovery.behaviours: {unknown or 'none given'}; use some of {', '.join(BEHAVIOURS)}")


@dataclass(frozen=True)
class RecoveryStep:
    v: float
    w: float
    detail: str
    clear_radius: float = 0.0  # > 0: clear the costmap beyond this many metres from the robot, now
    done: bool = False  # the behaviour finished (or could not run): replan


class ProgressChecker:
    """Nav2's SimpleProgressChecker: progress is moving `radius` from the last anchor within `time`."""

    def __init__(self, radius: float, time: float) -> None:
        self.radius, self.time = float(radius), float(time)
        self.anchor: tuple[float, float, float] | None = None  # x, y, t

    def reset(self) -> None:
        self.anchor = None

    def check(self, x: float, y: float, now: float) -> bool:
        """False once the robot has spent `time` without moving `radius` from the anchor."""
        if self.anchor is None or math.hypot(x - self.anchor[0], y - self.anchor[1]) >= self.radius:
            self.anchor = (x, y, now)
            return True
        return now - self.anchor[2] < self.time


class GoalProgressChecker:
    """Progress is getting `distance` nearer the goal than the best so far within `time`."""

    def __init__(self, distance: float, time: float) -> None:
        self.distance, self.time = float(distance), float(time)
        self.best: tuple[float, float] | None = None  # distance to the goal, t

    def reset(self) -> None:
        self.best = None

    def check(self, goal_distance: float | None, now: float) -> bool:
        """False once the robot has spent `time` without beating its best distance by `distance`."""
        if goal_distance is None or not math.isfinite(goal_distance):
            return True
        if self.best is None or goal_distance <= self.best[0] - self.distance:
            self.best = (float(goal_distance), now)
            return True
        return now - self.best[1] < self.time


class Recovery:
    """Watches progress and runs the recovery behaviours; holds no ROS and no costmap of its own."""

    def __init__(self, config: RecoveryConfig, profile: RobotProfile) -> None:
        self.config = config
        self.w_max = min(config.spin_speed, profile.max_angular_velocity)
        self.v_back = min(config.backup_speed, profile.max_linear_velocity)
        self.backup_distance = (2.0 * profile.footprint_half_x if config.backup_distance is None
                                else config.backup_distance)
        self.progress = ProgressChecker(config.progress_radius, config.progress_time)
        self.slow_progress = ProgressChecker(config.slow_progress_radius, config.slow_progress_time)
        self.goal_progress = GoalProgressChecker(config.goal_progress_distance, config.goal_progress_time)
        self.route_progress = GoalProgressChecker(config.goal_progress_distance, config.goal_progress_time)
        self.attempts = 0
        self.total = 0  # behaviours started since the goal was set
        self.exhausted = False
        self.history: list[str] = []  # behaviours run (or skipped) since the attempts last reset, in order
        self.log: list[str] = []  # every behaviour run (or skipped) since the goal was set, in order
        self._stalled_since: float | None = None
        # x, y and the straight-line goal distance (None: not given) where the first attempt began
        self._episode_start: tuple[float, float, float | None] | None = None
        self._behaviour: str | None = None
        self._turn = 0  # round-robin position: behaviours chosen, run or skipped
        self._start: tuple[float, float, float, float] | None = None  # x, y, yaw, t of the running behaviour
        self._spin_direction: float | None = None  # chosen when a spin starts

    @property
    def active(self) -> bool:
        return self._behaviour is not None

    def reset(self) -> None:
        """A new goal: everything starts again."""
        self._reset_checkers()
        self.attempts, self.total, self.exhausted, self.history, self.log, self._turn = 0, 0, False, [], [], 0
        self._stalled_since = self._episode_start = self._behaviour = self._start = None

    def pause(self) -> None:
        """Inputs stale or missing: the robot is stopped on purpose, so that is not lack of progress."""
        self._reset_checkers()
        self._stalled_since = None

    def _reset_checkers(self) -> None:
        for checker in (self.progress, self.slow_progress, self.goal_progress, self.route_progress):
            checker.reset()

    def watch(self, stalled: bool, pose, now: float, goal_distance: float | None = None,
              route_distance: float | None = None) -> bool:
        """Called each control tick while driving (stalled: no path or every rollout blocked;
        goal_distance: metres to the goal in a straight line, route_distance: along the plan, None
        for either to skip it); True when a recovery behaviour should start now."""
        if not self.config.enabled or self.exhausted or self.active:
            return False
        x, y = float(pose[0]), float(pose[1])
        if self._got_on(x, y, goal_distance):
            self.attempts, self.history, self._episode_start, self._turn = 0, [], None, 0
        # Nearer the goal either way counts; a distance that is not known takes no part.
        nearer = [checker.check(distance, now) for checker, distance in
                  ((self.goal_progress, goal_distance), (self.route_progress, route_distance)) if distance is not None]
        progressing = (self.progress.check(x, y, now) & self.slow_progress.check(x, y, now)
                       & (any(nearer) or not nearer))
        self._stalled_since = (self._stalled_since if self._stalled_since is not None else now) if stalled else None
        long_stalled = self._stalled_since is not None and now - self._stalled_since >= self.config.stalled_time
        if progressing and not long_stalled:
            return False
        if self.attempts >= self.config.max_attempts:
            self.exhausted = True
            return False
        self._begin(pose, now, goal_distance)
        return True

    def _got_on(self, x: float, y: float, goal_distance: float | None) -> bool:
        """The robot got `reset_distance` nearer the goal than where this run of attempts began (or,
        without goal distances, that far from it)."""
        if self._episode_start is None:
            return False
        x0, y0, goal0 = self._episode_start
        if goal0 is not None and goal_distance is not None and math.isfinite(goal_distance):
            return goal_distance <= goal0 - self.config.reset_distance
        return math.hypot(x - x0, y - y0) >= self.config.reset_distance

    def _begin(self, pose, now: float, goal_distance: float | None = None) -> None:
        behaviours = self.config.behaviours
        self._behaviour = behaviours[self._turn % len(behaviours)]
        self._turn += 1
        self.attempts += 1
        self.total += 1
        if self._episode_start is None:
            known = goal_distance is not None and math.isfinite(goal_distance)
            self._episode_start = (float(pose[0]), float(pose[1]), float(goal_distance) if known else None)
        self._start = (float(pose[0]), float(pose[1]), float(pose[2]), float(now))
        self._spin_direction = None

    def _note(self, what: str) -> None:
        self.history.append(what)
        self.log.append(what)

    def _finish(self, what: str) -> None:
        self._note(what)
        self._behaviour = self._start = None
        self._reset_checkers()
        self._stalled_since = None

    def step(self, pgrid: PlanningGrid | None, pose, now: float, toward: float = 0.0) -> RecoveryStep:
        """The running behaviour's command; `toward` is the heading error to the path or goal (the
        spin turns that way first). A behaviour that cannot start safely is skipped for the next."""
        for _ in range(len(self.config.behaviours)):
            step = self._step(pgrid, pose, now, toward)
            if step is not None:
                return step
            # Skipped: it does not count; the next one in turn starts now.
            self.attempts -= 1
            self.total -= 1
            self._begin(pose, now)  # the run of attempts already began: its start stays
        self._finish("none could run")
        return RecoveryStep(0.0, 0.0, "recovery: no behaviour can run safely here", done=True)

    def _step(self, pgrid: PlanningGrid | None, pose, now: float, toward: float) -> RecoveryStep | None:
        behaviour = self._behaviour
        n = f"recovery {self.attempts}/{self.config.max_attempts}"
        x, y, yaw = (float(p) for p in pose)
        x0, y0, yaw0, t0 = self._start
        cfg = self.config
        if behaviour == "clear":
            self._finish("clear")
            return RecoveryStep(0.0, 0.0, f"{n}: clearing the costmap beyond {cfg.clear_radius:g} m",
                                clear_radius=max(cfg.clear_radius, 1e-3), done=True)
        if behaviour == "wait":
            if now - t0 >= cfg.wait_time:
                self._finish("wait")
                return RecoveryStep(0.0, 0.0, f"{n}: waited {cfg.wait_time:g} s", done=True)
            return RecoveryStep(0.0, 0.0, f"{n}: waiting {now - t0:.1f}/{cfg.wait_time:g} s")
        if behaviour == "backup":
            distance = self.backup_distance
            travelled = math.hypot(x - x0, y - y0)
            left = distance - travelled
            allowance = 2.0 * distance / self.v_back + 2.0
            if left <= 0.0 or now - t0 > allowance:
                self._finish("backup")
                return RecoveryStep(0.0, 0.0, f"{n}: backed up {travelled:.2f} m", done=True)
            if not self.backup_clear(pgrid, (x, y, yaw), left):
                if travelled < 1e-3:
                    self._note("backup (blocked)")
                    return None
                self._finish("backup")
                return RecoveryStep(0.0, 0.0, f"{n}: backed up {travelled:.2f} m, the rest is not clear", done=True)
            return RecoveryStep(-self.v_back, 0.0, f"{n}: backing up {travelled:.2f}/{distance:.2f} m")
        # spin
        turned = abs(math.remainder(yaw - yaw0, 2.0 * math.pi))
        if self._spin_direction is None:
            first = 1.0 if toward >= 0 else -1.0
            clear = [d for d in (first, -first) if self.spin_clear(pgrid, (x, y, yaw), d * cfg.spin_angle)]
            if not clear:
                self._note("spin (blocked)")
                return None
            self._spin_direction = clear[0]
        allowance = 2.0 * cfg.spin_angle / self.w_max + 2.0
        if turned >= cfg.spin_angle - 0.05 or now - t0 > allowance:
            self._finish("spin")
            return RecoveryStep(0.0, 0.0, f"{n}: spun {math.degrees(turned):.0f} degrees", done=True)
        left = self._spin_direction * (cfg.spin_angle - turned)
        if not self.spin_clear(pgrid, (x, y, yaw), left):
            self._finish("spin")
            return RecoveryStep(0.0, 0.0, f"{n}: spin stopped after {math.degrees(turned):.0f} degrees, the "
                                          "footprint would meet a lethal cell", done=True)
        return RecoveryStep(0.0, self._spin_direction * self.w_max,
                            f"{n}: spinning {math.degrees(turned):.0f}/{math.degrees(cfg.spin_angle):.0f} degrees")

    # Checked with the footprint as it is, without the padding: a recovery behaviour is how a robot
    # gets out of a spot tighter than its margin, which the padding exists to keep it out of.
    # Lethal cells it already overlaps are left out, as in the controller (PlanningGrid.checks_at).
    def backup_clear(self, pgrid: PlanningGrid | None, pose, distance: float) -> bool:
        if pgrid is None:
            return False
        check, lethal = pgrid.unpadded().checks_at(pose)
        if lethal is not None:  # cells already under the footprint: never back towards them
            rows, cols = np.nonzero(check.lethal & ~lethal)
            cx, cy = check.grid.cell_to_world(rows, cols)
            x, y, yaw = pose
            if np.any((cx - x) * math.cos(yaw) + (cy - y) * math.sin(yaw) < 0.0):
                return False
        return not check.reverse_collides(pose, distance, lethal)

    def spin_clear(self, pgrid: PlanningGrid | None, pose, angle: float) -> bool:
        if pgrid is None:
            return False
        check, lethal = pgrid.unpadded().checks_at(pose)
        return not check.spin_collides(pose, angle, lethal)
