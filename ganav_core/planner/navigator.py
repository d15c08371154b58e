"""The planner's decisions, without ROS: inputs with their arrival times in, a velocity command out.

    nav = Navigator(load_robot("jackal"), load_planner_config("jackal"), input_timeout=0.5)
    nav.set_costmap(grid, now); nav.set_odometry(x, y, yaw, v, w, now); nav.set_goal(gx, gy, now)
    plan = nav.replan(now)          # None while it cannot plan (no goal, stale inputs, goal reached)
    cmd = nav.control(now)          # NavCommand(v, w, state, detail): zero unless `state` is moving
    nav.cancel_goal()               # drop the goal: idle until a new one

Zero velocity whenever the costmap or the odometry is older than the timeout (or missing), when no
path exists, and once the goal is reached (until a new goal arrives). When progress stops (or no
path exists for a while) the recovery behaviours run (recovery.py): a command with `clear_radius`
> 0 asks the caller to clear the costmap beyond that radius from the robot; when they are spent
the state is RECOVERY_FAILED (zero velocity until a new goal). Where a recovery started, the plan's
narrowest point just ahead is kept off by later searches for the same goal (`avoid`). Without a goal (none yet,
reached, cancelled) the navigator is idle: `IdleCommands` then lets a few zero commands out and
nothing more, so a teleop or twist_mux input can drive the robot. Times are seconds on whatever
clock the caller uses (the node uses the ROS clock, so simulated time works).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..geometry import path_length
from ..grid import CostGrid
from ..robots import RobotProfile
from .config import PlannerConfig
from .costs import PlanningGrid, prepare_grid
from .dwa import DwaController
from .recovery import Recovery
from .search import Plan, narrowest_point, plan_path
from .smoothing import blocked_at, resample
from .states import ControllerStatus, NavigatorState

MOVING = (NavigatorState.DRIVING, NavigatorState.ROTATING, NavigatorState.RECOVERING)
# States in which the robot tries to reach its goal: where the progress checker watches it.
TRYING = (NavigatorState.DRIVING, NavigatorState.ROTATING, NavigatorState.BLOCKED, NavigatorState.NO_PATH)
# No goal to drive to: the robot is left to other command sources.
IDLE = (NavigatorState.WAITING, NavigatorState.GOAL_REACHED, NavigatorState.CANCELLED)

# A goal within this distance of the current one is the same goal re-sent (bags repeat it at 1 Hz).
SAME_GOAL = 1e-3


@dataclass(frozen=True)
class NavCommand:
    v: float
    w: float
    state: NavigatorState
    detail: str = ""
    clear_radius: float = 0.0  # > 0: clear the costmap beyond this many metres from the robot (recovery)

    @property
    def moving(self) -> bool:
        return self.state in MOVING

    @property
    def idle(self) -> bool:
        return self.state in IDLE


class IdleCommands:
    """Which control ticks publish a command: every one while a goal is active; on going idle
    `zero_commands` zeros (the robot stops even if one is lost), then none until the next goal.

    Call `publish(idle, delivered)` once per tick. A zero sent while nobody subscribes (the base not
    up yet) is not counted: the zeros are for a listener. Starting up counts as going idle.
    """

    def __init__(self, zero_commands: int) -> None:
        if zero_commands < 1:
            raise ValueError("zero_commands must be at least 1")
        self.zero_commands = int(zero_commands)
        self.left = self.zero_commands

    def publish(self, idle: bool, delivered: bool = True) -> bool:
        if not idle:
            self.left = self.zero_commands
            return True
        if self.left <= 0:
            return False
        if delivered:
            self.left -= 1
        return True

    @property
    def silent(self) -> bool:
        """Idle with every zero sent: nothing goes out until the next goal."""
        return self.left <= 0


class Navigator:
    """Holds the newest costmap, odometry, goal and plan; `replan` and `control` are called by timers."""

    def __init__(self, profile: RobotProfile, config: PlannerConfig, input_timeout: float = 0.5) -> None:
        self.profile = profile
        self.config = config
        self.input_timeout = float(input_timeout)
        self.controller = DwaController(config.controller, profile)
        self.recovery = Recovery(config.recovery, profile)
        self.costmap: CostGrid | None = None
        self.costmap_time: float | None = None
        self._pgrid: PlanningGrid | None = None
        self.pose: tuple[float, float, float] | None = None
        self.velocity = (0.0, 0.0)
        self.odometry_time: float | None = None
        self.goal: tuple[float, float] | None = None
        self.goal_reached = False
        self.cancelled_goal: tuple[float, float] | None = None  # the last goal dropped by cancel_goal
        self.plan: Plan | None = None
        self.avoid: list[tuple[float, float]] = []  # spots the robot stalled at, kept off for this goal
        self.last_replan_s = 0.0  # seconds the last replan took (wall clock)

    # -- inputs ---------------------------------------------------------------------------------
    def set_costmap(self, grid: CostGrid, now: float) -> None:
        self.costmap, self.costmap_time, self._pgrid = grid, float(now), None

    def set_odometry(self, x: float, y: float, yaw: float, v: float, w: float, now: float) -> None:
        self.pose, self.velocity = (float(x), float(y), float(yaw)), (float(v), float(w))
        self.odometry_time = float(now)

    def set_goal(self, x: float, y: float, now: float) -> bool:
        """True for a new goal (which clears 'goal reached' and the old plan); a re-sent goal changes
        nothing, and neither does a re-send of the goal just cancelled (a bag repeating it at 1 Hz
        must not undo the cancel)."""
        previous = self.goal if self.goal is not None else self.cancelled_goal
        if previous is not None and math.hypot(x - previous[0], y - previous[1]) < SAME_GOAL:
            return False
        self.goal, self.goal_reached, self.plan = (float(x), float(y)), False, None
        self.cancelled_goal, self.avoid = None, []
        self.controller.reset()
        self.recovery.reset()
        return True

    def cancel_goal(self) -> bool:
        """Drop the goal and its plan (the robot stops, then idles); False when there was none to drop."""
        if self.goal is None:
            return False
        self.cancelled_goal, self.goal = self.goal, None
        self.goal_reached, self.plan, self.avoid = False, None, []
        self.controller.reset()
        self.recovery.reset()
        return True

    # -- state ----------------------------------------------------------------------------------
    def planning_grid(self) -> PlanningGrid | None:
        if self._pgrid is None and self.costmap is not None:
            self._pgrid = prepare_grid(self.costmap, self.config.search, self.profile)
        return self._pgrid

    def input_problem(self, now: float) -> tuple[NavigatorState, str] | None:
        """(state, detail) when the costmap or odometry is missing or older than the timeout."""
        if self.costmap_time is None:
            return NavigatorState.NO_COSTMAP, "no costmap received"
        if self.odometry_time is None:
            return NavigatorState.NO_ODOMETRY, "no odometry received"
        costmap_age, odometry_age = now - self.costmap_time, now - self.odometry_time
        if costmap_age > self.input_timeout:
            return NavigatorState.STALE_COSTMAP, f"costmap is {costmap_age:.2f} s old (timeout {self.input_timeout} s)"
        if odometry_age > self.input_timeout:
            return (NavigatorState.STALE_ODOMETRY,
                    f"odometry is {odometry_age:.2f} s old (timeout {self.input_timeout} s)")
        return None

    def path_blocked(self) -> bool:
        """Whether the newest costmap blocks the current plan ahead of the robot: a point of it
        (every half cell) from the one nearest the robot on, past the robot's own blocking radius,
        lies on a blocked cell. The robot's own cell may be blocked (it drove close to something):
        that is the controller's and the recovery's business, not a reason to replan."""
        if self.plan is None or not self.plan.ok or len(self.plan.path) < 2 or self.pose is None:
            return False
        pgrid = self.planning_grid()
        points = resample(self.plan.path, pgrid.resolution / 2)
        offsets = points - np.asarray(self.pose[:2])
        distance = np.hypot(offsets[:, 0], offsets[:, 1])
        ahead = points[int(np.argmin(distance)):]
        ahead = ahead[distance[-len(ahead):] > pgrid.radius + pgrid.resolution]
        return bool(blocked_at(pgrid, ahead).any())

    def goal_distance(self) -> float | None:
        if self.goal is None or self.pose is None:
            return None
        return math.hypot(self.goal[0] - self.pose[0], self.goal[1] - self.pose[1])

    def route_distance(self) -> float | None:
        """Metres to the goal along the plan: from the path point nearest the robot to the path's
        end, then straight on to the goal (the plan may end at the window's edge); None without one."""
        if self.goal is None or self.pose is None or self.plan is None or not self.plan.ok or len(self.plan.path) < 2:
            return None
        path = np.asarray(self.plan.path, dtype=float)
        nearest = int(np.argmin(np.hypot(path[:, 0] - self.pose[0], path[:, 1] - self.pose[1])))
        ahead = path[nearest:]
        along = path_length(ahead)
        to_start = math.hypot(ahead[0, 0] - self.pose[0], ahead[0, 1] - self.pose[1])
        return to_start + along + math.hypot(self.goal[0] - ahead[-1, 0], self.goal[1] - ahead[-1, 1])

    # -- timers ---------------------------------------------------------------------------------
    def replan(self, now: float) -> Plan | None:
        """A new plan from the robot to the goal, or None when it cannot plan now."""
        if self.goal is None or self.goal_reached or self.input_problem(now) is not None:
            return None
        start = time.perf_counter()
        pgrid = self.planning_grid()
        previous = self.plan.path if self.plan is not None and self.plan.ok else None
        turn = dict(start_yaw=self.pose[2], turn_metres_per_radian=self.controller.v_max / self.controller.w_max)
        plan = plan_path(pgrid, self.pose[:2], self.goal, self.config.search, previous, self.avoid,
                         self.config.recovery.avoid_radius, **turn)
        if not plan.ok and self.avoid:  # the spots kept off were the only way: forget them, try them again
            self.avoid = []
            plan = plan_path(pgrid, self.pose[:2], self.goal, self.config.search, previous, **turn)
        self.last_replan_s = time.perf_counter() - start
        self.plan = plan
        return plan

    def control(self, now: float) -> NavCommand:
        if self.goal is None:
            if self.cancelled_goal is not None:
                return NavCommand(0.0, 0.0, NavigatorState.CANCELLED, "goal cancelled; waiting for a new one")
            return NavCommand(0.0, 0.0, NavigatorState.WAITING, "no goal")
        problem = self.input_problem(now)
        if problem is not None:
            self.recovery.pause()
            return NavCommand(0.0, 0.0, *problem)
        if not self.goal_reached and self.goal_distance() < self.config.controller.goal_tolerance:
            self.goal_reached = True
        if self.goal_reached:
            return NavCommand(0.0, 0.0, NavigatorState.GOAL_REACHED,
                              f"within {self.config.controller.goal_tolerance} m of the goal")
        if self.recovery.exhausted:
            return self._gave_up()
        if self.recovery.active:
            return self._recover(now)
        cmd = self._drive(now)
        if cmd.state in TRYING:
            stalled = cmd.state in (NavigatorState.BLOCKED, NavigatorState.NO_PATH)
            if self.recovery.watch(stalled, self.pose, now, self.goal_distance(), self.route_distance()):
                self._remember_stall()
                return self._recover(now)
            if self.recovery.exhausted:
                return self._gave_up()
        return cmd

    def _drive(self, now: float) -> NavCommand:
        if self.plan is None:
            self.replan(now)
        if not self.plan.ok:
            return NavCommand(0.0, 0.0, NavigatorState.NO_PATH, self.plan.detail or self.plan.status)
        # A goal (or its snapped stand-in) is driven to and stopped at; a boundary target stands in
        # for a goal beyond the window (or cut off inside it) and moves on with the next replan.
        final = self.plan.final
        cmd = self.controller.command(self.planning_grid(), self.pose, self.velocity, self.plan.path,
                                      self.plan.target, goal_is_final=final)
        # At the stand-in of a blocked goal: as close as the robot gets.
        if cmd.status == ControllerStatus.GOAL_REACHED:
            self.goal_reached = True
            return NavCommand(0.0, 0.0, NavigatorState.GOAL_REACHED, "at the nearest free cell to the blocked goal")
        detail = f"{cmd.valid_samples}/{cmd.samples} rollouts safe" if cmd.samples else ""
        return NavCommand(cmd.v, cmd.w, NavigatorState(cmd.status), detail)

    def _remember_stall(self) -> None:
        """Where the robot did not get through (the plan's narrowest point just ahead) is kept off
        by later searches, for this goal: the replan after the recovery tries another way."""
        cfg = self.config.recovery
        if cfg.avoid_spots <= 0 or self.plan is None or not self.plan.ok:
            return
        spot = narrowest_point(self.planning_grid(), self.plan.path, self.pose[:2], cfg.avoid_lookahead)
        if spot is not None:
            self.avoid = (self.avoid + [spot])[-cfg.avoid_spots:]

    def _recover(self, now: float) -> NavCommand:
        toward = 0.0
        if self.plan is not None and self.plan.ok and self.plan.target is not None:
            tx, ty = self.plan.target
            toward = math.remainder(math.atan2(ty - self.pose[1], tx - self.pose[0]) - self.pose[2], 2.0 * math.pi)
        step = self.recovery.step(self.planning_grid(), self.pose, now, toward)
        if step.done:  # plan afresh from wherever the behaviour left the robot
            self.plan = None
            self.controller.reset()
        return NavCommand(step.v, step.w, NavigatorState.RECOVERING, step.detail, step.clear_radius)

    def _gave_up(self) -> NavCommand:
        r = self.recovery
        return NavCommand(0.0, 0.0, NavigatorState.RECOVERY_FAILED,
                          f"no progress after {r.attempts} recovery behaviours ({', '.join(r.history)}); "
                          "send a new goal")
