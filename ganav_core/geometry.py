"""Camera model, sensor mounts and the analytic ground-plane homography (no ROS).

Frames (REP-103/105): `base_link` sits on the ground under the robot centre, x forward, y left,
z up; `camera_optical` has z forward, x right, y down; `lidar` is a body frame. Mount rotations
are Rz(yaw) Ry(pitch) Rx(roll); a positive camera `pitch_down_deg` turns the view towards the
ground. Pixel centres are at integer coordinates (OpenCV), as in CameraInfo's K.

The ground is the plane z = ground_z of base_link: 0 where base_link sits on the ground, the
robot's `-base_height` where it sits above it. A ground point (X, Y) reaches the normalised
camera coordinates `N @ (X, Y, 1)` with `N = [r1 r2 t + ground_z r3]`, where r1, r2, r3 are the
columns and t the translation of the optical-from-base transform, and a pinhole's pixel
`K N @ (X, Y, 1)`; a lens bends the normalised coordinates first (CameraModel.pixels). Pixels
above the horizon have no ground point.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .errors import GanavError
from .robots import LENS_MODELS, CameraMount, CameraSpec, LidarMount, check_lens

# Angles off the optical axis, over [0, 90) degrees, at which a lens's radial mapping is sampled.
LENS_PROFILE_SAMPLES = 16384

# Optical axes (x right, y down, z forward) as columns in a body frame (x forward, y left, z up).
BODY_FROM_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


@dataclass(frozen=True)
class CameraModel:
    """A camera: image size, K and the lens (CameraInfo's `distortion_model` and D).

    Lens models as ROS's image_geometry and OpenCV define them, on normalised coordinates
    (x, y) = (X / Z, Y / Z) of an optical-frame point: `plumb_bob` (k1 k2 p1 p2 k3) and
    `rational_polynomial` (k1 k2 p1 p2 k3 k4 k5 k6) as cv2.projectPoints, `equidistant`
    (k1 k2 k3 k4) as cv2.fisheye.projectPoints; `none` is a pinhole."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion_model: str = "none"
    distortion: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0:
            raise GanavError(f"camera size {self.width}x{self.height} must be positive")
        values = (self.fx, self.fy, self.cx, self.cy)
        if not all(math.isfinite(v) for v in values) or self.fx <= 0 or self.fy <= 0:
            raise GanavError(f"camera intrinsics fx={self.fx}, fy={self.fy}, cx={self.cx}, cy={self.cy} are not valid")
        check_lens(self.distortion_model, self.distortion)
        need = LENS_MODELS[self.distortion_model]
        coefficients = tuple(float(c) for c in self.distortion[:need])
        if not all(math.isfinite(c) for c in coefficients):
            raise GanavError(f"distortion coefficients {list(self.distortion)} are not finite")
        object.__setattr__(self, "distortion", coefficients)
        # All-zero polynomial coefficients are a pinhole; an equidistant lens without them still maps
        # angles to radii (r = theta, as cv2.fisheye does), so it stays a lens.
        if not any(coefficients) and self.distortion_model != "equidistant":
            object.__setattr__(self, "distortion_model", "none")
            object.__setattr__(self, "distortion", ())

    @property
    def is_distorted(self) -> bool:
        return self.distortion_model != "none"

    @classmethod
    def from_k(cls, k: Sequence[float], width: int, height: int, distortion_model: str = "none",
               distortion: Sequence[float] = ()) -> CameraModel:
        """From CameraInfo's row-major 3x3 K, image size and lens (skew is not supported)."""
        k = np.asarray(k, np.float64).reshape(-1)
        if k.size != 9:
            raise GanavError(f"K must have 9 values, got {k.size}")
        if abs(k[1]) > 1e-9 or abs(k[3]) > 1e-9 or abs(k[6]) > 1e-9 or abs(k[7]) > 1e-9 or abs(k[8] - 1.0) > 1e-9:
            raise GanavError("K must be [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]")
        return cls(int(width), int(height), float(k[0]), float(k[4]), float(k[2]), float(k[5]),
                   distortion_model or "none", tuple(float(d) for d in distortion))

    @classmethod
    def from_spec(cls, spec: CameraSpec) -> CameraModel:
        """From a robot profile's camera: square pixels, principal point at the image centre, its lens."""
        fx = (spec.width / 2.0) / math.tan(math.radians(spec.horizontal_fov_deg) / 2.0)
        return cls(spec.width, spec.height, fx, fx, (spec.width - 1) / 2.0, (spec.height - 1) / 2.0,
                   spec.distortion_model, spec.distortion)

    def pinhole(self) -> CameraModel:
        """The same K without the lens."""
        return CameraModel(self.width, self.height, self.fx, self.fy, self.cx, self.cy)

    def distort(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Normalised pinhole coordinates -> normalised coordinates through the lens (vectorised;
        the inputs are returned unchanged for a pinhole)."""
        if not self.is_distorted:
            return x, y
        d = self.distortion
        if self.distortion_model == "equidistant":
            k1, k2, k3, k4 = d
            r = np.hypot(x, y)
            theta = np.arctan(r)
            t2 = theta * theta
            theta_d = theta * (1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))))
            with np.errstate(divide="ignore", invalid="ignore"):
                scale = np.where(r > 1e-12, theta_d / r, 1.0)
            return x * scale, y * scale
        k1, k2, p1, p2, k3 = d[:5]
        k4, k5, k6 = d[5:8] if self.distortion_model == "rational_polynomial" else (0.0, 0.0, 0.0)
        r2 = x * x + y * y
        radial = (1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1.0 + r2 * (k4 + r2 * (k5 + r2 * k6)))
        xy = x * y
        xd = x * radial + 2.0 * p1 * xy + p2 * (r2 + 2.0 * x * x)
        yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * xy
        return xd, yd

    def distorted_radius(self, r: np.ndarray) -> np.ndarray:
        """The radial part of the lens: the normalised radius through the lens of pinhole radius `r`
        (tangential terms left out; `r` itself for a pinhole)."""
        r = np.asarray(r, np.float64)
        if not self.is_distorted:
            return r
        d = self.distortion
        if self.distortion_model == "equidistant":
            k1, k2, k3, k4 = d
            theta = np.arctan(r)
            t2 = theta * theta
            return theta * (1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))))
        k1, k2, _p1, _p2, k3 = d[:5]
        k4, k5, k6 = d[5:8] if self.distortion_model == "rational_polynomial" else (0.0, 0.0, 0.0)
        r2 = r * r
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            return r * (1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1.0 + r2 * (k4 + r2 * (k5 + r2 * k6)))

    @cached_property
    def _radial_profile(self) -> tuple[np.ndarray, np.ndarray]:
        """(angles off the optical axis, distorted radii) over [0, 90) degrees, up to the last angle
        where the lens's radial mapping still increases."""
        theta = np.linspace(0.0, 0.5 * math.pi, LENS_PROFILE_SAMPLES + 1)[:-1]
        radius = self.distorted_radius(np.tan(theta))
        increasing = np.isfinite(radius[1:]) & (np.diff(radius) > 0)
        end = radius.size if increasing.all() else int(np.argmin(increasing)) + 1
        return theta[:end], radius[:end]

    @cached_property
    def max_radius(self) -> float:
        """The normalised pinhole radius up to which the lens's radial mapping keeps increasing (inf for
        a pinhole, or where it increases over the whole half-space in front). A polynomial lens folds
        back beyond it: points far outside the field of view would land inside the image, so the
        costmap never projects them. Tangential terms are left out of this bound."""
        if not self.is_distorted:
            return math.inf
        theta, _radius = self._radial_profile
        return math.inf if theta.size == LENS_PROFILE_SAMPLES else float(math.tan(theta[-1]))

    @cached_property
    def max_view_angle(self) -> float:
        """The largest angle (radians) off the optical axis that a pixel of the image sees: the image
        corner farthest from the principal point, through the lens (tangential terms left out)."""
        half_u = max(self.cx + 0.5, self.width - 0.5 - self.cx) / self.fx
        half_v = max(self.cy + 0.5, self.height - 0.5 - self.cy) / self.fy
        corner = math.hypot(half_u, half_v)
        if not self.is_distorted:
            return math.atan(corner)
        theta, radius = self._radial_profile
        return float(np.interp(corner, radius, theta))

    def pixels(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates (u, v) of normalised pinhole coordinates, through the lens."""
        xd, yd = self.distort(x, y)
        return self.fx * xd + self.cx, self.fy * yd + self.cy

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def P(self) -> np.ndarray:
        """CameraInfo's 3x4 projection of a monocular camera: [K | 0]."""
        return np.hstack([self.K, np.zeros((3, 1))])

    def project(self, points_optical: np.ndarray) -> np.ndarray:
        """(N, 2) pixel coordinates (u, v) of (N, 3) optical-frame points with z > 0, through the lens."""
        p = np.asarray(points_optical, np.float64)
        u, v = self.pixels(p[:, 0] / p[:, 2], p[:, 1] / p[:, 2])
        return np.stack([u, v], 1)


def rotation_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """The 3x3 rotation Rz(yaw) @ Ry(pitch) @ Rx(roll), expanded (the simulator renders with it)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def rigid(rotation: np.ndarray, translation) -> np.ndarray:
    """A 4x4 homogeneous transform."""
    out = np.eye(4)
    out[:3, :3] = rotation
    out[:3, 3] = translation
    return out


def invert_rigid(matrix: np.ndarray) -> np.ndarray:
    rotation = matrix[:3, :3]
    return rigid(rotation.T, -rotation.T @ matrix[:3, 3])


def rotation_from_quaternion(x: float, y: float, z: float, w: float) -> np.ndarray:
    """3x3 rotation of a (normalised here) quaternion."""
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not n > 0 or not math.isfinite(n):
        raise GanavError("quaternion has zero or non-finite norm")
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def pose_matrix(position: Sequence[float], quaternion: Sequence[float]) -> np.ndarray:
    """4x4 transform from a position (x, y, z) and quaternion (x, y, z, w)."""
    return rigid(rotation_from_quaternion(*quaternion), position)


def planar_pose_matrix(x: float, y: float, yaw: float, z: float = 0.0) -> np.ndarray:
    return rigid(rotation_rpy(0.0, 0.0, yaw), [x, y, z])


def base_from_camera(mount: CameraMount) -> np.ndarray:
    """4x4 transform of the camera's optical frame in base_link."""
    return rigid(np.asarray(mount.rotation, np.float64) @ BODY_FROM_OPTICAL, [mount.x, mount.y, mount.z])


def base_from_lidar(mount: LidarMount) -> np.ndarray:
    """4x4 transform of the LiDAR's frame in base_link."""
    return rigid(np.asarray(mount.rotation, np.float64), [mount.x, mount.y, mount.z])


def ground_to_normalised(base_T_camera: np.ndarray, ground_z: float = 0.0) -> np.ndarray:
    """3x3 homography from ground points (X, Y, 1) on the plane z = ground_z of base_link to
    homogeneous normalised camera coordinates (before the lens and K)."""
    camera_T_base = invert_rigid(base_T_camera)
    r, t = camera_T_base[:3, :3], camera_T_base[:3, 3]
    return np.stack([r[:, 0], r[:, 1], t + ground_z * r[:, 2]], 1)


def ground_to_image(camera: CameraModel, base_T_camera: np.ndarray, ground_z: float = 0.0) -> np.ndarray:
    """3x3 homography from ground points (X, Y, 1) on base_link's plane z = ground_z to homogeneous
    pixels (unnormalised) of the camera's pinhole part (K only: a lens bends it, see CameraModel)."""
    return camera.K @ ground_to_normalised(base_T_camera, ground_z)


def image_to_ground(camera: CameraModel, base_T_camera: np.ndarray, ground_z: float = 0.0) -> np.ndarray:
    """3x3 homography from pinhole pixels (u, v, 1) to ground points (X, Y) on base_link's plane
    z = ground_z (valid below the horizon only)."""
    h = np.linalg.inv(ground_to_image(camera, base_T_camera, ground_z))
    return h / h[2, 2] if abs(h[2, 2]) > 1e-12 else h


def pixel_rays(camera: CameraModel, base_T_camera: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(3, ...) ray directions in base_link of pinhole pixels (K only, no lens; not normalised)."""
    u, v = np.asarray(u, np.float64), np.asarray(v, np.float64)
    optical = np.stack([(u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, np.ones_like(u)], 0)
    r = base_T_camera[:3, :3]
    return np.tensordot(r, optical, axes=1)


def ground_pixel_mask(camera: CameraModel, base_T_camera: np.ndarray, max_range: float,
                      ground_z: float = 0.0) -> np.ndarray:
    """HxW bool: pinhole pixels whose ray meets the ground (base_link's plane z = ground_z) in front
    of the camera within `max_range` (horizontal distance from the camera). Everything else is
    never projected."""
    v, u = np.mgrid[0:camera.height, 0:camera.width]
    rays = pixel_rays(camera, base_T_camera, u, v)
    height = base_T_camera[2, 3] - ground_z
    down = rays[2] < -1e-12
    t = np.where(down, -height / np.where(down, rays[2], -1.0), np.inf)
    reach = t * np.hypot(rays[0], rays[1])
    return down & (reach <= max_range)


def horizon_line(camera: CameraModel, base_T_camera: np.ndarray) -> np.ndarray:
    """(a, b, c) of the image horizon a u + b v + c = 0; a u + b v + c < 0 below it (ground side)."""
    # A pixel ray d = R K^-1 (u, v, 1) is horizontal when d_z = 0: the third row of R K^-1.
    line = base_T_camera[2, :3] @ np.linalg.inv(camera.K)
    return line / max(np.linalg.norm(line[:2]), 1e-12)


def path_length(points) -> float:
    """Length of a polyline of (N, D) points: the sum of its segment lengths; 0 below two points."""
    points = np.asarray(points, float)
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum()) if len(points) > 1 else 0.0


def arc_lengths(points) -> np.ndarray:
    """(N,) distance along a polyline of (N, D) points to each point: 0 at the first, then the running
    sum of the segment lengths (whose last value may differ from `path_length`'s pairwise sum in the
    last bits)."""
    points = np.asarray(points, float)
    if len(points) == 0:
        return np.zeros(0)
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
