"""A spinning multi-beam LiDAR (default: 16 beams, +-15 degrees, 0.2 degree azimuth step, 100 m).

`scan(pose)` returns an (N, 5) float32 array x, y, z, intensity, ring in the `lidar` frame
(x forward, y left, z up), ordered by azimuth then ring; ring 0 is the lowest beam. Beams that
return nothing (sky, beyond range, most hits on water) are dropped, as a Velodyne driver does.
Range noise is Gaussian along the beam, from the scanner's own seeded generator.
"""
from __future__ import annotations

import math

import numpy as np

from ..geometry import base_from_lidar
from ..robots import LidarMount, LidarSpec
from .appearance import REFLECTIVITY
from .obstacle_pass import centres_in_sensor_frame
from .raycast import TerrainCaster, intersect, normals, primitives_of
from .transforms import Pose3D, rotate_columns
from .world import WATER, World

LIDAR_FRAME = "lidar"


# The LiDAR's frame in base_link (its rotation from the angles or the quaternion).
base_to_lidar = base_from_lidar


def lidar_pose(robot_pose: Pose3D, mount: LidarMount) -> np.ndarray:
    """4x4 transform of the lidar frame in the world for a robot pose."""
    return robot_pose.matrix() @ base_to_lidar(mount)


def beam_elevations(spec: LidarSpec) -> np.ndarray:
    """Beam elevations in radians, lowest first (ring order)."""
    if spec.beams == 1:
        return np.array([math.radians(spec.vertical_min_deg)])
    return np.radians(np.linspace(spec.vertical_min_deg, spec.vertical_max_deg, spec.beams))


class Lidar:
    """Ray-casts a LiDAR scan against a world's height field and obstacles."""

    def __init__(self, world: World, spec: LidarSpec = LidarSpec(), mount: LidarMount = LidarMount(),
                 seed: int = 0, noise: bool = True):
        self.world = world
        self.spec = spec
        self.mount = mount
        self.noise = noise and spec.range_noise_std > 0
        self.rng = np.random.default_rng([int(seed), 8001])
        self.elevations = beam_elevations(spec)
        count = int(round(360.0 / spec.azimuth_step_deg))
        self.azimuths = np.radians(np.arange(count) * (360.0 / count))
        az, el = np.meshgrid(self.azimuths, self.elevations, indexing="ij")  # azimuth-major
        self._dirs = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], 0).reshape(3, -1)
        self._dirs = self._dirs.astype(np.float32)
        self._ring = np.tile(np.arange(spec.beams, dtype=np.float32), count)
        self.caster = TerrainCaster(world, spec.max_range, azimuth_step=math.radians(0.5), relative_step=0.02,
                                    refinements=2)
        self.prims = primitives_of(world)
        self.last_classes = np.zeros(0, np.uint8)  # RUGD class of each point of the last scan

    def scan(self, robot_pose: Pose3D) -> np.ndarray:
        return self.scan_from(lidar_pose(robot_pose, self.mount))

    def scan_from(self, world_from_lidar: np.ndarray) -> np.ndarray:
        """Scan from a lidar pose in the world (4x4): (N, 5) float32 x, y, z, intensity, ring."""
        spec = self.spec
        origin = world_from_lidar[:3, 3].astype(np.float64)
        dirs = rotate_columns(world_from_lidar[:3, :3], self._dirs)
        t = self.caster.cast(origin, dirs[0], dirs[1], dirs[2], full_circle=True)
        prim = np.full(t.shape, -1, np.int32)
        self._cast_obstacles(world_from_lidar, dirs, t, prim)
        keep = np.nonzero((t <= spec.max_range) & (t >= spec.min_range))[0]
        t_keep = t[keep]
        px = origin[0] + t_keep * dirs[0, keep]
        py = origin[1] + t_keep * dirs[1, keep]
        pz = origin[2] + t_keep * dirs[2, keep]
        on_obstacle = prim[keep] >= 0
        classes = self.world.class_at(px, py)
        classes[on_obstacle] = self.prims.class_id[prim[keep][on_obstacle]]
        # Incidence: terrain normal from the height gradient, or the primitive's normal.
        nx, ny, nz = self._terrain_normals(px, py)
        if on_obstacle.any():
            ids = prim[keep][on_obstacle]
            ox, oy, oz = normals(self.prims, ids, px[on_obstacle], py[on_obstacle], pz[on_obstacle])
            nx[on_obstacle], ny[on_obstacle], nz[on_obstacle] = ox, oy, oz
        d = dirs[:, keep]
        cos_i = np.abs(nx * d[0] + ny * d[1] + nz * d[2])
        intensity = 255.0 * REFLECTIVITY[classes] * (0.25 + 0.75 * cos_i)
        random = self.rng.standard_normal(keep.size).astype(np.float32) if self.noise else None
        returns = np.ones(keep.size, bool)
        water = np.nonzero((classes == WATER) & ~on_obstacle)[0]
        if water.size:
            returns[water] = self.rng.uniform(0.0, 1.0, water.size) < spec.water_return_probability
        rng_m = t_keep if random is None else t_keep + np.float32(spec.range_noise_std) * random
        sel = np.nonzero(returns & (rng_m >= spec.min_range) & (rng_m <= spec.max_range))[0]
        local = self._dirs[:, keep[sel]] * rng_m[sel]
        out = np.empty((sel.size, 5), np.float32)
        out[:, 0:3] = local.T
        out[:, 3] = np.clip(intensity[sel], 0.0, 255.0)
        out[:, 4] = self._ring[keep[sel]]
        self.last_classes = classes[sel]
        return out

    def _terrain_normals(self, px, py):
        e = np.float32(0.1)
        world = self.world
        gx = (world.height_at(px + e, py) - world.height_at(px - e, py)) / (2 * e)
        gy = (world.height_at(px, py + e) - world.height_at(px, py - e)) / (2 * e)
        norm = np.sqrt(gx * gx + gy * gy + 1.0)
        return -gx / norm, -gy / norm, 1.0 / norm

    def _cast_obstacles(self, pose, dirs, t, prim) -> None:
        prims = self.prims
        if len(prims) == 0:
            return
        spec = self.spec
        _, x, y, z, dist = centres_in_sensor_frame(prims, pose)
        bound = prims.bound
        horizontal = np.hypot(x, y)
        reach = np.arcsin(np.clip(bound / np.maximum(dist, 1e-9), 0.0, 1.0))
        elevation = np.arctan2(z, horizontal)
        low, high = self.elevations[0], self.elevations[-1]
        candidates = (dist - bound < spec.max_range) & (elevation + reach >= low) & (elevation - reach <= high)
        count = self.azimuths.size
        beams = self.elevations.size
        step = 2 * np.pi / count
        centre_az = np.arctan2(y, x)
        origin = tuple(float(c) for c in pose[:3, 3])
        ids = np.nonzero(candidates)[0]
        if ids.size == 0:
            return
        # Every (primitive, azimuth column, beam) triple within the primitive's angular reach, in one batch.
        wide = (dist[ids] <= bound[ids] * 1.001) | (reach[ids] > np.pi / 2 - 1e-3)
        lo = np.where(wide, 0, np.floor((centre_az[ids] - reach[ids]) / step).astype(np.int64) - 1)
        hi = np.where(wide, count - 1, np.ceil((centre_az[ids] + reach[ids]) / step).astype(np.int64) + 1)
        b_lo = np.where(wide, 0, np.searchsorted(self.elevations, elevation[ids] - reach[ids] - 1e-3))
        b_hi = np.where(wide, beams, np.searchsorted(self.elevations, elevation[ids] + reach[ids] + 1e-3))
        pair_prim, pair_col = _ragged(ids, lo, hi - lo + 1)
        pair_col %= count
        owner = np.searchsorted(ids, pair_prim)
        pair_prim, pair_beam = _ragged(pair_prim, b_lo[owner], (b_hi - b_lo)[owner], pair_col)
        ray = pair_beam[0] * beams + pair_beam[1]
        ti = intersect(prims, pair_prim, origin, dirs[0, ray], dirs[1, ray], dirs[2, ray])
        hit = np.nonzero(ti < t[ray])[0]
        if hit.size == 0:
            return
        ray, ti, pair_prim = ray[hit], ti[hit], pair_prim[hit]
        np.minimum.at(t, ray, ti)
        won = ti == t[ray]
        prim[ray[won]] = pair_prim[won]


def _ragged(owner: np.ndarray, start: np.ndarray, length: np.ndarray, carry: np.ndarray | None = None):
    """Expand each owner into `length` consecutive values from `start` (vectorised).

    Returns (owner repeated, values), or with `carry` (owner repeated, (carry repeated, values)).
    """
    length = np.maximum(length, 0)
    first = np.repeat(np.cumsum(length) - length, length)
    values = np.repeat(start, length) + np.arange(int(length.sum())) - first
    if carry is None:
        return np.repeat(owner, length), values
    return np.repeat(owner, length), (np.repeat(carry, length), values)
