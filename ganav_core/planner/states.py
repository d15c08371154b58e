"""The planner's results and states, each spelled once.

    PlanStatus        what a search returns (`Plan.status`)
    ControllerStatus  what the velocity controller returns (`Command.status`)
    NavigatorState    what the navigator reports (`NavCommand.state`, the planner node's diagnostics)

StrEnum members are their strings: they compare equal to them and print as them, so the
diagnostics text and JSON carry the plain values. The navigator passes the controller's status
on as its own state, and reports every plan that is not OK as NO_PATH (the plan's detail says
why), so those states take their values from the statuses they come from.
"""
from __future__ import annotations

from enum import StrEnum


class PlanStatus(StrEnum):
    """A search result; only OK carries a path."""

    OK = "ok"
    NO_PATH = "no_path"  # the goal, or every boundary cell towards it, is cut off from the robot
    GOAL_BLOCKED = "goal_blocked"  # the goal is blocked and no reachable free cell is near it
    START_OUTSIDE = "start_outside"  # the robot is outside the costmap
    START_BLOCKED = "start_blocked"  # the robot is in blocked cells with no free cell near it


class ControllerStatus(StrEnum):
    """A velocity command's kind."""

    DRIVING = "driving"
    ROTATING = "rotating"  # in place, towards the path
    GOAL_REACHED = "goal_reached"
    BLOCKED = "blocked"  # every rollout runs into blocked cells: zero velocity


class NavigatorState(StrEnum):
    """The navigator's state; zero velocity in every state but DRIVING, ROTATING and RECOVERING."""

    WAITING = "waiting_for_goal"
    NO_COSTMAP = "no_costmap"
    NO_ODOMETRY = "no_odometry"
    STALE_COSTMAP = "stale_costmap"
    STALE_ODOMETRY = "stale_odometry"
    NO_PATH = PlanStatus.NO_PATH.value  # any plan that is not OK
    CANCELLED = "cancelled"
    CONTROL_ERROR = "error"  # planning or control raised: zero velocity, reported, the node keeps running
    RECOVERING = "recovering"  # a recovery behaviour runs (clear, back up, spin, wait)
    RECOVERY_FAILED = "recovery_failed"  # no progress after every recovery attempt: stopped until a new goal
    GOAL_REACHED = ControllerStatus.GOAL_REACHED.value
    BLOCKED = ControllerStatus.BLOCKED.value
    DRIVING = ControllerStatus.DRIVING.value
    ROTATING = ControllerStatus.ROTATING.value

