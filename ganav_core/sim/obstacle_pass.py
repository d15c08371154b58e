"""The camera's obstacle pass: analytic primitives against every pixel ray, on 8x8 pixel blocks.

Primitives go front to back. For each, only the blocks inside its projected bounding box are
considered, and of those only blocks that
  * still hold something farther than the primitive's near side (a per-block maximum depth), and
  * whose centre ray meets the primitive inflated by the block's angular size at that range
    (so no pixel ray of a rejected block can touch the real primitive).
The surviving blocks' pixel rays get the exact test, so the result equals testing every pixel.
"""
from __future__ import annotations

import math

import numpy as np

from .raycast import Primitives, intersect, intersect_grown
from .transforms import apply_transform, invert, rotate_columns

BLOCK = 8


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
        inv = invert(pose)
        centres = apply_transform(inv, np.stack([prims.cx, prims.cy, prims.bz], 1))
        x, y, z = centres[:, 0], centres[:, 1], centres[:, 2]
        bound = prims.bound
        dist = np.sqrt(x * x + y * y + z * z)
        candidates = (z > -bound) & (dist - bound < self.far)
        u0, u1 = _extent(x, z, bound, k.fx, k.cx, k.width)
        v0, v1 = _extent(y, z, bound, k.fy, k.cy, k.height)
        # Tighter: the projected bounding box, where all its corners lie in front of the camera.
        corners = apply_transform(inv, prims.box_corners())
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
        origin = tuple(float(c) for c in pose[:3, 3])
        shape4 = (self.wb, BLOCK, self.hb, BLOCK)
        dx4, dy4, dz4 = (d.reshape(shape4) for d in dirs)
        t4 = t.reshape(shape4)
        p4 = prim.reshape(shape4)
        block_far = t4.max(axis=(1, 3))
        block_dirs = rotate_columns(pose[:3, :3], self.centre_rays).reshape(3, self.wb, self.hb)
        # Block ranges of the boxes (pixel rows are stored bottom-up: j = H_pad - 1 - v).
        bu0 = (u0 // BLOCK).astype(np.int64)
        bu1 = -(-u1 // BLOCK).astype(np.int64)
        bj0 = ((self.height_pad - v1) // BLOCK).astype(np.int64)
        bj1 = -(-(self.height_pad - v0) // BLOCK).astype(np.int64)
        for i in ids[np.argsort(nearest[ids], kind="stable")]:
            cols = slice(int(bu0[i]), int(bu1[i]))
            rows = slice(int(bj0[i]), int(bj1[i]))
            keep = block_far[cols, rows] > np.float32(nearest[i])
            if not keep.any():
                continue
            grow = (dist[i] + bound[i]) * self.block_tan
            if dist[i] > bound[i] + grow + 0.05:  # the camera is outside the inflated primitive
                bd = block_dirs[:, cols, rows]
                keep &= np.isfinite(intersect_grown(prims, i, grow, origin, bd[0], bd[1], bd[2]))
            sel_u, sel_j = np.nonzero(keep)
            if sel_u.size == 0:
                continue
            sel_u += cols.start
            sel_j += rows.start
            ti = intersect(prims, i, origin, dx4[sel_u, :, sel_j, :], dy4[sel_u, :, sel_j, :], dz4[sel_u, :, sel_j, :])
            current = t4[sel_u, :, sel_j, :]
            closer = ti < current
            if not closer.any():
                continue
            updated = np.where(closer, ti, current)
            t4[sel_u, :, sel_j, :] = updated
            p4[sel_u, :, sel_j, :] = np.where(closer, np.int32(i), p4[sel_u, :, sel_j, :])
            block_far[sel_u, sel_j] = updated.max(axis=(1, 2))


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
