"""Camera: intrinsics and lens, its pose on the robot, and a vectorised renderer (RGB + exact classes).

Pixel (u, v) has its centre at integer coordinates (OpenCV convention); the principal point is
the image centre, cx = (W - 1) / 2, cy = (H - 1) / 2; fx = fy = (W / 2) / tan(hfov / 2). A world
point projects with K, the lens and the world -> camera_optical transform to the pixel whose ray
the renderer traced, so projection and rendering agree. A pinhole spec is traced pixel by pixel;
a spec with a lens (`distortion_model`, `distortion`) is traced as a larger pinhole image with the
same fx, fy and resampled through the lens (ganav_core.sim.lens).
"""
from __future__ import annotations

import math

import cv2
import numpy as np

from ..geometry import CameraModel, base_from_camera
from ..groups import IGNORE_INDEX, RUGD_CLASS_ID
from ..robots import CameraMount, CameraSpec
from .appearance import DETAIL_AMPLITUDE, DETAIL_TEXELS_PER_M, OBSTACLE_ALBEDO, cloud_tile, detail_tile
from .lens import LensResampler
from .obstacle_pass import BLOCK, ObstaclePass
from .raycast import ELLIPSOID, HCYL, VCYL, TerrainCaster, normals, primitives_of
from .transforms import Pose3D, rotate_columns
from .world import KIND_ID, WATER, World

SKY = RUGD_CLASS_ID["sky"]
CAMERA_FRAME = "camera_optical"
_PRIM_FIELDS = ("cx", "cy", "cz", "a", "z1", "kind", "k2", "cyl", "leafy", "albedo_r", "albedo_g", "albedo_b",
                "texture_amp", "diffuse", "class_id")


# The simulator's camera is the costmap's camera model (one pinhole definition in the project).
CameraIntrinsics = CameraModel
base_to_optical = base_from_camera


def camera_intrinsics(spec: CameraSpec = CameraSpec()) -> CameraModel:
    """Intrinsics of a camera spec (square pixels, centred principal point) with its lens."""
    return CameraModel.from_spec(spec)


def camera_pose(robot_pose: Pose3D, mount: CameraMount) -> np.ndarray:
    """4x4 transform of camera_optical in the world for a robot pose."""
    return robot_pose.matrix() @ base_to_optical(mount)


class CameraRenderer:
    """Renders a world from a robot pose: `render(pose) -> (rgb uint8 HxWx3, class_ids uint8 HxW)`.

    Class ids are RUGD ids, sky = 6, 255 where the ground lies outside the map. After a call,
    `range_image` holds the distance along each pixel ray (inf for sky) and `depth` the optical z.
    `intrinsics` is the camera the images come from (its lens included); `render_camera` the
    pinhole that is traced (that camera itself, or for a lens one with its fx, fy covering its view).
    """

    def __init__(self, world: World, spec: CameraSpec = CameraSpec(), mount: CameraMount = CameraMount(),
                 far: float = 150.0):
        self.world = world
        self.spec = spec
        self.mount = mount
        self.intrinsics = camera_intrinsics(spec)
        self.lens = LensResampler(self.intrinsics) if self.intrinsics.is_distorted else None
        self.render_camera = self.lens.render_camera if self.lens is not None else self.intrinsics
        k = self.render_camera
        out = self.intrinsics
        # Pixels are processed column by column, bottom to top: along that order the ray
        # azimuth and slope both grow, so the terrain search sees nearly sorted queries.
        # The grid is padded to whole 8x8 blocks (extra pixels right and below, cropped on output).
        self._pad = (-(-k.width // BLOCK) * BLOCK, -(-k.height // BLOCK) * BLOCK)
        width_pad, height_pad = self._pad
        u = np.repeat(np.arange(width_pad, dtype=np.float64), height_pad)
        v = np.tile(np.arange(height_pad - 1, -1, -1, dtype=np.float64), width_pad)
        rays = np.stack([(u - k.cx) / k.fx, (v - k.cy) / k.fy, np.ones_like(u)], 0)
        norm = np.linalg.norm(rays, axis=0)
        self._rays = (rays / norm).astype(np.float32)
        self._inv_norm = (1.0 / norm).astype(np.float32)  # optical z of each unit ray
        pixel_angle = math.atan(1.0 / k.fx)
        self.caster = TerrainCaster(world, far, azimuth_step=pixel_angle, near_step=0.12, relative_step=0.03,
                                    refinements=0)
        self.prims = primitives_of(world)
        self.obstacles = ObstaclePass(self.prims, k, width_pad, height_pad, far)
        self._prim_table = self._build_prim_table()
        # A shifted world's salt gives it detail and cloud noise that no training world has.
        salt = getattr(world, "texture_salt", None)
        self.detail = detail_tile(world.seed) if salt is None else detail_tile(world.seed, salt=salt)
        # The same tile as int8 (1/32 steps): a quarter of the memory traffic for the per-pixel lookups.
        self._detail_q = np.clip(np.round(self.detail * 32.0), -127, 127).astype(np.int8).ravel()
        self.clouds = cloud_tile(world.seed) if salt is None else cloud_tile(world.seed, salt=salt)
        texture = world.ground_texture
        packed = np.zeros(texture.shape[:2] + (4,), np.uint8)
        packed[..., :3] = texture
        self._texture = packed.view(np.uint32).ravel()  # one gather fetches a texel's RGB
        radius = np.hypot((u - k.cx) / out.width, (v - k.cy) / out.height)
        # Vignetting, with the 0..255 output scale folded in.
        self._vignette = (255.0 * (1.0 - 0.35 * radius**2)).astype(np.float32)
        # Colours are kept as three channel planes (3, pixels), reused between frames: whole-plane
        # arithmetic is much faster than on interleaved (pixels, 3) rows.
        self._haze_vignetted = self._vignette[None, :] * np.asarray(world.look.haze_colour, np.float32)[:, None]
        self._colour = np.empty((3, width_pad * height_pad), np.float32)
        self.range_m = np.full(width_pad * height_pad, np.inf, np.float32)

    def _to_image(self, values: np.ndarray) -> np.ndarray:
        """Pixel-order values (column-major, bottom-up) as an HxW(xC) image of the render camera."""
        k = self.render_camera
        grid = values.reshape(self._pad + values.shape[1:])[:, ::-1]  # now (u, v) with v growing
        return np.ascontiguousarray(np.swapaxes(grid[: k.width, : k.height], 0, 1))

    def _plane_to_image(self, plane: np.ndarray) -> np.ndarray:
        """One uint8 pixel-order plane as an HxW image (a 90 degree turn of the (u, j) grid)."""
        k = self.render_camera
        return cv2.rotate(plane.reshape(self._pad), cv2.ROTATE_90_COUNTERCLOCKWISE)[: k.height, : k.width]

    def _through_lens(self, image: np.ndarray) -> np.ndarray:
        return image if self.lens is None else self.lens.nearest(image)

    @property
    def depth(self) -> np.ndarray:
        """Optical-frame z of the last render's hits (HxW, inf for sky)."""
        return self._through_lens(self._to_image(self.range_m * self._inv_norm))

    @property
    def range_image(self) -> np.ndarray:
        """Distance along each pixel's ray in the last render (HxW, inf for sky); through a lens, along
        the traced ray nearest the pixel's own."""
        return self._through_lens(self._to_image(self.range_m))

    def render(self, robot_pose: Pose3D) -> tuple[np.ndarray, np.ndarray]:
        return self.render_from(camera_pose(robot_pose, self.mount))

    def render_from(self, world_from_optical: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Render from a camera_optical pose in the world (4x4)."""
        rotation = world_from_optical[:3, :3]
        origin = tuple(float(c) for c in world_from_optical[:3, 3])
        dirs = rotate_columns(rotation, self._rays)
        dx, dy, dz = dirs[0], dirs[1], dirs[2]
        t = self.caster.cast(origin, dx, dy, dz)
        prim = np.full(t.shape, -1, np.int32)
        self.obstacles.run(world_from_optical, dirs, t, prim)
        self.range_m = t

        classes = np.full(t.shape, SKY, np.uint8)
        colour = self._colour
        hit = np.isfinite(t)
        ground = np.nonzero(hit & (prim < 0))[0]
        obstacle = np.nonzero(prim >= 0)[0]
        sky = np.nonzero(~hit)[0]
        parts = [(ground, self._shade_ground(origin, dirs, t, ground, classes)),
                 (sky, self._sky(origin, np.take(dx, sky), np.take(dy, sky), np.take(dz, sky)))]
        if obstacle.size:
            parts.append((obstacle, self._shade_obstacles(origin, dirs, t, prim, obstacle, classes)))
        for where, values in parts:
            for c in range(3):
                colour[c][where] = values[c]
        # Distance haze everywhere (sky: t = inf, fog 0 -> haze colour would be wrong, so fog 1).
        look = self.world.look
        fog = np.exp(t * np.float32(-1.0 / look.haze_distance))
        fog[sky] = 1.0
        # colour * fog + haze * (1 - fog), then vignetting (with the 0..255 scale) in one factor.
        scale = fog
        scale *= self._vignette
        haze = np.asarray(look.haze_colour, np.float32)
        channels = []
        for c in range(3):
            plane = colour[c]
            plane -= haze[c]
            plane *= scale
            plane += self._haze_vignetted[c]
            np.clip(plane, 0.0, 255.0, out=plane)
            channels.append(self._plane_to_image(plane.astype(np.uint8)))
        labels = np.ascontiguousarray(self._plane_to_image(classes))
        if self.lens is not None:
            return self.lens.colour(cv2.merge(channels)), self.lens.nearest(labels)
        return cv2.merge(channels), labels

    # -- shading -------------------------------------------------------------------------------
    def _shade_ground(self, origin, dirs, t, idx, classes) -> np.ndarray:
        world = self.world
        td = np.take(t, idx)
        px = np.float32(origin[0]) + td * np.take(dirs[0], idx)
        py = np.float32(origin[1]) + td * np.take(dirs[1], idx)
        flat, inside = world.flat_cell(px, py)
        cls = np.take(world.class_map.ravel(), flat)
        outside = None if inside.all() else np.nonzero(~inside)[0]
        if outside is not None:
            cls[outside] = IGNORE_INDEX
        classes[idx] = cls
        texels = np.take(self._texture, flat).view(np.uint8).reshape(-1, 4)
        mask = self.detail.shape[0] - 1
        per_m = np.float32(DETAIL_TEXELS_PER_M)
        ti = ((py * per_m).astype(np.int32) & mask) * (mask + 1) + ((px * per_m).astype(np.int32) & mask)
        gain = np.take(DETAIL_AMPLITUDE, cls) * np.clip(np.float32(8.0 / 32.0) / td, 0.3 / 32.0, 1.0 / 32.0)
        detail = np.float32(1.0) + gain * np.take(self._detail_q, ti)
        base = np.empty((3, idx.size), np.float32)
        for c, void_colour in enumerate((0.33, 0.37, 0.30)):
            # float32(byte) * float32(1/255), then the fine detail
            np.multiply(texels[:, c], np.float32(1 / 255), out=base[c], dtype=np.float32)
            if outside is not None:
                base[c, outside] = void_colour
            base[c] *= detail
        water = np.nonzero(cls == WATER)[0]
        if water.size:
            base[:, water] = self._water(origin, dirs[:, idx[water]], px[water], py[water], base[:, water])
        return base

    def _water(self, origin, d, px, py, body):
        size = self.detail.shape[0]
        tile = self.detail.ravel()

        def sample(x, y):
            return tile[(np.floor(y * 30).astype(np.int64) % size) * size + np.floor(x * 30).astype(np.int64) % size]

        h0 = sample(px, py)
        gx = sample(px + 0.1, py) - h0
        gy = sample(px, py + 0.1) - h0
        nx, ny, nz = -0.04 * gx, -0.04 * gy, np.ones_like(gx)
        norm = np.sqrt(nx * nx + ny * ny + nz * nz)
        nx, ny, nz = nx / norm, ny / norm, nz / norm
        dot = d[0] * nx + d[1] * ny + d[2] * nz
        rx, ry, rz = d[0] - 2 * dot * nx, d[1] - 2 * dot * ny, np.abs(d[2] - 2 * dot * nz)
        cos_i = np.clip(-dot, 0.0, 1.0)
        fresnel = 0.02 + 0.98 * (1.0 - cos_i) ** 5
        reflected = self._sky(origin, rx, ry, rz) * 0.92
        return reflected * fresnel + body * (1 - fresnel)

    def _shade_obstacles(self, origin, dirs, t, prim, idx, classes) -> np.ndarray:
        ids = np.take(prim, idx)
        # All per-primitive constants in one gather, one plane each.
        tab = dict(zip(_PRIM_FIELDS, np.take(self._prim_table, ids, axis=1)))
        td = np.take(t, idx)
        px = np.float32(origin[0]) + td * np.take(dirs[0], idx)
        py = np.float32(origin[1]) + td * np.take(dirs[1], idx)
        pz = np.float32(origin[2]) + td * np.take(dirs[2], idx)
        classes[idx] = tab["class_id"].astype(np.uint8)
        qx = px - tab["cx"]
        qy = py - tab["cy"]
        qz = pz - tab["cz"]
        # Normals: cylinders radial in xy, ellipsoids scaled by (a/b)^2 in z; special faces below.
        nx, ny, nz = qx.copy(), qy.copy(), qz * tab["k2"]
        kind = tab["kind"]
        top = np.nonzero((kind == VCYL) & (pz >= tab["z1"] - 1e-4))[0]
        nx[top], ny[top], nz[top] = 0.0, 0.0, 1.0
        logs = np.nonzero(kind == HCYL)[0]
        if logs.size:
            nx[logs], ny[logs], nz[logs] = normals(self.prims, ids[logs], px[logs], py[logs], pz[logs])
        norm = np.float32(1.0) / (np.sqrt(nx * nx + ny * ny + nz * nz) + np.float32(1e-9))
        albedo = np.stack([tab["albedo_r"], tab["albedo_g"], tab["albedo_b"]])
        size = self.detail.shape[0]
        mask = size - 1
        cyl = tab["cyl"] != 0
        # Texture coordinates in tile texels: bark is streaked along the trunk, leaves are blobs.
        around = np.arctan2(qy, qx) * tab["a"]
        # Round shapes take the texture along the plane facing their normal's largest axis.
        ax, ay, az = np.abs(nx), np.abs(ny), np.abs(nz)
        up = (az >= ax) & (az >= ay)
        side_u = np.where(ax >= ay, py, px)
        round_u = np.where(up, px, side_u) * np.float32(70.0)
        round_v = np.where(up, py, pz) * np.float32(70.0)
        tu = np.where(cyl, around * np.float32(160.0), round_u)
        tv = np.where(kind == VCYL, pz * np.float32(12.0), np.where(cyl, pz * np.float32(70.0), round_v))
        tex = np.take(self._detail_q, (tv.astype(np.int32) & mask) * size + (tu.astype(np.int32) & mask))
        albedo *= np.clip(np.float32(1.0) + tab["texture_amp"] * np.float32(1 / 32) * tex, 0.25, 1.8)
        look = self.world.look
        sun = np.asarray(look.sun_direction, np.float32)
        lambert = np.clip((nx * sun[0] + ny * sun[1] + nz * sun[2]) * norm, 0.0, 1.0)
        leafy = tab["leafy"] != 0
        occlusion = np.where(leafy, np.float32(0.75) + np.float32(0.25) * nz * norm, np.float32(1.0))
        light = np.float32(look.ambient) * occlusion + np.float32(1 - look.ambient) * tab["diffuse"] * lambert
        light *= np.float32(look.exposure)
        albedo *= light
        albedo *= np.asarray(look.sun_colour, np.float32)[:, None]
        return albedo

    def _build_prim_table(self) -> np.ndarray:
        """Per-primitive shading constants, (len(_PRIM_FIELDS), P) float32, gathered per pixel by id."""
        prims, obs = self.prims, self.world.obstacles
        kind_of = obs.kind[prims.obstacle] if len(prims) else np.zeros(0, int)
        names = np.where(kind_of == KIND_ID["tree"], np.where(prims.part == 1, "foliage", "bark"),
                         np.array([("tree", "pole", "log", "rock", "bush")[k] for k in kind_of], dtype=object))
        names = np.where(names == "tree", "bark", names)
        albedo = np.array([OBSTACLE_ALBEDO[str(n)] for n in names], np.float32).reshape(-1, 3)
        albedo *= obs.tint[prims.obstacle].astype(np.float32)
        leafy = np.isin(names, ["foliage", "bush"])
        fields = {
            "cx": prims.cx, "cy": prims.cy, "cz": prims.cz, "a": prims.a, "z1": prims.z1, "kind": prims.kind,
            "k2": np.where(prims.kind == ELLIPSOID, (prims.a / np.maximum(prims.b, 1e-9)) ** 2, 0.0),
            "cyl": prims.kind != ELLIPSOID, "leafy": leafy,
            "albedo_r": albedo[:, 0], "albedo_g": albedo[:, 1], "albedo_b": albedo[:, 2],
            "texture_amp": np.where(leafy, 0.45, 0.22),
            "diffuse": np.where(names == "bark", 0.6, 1.2),  # trunks sit in the crown's shade
            "class_id": prims.class_id,
        }
        # float32 holds every value exactly as the shading uses it (small ints, flags, float32 constants).
        return np.stack([np.asarray(fields[name]).astype(np.float32) for name in _PRIM_FIELDS]).reshape(
            len(_PRIM_FIELDS), len(prims))

    def _sky(self, origin, dx, dy, dz) -> np.ndarray:
        """Sky colour of view directions: horizon-to-zenith gradient, a cloud layer, sun glow."""
        look = self.world.look
        up = np.clip(dz, 0.0, 1.0)
        horizon = np.asarray(look.sky_horizon, np.float32)
        zenith = np.asarray(look.sky_zenith, np.float32)
        colour = np.sqrt(up)[None, :] * (zenith - horizon)[:, None] + horizon[:, None]
        size = self.clouds.shape[0]
        # Cloud layer 800 m up with 25 m texels; rays near the horizon are capped at 40 km.
        reach = np.float32(800.0 / 25.0) / np.maximum(up, np.float32(0.02))
        cu = (np.float32(origin[0] / 25.0) + reach * dx).astype(np.int32) & (size - 1)
        cv = (np.float32(origin[1] / 25.0) + reach * dy).astype(np.int32) & (size - 1)
        density = np.take(self.clouds.ravel(), cv * size + cu)
        cover = np.float32(1.0 - look.cloud_cover)
        cloud = np.clip((density - cover) * np.float32(1 / 0.15), 0.0, 1.0) * np.clip(up * 8.0, 0.0, 1.0)
        shade = np.float32(0.82) + np.float32(0.18) * density
        colour += (shade - colour) * cloud
        sun = np.asarray(look.sun_direction, np.float32)
        glow = np.exp((dx * sun[0] + dy * sun[1] + dz * sun[2] - 1.0) * np.float32(40.0)) * np.float32(0.35)
        colour += glow
        return colour
