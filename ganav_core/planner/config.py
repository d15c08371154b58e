"""Planner configuration: the `planner:` section of a robot file (`search:`, `controller:`, `recovery:`).

    planner = load_planner_config("jackal")      # params/robots/jackal.yaml, section planner
    planner.controller.cruise_speed              # 0.65 for the Jackal
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..robots import load_robot_section
from .recovery import RecoveryConfig

_NON_NEGATIVE = {"min": 0.0}


@dataclass(frozen=True)
class SearchConfig:
    """Least-cost path search over the costmap (TERP's minimum-cost path)."""

    # Step cost between 8-neighbours a, b: |a - b| * (1 + cost_weight * (cost_a + cost_b) / 200).
    cost_weight: float = field(default=5.0, metadata={"min": 0.0, "max": 1000.0})
    # Cells at or above this cost are lethal (TERP makes >= 80 prohibitive; Nav2's lethal is 100).
    lethal_cost: int = field(default=100, metadata={"min": 1, "max": 100})
    # Cost given to unknown (-1) cells; at or above lethal_cost makes unknown lethal.
    unknown_cost: int = field(default=20, metadata={"min": 0, "max": 100})
    # Inflation as Nav2's inflation layer does it, from the footprint's radii: a robot centred within
    # the (padded) footprint's inscribed radius (+ inflation_margin) of a lethal cell surely collides,
    # so those cells are blocked; beyond, the cost falls as inscribed_cost * exp(-cost_scaling_factor
    # * (distance - inscribed radius)) out to inflation_radius. Cells within the circumscribed radius
    # may collide depending on the heading: the search prices them, the controller checks the footprint.
    inflation_radius: float = field(default=1.0, metadata={"min": 0.0, "max": 10.0})  # m from lethal cells
    cost_scaling_factor: float = field(default=3.0, metadata={"min": 0.0, "max": 100.0})  # 1/m (Nav2's default)
    inscribed_cost: int = field(default=99, metadata={"min": 0, "max": 99})
    # Every footprint check uses the footprint grown by this on each side (Nav2's footprint_padding):
    # a costmap marks an obstacle's cells where the LiDAR hit it, so its flanks can be a cell short.
    footprint_padding: float = field(default=0.1, metadata={"min": 0.0, "max": 2.0})  # m
    # m added to the padded footprint's inscribed radius: about the footprint check's error (6.5 cm
    # for a Jackal), so the gaps the search takes are gaps the controller's check lets the robot through
    inflation_margin: float = field(default=0.05, metadata={"min": 0.0, "max": 5.0})
    # The first footprint_check_distance metres of each path are checked with the oriented footprint
    # (the path's tangent as the heading); where it meets a lethal cell the search is told to keep off
    # that spot (a disc of the circumscribed less the inscribed radius) and runs again, at most
    # footprint_check_passes more times. 0 turns it off.
    footprint_check_distance: float = field(default=5.0, metadata={"min": 0.0, "max": 100.0})  # m
    footprint_check_passes: int = field(default=3, metadata={"min": 0, "max": 20})
    # Plan hysteresis: the cells along the path being driven cost (1 - path_bias) x as much in the
    # next replan, so another route replaces it only when at least that much cheaper. 0 turns it off.
    path_bias: float = field(default=0.0, metadata={"min": 0.0, "max": 0.9})
    # Turning costs time the cell costs do not hold: cells within turn_cost_radius of the robot cost
    # more the further their bearing lies outside the +-45 degree cone ahead, so a path that sets off
    # straight back pays turn_cost x (the metres the robot drives at cruise speed in the time its
    # turn in place takes), one to the side part of it. Two routes within that of each other then
    # stop trading places as the robot turns from one to the other. 0 turns it off.
    turn_cost: float = field(default=1.0, metadata={"min": 0.0, "max": 10.0})
    turn_cost_radius: float = field(default=1.5, metadata={"min": 0.1, "max": 10.0})  # m round the robot
    # A goal beyond the window: the border cell where the ray towards it leaves the window is the
    # target while its estimated cost (least cost to it + the straight line on) is within this share
    # of the cheapest border cell's; otherwise the cheapest is (see search.boundary_cell).
    boundary_ray_tolerance: float = field(default=0.05, metadata={"min": 0.0, "max": 10.0})
    # A goal in a lethal or inflated cell moves to the nearest free reachable cell within this radius.
    goal_snap_radius: float = field(default=1.0, metadata=_NON_NEGATIVE)
    # A robot inside blocked cells starts its path from the nearest free cell within this radius.
    start_escape_radius: float = field(default=1.0, metadata=_NON_NEGATIVE)
    # Path smoothing: Laplacian passes that never move a point or segment into blocked cells.
    smoothing_iterations: int = field(default=30, metadata={"min": 0, "max": 1000})
    smoothing_weight: float = field(default=0.5, metadata={"min": 0.0, "max": 1.0})
    path_spacing: float = field(default=0.05, metadata={"min": 0.01, "max": 1.0})  # m between path points


@dataclass(frozen=True)
class ControllerConfig:
    """Dynamic window approach (TERP's controller): sample (v, w), roll out, score, pick the best."""

    cruise_speed: float = field(default=0.5, metadata={"min": 0.01, "max": 10.0})  # m/s, capped by the robot
    max_turn_rate: float = field(default=1.0, metadata={"min": 0.01, "max": 20.0})  # rad/s, capped by the robot
    # The window: velocities reachable within dt under the robot's accelerations (TERP: dt 0.5 s).
    dt: float = field(default=0.5, metadata={"min": 0.01, "max": 5.0})
    horizon: float = field(default=1.5, metadata={"min": 0.1, "max": 10.0})  # s rolled out (TERP: 1.5 s)
    rollout_step: float = field(default=0.1, metadata={"min": 0.01, "max": 1.0})  # s between rollout poses
    # Time between commands: a command moves the velocity at most acceleration x control_period.
    control_period: float = field(default=0.1, metadata={"min": 0.005, "max": 2.0})
    linear_samples: int = field(default=9, metadata={"min": 2, "max": 101})
    angular_samples: int = field(default=21, metadata={"min": 3, "max": 201})
    goal_tolerance: float = field(default=0.3, metadata={"min": 0.01, "max": 10.0})  # m: stop inside it
    lookahead: float = field(default=1.0, metadata={"min": 0.05, "max": 20.0})  # m along the path (heading)
    # Rotate in place above this heading error (rad) until it falls below half of it.
    rotate_in_place_above: float = field(default=1.0, metadata={"min": 0.05, "max": 3.2})
    # When the path lies behind the robot and its turn in place is blocked both ways (a Husky nosed
    # into a pocket it cannot turn in), the rollouts also back up along the path, at up to this
    # speed (Nav2's back-up: 0.15 m/s), until the turn is clear. 0: never reverse.
    reverse_speed: float = field(default=0.15, metadata={"min": 0.0, "max": 2.0})  # m/s
    # Score = progress - path_distance - terrain_cost + clearance + speed - heading, each term weighted.
    progress_weight: float = field(default=3.0, metadata=_NON_NEGATIVE)  # metres along the path / best possible
    path_distance_weight: float = field(default=2.0, metadata=_NON_NEGATIVE)  # per metre off the path at the end
    heading_weight: float = field(default=0.5, metadata=_NON_NEGATIVE)  # per rad off the path direction at the end
    terrain_cost_weight: float = field(default=1.0, metadata=_NON_NEGATIVE)  # mean cost under the rollout / 100
    clearance_weight: float = field(default=0.3, metadata=_NON_NEGATIVE)  # min clearance / clearance_cap
    clearance_cap: float = field(default=1.0, metadata={"min": 0.01})  # m: clearance beyond this scores the same
    speed_weight: float = field(default=0.5, metadata=_NON_NEGATIVE)  # v / cruise speed


@dataclass(frozen=True)
class PlannerConfig:
    """The `planner:` section of a robot file."""

    search: SearchConfig = field(default_factory=SearchConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    recovery: RecoveryConfig = field(default_factory=RecoveryConfig)


def load_planner_config(robot: str | Path) -> PlannerConfig:
    """The planner section of a robot (name or file); defaults where the file has none."""
    return load_robot_section(robot, PlannerConfig, "planner")
