"""Settings of one closed-loop trial and the planners (cost sources) the benchmark compares."""
from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import Literal

from ..planner.states import NavigatorState
from ..sim.robot import SimEventKind

# Cost sources: the same costmap, planner and controller, only what feeds the semantic layer changes.
ELEVATION = "elevation"  # LiDAR elevation only, no semantic input (the TERP-like baseline)
GANAV = "ganav"  # the GA-Nav checkpoint's segmentation + elevation
TRUTH = "truth"  # the renderer's exact ground-truth groups + elevation (the upper bound)
SEGFORMER = "segformer"  # a trained segformer-b0 checkpoint + elevation (only when one is given)
PLANNERS = (ELEVATION, GANAV, TRUTH, SEGFORMER)
SEGMENTING = (GANAV, SEGFORMER)  # sources that run a network and so have forbidden false positives
PLANNER_LABELS = {ELEVATION: "elevation only (TERP-like)", GANAV: "GA-Nav + elevation",
                  TRUTH: "ground truth + elevation", SEGFORMER: "SegFormer-B0 + elevation"}


class TrialOutcome(StrEnum):
    """How a trial ended; only REACHED counts as a success."""

    REACHED = "reached"
    # The planner declared the goal reached from further than the goal tolerance (+ 0.1 m), i.e. it
    # took the goal for blocked.
    STOPPED_SHORT = "stopped_short"
    COLLISION = SimEventKind.COLLISION.value  # the simulator's event
    WATER = SimEventKind.WATER.value  # the simulator's event: the robot drove into water
    NO_PATH = NavigatorState.NO_PATH.value  # the navigator's state, for no_path_limit s in a row
    RECOVERY_FAILED = NavigatorState.RECOVERY_FAILED.value  # the navigator gave up after its recovery behaviours
    STUCK = "stuck"  # moved less than stuck_distance in the last stuck_time seconds
    TIMEOUT = "timeout"  # the time limit passed


@dataclass(frozen=True)
class TrialConfig:
    """Rates and limits of a closed-loop trial (physics at 50 Hz; every other rate divides it)."""

    # `ganav bench nav` runs the Segmenter at the camera's size, so frames are never resized.
    camera_width: int = field(default=320, metadata={"min": 16, "max": 4096})
    camera_height: int = field(default=240, metadata={"min": 16, "max": 4096})
    camera_rate: float = field(default=5.0, metadata={"min": 0.5, "max": 50.0})  # Hz: segmentation + mask update
    lidar_rate: float = field(default=10.0, metadata={"min": 0.5, "max": 50.0})  # Hz
    lidar_azimuth_step: float = field(default=1.0, metadata={"min": 0.05, "max": 10.0})  # degrees
    # Hz: the costmap timer that hands on what scans added (a new mask is handed on at once)
    costmap_rate: float = field(default=5.0, metadata={"min": 0.5, "max": 50.0})
    max_costmap_rate: float = field(default=15.0, metadata={"min": 0.5, "max": 100.0})  # Hz cap (the node's)
    replan_rate: float = field(default=2.0, metadata={"min": 0.5, "max": 50.0})  # Hz (the planner node's)
    max_replan_rate: float = field(default=5.0, metadata={"min": 0.5, "max": 50.0})  # Hz, replans on a blocked path
    control_rate: float = field(default=10.0, metadata={"min": 1.0, "max": 50.0})  # Hz (the planner node's)
    # The costmap is params/costmap.yaml's (the node's); this overrides its mask projection when set.
    projection: Literal["flat", "elevation"] | None = None
    input_timeout: float = field(default=0.5, metadata={"min": 0.05, "max": 10.0})  # s (the planner node's)
    # Compute time in the loop: "none" (the world waits for each mask and command), "measured" (a mask
    # takes effect the segmentation's wall time after its frame, a command the planner's after its
    # inputs), "fixed" (each mask takes effect latency_s after its frame; commands at once).
    latency: Literal["none", "measured", "fixed"] = "none"
    latency_s: float = field(default=0.0, metadata={"min": 0.0, "max": 5.0})
    # The trial ends unsuccessfully after time_limit_factor x (straight-line distance / cruise speed) + 30 s,
    # after no_path_limit s of uninterrupted "no path", when the navigator gives up after its recovery
    # behaviours, or when the robot moved less than stuck_distance metres in the last stuck_time seconds
    # (long enough for the recovery behaviours to run: a backstop).
    time_limit_factor: float = field(default=2.5, metadata={"min": 1.0, "max": 20.0})
    no_path_limit: float = field(default=10.0, metadata={"min": 0.5, "max": 600.0})
    stuck_time: float = field(default=90.0, metadata={"min": 2.0, "max": 600.0})
    stuck_distance: float = field(default=0.5, metadata={"min": 0.0, "max": 10.0})
    # Goal at this fraction of the expert route (1: the world's goal); shorter trials for tests.
    goal_route_fraction: float = field(default=1.0, metadata={"min": 0.05, "max": 1.0})
    # A predicted forbidden region is false when it touches no true forbidden pixel and covers at
    # least this many pixels of known ground truth (specks smaller than this do not count).
    forbidden_min_pixels: int = field(default=25, metadata={"min": 1})
    trajectory_every: int = field(default=10, metadata={"min": 1, "max": 50})  # physics ticks per kept pose
