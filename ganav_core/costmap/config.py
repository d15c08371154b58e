"""Costmap configuration: the per-robot terrain costs (robot file `costmap:` section) and the
costmap's own settings (params/costmap.yaml, `costmap` in the node's parameters)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ..errors import ConfigError
from ..grid import LETHAL, UNKNOWN
from ..groups import GROUP_NAMES, IGNORE_INDEX

# Cost per terrain group (0 free .. 100 lethal, -1 unknown); groupings with other names (rugd_4: navigable,
# water) are covered too.
DEFAULT_GROUP_COSTS = {"background": UNKNOWN, "smooth": 0, "rough": 20, "bumpy": 50, "forbidden": LETHAL,
                       "obstacle": LETHAL, "navigable": 10, "water": LETHAL}


@dataclass(frozen=True)
class TerrainCosts:
    """The robot file's `costmap:` section: what each group costs and which ground is too steep,
    too high a step or too rough for this robot (the common slope / step / roughness traversability recipe: each term is
    value / critical, clipped at 1; slope or step at their critical value are lethal)."""

    # group name -> cost 0..100, 100 lethal, -1 unknown
    group_costs: dict[str, int] = field(default_factory=lambda: dict(DEFAULT_GROUP_COSTS))
    slope_critical_rad: float = field(default=1.0, metadata={"min": 0.05, "max": 1.5})
    step_critical_m: float = field(default=0.12, metadata={"min": 0.01, "max": 2.0})
    # Obstacles narrower than the obstacle square (rocks, logs) are lethal from this height above the
    # ground under them, e.g. the chassis' ground clearance (the robot cannot straddle what is taller).
    # None: step_critical_m. At most step_critical_m.
    obstacle_height_critical_m: float | None = field(default=None, metadata={"min": 0.01, "max": 2.0})
    # Obstacle hysteresis: a narrow obstacle once read at the obstacle height limit stays lethal
    # while it reads at least this share of the limit, and its flank reading that share is lethal
    # out to obstacle_grow_radius from its tall cells; 1 (the default) turns both off.
    obstacle_hold_fraction: float = field(default=1.0, metadata={"min": 0.0, "max": 1.0})
    obstacle_grow_radius: float = field(default=0.3, metadata={"min": 0.0, "max": 2.0})  # m
    # A held cell is let go only where at least this share of the cells round it (the obstacle
    # square) is known: once the ground round a rock has decayed or lies in the LiDAR's shadow, its
    # height above the ground cannot be read, and a low reading is no evidence that it went.
    obstacle_hold_support: float = field(default=0.25, metadata={"min": 0.0, "max": 1.0})
    roughness_critical_m: float = field(default=0.05, metadata={"min": 0.001, "max": 1.0})
    slope_weight: float = field(default=0.4, metadata={"min": 0.0})
    step_weight: float = field(default=0.4, metadata={"min": 0.0})
    roughness_weight: float = field(default=0.2, metadata={"min": 0.0})
    # Points higher than this above the ground under the robot (base_link's z + robot.base_height):
    # branches and canopy that cannot touch the robot. Also the most a point may rise above the
    # lowest point near its cell (this scan's or a fresh earlier one's) and still count as terrain ...
    max_point_height_m: float = field(default=1.5, metadata={"min": 0.1, "max": 10.0})
    # ... lowest point within this radius (a square of twice its side): a 16-beam LiDAR leaves most
    # cells under a crown without a ground return, where a crown point would be its cell's lowest
    # and count as terrain standing metres tall. On a slope the nearby floor lies lower than a
    # cell's own, so the clearance there shrinks by up to radius x slope. 0: the cell's own lowest point.
    overhead_floor_radius: float = field(default=0.0, metadata={"min": 0.0, "max": 10.0})  # m

    def __post_init__(self) -> None:
        for name, cost in self.group_costs.items():
            if not (cost == UNKNOWN or 0 <= cost <= LETHAL):
                raise ConfigError(f"group_costs.{name}: {cost} is not a cost; use 0..100 (100 lethal) or -1 (unknown)")
        limit = self.obstacle_height_critical_m
        if limit is not None and limit > self.step_critical_m:
            raise ConfigError(f"obstacle_height_critical_m: {limit} is above step_critical_m ({self.step_critical_m}); "
                              "use at most step_critical_m (a wheel meets what the chassis clears)")
        if self.slope_weight + self.step_weight + self.roughness_weight <= 0:
            raise ConfigError("slope_weight, step_weight and roughness_weight must not all be 0")

    @property
    def obstacle_critical_m(self) -> float:
        """Height above the ground from which a narrow obstacle is lethal."""
        if self.obstacle_height_critical_m is None:
            return self.step_critical_m
        return self.obstacle_height_critical_m

    @property
    def weights(self) -> tuple[float, float, float]:
        """(slope, step, roughness) weights, normalised to sum 1."""
        total = self.slope_weight + self.step_weight + self.roughness_weight
        return self.slope_weight / total, self.step_weight / total, self.roughness_weight / total

    def cost_table(self, group_names: tuple[str, ...]) -> np.ndarray:
        """256-entry int16 lookup: mask group id -> cost; ids beyond the names and IGNORE_INDEX -> unknown."""
        if len(group_names) > IGNORE_INDEX:
            raise ConfigError(f"group_names: at most {IGNORE_INDEX} groups, got {len(group_names)}")
        table = np.full(256, UNKNOWN, np.int16)
        for gid, name in enumerate(group_names):
            if name not in self.group_costs:
                known = ", ".join(sorted(self.group_costs))
                raise ConfigError(f"group_names: group {name!r} has no cost in costmap.group_costs (it has {known})")
            table[gid] = self.group_costs[name]
        return table


@dataclass(frozen=True)
class CostmapConfig:
    """The rolling costmap: window, semantic projection, LiDAR filtering and decay."""

    robot: str = "jackal"  # robot profile: mounts, footprint and its costmap section
    resolution: float = field(default=0.1, metadata={"min": 0.01, "max": 2.0})  # m per cell
    size: float = field(default=20.0, metadata={"min": 1.0, "max": 500.0})  # m, square window round the robot
    frame: str = "odom"
    # mask group id -> name (the segmentation checkpoint's grouping order)
    group_names: tuple[str, ...] = GROUP_NAMES
    projection: Literal["flat", "elevation"] = "flat"  # flat: the paper's ground-plane homography
    max_range: float = field(default=10.0, metadata={"min": 0.5, "max": 200.0})  # m, horizontal, from the camera
    min_depth: float = field(default=0.2, metadata={"min": 0.01, "max": 10.0})  # m along the optical axis
    # Cells in view whose pixels have no cost (background, void): None leaves them as they were;
    # a cost marks "looked and saw nothing navigable" (e.g. 50), -1 clears them to unknown.
    unseen_in_view_cost: int | None = None
    # Flat projection: groups that stand above the ground (trees, poles, bushes). The ground-plane
    # homography would paint each one as a lethal shadow stretching behind it to max_range, so
    # their pixels are not projected; the LiDAR elevation layer measures them where they stand.
    unprojected_groups: tuple[str, ...] = ("obstacle",)
    point_min_range: float = field(default=0.4, metadata={"min": 0.0, "max": 100.0})  # m from the LiDAR
    point_max_range: float = field(default=20.0, metadata={"min": 0.5, "max": 500.0})
    self_filter_margin: float = field(default=0.1, metadata={"min": 0.0, "max": 2.0})  # m round the footprint
    neighbourhood: int = field(default=1, metadata={"min": 1, "max": 5})  # cells: plane-fit and step radius
    # Obstacles up to twice this wide are steps over their whole footprint, not only at their rim
    # (a top-hat); 0 turns that off. Convex creases (a ramp's top) read up to ~slope change x radius / 2.
    obstacle_radius: float = field(default=0.9, metadata={"min": 0.0, "max": 5.0})  # m
    # Below the step limit, height above the ground counts only for bumps up to twice this wide:
    # a wider raised surface (a graded walkway) costs only its edges. Clipped at obstacle_radius.
    bump_radius: float = field(default=0.4, metadata={"min": 0.0, "max": 5.0})  # m
    # Height ranges within one cell up to this are LiDAR noise, not a step (m).
    height_noise: float = field(default=0.02, metadata={"min": 0.0, "max": 1.0})
    decay_time: float = field(default=30.0, metadata={"min": 0.0})  # s; older cells are dropped; 0 keeps all
    # Cells this near the robot never decay: the sensors cannot see what is beside the robot (below
    # the LiDAR's lowest beam, under the camera's view), so what they saw there stays until seen
    # again. None: the sensors' blind radius (where the LiDAR's lowest beam and the camera's lowest
    # ray meet the ground, the further) plus the footprint's circumscribed radius; 0 turns it off.
    # A clear (clear_outside, the recovery's) never forgets within it either.
    decay_keep_radius: float | None = field(default=None, metadata={"min": 0.0, "max": 100.0})
    # Elevation projection: gaps between LiDAR rings take the mean height of measured cells this near (m).
    surface_fill_radius: float = field(default=1.0, metadata={"min": 0.0, "max": 20.0})
    occlusion_tolerance_px: float = field(default=1.0, metadata={"min": 0.0, "max": 50.0})

    def __post_init__(self) -> None:
        if not self.group_names:
            raise ConfigError("group_names: at least one group is needed")
        if self.point_max_range <= self.point_min_range:
            raise ConfigError("point_max_range must be above point_min_range")
        cost = self.unseen_in_view_cost
        if cost is not None and not (cost == UNKNOWN or 0 <= cost <= LETHAL):
            raise ConfigError(f"unseen_in_view_cost: {cost} is not a cost; use 0..100 or -1")
        cells = self.cells
        if cells < 3 or cells > 5000:
            raise ConfigError(f"size / resolution gives {cells} cells a side; use 3..5000")

    @property
    def cells(self) -> int:
        """Cells along each side of the window."""
        return int(math.ceil(self.size / self.resolution - 1e-9))
