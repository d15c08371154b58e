"""The camera's obstacle pass: analytic primitives against every pixel ray, on 8x8 pixel blocks.

Primitives go front to back. For each, only the blocks inside its projected bounding box are
considered, and of those only blocks that
  * still hold something farther than the primitive's near side (a per-block maximum depth), and
  * whose centre ray meets the primitive inflated by the block's angular size at that range
    (so no pixel ray of a rejected block can touch the real primitive).
The surviving blocks' pixel rays get the exact test, so the result equals testing every pixel.
Before the inflated test, a centre ray that passes far outside the primitive's bounding sphere
(grown by the inflation and a wide margin) is dropped: the inflated test would reject it too.

Blocks never interact, so the front-to-back sweep runs for all blocks at once: every (primitive,
block) pair is listed, and the sweep loops over a pair's place in its block's front-to-back list
(every block's first candidate together, then every second, ...), not over primitives. Each block
sees the same candidates, tests and updates, in the same order, as a sweep primitive by primitive.
"""
from __future__ import annotations

import itertools
import math
from typing import NamedTuple

import numpy as np

from ..geometry import invert_rigid
from .raycast import ELLIPSOID, VCYL, Primitives, ellipsoid_hits, horizontal_cylinder_hits, vertical_cylinder_hits
from .transforms import apply_transform, rotate_columns

BLOCK = 8
# A block centre ray passing farther than this from a primitive's bounding sphere (grown by the
# block's size) cannot meet the inflated primitive, float32 rounding included (a generous margin).
_CULL_MARGIN_M, _CULL_MARGIN_REL = 0.1, 0.02
_DENSE_AREA = 512  # boxes of more blocks than this are culled as dense masks


class SensorFrameCentres(NamedTuple):
    """The primitives' bounding-sphere centres seen from a sensor: x, y, z in the sensor frame, and distance."""

    sensor_from_world: np.ndarray  # 4x4, the inverse of the sensor's pose
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    dist: np.ndarray


def centres_in_sensor_frame(prims: Primitives, world_from_sensor: np.ndarray) -> SensorFrameCentres:
    """Bounding-sphere centres of `prims` in the frame of a sensor at `world_from_sensor` (4x4), for culling;
    shared by this pass and the LiDAR's."""
    sensor_from_world = invert_rigid(world_from_sensor)
    centres = apply_transform(sensor_from_world, np.stack([prims.cx, prims.cy, prims.bz], 1))
    x, y, z = centres[:, 0], centres[:, 1], centres[:, 2]
    return SensorFrameCentres(sensor_from_world, x, y, z, np.sqrt(x * x + y * y + z * z))


class ObstaclePass:
    def __init__(self, prims: Primitives, intrinsics, width_pad: int, height_pad: int, far: float):
        self.prims = prims
        self.k = intrinsics
        self.far = far
        self.wb, self.hb = width_pad // BLOCK, height_pad // BLOCK
        self.height_pad = height_pad
        half = (BLOCK - 1) / 2.0
        # Block centres in pixel-order coordinates: u = bu*B + half, j = bj*B + half, v = H_pad-1-j.
        bu, bj = np.meshgrid(np.arange(self.wb), np.arange(self.hb), indexing="ij")
        uc = bu * BLOCK + half
        vc = height_pad - 1 - (bj * BLOCK + half)
        centre = self._unit(uc, vc)
        corner_cos = np.min([np.sum(centre * self._unit(uc + du, vc + dv), axis=0)
                             for du in (-half, half) for dv in (-half, half)], axis=0)
        self.block_tan = math.tan(math.acos(float(np.clip(corner_cos.min(), -1.0, 1.0))))
        self.centre_rays = centre.reshape(3, -1).astype(np.float32)
        # Pixel-order indices of each block's 64 pixels; block b = bu * hb + bj.
        pixel = np.arange(width_pad * height_pad, dtype=np.int32).reshape(self.wb, BLOCK, self.hb, BLOCK)
        self.block_pixels = np.ascontiguousarray(pixel.transpose(0, 2, 1, 3)).reshape(-1, BLOCK * BLOCK)
        self.corners = prims.box_corners()
        self.params = _float32_params(prims)

    def _unit(self, u, v):
        k = self.k
        rays = np.stack([(u - k.cx) / k.fx, (v - k.cy) / k.fy, np.ones_like(u, dtype=float)], 0)
        return rays / np.linalg.norm(rays, axis=0, keepdims=True)

    def run(self, pose: np.ndarray, dirs: np.ndarray, t: np.ndarray, prim: np.ndarray) -> None:
        """Update ranges `t` and primitive ids `prim` (pixel order) with the obstacles' hits."""
        prims = self.prims
        if len(prims) == 0:
            return
        k = self.k
        inv, x, y, z, dist = centres_in_sensor_frame(prims, pose)
        bound = prims.bound
        candidates = (z > -bound) & (dist - bound < self.far)
        u0, u1 = _extent(x, z, bound, k.fx, k.cx, k.width)
        v0, v1 = _extent(y, z, bound, k.fy, k.cy, k.height)
        # Tighter: the projected bounding box, where all its corners lie in front of the camera.
        corners = apply_transform(inv, self.corners)
        cz = corners[..., 2]
        front = cz.min(axis=1) > 0.05
        if front.any():
            cu = k.fx * corners[front, :, 0] / cz[front] + k.cx
            cv = k.fy * corners[front, :, 1] / cz[front] + k.cy
            u0[front] = np.maximum(u0[front], np.clip(np.floor(cu.min(1)), 0, k.width))
            u1[front] = np.minimum(u1[front], np.clip(np.ceil(cu.max(1)) + 1, 0, k.width))
            v0[front] = np.maximum(v0[front], np.clip(np.floor(cv.min(1)), 0, k.height))
            v1[front] = np.minimum(v1[front], np.clip(np.ceil(cv.max(1)) + 1, 0, k.height))
        candidates &= (u1 > u0) & (v1 > v0)
        ids = np.nonzero(candidates)[0]
        if ids.size == 0:
            return
        nearest = dist - bound
        order = ids[np.argsort(nearest[ids], kind="stable")]
        # Block ranges of the boxes (pixel rows are stored bottom-up: j = H_pad - 1 - v).
        box = (u0[order] // BLOCK, -(-u1[order] // BLOCK), (self.height_pad - v1[order]) // BLOCK,
               -(-(self.height_pad - v0[order]) // BLOCK))
        block_far = t.reshape(self.wb, BLOCK, self.hb * BLOCK).max(axis=1).reshape(-1, BLOCK).max(axis=1)
        nearest32 = nearest.astype(np.float32)
        origin = tuple(float(c) for c in pose[:3, 3])
        grow = (dist + bound) * self.block_tan
        frame = _Frame(self, pose, origin, dist, bound, grow, block_far, nearest32)
        # (rank in front-to-back order, block) of the pairs left by the cheap tests; big boxes
        # (mostly primitives beside the camera, whose box is the whole image) are tested densely.
        area = (box[1] - box[0]) * (box[3] - box[2])
        big = area > _DENSE_AREA
        small = np.nonzero(~big)[0]
        rank, block = _box_pairs(small, box[0][small], (box[1] - box[0])[small], box[2][small],
                                 (box[3] - box[2])[small], self.hb)
        keep = frame.cheap_tests(order[rank], block)
        rank, block = rank[keep], block[keep]
        if big.any():
            dense_rank, dense_block = frame.dense_tests(order, np.nonzero(big)[0], box)
            rank, block = np.concatenate([rank, dense_rank]), np.concatenate([block, dense_block])
        pair_prim = order[rank]
        # The exact (float32) inflated test on the block centre rays, where the camera is outside.
        test = np.nonzero(frame.outside[pair_prim])[0]
        if test.size:
            p, b = pair_prim[test], block[test]
            bd = frame.block_dirs
            grown = _batched_hits(self.params, p, origin, np.take(bd[0], b), np.take(bd[1], b), np.take(bd[2], b),
                                  grow.astype(np.float32)[p])
            keep = np.ones(rank.size, bool)
            keep[test] = grown < np.inf
            rank, block = rank[keep], block[keep]
        if rank.size == 0:
            return
        self._sweep(origin, dirs, t, prim, block_far, nearest32, order, rank, block)

    def _sweep(self, origin, dirs, t, prim, block_far, nearest32, order, rank, block):
        """Front-to-back updates, every block at once, one candidate rank at a time."""
        by_block = np.argsort(block * np.int64(order.size) + rank)  # per block, front to back
        sorted_block = block[by_block]
        first = np.ones(by_block.size, bool)
        first[1:] = sorted_block[1:] != sorted_block[:-1]
        start = np.maximum.accumulate(np.where(first, np.arange(by_block.size), 0))
        place = np.arange(by_block.size) - start  # the pair's place among its block's candidates
        by_place = by_block[np.argsort(place, kind="stable")]
        bounds = np.concatenate([[0], np.cumsum(np.bincount(place))])
        kinds = self.params["kind"]
        for r0, r1 in itertools.pairwise(bounds):
            pairs = by_place[r0:r1]  # at most one per block
            b = block[pairs]
            ids = order[rank[pairs]]
            live = np.nonzero(np.take(block_far, b) > np.take(nearest32, ids))[0]
            if live.size == 0:
                continue
            b, ids = b[live], ids[live]
            kind = kinds[ids]
            present = np.unique(kind)
            for k in present:  # the pairs of one place lie in distinct blocks: any order will do
                sel = slice(None) if present.size == 1 else np.nonzero(kind == k)[0]
                bk, ik = b[sel], ids[sel]
                pixels = self.block_pixels[bk]
                current = np.take(t, pixels)
                ti = _hits_of_kind(self.params, int(k), ik[:, None], origin, np.take(dirs[0], pixels),
                                   np.take(dirs[1], pixels), np.take(dirs[2], pixels), np.float32(0.0))
                closer = ti < current
                np.copyto(current, ti, where=closer)
                which = np.flatnonzero(closer)
                hit = np.take(pixels, which)
                t[hit] = np.take(ti, which)
                prim[hit] = np.take(ik, which // (BLOCK * BLOCK))
                block_far[bk] = current.max(axis=1)


class _Frame:
    """Per-frame culling data of an obstacle pass."""

    def __init__(self, owner: ObstaclePass, pose, origin, dist, bound, grow, block_far, nearest32):
        self.owner = owner
        self.dist, self.block_far, self.nearest32 = dist, block_far, nearest32
        self.outside = dist > bound + grow + 0.05  # the camera is outside the inflated primitive
        self.block_dirs = rotate_columns(pose[:3, :3], owner.centre_rays)
        # Cheap bound first: the centre ray against the bounding sphere, grown and with a margin.
        self.reach = bound + 1.5 * grow + _CULL_MARGIN_M + _CULL_MARGIN_REL * dist
        self.cone = self.outside & (dist > self.reach)  # the cone test applies
        prims, o = owner.prims, origin
        self.towards = np.stack([prims.cx - o[0], prims.cy - o[1], prims.bz - o[2]], 1)

    def _cone_miss(self, p, along):
        dist, reach = self.dist[p], self.reach[p]
        return self.cone[p] & ((along <= 0) | (dist * dist - along * along > reach * reach))

    def cheap_tests(self, p, b) -> np.ndarray:
        """Pairs (primitive p, block b) that may hold a hit: the block is farther, the cone test passes."""
        live = np.take(self.block_far, b) > np.take(self.nearest32, p)
        w, d = self.towards[p], self.block_dirs
        along = np.take(d[0], b) * w[:, 0] + np.take(d[1], b) * w[:, 1] + np.take(d[2], b) * w[:, 2]
        return live & ~self._cone_miss(p, along)

    def dense_tests(self, order, ranks, box):
        """(rank, block) pairs of the given ranks' boxes passing the cheap tests, tested on all blocks at once."""
        owner = self.owner
        p = order[ranks]
        inside = np.zeros((ranks.size, owner.wb, owner.hb), bool)
        for row, r in enumerate(ranks):
            inside[row, box[0][r]:box[1][r], box[2][r]:box[3][r]] = True
        inside = inside.reshape(ranks.size, -1)
        inside &= self.block_far[None, :] > self.nearest32[p, None]
        w, d = self.towards[p], self.block_dirs
        along = w[:, 0:1] * d[0] + w[:, 1:2] * d[1] + w[:, 2:3] * d[2]
        inside &= ~self._cone_miss(p[:, None], along)
        row, block = np.nonzero(inside)
        return ranks[row], block


def _box_pairs(owner, u_start, u_count, j_start, j_count, hb):
    """(owner, block) for every block of every owner's box of u_count x j_count blocks, in owner order."""
    area = u_count * j_count
    total = int(area.sum())
    first = np.repeat(np.cumsum(area) - area, area)
    local = np.arange(total) - first
    rows = np.repeat(j_count, area)
    block = (np.repeat(u_start, area) + local // rows) * hb + np.repeat(j_start, area) + local % rows
    return np.repeat(owner, area), block


def _float32_params(prims: Primitives) -> dict:
    """The primitives' parameters in float32, as the per-primitive tests round them."""
    f = {name: getattr(prims, name).astype(np.float32) for name in ("cx", "cy", "cz", "z0", "z1", "a", "b", "yaw")}
    # cos/sin exactly as a one-primitive call computes them (float32 scalars).
    f["cos_yaw"] = np.array([np.cos(v) for v in f["yaw"]], np.float32).reshape(-1)
    f["sin_yaw"] = np.array([np.sin(v) for v in f["yaw"]], np.float32).reshape(-1)
    f["kind"] = prims.kind
    return f


def _batched_hits(params, ids, origin, dx, dy, dz, grow):
    """Hit distances of primitives `ids` (one per ray), inflated by `grow` metres."""
    out = np.full(dx.shape, np.inf, np.float32)
    kinds = params["kind"][ids]
    for kind in np.unique(kinds):
        sel = np.nonzero(kinds == kind)[0]
        out[sel] = _hits_of_kind(params, int(kind), ids[sel], origin, dx[sel], dy[sel], dz[sel], grow[sel])
    return out


def _hits_of_kind(params, kind, i, origin, dx, dy, dz, grow):
    """Rays against primitives `i` of one kind (float32 throughout, as a one-primitive test computes)."""
    ox, oy, oz = (np.float32(v) for v in origin)

    def p(name):
        return params[name][i]

    if kind == VCYL:
        return vertical_cylinder_hits(ox - p("cx"), oy - p("cy"), oz, dx, dy, dz, p("a") + grow, p("z0") - grow,
                                      p("z1") + grow)
    if kind == ELLIPSOID:
        return ellipsoid_hits(ox - p("cx"), oy - p("cy"), oz - p("cz"), dx, dy, dz, p("a") + grow, p("b") + grow)
    return horizontal_cylinder_hits(ox - p("cx"), oy - p("cy"), oz - p("cz"), dx, dy, dz, p("a") + grow,
                                    p("b") + grow, p("cos_yaw"), p("sin_yaw"))


def _extent(a, z, bound, focal, centre, size):
    """Pixel range [lo, hi) covering a sphere's projection along one image axis."""
    rho = np.sqrt(a * a + z * z)
    ahead = z > bound * 1.001
    half = np.arcsin(np.clip(bound / np.maximum(rho, 1e-9), 0.0, 1.0))
    angle = np.arctan2(a, z)
    lim = np.pi / 2 - 1e-3
    lo_angle = angle - half
    hi_angle = angle + half
    lo = np.where(lo_angle <= -lim, -np.inf, centre + focal * np.tan(np.clip(lo_angle, -lim, lim)))
    hi = np.where(hi_angle >= lim, np.inf, centre + focal * np.tan(np.clip(hi_angle, -lim, lim)))
    lo = np.where(ahead, lo, -np.inf)
    hi = np.where(ahead, hi, np.inf)
    lo_px = np.clip(np.floor(lo), 0, size).astype(np.int64)
    hi_px = np.clip(np.ceil(hi) + 1, 0, size).astype(np.int64)
    return lo_px, hi_px
