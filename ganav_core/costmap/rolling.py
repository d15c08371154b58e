"""The rolling costmap: semantic and elevation layers in a robot-centred odom window, fused.

    costmap = Costmap(CostmapConfig(robot="jackal"), camera=CameraModel.from_k(K, 640, 480))
    costmap.update_scan(points_lidar, stamp_ns, odom_T_base)   # (N, 3+) float, lidar frame
    costmap.update_scan(points_base, stamp_ns, odom_T_base, base_T_sensor=np.eye(4))  # a cloud in base_link
    costmap.update_mask(group_mask, stamp_ns, odom_T_base)     # HxW uint8 group ids
    grid = costmap.grid()                                      # CostGrid, OccupancyGrid semantics

The ground under the robot is base_link's plane z = -robot.base_height: masks are projected onto
it (or onto the measured heights), and the LiDAR filter's heights (the body, the canopy cut-off)
are measured from it.

Every update first moves the window to the robot, then drops cells older than `decay_time`
behind the newest stamp seen, except within `decay_keep_radius` of the robot: what the sensors saw
there (a low rock now under the LiDAR's lowest beam) stays until it is measured again. The cores
of obstacles the hysteresis holds (the Husky's) do not decay either. Each cell
keeps the stamp of its last observation (`age`). `clear_outside(radius)` forgets everything
further than `radius` (at least the keep radius) from the robot (a recovery behaviour, as Nav2's
"clear except region").
Inputs that would present old data as new are refused with InputRejected (the node counts them).
"""
from __future__ import annotations

import math

import cv2
import numpy as np

from ..geometry import CameraModel, base_from_camera, base_from_lidar
from ..grid import UNKNOWN, CostGrid
from ..robots import RobotProfile, load_robot, load_robot_section
from .config import CostmapConfig, TerrainCosts
from .elevation import (
    ElevationStats,
    PointFilter,
    ScanSummary,
    TerrainTerms,
    filter_points,
    terrain_terms,
    transform_points,
)
from .fusion import fuse
from .semantic import NOT_SEEN, SemanticProjector
from .window import RollingWindow

LAYER_NAMES = ("fused", "semantic", "elevation")
# A mask moves the window only when its pose is further than this share of the window from the
# middle cell (1 m of the default 20 m): within it the window stays where the scans put it.
MASK_RECENTRE_SLACK = 0.05

# Azimuths sampled when finding where a (possibly tilted) LiDAR's lowest beam meets the ground.
_BLIND_AZIMUTHS = 72


def lidar_blind_radius(robot: RobotProfile) -> float:
    """Horizontal distance from base_link within which the LiDAR's lowest beam cannot reach the
    ground (the furthest over its azimuths; its max range where the beam never comes down)."""
    mount = base_from_lidar(robot.lidar_mount)
    lidar = robot.lidar
    elevation = math.radians(lidar.vertical_min_deg)
    azimuth = np.linspace(0.0, 2.0 * math.pi, _BLIND_AZIMUTHS, endpoint=False)
    rays = mount[:3, :3] @ np.stack([np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth),
                                     np.full_like(azimuth, math.sin(elevation))])
    origin = mount[:3, 3]
    drop = origin[2] + robot.base_height  # the LiDAR's height above the ground
    with np.errstate(divide="ignore"):
        t = np.where(rays[2] < -1e-9, drop / -rays[2], np.inf)
    reach = np.minimum(t, lidar.max_range)
    ground = np.hypot(origin[0] + reach * rays[0], origin[1] + reach * rays[1])
    return float(ground.max())


def keep_radius(config: CostmapConfig, robot: RobotProfile) -> float:
    """The radius round the robot within which cells never decay (config.decay_keep_radius resolved)."""
    if config.decay_keep_radius is not None:
        return float(config.decay_keep_radius)
    return lidar_blind_radius(robot) + robot.circumscribed_radius


def disc_round_centre(rows: int, cols: int, resolution: float, radius: float) -> np.ndarray:
    """Bool (rows, cols): cells any part of which may lie within `radius` of a point in the middle
    cell (rows // 2, cols // 2), where the window keeps the robot."""
    r = np.arange(rows)[:, None] - rows // 2
    c = np.arange(cols)[None, :] - cols // 2
    return np.hypot(r, c) * resolution <= radius + math.sqrt(2.0) * resolution


class InputRejected(ValueError):
    """An input the costmap will not integrate; `kind` names why (for counting on /diagnostics)."""

    def __init__(self, kind: str, detail: str) -> None:
        super().__init__(f"{kind}: {detail}")
        self.kind = kind
        self.detail = detail


class Costmap:
    def __init__(self, config: CostmapConfig = CostmapConfig(), robot: RobotProfile | None = None,
                 terrain: TerrainCosts | None = None, camera: CameraModel | None = None) -> None:
        self.config = config
        self.robot = robot if robot is not None else load_robot(config.robot)
        self.terrain = terrain if terrain is not None else load_robot_section(config.robot, TerrainCosts, "costmap")
        self.cost_table = self.terrain.cost_table(config.group_names)
        if config.projection == "flat":  # names the grouping lacks are ignored (rugd_4 has no 'obstacle')
            for gid, name in enumerate(config.group_names):
                if name in config.unprojected_groups:
                    self.cost_table[gid] = UNKNOWN
        self.base_T_lidar = base_from_lidar(self.robot.lidar_mount)
        self._floor: np.ndarray | None = None  # per-cell lowest point of a scan (reused)
        k = int(round(self.terrain.overhead_floor_radius / config.resolution))
        self._floor_kernel = np.ones((2 * k + 1, 2 * k + 1), np.uint8) if k > 0 else None  # overhead floor square
        self.base_T_camera = base_from_camera(self.robot.camera_mount)
        margin = config.self_filter_margin
        self.point_filter = PointFilter(
            min_range=config.point_min_range, max_range=config.point_max_range,
            body_half_x=self.robot.footprint_half_x + margin, body_half_y=self.robot.footprint_half_y + margin,
            body_top=float(self.base_T_lidar[2, 3]) + self.robot.base_height + margin,
            max_height=self.terrain.max_point_height_m, base_height=self.robot.base_height)
        self.window = RollingWindow(config.resolution, config.cells)
        self.window.add_layer("semantic", np.int8, UNKNOWN)
        self.window.add_layer("semantic_stamp", np.float64, -np.inf)
        for name, (dtype, fill) in ElevationStats.LAYERS.items():
            self.window.add_layer(name, dtype, fill)
        self.window.add_layer("obstacle_core", np.bool_, False)  # narrow obstacles held lethal (hysteresis)
        self.keep_radius = keep_radius(config, self.robot)
        self._keep = (disc_round_centre(config.cells, config.cells, config.resolution, self.keep_radius)
                      if self.keep_radius > 0 else np.zeros((config.cells, config.cells), bool))
        self.projector: SemanticProjector | None = None
        self.set_camera(camera if camera is not None else CameraModel.from_spec(self.robot.camera))
        self.stamp_ns = 0  # newest stamp integrated (the output grids carry it)
        self._last_mask_ns = -1
        self._last_scan_ns = -1
        self._terms: TerrainTerms | None = None

    # -- inputs ------------------------------------------------------------------------------------
    def set_camera(self, camera: CameraModel) -> None:
        """Use these intrinsics (from CameraInfo) for the following masks."""
        if self.projector is not None and self.projector.camera == camera:
            return
        c = self.config
        self.projector = SemanticProjector(camera, self.base_T_camera, c.max_range, c.min_depth,
                                           c.occlusion_tolerance_px, ground_z=-self.robot.base_height)

    @property
    def camera(self) -> CameraModel:
        return self.projector.camera

    @property
    def now(self) -> float:
        """Seconds of the newest stamp integrated."""
        return self.stamp_ns * 1e-9

    def _begin(self, stamp_ns: int, last_ns: int, what: str, odom_T_base: np.ndarray) -> None:
        if stamp_ns <= last_ns:
            raise InputRejected("out_of_order", f"{what} stamp {stamp_ns * 1e-9:.3f} s is not after the last "
                                                f"{what} at {last_ns * 1e-9:.3f} s")
        decay = self.config.decay_time
        if decay > 0 and stamp_ns < self.stamp_ns - decay * 1e9:
            raise InputRejected("stale", f"{what} is {(self.stamp_ns - stamp_ns) * 1e-9:.1f} s older than the map")
        pose = np.asarray(odom_T_base, np.float64)
        if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
            raise InputRejected("pose", "the robot pose must be a finite 4x4 transform")
        self.stamp_ns = max(self.stamp_ns, int(stamp_ns))
        # A mask is posed at its camera frame, a segmentation time behind the newest scan: re-centring
        # on it would move the window back and forth between masks and scans, and each move throws
        # away the elevation terms the mask's costmap needs. Scans keep the window on the robot; a
        # mask moves it only when no scan has (beyond the slack, as with a silent LiDAR).
        slack = 0 if what == "scan" else int(self.config.cells * MASK_RECENTRE_SLACK)
        if any(self.window.recentre(pose[0, 3], pose[1, 3], slack)):
            self._terms = None  # cached in the old window's cells
        self._decay(elevation=what == "scan")

    def _decay(self, elevation: bool = True) -> None:
        """Forget the semantic cells (and with `elevation`, the LiDAR cells) older than decay_time.
        Elevation goes at the next scan: a mask never invalidates the elevation terms it is fused with."""
        decay = self.config.decay_time
        if decay <= 0:
            return
        before = self.now - decay
        w = self.window
        stale = (w["semantic_stamp"] < before) & ~self._keep
        w["semantic"][stale] = UNKNOWN
        if elevation:
            # A held obstacle's core does not decay: a rock not hit by a beam for the decay time
            # and then seen only by its top, its ground unmeasured, would read flat. It goes when
            # measured clearly lower with its ground, on a clear, or out of the window.
            self._forget((w["elevation_stamp"] < before) & (w["count"] > 0) & ~self._keep & ~w["obstacle_core"])

    def _forget(self, cells: np.ndarray) -> None:
        """Drop the elevation statistics of these cells (their stamps stay: they count as stale)."""
        if cells.any():
            w = self.window
            for name, (_, fill) in ElevationStats.LAYERS.items():
                if name != "elevation_stamp":
                    w[name][cells] = fill
            w["obstacle_core"][cells] = False
            self._terms = None

    def kept_radius(self, radius: float) -> float:
        """The radius a clear beyond `radius` really keeps round the robot."""
        return max(float(radius), self.keep_radius, 0.0)

    def clear_outside(self, radius: float) -> int:
        """Forget every observation further than `radius` m from the robot (semantic and elevation),
        keeping what is round it, and never within the decay's keep radius: what the LiDAR cannot see
        beside the robot would not come back. Returns the number of cells that held something."""
        w = self.window
        far = ~disc_round_centre(w.rows, w.cols, w.resolution, self.kept_radius(radius))
        held = far & ((w["semantic"] != UNKNOWN) | (w["count"] > 0))
        w["semantic"][far] = UNKNOWN
        w["semantic_stamp"][far] = -np.inf
        self._forget(far & (w["count"] > 0))
        w["elevation_stamp"][far] = -np.inf
        return int(np.count_nonzero(held))

    def update_scan(self, points: np.ndarray, stamp_ns: int, odom_T_base: np.ndarray,
                    base_T_sensor: np.ndarray | None = None) -> ScanSummary:
        """Add a LiDAR scan: (N, 3+) points (x, y, z first) seen from odom_T_base, in the profile's
        LiDAR frame, or in the frame `base_T_sensor` (4x4, that frame in base_link) places, e.g. the
        identity for a cloud already in base_link. Ranges are measured from the profile's LiDAR."""
        points = np.asarray(points)
        if points.ndim != 2 or points.shape[1] < 3:
            raise InputRejected("points_shape", f"points must be (N, 3+), got shape {points.shape}")
        range_origin = None
        if base_T_sensor is not None:
            base_T_sensor = np.asarray(base_T_sensor, np.float64)
            if base_T_sensor.shape != (4, 4) or not np.all(np.isfinite(base_T_sensor)):
                raise InputRejected("sensor_pose", "the cloud's frame in base_link must be a finite 4x4 transform")
            try:  # the profile's LiDAR in the cloud's frame: ranges count from it
                range_origin = np.linalg.solve(base_T_sensor, np.append(self.base_T_lidar[:3, 3], 1.0))[:3]
            except np.linalg.LinAlgError:
                raise InputRejected("sensor_pose", "the cloud's frame in base_link is not invertible") from None
        self._begin(stamp_ns, self._last_scan_ns, "scan", odom_T_base)
        self._last_scan_ns = int(stamp_ns)
        base_T_points = self.base_T_lidar if base_T_sensor is None else base_T_sensor
        bx, by, bz, non_finite = filter_points(points, base_T_points, self.point_filter, range_origin)
        x, y, z = transform_points(np.asarray(odom_T_base, np.float64), bx, by, bz)
        geometry = self.window.geometry
        row, col = geometry.cell_of(x, y)
        inside = (row >= 0) & (row < geometry.rows) & (col >= 0) & (col < geometry.cols)
        flat = (row[inside] * geometry.cols + col[inside]).astype(np.int64)
        before = self.now - self.config.decay_time if self.config.decay_time > 0 else -np.inf
        z_in = z[inside]
        under = self._below_clearance(flat, z_in, before)
        ElevationStats.merge(self.window.layers, flat[under], z_in[under], stamp_ns * 1e-9, before)
        # Computed here, once per scan, so the costmap after the next mask is only a fusion away; the
        # obstacle hysteresis steps once per scan whoever reads the terms.
        self._terms = None
        self.elevation_terms()
        return ScanSummary(received=len(points), kept=int(bx.size), in_window=int(flat.size), non_finite=non_finite)

    def _below_clearance(self, flat: np.ndarray, z: np.ndarray, stale_before: float) -> np.ndarray:
        """Points at most the robot's clearance (max_point_height_m) above the lowest point within
        overhead_floor_radius of their cell, this scan's or a still-fresh earlier one's: tree crowns
        and branches the robot passes under stay out of the heights, even over cells no ring of the
        LiDAR reached the ground in, while a trunk, rock or wall rising from the ground stays in."""
        geometry = self.window.geometry
        size = geometry.rows * geometry.cols
        if self._floor is None or self._floor.size != size:
            self._floor = np.empty(size, np.float64)
        floor = self._floor
        floor.fill(np.inf)
        np.minimum.at(floor, flat, z)
        layers = self.window.layers
        fresh = layers["elevation_stamp"].reshape(-1) >= stale_before
        np.minimum(floor, layers["zmin"].reshape(-1), out=floor, where=fresh)
        if self._floor_kernel is not None:
            lowest = cv2.erode(floor.reshape(geometry.rows, geometry.cols).astype(np.float32), self._floor_kernel,
                               borderType=cv2.BORDER_CONSTANT, borderValue=np.inf).reshape(-1)[flat]
        else:
            lowest = floor[flat]
        return z <= lowest + self.terrain.max_point_height_m

    def update_mask(self, mask: np.ndarray, stamp_ns: int, odom_T_base: np.ndarray) -> int:
        """Add a group mask (HxW uint8 group ids, the camera's size) seen from odom_T_base;
        returns the number of cells it gave a cost."""
        mask = np.asarray(mask)
        camera = self.camera
        if mask.shape != (camera.height, camera.width):
            size = f"{mask.shape[1]}x{mask.shape[0]}" if mask.ndim == 2 else f"of shape {mask.shape}"
            raise InputRejected("mask_size", f"mask is {size}, the camera {camera.width}x{camera.height}")
        if mask.dtype != np.uint8:
            raise InputRejected("mask_type", f"mask must be uint8 group ids, got {mask.dtype}")
        self._begin(stamp_ns, self._last_mask_ns, "mask", odom_T_base)
        self._last_mask_ns = int(stamp_ns)
        pose = np.asarray(odom_T_base, np.float64)
        if self.config.projection == "elevation":
            groups, in_view = self.projector.on_surface(mask, self.window.geometry, pose, self.surface_heights())
        else:
            groups, in_view = self.projector.flat(mask, self.window.geometry, pose)
        cost = self.cost_table[groups]
        cost[groups == NOT_SEEN] = UNKNOWN
        known = in_view & (cost >= 0)
        semantic, stamps = self.window["semantic"], self.window["semantic_stamp"]
        semantic[known] = cost[known]
        stamps[known] = stamp_ns * 1e-9
        unseen_cost = self.config.unseen_in_view_cost
        if unseen_cost is not None:
            unseen = in_view & ~known
            semantic[unseen] = unseen_cost
            stamps[unseen] = stamp_ns * 1e-9 if unseen_cost != UNKNOWN else -np.inf
        return int(np.count_nonzero(known))

    def reset(self, stamp_ns: int = 0) -> None:
        """Forget every observation (after an odometry jump: they are in the old frame); the empty
        map is stamped `stamp_ns` (when it was known to be empty)."""
        self.window.clear()
        self._terms = None
        self._last_mask_ns = self._last_scan_ns = -1
        self.stamp_ns = int(stamp_ns)

    # -- outputs -----------------------------------------------------------------------------------
    def elevation_terms(self) -> TerrainTerms:
        """Slope, step, roughness and elevation cost of the window (cached until the next scan)."""
        if self._terms is None:
            w, c = self.window, self.config
            self._terms = terrain_terms(w["count"], w["mean"], w["m2"], w["zmin"], w["zmax"], w["count"] > 0,
                                        c.resolution, self.terrain, c.neighbourhood,
                                        int(round(c.obstacle_radius / c.resolution)), c.height_noise,
                                        int(round(c.bump_radius / c.resolution)), held=w["obstacle_core"],
                                        hold_fraction=self.terrain.obstacle_hold_fraction,
                                        grow_cells=int(round(self.terrain.obstacle_grow_radius / c.resolution)),
                                        hold_support=self.terrain.obstacle_hold_support)
            if self._terms.obstacle_core is not None:
                w["obstacle_core"][...] = self._terms.obstacle_core
        return self._terms

    def layer(self, name: str = "fused") -> np.ndarray:
        """int8 cost layer (rows x cols): 'fused', 'semantic' or 'elevation'."""
        if name == "semantic":
            return self.window["semantic"].copy()
        if name == "elevation":
            return self.elevation_terms().cost.copy()
        if name == "fused":
            return fuse(self.window["semantic"], self.elevation_terms().cost)
        raise ValueError(f"unknown layer {name!r}; use one of {', '.join(LAYER_NAMES)}")

    def grid(self, name: str = "fused") -> CostGrid:
        g = self.window.geometry
        return CostGrid(self.layer(name), g.resolution, g.origin_x, g.origin_y, self.config.frame, self.stamp_ns)

    def age(self, name: str = "semantic") -> np.ndarray:
        """Seconds since each cell's last observation ('semantic' or 'elevation'), inf if never."""
        stamps = self.window["semantic_stamp" if name == "semantic" else "elevation_stamp"]
        return self.now - stamps

    def heights(self) -> np.ndarray:
        """Mean height per cell (odom z), NaN where no return fell."""
        w = self.window
        return np.where(w["count"] > 0, w["mean"], np.nan)

    def surface_heights(self) -> np.ndarray:
        """Heights to project masks onto: measured cells as they are, gaps between LiDAR rings filled
        with the mean of the measured cells within `surface_fill_radius` (NaN beyond: the flat plane)."""
        w = self.window
        known = (w["count"] > 0).astype(np.float32)
        radius = int(round(self.config.surface_fill_radius / self.config.resolution))
        if radius <= 0:
            return self.heights()
        k = 2 * radius + 1
        weights = cv2.boxFilter(known, -1, (k, k), normalize=False, borderType=cv2.BORDER_CONSTANT)
        sums = cv2.boxFilter((w["mean"] * known).astype(np.float32), -1, (k, k), normalize=False,
                             borderType=cv2.BORDER_CONSTANT)
        with np.errstate(divide="ignore", invalid="ignore"):
            filled = np.where(weights > 0.5, sums / weights, np.nan)
        return np.where(known > 0, w["mean"], filled)
