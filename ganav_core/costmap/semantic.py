"""Group masks onto the odom grid: the flat ground-plane homography (the paper's) or the measured
elevation surface, with nearest-neighbour sampling in OpenCV.

Both modes sample, for each grid cell, the mask pixel its centre projects to (the inverse
direction of the paper's image -> ground homography, so every cell gets exactly one pixel and no
holes appear). The ground is base_link's plane z = `ground_z` (the robot's -base_height). Flat
mode: for a pinhole, grid -> image is one 3x3 homography (cv2.warpPerspective with
WARP_INVERSE_MAP); through a lens, grid -> normalised camera coordinates is that homography
without K, the lens bends the coordinates (CameraModel.pixels) and cv2.remap samples the mask at
the resulting pixels. Cells behind the camera or beyond `max_range` are masked out, so a pixel
above the horizon or a ground point beyond the range is never used; through a lens, so are cells
beyond the radius where its polynomial folds back (CameraModel.max_radius). Elevation mode: each
cell's centre at its measured height goes through the full camera pose and the lens; cells hidden
behind nearer terrain are skipped. Cells outside the view get NOT_SEEN (255).
"""
from __future__ import annotations

import cv2
import numpy as np

from ..geometry import CameraModel, ground_to_image, ground_to_normalised, invert_rigid
from .window import WindowGeometry

NOT_SEEN = 255
OUTSIDE_PX = -1.0e4  # a map coordinate no image has: cv2.remap gives the border value there


class _LensBuffers:
    """Per-window-shape arrays the lens path of `flat` fills every frame instead of allocating them."""

    def __init__(self, rows: int, cols: int) -> None:
        self.shape = (rows, cols)
        self.col = np.arange(cols, dtype=np.float64)
        self.row = np.arange(rows, dtype=np.float64)
        self.depth = np.empty((rows, cols), np.float64)
        self.inverse_depth = np.empty((rows, cols), np.float64)
        self.numerator = np.empty((rows, cols), np.float64)
        self.x = np.empty((rows, cols), np.float32)  # normalised coordinates: float32 keeps the lens fast
        self.y = np.empty((rows, cols), np.float32)  # and is exact to ~1e-4 px
        self.scratch = np.empty((rows, cols), np.float32)
        self.map_u = np.empty((rows, cols), np.float32)
        self.map_v = np.empty((rows, cols), np.float32)
        self.valid = np.empty((rows, cols), bool)
        self.test = np.empty((rows, cols), bool)
        self.groups = np.empty((rows, cols), np.uint8)


class SemanticProjector:
    """Samples group masks of one camera (intrinsics, lens + mount) onto window cells; the ground is
    base_link's plane z = `ground_z` (-base_height of a robot whose base_link is above the ground)."""

    def __init__(self, camera: CameraModel, base_T_camera: np.ndarray, max_range: float = 10.0,
                 min_depth: float = 0.2, occlusion_tolerance_px: float = 1.0, ground_z: float = 0.0) -> None:
        self.camera = camera
        self.base_T_camera = np.asarray(base_T_camera, np.float64)
        self.camera_T_base = invert_rigid(self.base_T_camera)
        self.max_range = float(max_range)
        self.min_depth = float(min_depth)
        self.occlusion_tolerance_px = float(occlusion_tolerance_px)
        self.ground_z = float(ground_z)
        self.ground_to_normalised = ground_to_normalised(self.base_T_camera, self.ground_z)
        self.ground_to_image = ground_to_image(camera, self.base_T_camera, self.ground_z)
        self._lens_buffers: _LensBuffers | None = None

    def _check(self, mask: np.ndarray) -> None:
        if mask.shape != (self.camera.height, self.camera.width):
            cam = self.camera
            raise ValueError(f"mask is {mask.shape[1]}x{mask.shape[0]}, the camera {cam.width}x{cam.height}")

    # -- flat ground plane ------------------------------------------------------------------------
    def _ground_from_cell(self, window: WindowGeometry, odom_T_base: np.ndarray) -> np.ndarray:
        # A base_link ground point (X, Y, ground_z) lands at odom xy = R[:2, :2] (X, Y) + ground_z R[:2, 2]
        # + t[:2]; invert that affine.
        gz = self.ground_z
        odom_from_ground = np.array([[odom_T_base[0, 0], odom_T_base[0, 1], odom_T_base[0, 3] + gz * odom_T_base[0, 2]],
                                     [odom_T_base[1, 0], odom_T_base[1, 1], odom_T_base[1, 3] + gz * odom_T_base[1, 2]],
                                     [0.0, 0.0, 1.0]])
        return np.linalg.inv(odom_from_ground) @ window.odom_from_cell()

    def flat(self, mask: np.ndarray, window: WindowGeometry, odom_T_base: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(groups uint8 rows x cols, NOT_SEEN outside the view; in_view bool) for a mask seen from
        `odom_T_base` (the robot pose in odom, 4x4), projected onto the ground plane."""
        self._check(mask)
        ground_from_cell = self._ground_from_cell(window, odom_T_base)
        mask = np.ascontiguousarray(mask, np.uint8)
        if self.camera.is_distorted:
            buffers = self._lens_pixels(window, ground_from_cell)
            # Cells out of view have OUTSIDE_PX in the maps, so the border value marks them NOT_SEEN.
            groups = cv2.remap(mask, buffers.map_u, buffers.map_v, cv2.INTER_NEAREST, dst=buffers.groups,
                               borderMode=cv2.BORDER_CONSTANT, borderValue=NOT_SEEN)
            return groups.copy(), buffers.valid.copy()
        homography = self.ground_to_image @ ground_from_cell
        groups = cv2.warpPerspective(mask, homography, (window.cols, window.rows),
                                     flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP, borderMode=cv2.BORDER_CONSTANT,
                                     borderValue=NOT_SEEN)
        _u, _v, in_view = self._pinhole_pixels(window, ground_from_cell, homography)
        groups[~in_view] = NOT_SEEN
        return groups, in_view

    def flat_pixels(self, window: WindowGeometry, odom_T_base: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(u, v, in_view), each rows x cols: the pixel `flat` samples for each cell (through the lens,
        where the camera has one) and whether it samples one at all."""
        ground_from_cell = self._ground_from_cell(window, odom_T_base)
        if self.camera.is_distorted:
            b = self._lens_pixels(window, ground_from_cell)
            return b.map_u.astype(np.float64), b.map_v.astype(np.float64), b.valid.copy()
        return self._pinhole_pixels(window, ground_from_cell, self.ground_to_image @ ground_from_cell)

    def _pinhole_pixels(self, window: WindowGeometry, ground_from_cell: np.ndarray, homography: np.ndarray):
        # Depth, reach and pixel position are affine / projective in (col, row): no per-cell loop.
        col = np.arange(window.cols, dtype=np.float64)[None, :]
        row = np.arange(window.rows, dtype=np.float64)[:, None]
        g = ground_from_cell
        ground_x = g[0, 0] * col + g[0, 1] * row + g[0, 2]
        ground_y = g[1, 0] * col + g[1, 1] * row + g[1, 2]
        c = self.camera_T_base[2]
        depth = c[0] * ground_x + c[1] * ground_y + (c[3] + c[2] * self.ground_z)
        reach_sq = (ground_x - self.base_T_camera[0, 3]) ** 2 + (ground_y - self.base_T_camera[1, 3]) ** 2
        h = homography
        w = h[2, 0] * col + h[2, 1] * row + h[2, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = (h[0, 0] * col + h[0, 1] * row + h[0, 2]) / w
            v = (h[1, 0] * col + h[1, 1] * row + h[1, 2]) / w
        in_view = (depth > self.min_depth) & (reach_sq <= self.max_range ** 2) & self._inside(u, v)
        return u, v, in_view

    def _lens_pixels(self, window: WindowGeometry, ground_from_cell: np.ndarray) -> _LensBuffers:
        """Fills the float32 remap maps (OUTSIDE_PX where no pixel is sampled) and `valid` (in view)."""
        b = self._lens_buffers
        if b is None or b.shape != (window.rows, window.cols):
            b = self._lens_buffers = _LensBuffers(window.rows, window.cols)
        col, row = b.col, b.row
        # (col, row, 1) -> homogeneous normalised coordinates (x d, y d, d), d the optical depth.
        n = self.ground_to_normalised @ ground_from_cell
        np.add((n[2, 0] * col)[None, :], (n[2, 1] * row + n[2, 2])[:, None], out=b.depth)
        np.greater(b.depth, self.min_depth, out=b.valid)
        # Within range: the horizontal distance from the camera is affine in (col, row) too.
        g = ground_from_cell
        np.add((g[0, 0] * col)[None, :], (g[0, 1] * row + g[0, 2] - self.base_T_camera[0, 3])[:, None], out=b.x)
        np.add((g[1, 0] * col)[None, :], (g[1, 1] * row + g[1, 2] - self.base_T_camera[1, 3])[:, None], out=b.y)
        np.multiply(b.x, b.x, out=b.scratch)
        np.multiply(b.y, b.y, out=b.map_u)
        b.scratch += b.map_u
        np.less_equal(b.scratch, self.max_range ** 2, out=b.test)
        b.valid &= b.test
        # Cells behind the camera get coordinates 0 (never sampled: `valid` is False there).
        np.divide(1.0, b.depth, out=b.inverse_depth, where=b.valid)
        np.copyto(b.inverse_depth, 0.0, where=~b.valid)
        np.add((n[0, 0] * col)[None, :], (n[0, 1] * row + n[0, 2])[:, None], out=b.numerator)
        np.multiply(b.numerator, b.inverse_depth, out=b.x)
        np.add((n[1, 0] * col)[None, :], (n[1, 1] * row + n[1, 2])[:, None], out=b.numerator)
        np.multiply(b.numerator, b.inverse_depth, out=b.y)
        np.multiply(b.x, b.x, out=b.scratch)
        np.multiply(b.y, b.y, out=b.map_u)
        b.scratch += b.map_u
        np.less_equal(b.scratch, self.camera.max_radius ** 2, out=b.test)  # where the lens does not fold back
        b.valid &= b.test
        with np.errstate(over="ignore", invalid="ignore"):
            u, v = self.camera.pixels(b.x, b.y)
        np.copyto(b.map_u, u)
        np.copyto(b.map_v, v)
        b.valid &= self._inside(b.map_u, b.map_v)
        np.logical_not(b.valid, out=b.test)
        np.copyto(b.map_u, OUTSIDE_PX, where=b.test)
        np.copyto(b.map_v, OUTSIDE_PX, where=b.test)
        return b

    def _inside(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        cam = self.camera
        return (u > -0.5) & (u < cam.width - 0.5) & (v > -0.5) & (v < cam.height - 0.5)

    # -- measured elevation surface ---------------------------------------------------------------
    def on_surface(self, mask: np.ndarray, window: WindowGeometry, odom_T_base: np.ndarray,
                   heights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Like `flat`, but each cell is projected at its measured height (`heights`, odom z, NaN
        where unknown: the ground plane there) through the lens; cells hidden behind nearer terrain
        are skipped."""
        self._check(mask)
        x, y = window.cell_centres()
        ground_from_cell = self._ground_from_cell(window, odom_T_base)
        col = np.arange(window.cols, dtype=np.float64)[None, :]
        row = np.arange(window.rows, dtype=np.float64)[:, None]
        g = ground_from_cell
        ground_x = g[0, 0] * col + g[0, 1] * row + g[0, 2]
        ground_y = g[1, 0] * col + g[1, 1] * row + g[1, 2]
        plane_z = (odom_T_base[2, 0] * ground_x + odom_T_base[2, 1] * ground_y
                   + (odom_T_base[2, 3] + self.ground_z * odom_T_base[2, 2]))
        z = np.where(np.isfinite(heights), heights, plane_z)
        camera_T_odom = self.camera_T_base @ invert_rigid(odom_T_base)
        r, t = camera_T_odom[:3, :3], camera_T_odom[:3, 3]
        reach_sq = (ground_x - self.base_T_camera[0, 3]) ** 2 + (ground_y - self.base_T_camera[1, 3]) ** 2
        candidates = np.flatnonzero(reach_sq <= self.max_range ** 2)
        px, py, pz = x.ravel()[candidates], y.ravel()[candidates], z.ravel()[candidates]
        cx = r[0, 0] * px + r[0, 1] * py + r[0, 2] * pz + t[0]
        cy = r[1, 0] * px + r[1, 1] * py + r[1, 2] * pz + t[1]
        depth = r[2, 0] * px + r[2, 1] * py + r[2, 2] * pz + t[2]
        front = depth > self.min_depth
        candidates, cx, cy, depth = candidates[front], cx[front], cy[front], depth[front]
        cam = self.camera
        if cam.is_distorted:
            x_n, y_n = cx / depth, cy / depth
            within = x_n * x_n + y_n * y_n <= cam.max_radius ** 2  # where the lens does not fold back
            candidates, x_n, y_n = candidates[within], x_n[within], y_n[within]
            u, v = cam.pixels(x_n, y_n)
        else:
            u = cam.fx * cx / depth + cam.cx
            v = cam.fy * cy / depth + cam.cy
        inside = self._inside(u, v)
        candidates, u, v = candidates[inside], u[inside], v[inside]
        odom_T_camera = odom_T_base @ self.base_T_camera
        origin = odom_T_camera[:3, 3]
        # Azimuths about the camera's heading, so the +-pi seam lies behind it.
        heading = np.arctan2(odom_T_camera[1, 2], odom_T_camera[0, 2])
        c, s = np.cos(heading), np.sin(heading)
        ex, ey = x.ravel() - origin[0], y.ravel() - origin[1]
        dx, dy = c * ex + s * ey, -s * ex + c * ey
        # Only cells within the view's azimuths (plus a margin for a tilted camera and for near cells
        # that straddle the edge) can stand between the camera and a cell it sees.
        if cam.is_distorted:  # a lens's view reaches past its pinhole's: take the widest corner's angle
            half_view = cam.max_view_angle + np.radians(10.0)
        else:
            half_view = np.arctan2(0.5 * cam.width, cam.fx) + np.radians(10.0)
        ahead = np.flatnonzero((reach_sq.ravel() <= self.max_range ** 2) & (dx > -window.resolution))
        ax, ay = dx[ahead], dy[ahead]  # the angles only where they can matter: arctan2 is the costly part
        occluders = ahead[(np.abs(np.arctan2(ay, ax)) <= half_view) | (np.hypot(ax, ay) < 1.0)]
        visible = self._unoccluded(candidates, occluders, dx, dy, z.ravel() - origin[2], window.resolution)
        candidates, u, v = candidates[visible], u[visible], v[visible]
        groups = np.full(window.rows * window.cols, NOT_SEEN, np.uint8)
        ui = np.clip(np.rint(u).astype(np.int64), 0, cam.width - 1)
        vi = np.clip(np.rint(v).astype(np.int64), 0, cam.height - 1)
        groups[candidates] = mask[vi, ui]
        in_view = np.zeros(window.rows * window.cols, bool)
        in_view[candidates] = True
        return groups.reshape(window.rows, window.cols), in_view.reshape(window.rows, window.cols)

    def _unoccluded(self, targets, occluders, dx, dy, dz, resolution) -> np.ndarray:
        """Which target cells the camera sees over the terrain. A line of sight runs in the vertical
        plane of its azimuth, so a target is hidden when a cell at least one cell nearer in the same
        azimuth bin rises to a higher elevation angle. Bins are as narrow as a cell at `max_range`;
        nearer cells cover every bin they span. Entries are sorted by (bin, distance), and a running
        maximum offset per bin (so it restarts at each bin) gives "the highest nearer" by lookup."""
        if targets.size == 0 or occluders.size == 0:
            return np.ones(targets.size, bool)
        bin_width = resolution / self.max_range
        r_occ = np.maximum(np.hypot(dx[occluders], dy[occluders]), resolution)
        az_occ = np.arctan2(dy[occluders], dx[occluders]) + 2.0 * np.pi  # positive, so floor is a bin
        half_span = 0.5 * np.sqrt(2.0) * resolution / r_occ
        first = np.floor((az_occ - half_span) / bin_width).astype(np.int64)
        count = np.floor((az_occ + half_span) / bin_width).astype(np.int64) - first + 1
        owner = np.repeat(np.arange(occluders.size), count)
        bins = np.repeat(first, count) + np.arange(owner.size) - np.repeat(np.cumsum(count) - count, count)
        r_far = self.max_range + 2.0 * resolution + 1.0  # > any distance: bins never overlap in `key`
        key = bins * r_far + r_occ[owner]
        order = np.argsort(key)  # ties (same bin and distance) may come in any order: the running maximum is the same
        key, bins = key[order], bins[order]
        elevation = np.arctan2(dz[occluders], r_occ)[owner][order]
        span = 4.0  # > the range of elevation angles
        running = np.maximum.accumulate(elevation + bins * span) - bins * span
        r_t = np.maximum(np.hypot(dx[targets], dy[targets]), resolution)
        bin_t = np.floor((np.arctan2(dy[targets], dx[targets]) + 2.0 * np.pi) / bin_width).astype(np.int64)
        j = np.maximum(np.searchsorted(key, bin_t * r_far + (r_t - resolution)) - 1, 0)
        highest = np.where(bins[j] == bin_t, running[j], -np.inf)
        tolerance = self.occlusion_tolerance_px / self.camera.fx
        return np.arctan2(dz[targets], r_t) >= highest - tolerance
