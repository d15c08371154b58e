"""When the planner replans and computes a command, and when the costmap hands its grid on: on the
events that change the answer, within rate caps, with the periods as a fallback.

Timers alone make a frame wait for them: a mask integrated just after the costmap's publish waits a
whole publish period, and the grid then waits for the controller's next tick. Here a new costmap is
acted on when it arrives, and a new mask is published at once, each within its cap:

- `PublishGate(max_rate)`: the costmap publishes right after a mask (or, with no mask, at its timer)
  when the last publish is at least 1/max_rate ago and the publishing has taken no more than
  `max_duty` of the time since (so it never runs above what it can sustain).
- `CommandSchedule(control_rate, replan_rate, max_replan_rate)`: a command on every new costmap (the
  costmap is itself capped) and on new odometry at most `control_rate`, and at least every
  1/control_rate (a timer, so stale inputs still turn into zero commands); a replan every
  1/replan_rate, and at once (capped at `max_replan_rate`) when a new costmap blocks the current path
  (without a plan the navigator plans on its own, at the next command).

Times are seconds on the caller's clock (simulated time in the benchmark, the ROS clock in the nodes).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass
class PublishGate:
    """Whether a new grid may go out now; `published(now, took)` after each publish."""

    max_rate: float
    max_duty: float = 0.5  # at most this share of the time spent publishing
    last: float = -math.inf
    last_took: float = 0.0

    def ready(self, now: float) -> bool:
        since = now - self.last
        return since >= 1.0 / self.max_rate and (self.last_took <= self.max_duty * since)

    def published(self, now: float, took: float = 0.0) -> None:
        self.last, self.last_took = float(now), float(took)


@dataclass
class CommandSchedule:
    """Call `costmap_arrived` on a new costmap, then `replan_due` / `control_due` (on every input and
    the timer) and `replanned` / `controlled` when acting."""

    control_rate: float
    replan_rate: float
    max_replan_rate: float = 10.0
    last_control: float = -math.inf
    last_replan: float = -math.inf
    _fresh_costmap: bool = field(default=False, repr=False)
    _wanted: str = field(default="", repr=False)  # why a replan is wanted before its period ("": none)
    _due: str = field(default="period", repr=False)
    reasons: dict[str, int] = field(default_factory=lambda: {"period": 0, "blocked": 0})

    def costmap_arrived(self, path_blocked: bool = False) -> None:
        self._fresh_costmap = True
        if path_blocked:
            self._wanted = "blocked"

    def replan_due(self, now: float) -> bool:
        since = now - self.last_replan
        if since >= 0.999 / self.replan_rate:
            self._due = "period"
            return True
        if self._wanted and since >= 0.999 / self.max_replan_rate:
            self._due = self._wanted
            return True
        return False

    def replanned(self, now: float) -> None:
        self.reasons[self._due] += 1
        self.last_replan, self._wanted, self._due = float(now), "", "period"

    def control_due(self, now: float) -> bool:
        """On a new costmap, else once 1/control_rate has passed (new odometry or the timer); a hair
        of tolerance so that inputs at exactly the control rate do not skip every other one. Never
        twice at one instant: while a simulated clock is paused, nothing is commanded."""
        if now <= self.last_control:
            return False
        return self._fresh_costmap or now - self.last_control >= 0.999 / self.control_rate

    def controlled(self, now: float) -> None:
        self.last_control, self._fresh_costmap = float(now), False
