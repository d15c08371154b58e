"""Vectorised ray casting against the height field and the analytic obstacle primitives.

Height field: rays are grouped by azimuth. For each azimuth of a fine fan we sample the
terrain profile at radial distances r_k and take the running maximum of its elevation slope
(h_k - o_z) / r_k. A ray of slope s = d_z / |d_xy| first meets the ground in the first
interval where that running maximum reaches s (one sorted search for all rays), so terrain
bumps occlude what is behind them. Two regula-falsi steps on the ray's own exact profile then
place the hit; on planar ground the result is exact.

Primitives (vertical cylinders, ellipsoids, horizontal cylinders) are intersected analytically.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .world import KIND_ID, World

VCYL, ELLIPSOID, HCYL = 0, 1, 2
_KEY_OFFSET = 4096.0  # separates the azimuth rows in the flattened search key
_SLOPE_CLAMP = 1000.0


def radial_samples(r_max: float, near_step: float = 0.1, relative_step: float = 0.02, r_min: float = 0.05):
    """Radial distances: `near_step` apart up to near_step/relative_step, then growing geometrically."""
    knee = near_step / relative_step
    near = np.arange(r_min, min(knee, r_max), near_step)
    far = []
    r = near[-1] if near.size else r_min
    while r < r_max:
        r = r * (1.0 + relative_step)
        far.append(min(r, r_max))
    return np.concatenate([near, np.array(far)]).astype(np.float32)


class TerrainCaster:
    """Casts many rays from one origin against a world's height field."""

    def __init__(self, world: World, r_max: float, azimuth_step: float, near_step: float = 0.1,
                 relative_step: float = 0.02, refinements: int = 1):
        self.world = world
        self.radii = radial_samples(r_max, near_step, relative_step)
        self.azimuth_step = float(azimuth_step)
        self.refinements = refinements
        self.r_max = float(r_max)
        self._radii_tiled = np.zeros(0, np.float32)

    def _radii_rows(self, count: int) -> np.ndarray:
        """(0, radii...) repeated for `count` profiles, as the flattened profile arrays lay them out."""
        width = self.radii.size + 1
        if self._radii_tiled.size < count * width:
            self._radii_tiled = np.tile(np.concatenate([np.zeros(1, np.float32), self.radii]), count)
        return self._radii_tiled[: count * width]

    def cast(self, origin, dx, dy, dz, full_circle: bool = False) -> np.ndarray:
        """Distance t along each (unit) ray to the first ground hit; inf where none within r_max."""
        world = self.world
        ox, oy, oz = (float(v) for v in origin)
        dx = np.asarray(dx, np.float32)
        dy = np.asarray(dy, np.float32)
        dz = np.asarray(dz, np.float32)
        dxy = np.sqrt(dx * dx + dy * dy)
        np.maximum(dxy, np.float32(1e-6), out=dxy)
        slope = dz / dxy
        step = self.azimuth_step
        if full_circle:
            start, centre = -np.pi, 0.0
            count = int(np.ceil(2 * np.pi / step)) + 2
            rel = np.arctan2(dy, dx)
        else:
            # Azimuths relative to the mean direction, so a fan narrower than 180 degrees never wraps.
            centre = float(np.arctan2(dy.mean(), dx.mean()))
            cos_c, sin_c = np.float32(np.cos(centre)), np.float32(np.sin(centre))
            rel = np.arctan2(dy * cos_c - dx * sin_c, dx * cos_c + dy * sin_c)
            start = float(rel.min()) - step
            count = int(np.ceil((float(rel.max()) - start) / step)) + 2
        # Profiles: column 0 is the origin itself (r = 0), then the radial samples.
        angles = (start + centre + step * np.arange(count)).astype(np.float32)
        radii = self.radii
        px = ox + np.cos(angles)[:, None] * radii[None, :]
        py = oy + np.sin(angles)[:, None] * radii[None, :]
        heights = np.empty((count, radii.size + 1), np.float32)
        heights[:, 0] = world.height_at(ox, oy)
        heights[:, 1:] = world.height_at(px, py)
        elevation = np.empty(heights.shape, np.float64)
        elevation[:, 0] = -_SLOPE_CLAMP
        np.clip((heights[:, 1:] - oz) / radii[None, :], -_SLOPE_CLAMP, _SLOPE_CLAMP, out=elevation[:, 1:])
        horizon = np.maximum.accumulate(elevation, axis=1)
        # Rays above every profile's horizon see no ground: their query is +inf (no hit, and cheap).
        # The search and the hit placement run on whole arrays; a ray's own values never depend on
        # the others, so this equals working on the candidates only.
        above = slope > horizon[:, -1].max()
        if above.all():
            return np.full(dx.shape, np.inf, np.float32)
        fan = ((rel - np.float32(start)) * np.float32(1.0 / step) + np.float32(0.5)).astype(np.int32)
        np.clip(fan, 0, count - 1, out=fan)
        width = radii.size + 1
        horizon += np.arange(count, dtype=np.float64)[:, None] * _KEY_OFFSET
        query = np.clip(slope, -_SLOPE_CLAMP + 1, _SLOPE_CLAMP - 1).astype(np.float64)
        query += fan * np.float64(_KEY_OFFSET)
        query[above] = np.inf
        flat_hi = first_at_least(horizon.ravel(), query)
        # One gather fetches what placing the hit needs: (height, radius) at flat_hi - 1 and
        # flat_hi. A ray whose first key at or above it starts the next row (or is past the end)
        # stays above its own profile's horizon: radius inf marks it.
        length = count * width
        found = np.empty((length + 1, 4), np.float32)
        radii_rows = self._radii_rows(count)
        found[1:, 0] = heights.ravel()
        found[1:, 1] = radii_rows
        found[:-1, 2] = heights.ravel()
        found[:-1, 3] = radii_rows
        found[0, :2] = 0.0
        found[length, 2] = 0.0
        found[::width, 3] = np.inf
        found = np.take(found.view(np.complex128).ravel(), flat_hi).view(np.float32).reshape(-1, 4)
        h_lo, r_lo, h_hi, r_hi = found.T
        hit = r_hi < np.inf
        if not hit.any():
            return np.full(dx.shape, np.inf, np.float32)
        with np.errstate(all="ignore"):  # rays without a hit compute garbage that is dropped below
            g_hi = oz + slope * r_hi - h_hi
            g_lo = oz + slope * r_lo - h_lo
            inv = 1.0 / dxy
            if not self.refinements:
                return np.where(hit, _secant(r_lo, r_hi, g_lo, g_hi) * inv, np.float32(np.inf))
        t = np.full(dx.shape, np.inf, np.float32)
        cand = np.nonzero(hit)[0]
        r_lo, r_hi, g_lo, g_hi, s, inv = r_lo[cand], r_hi[cand], g_lo[cand], g_hi[cand], slope[cand], inv[cand]
        cos_a = np.take(dx, cand) * inv
        sin_a = np.take(dy, cand) * inv
        for _ in range(self.refinements):
            r_mid = _secant(r_lo, r_hi, g_lo, g_hi)
            g_mid = oz + s * r_mid - world.height_at(ox + r_mid * cos_a, oy + r_mid * sin_a)
            above = g_mid > 0
            below = ~above
            np.copyto(r_lo, r_mid, where=above)
            np.copyto(g_lo, g_mid, where=above)
            np.copyto(r_hi, r_mid, where=below)
            np.copyto(g_hi, g_mid, where=below)
        t[cand] = _secant(r_lo, r_hi, g_lo, g_hi) * inv
        return t


def first_at_least(keys: np.ndarray, queries: np.ndarray) -> np.ndarray:
    """`np.searchsorted(keys, queries, side="left")` for sorted float64 keys, faster on queries
    that mostly follow each other closely (as pixel rays in a column do).

    `np.interp` looks each query up starting from the previous answer; interpolating the key
    indices gives j with keys'[j] <= q < keys'[j + 1] up to one step of rounding (fixed by one
    comparison). With keys' = the float64 just above each key, j + 1 counts the keys < q: the
    left insertion point.
    """
    if queries.size < keys.size:  # preparing the keys would cost more than it saves
        return np.searchsorted(keys, queries, side="left")
    # keys < q exactly when the next float64 above the key is <= q; +0.0 first so -0.0 steps up too.
    above = keys + 0.0
    bits = above.view(np.int64)
    bits += np.where(bits >= 0, np.int64(1), np.int64(-1))
    j = np.interp(queries, above, np.arange(keys.size, dtype=np.float64)).astype(np.int64)
    j -= np.take(above, j) > queries
    j += 1
    return j


def _secant(r_lo, r_hi, g_lo, g_hi):
    # g_lo > 0 >= g_hi by construction, so the fraction lies in [0, 1].
    frac = g_lo / (g_lo - g_hi + np.float32(1e-12))
    return r_lo + (r_hi - r_lo) * frac


@dataclass(frozen=True)
class Primitives:
    """Render/cast primitives of a world's obstacles (struct of arrays).

    VCYL: axis (cx, cy) from z0 to z1, radius a. ELLIPSOID: centre (cx, cy, cz), horizontal
    radius a, vertical half axis b. HCYL: centre (cx, cy, cz), axis along yaw, radius a,
    half length b. Bounding sphere (cx, cy, bz) radius bound, for culling.
    """

    kind: np.ndarray
    class_id: np.ndarray
    obstacle: np.ndarray
    part: np.ndarray  # 0 = trunk/body, 1 = tree crown
    cx: np.ndarray
    cy: np.ndarray
    cz: np.ndarray
    z0: np.ndarray
    z1: np.ndarray
    a: np.ndarray
    b: np.ndarray
    yaw: np.ndarray
    bz: np.ndarray
    bound: np.ndarray
    box_min: np.ndarray  # (P, 3) axis-aligned bounding box
    box_max: np.ndarray

    def __len__(self) -> int:
        return int(self.kind.size)

    def box_corners(self) -> np.ndarray:
        """(P, 8, 3) corners of each primitive's bounding box."""
        pick = np.array([[(i >> k) & 1 for k in range(3)] for i in range(8)], bool)
        return np.where(pick[None], self.box_max[:, None, :], self.box_min[:, None, :])


def primitives_of(world: World) -> Primitives:
    """The world's primitives, built once and kept on the world."""
    cached = getattr(world, "_primitives", None)
    if cached is None:
        cached = build_primitives(world)
        world._primitives = cached
    return cached


def build_primitives(world: World) -> Primitives:
    obs = world.obstacles
    rows = []
    for i in range(len(obs)):
        kind = int(obs.kind[i])
        x, y, z, r, h = obs.x[i], obs.y[i], obs.z[i], obs.radius[i], obs.height[i]
        cls = int(obs.class_id[i])
        if kind in (KIND_ID["tree"], KIND_ID["pole"]):
            # A trunk ends a quarter of the way into its crown, where the crown hides it from all sides.
            top = z + (h if kind == KIND_ID["pole"] or obs.crown_radius[i] <= 0
                       else obs.crown_base[i] + 0.25 * (h - obs.crown_base[i]))
            # Sunk 0.3 m so sloped ground never shows a gap under the trunk.
            rows.append((VCYL, cls, i, 0, x, y, z, z - 0.3, top, r, 0.0, 0.0))
            if kind == KIND_ID["tree"] and obs.crown_radius[i] > 0:
                half = 0.5 * (h - obs.crown_base[i])
                rows.append((ELLIPSOID, cls, i, 1, x, y, z + obs.crown_base[i] + half, 0, 0,
                             obs.crown_radius[i], half, 0.0))
        elif kind == KIND_ID["log"]:
            rows.append((HCYL, cls, i, 0, x, y, z + 0.8 * r, 0, 0, r, 0.5 * obs.length[i], obs.yaw[i]))
        elif kind == KIND_ID["rock"]:
            rows.append((ELLIPSOID, cls, i, 0, x, y, z, 0, 0, r, h, 0.0))
        elif kind == KIND_ID["bush"]:
            rows.append((ELLIPSOID, cls, i, 0, x, y, z + 0.45 * h, 0, 0, r, 0.55 * h, 0.0))
    arr = np.array(rows, np.float64).reshape(-1, 12)
    kind = arr[:, 0].astype(np.int8)
    cz, z0, z1, a, b = arr[:, 6], arr[:, 7], arr[:, 8], arr[:, 9], arr[:, 10]
    is_v = kind == VCYL
    is_h = kind == HCYL
    bz = np.where(is_v, 0.5 * (z0 + z1), cz)
    bound = np.where(is_v, np.hypot(a, 0.5 * (z1 - z0)), np.where(is_h, np.hypot(a, b), np.maximum(a, b)))
    yaw = arr[:, 11]
    ext_x = np.where(is_h, np.abs(np.cos(yaw)) * b + a, a)
    ext_y = np.where(is_h, np.abs(np.sin(yaw)) * b + a, a)
    low_z = np.where(is_v, z0, np.where(is_h, cz - a, cz - b))
    high_z = np.where(is_v, z1, np.where(is_h, cz + a, cz + b))
    box_min = np.stack([arr[:, 4] - ext_x, arr[:, 5] - ext_y, low_z], 1) - 1e-3
    box_max = np.stack([arr[:, 4] + ext_x, arr[:, 5] + ext_y, high_z], 1) + 1e-3
    return Primitives(
        kind=kind, class_id=arr[:, 1].astype(np.uint8), obstacle=arr[:, 2].astype(np.int32),
        part=arr[:, 3].astype(np.int8), cx=arr[:, 4], cy=arr[:, 5], cz=cz, z0=z0, z1=z1, a=a, b=b,
        yaw=yaw, bz=bz, bound=bound * 1.001, box_min=box_min, box_max=box_max,
    )


def intersect(prims: Primitives, i, origin, dx, dy, dz) -> np.ndarray:
    """Distance along unit rays to primitive(s) `i` (inf on a miss); rays start at `origin`.

    `i` is one primitive index, or an array of indices paired element-wise with the rays.
    """
    ox, oy, oz = origin
    if np.ndim(i) == 0:
        return _intersect_kind(prims, int(prims.kind[i]), i, ox, oy, oz, dx, dy, dz)
    i = np.asarray(i)
    t = np.full(np.shape(dx), np.inf, np.float32)
    kinds = prims.kind[i]
    for kind in (VCYL, ELLIPSOID, HCYL):
        sel = np.nonzero(kinds == kind)[0]
        if sel.size:
            t[sel] = _intersect_kind(prims, kind, i[sel], ox, oy, oz, dx[sel], dy[sel], dz[sel])
    return t


def _intersect_kind(prims, kind, i, ox, oy, oz, dx, dy, dz, grow: float = 0.0):
    """Rays against primitives `i` of one kind; `grow` > 0 tests them inflated by that many metres."""
    def f(values):  # float32 parameters keep the ray arithmetic in float32
        return np.float32(values) if np.ndim(values) == 0 else values.astype(np.float32)

    ox, oy, oz = np.float32(ox), np.float32(oy), np.float32(oz)
    g = np.float32(grow)
    if kind == VCYL:
        return vertical_cylinder_hits(ox - f(prims.cx[i]), oy - f(prims.cy[i]), oz, dx, dy, dz, f(prims.a[i]) + g,
                                      f(prims.z0[i]) - g, f(prims.z1[i]) + g)
    if kind == ELLIPSOID:
        return ellipsoid_hits(ox - f(prims.cx[i]), oy - f(prims.cy[i]), oz - f(prims.cz[i]), dx, dy, dz,
                              f(prims.a[i]) + g, f(prims.b[i]) + g)
    return _horizontal_cylinder(ox - f(prims.cx[i]), oy - f(prims.cy[i]), oz - f(prims.cz[i]), dx, dy, dz,
                                f(prims.a[i]) + g, f(prims.b[i]) + g, f(prims.yaw[i]))


_EPS_T = 1e-4


def vertical_cylinder_hits(qx, qy, oz, dx, dy, dz, r, z0, z1):
    """Rays from (qx, qy) relative to the axis, height oz, against a capped cylinder: distance or inf."""
    a = dx * dx + dy * dy
    b = qx * dx + qy * dy
    c = qx * qx + qy * qy - r * r
    disc = b * b - a * c
    t_side = (-b - np.sqrt(np.maximum(disc, 0.0))) / np.maximum(a, 1e-12)
    z = oz + t_side * dz
    side_ok = (disc >= 0) & (a > 1e-12) & (t_side > _EPS_T) & (z >= z0) & (z <= z1)
    t = np.where(side_ok, t_side, np.inf)
    above = oz > z1  # only an origin above the top can see the top cap
    if np.any(above):
        down = dz < -1e-9
        t_cap = (z1 - oz) / np.where(down, dz, -1e-9)
        cx = qx + t_cap * dx
        cy = qy + t_cap * dy
        cap_ok = above & down & (cx * cx + cy * cy <= r * r) & (t_cap < t)
        t = np.where(cap_ok, t_cap, t)
    return t.astype(np.float32, copy=False)


def ellipsoid_hits(qx, qy, qz, dx, dy, dz, r, half_height):
    """Rays from q relative to the centre against a spheroid (radius r, half height): distance or inf."""
    k = r / half_height
    qz = qz * k
    ez = dz * k
    a = dx * dx + dy * dy + ez * ez
    b = qx * dx + qy * dy + qz * ez
    c = qx * qx + qy * qy + qz * qz - r * r
    disc = b * b - a * c
    t = (-b - np.sqrt(np.maximum(disc, 0.0))) / a
    return np.where((disc >= 0) & (t > _EPS_T), t, np.inf).astype(np.float32, copy=False)


def _horizontal_cylinder(qx, qy, qz, dx, dy, dz, r, half_length, yaw):
    return horizontal_cylinder_hits(qx, qy, qz, dx, dy, dz, r, half_length, np.cos(yaw), np.sin(yaw))


def horizontal_cylinder_hits(qx, qy, qz, dx, dy, dz, r, half_length, cu, su):
    """Rays from q (relative to the centre) against a log along (cu, su): distance, inf on a miss."""
    qu, qw = qx * cu + qy * su, -qx * su + qy * cu
    du, dw = dx * cu + dy * su, -dx * su + dy * cu
    a = dw * dw + dz * dz
    b = qw * dw + qz * dz
    c = qw * qw + qz * qz - r * r
    disc = b * b - a * c
    t_side = (-b - np.sqrt(np.maximum(disc, 0.0))) / np.maximum(a, 1e-12)
    u = qu + t_side * du
    t = np.where((disc >= 0) & (a > 1e-12) & (t_side > _EPS_T) & (np.abs(u) <= half_length), t_side, np.inf)
    safe = np.where(np.abs(du) > 1e-9, du, 1e-9)
    for sign in (-1.0, 1.0):
        end = sign * half_length
        facing = (qu - end) * sign > 0  # the origin is beyond this end, so that cap faces it
        t_cap = (end - qu) / safe
        w = qw + t_cap * dw
        zz = qz + t_cap * dz
        ok = facing & (np.abs(du) > 1e-9) & (t_cap > _EPS_T) & (w * w + zz * zz <= r * r) & (t_cap < t)
        t = np.where(ok, t_cap, t)
    return t.astype(np.float32)


def normals(prims: Primitives, ids: np.ndarray, px, py, pz):
    """Outward unit normals of primitives `ids` at surface points (px, py, pz)."""
    kind = prims.kind[ids]
    qx = px - prims.cx[ids]
    qy = py - prims.cy[ids]
    qz = pz - prims.cz[ids]
    nx, ny, nz = qx.copy(), qy.copy(), np.zeros_like(qz)
    ell = kind == ELLIPSOID
    k2 = (prims.a[ids] / np.maximum(prims.b[ids], 1e-9)) ** 2
    nz = np.where(ell, qz * k2, nz)
    vc = kind == VCYL
    top = vc & (pz >= prims.z1[ids] - 1e-4)
    nx = np.where(top, 0.0, nx)
    ny = np.where(top, 0.0, ny)
    nz = np.where(top, 1.0, nz)
    hc = kind == HCYL
    if hc.any():
        cu, su = np.cos(prims.yaw[ids]), np.sin(prims.yaw[ids])
        qu = qx * cu + qy * su
        qw = -qx * su + qy * cu
        end = hc & (np.abs(qu) >= prims.b[ids] - 1e-4)
        side_x, side_y = -qw * su, qw * cu
        nx = np.where(hc, np.where(end, np.sign(qu) * cu, side_x), nx)
        ny = np.where(hc, np.where(end, np.sign(qu) * su, side_y), ny)
        nz = np.where(hc, np.where(end, 0.0, qz), nz)
    norm = np.sqrt(nx * nx + ny * ny + nz * nz) + 1e-12
    return nx / norm, ny / norm, nz / norm
