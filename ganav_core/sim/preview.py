"""Pictures of a world: a top-down map with obstacles and the expert route, label overlays.

`write_preview` makes the documentation images: one rendered frame, its ground-truth overlay and the
top-down map of the same world with the expert route.
"""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from ..geometry import arc_lengths
from ..groups import GROUPS, RUGD_CLASSES
from ..groups.grouping import overlay as blend
from ..robots import load_robot
from .camera import CameraRenderer
from .expert import expert_route
from .robot import footprint_samples, terrain_attitude
from .scenarios import make_world
from .transforms import Pose3D, raised
from .world import WATER, World, groups_from_classes

RUGD_PALETTE = np.zeros((256, 3), np.uint8)
for _c in RUGD_CLASSES:
    RUGD_PALETTE[_c.id] = _c.rgb
GROUP_PALETTE = np.zeros((256, 3), np.uint8)
for _g in GROUPS:
    GROUP_PALETTE[_g.id] = _g.rgb


def colour_labels(class_ids: np.ndarray) -> np.ndarray:
    """RUGD colour-coded label image (void 255 -> black) of RUGD class ids."""
    return RUGD_PALETTE[class_ids]


def overlay(rgb: np.ndarray, labels: np.ndarray, palette: np.ndarray = GROUP_PALETTE, alpha: float = 0.5) -> np.ndarray:
    """Blend a palette-coloured label image over an RGB image (label 255 left unblended)."""
    return blend(rgb, labels, palette[:255], alpha)


def top_down_map(world: World, path: np.ndarray | None = None, pixels_per_m: float = 10.0) -> np.ndarray:
    """RGB top-down map (north up): lit ground, obstacles in their RUGD colours, start, goal, path."""
    scale = pixels_per_m * world.resolution
    texture = world.ground_texture[::-1]  # rows grow with y; images grow downwards
    size = (int(round(texture.shape[1] * scale)), int(round(texture.shape[0] * scale)))
    image = cv2.resize(texture, size, interpolation=cv2.INTER_AREA)
    x0, y1 = world.origin[0], world.extent[3]

    def px(x, y):
        return int(round((x - x0) * pixels_per_m)), int(round((y1 - y) * pixels_per_m))

    obs = world.obstacles
    for i in range(len(obs)):
        colour = tuple(int(c) for c in RUGD_PALETTE[obs.class_id[i]])
        if obs.kind_name(i) == "log":
            d = 0.5 * obs.length[i] * np.array([np.cos(obs.yaw[i]), np.sin(obs.yaw[i])])
            cv2.line(image, px(obs.x[i] - d[0], obs.y[i] - d[1]), px(obs.x[i] + d[0], obs.y[i] + d[1]), colour,
                     max(1, int(2 * obs.radius[i] * pixels_per_m)), cv2.LINE_AA)
        else:
            radius = obs.crown_radius[i] if obs.kind_name(i) == "tree" else obs.radius[i]
            cv2.circle(image, px(obs.x[i], obs.y[i]), max(1, int(radius * pixels_per_m)), colour, 1, cv2.LINE_AA)
            cv2.circle(image, px(obs.x[i], obs.y[i]), max(1, int(obs.radius[i] * pixels_per_m)), colour, -1,
                       cv2.LINE_AA)
    if path is not None and len(path) > 1:
        pts = np.array([px(x, y) for x, y in path], np.int32).reshape(-1, 1, 2)
        cv2.polylines(image, [pts], False, (255, 255, 255), 5, cv2.LINE_AA)
        cv2.polylines(image, [pts], False, (220, 30, 200), 3, cv2.LINE_AA)
    for pose, colour in ((world.start, (30, 120, 255)), (world.goal, (255, 40, 40))):
        centre = px(pose.x, pose.y)
        cv2.circle(image, centre, int(0.8 * pixels_per_m), (255, 255, 255), -1, cv2.LINE_AA)
        cv2.circle(image, centre, int(0.6 * pixels_per_m), colour, -1, cv2.LINE_AA)
        tip = px(pose.x + 1.5 * np.cos(pose.yaw), pose.y + 1.5 * np.sin(pose.yaw))
        cv2.line(image, centre, tip, colour, 2, cv2.LINE_AA)
    return image


def pose_on_route(world: World, path: np.ndarray, distance: float, half_x: float, half_y: float,
                  base_height: float = 0.0) -> Pose3D:
    """The robot's base_link pose `distance` metres along a path, facing along it, resting on the terrain
    (`base_height` above the ground under its centre, as the profile's `robot.base_height`)."""
    arc = arc_lengths(path)
    i = int(np.clip(np.searchsorted(arc, distance), 1, len(path) - 1))
    x, y = path[i - 1]
    ahead = path[min(len(path) - 1, i + 4)]
    yaw = float(np.arctan2(ahead[1] - y, ahead[0] - x))
    z, roll, pitch = terrain_attitude(world, float(x), float(y), yaw, footprint_samples(half_x, half_y))
    return raised(Pose3D(float(x), float(y), z, roll, pitch, yaw), base_height)


def _most_water_distance(world: World, path: np.ndarray, profile) -> float:
    """The distance along the path (every 3 m) whose small preview frame shows the most water."""
    from ..robots import CameraSpec

    small = CameraRenderer(world, CameraSpec(160, 120, profile.camera.horizontal_fov_deg), profile.camera_mount)
    best, best_count = 4.0, -1
    for distance in np.arange(4.0, min(60.0, len(path) * 0.25), 3.0):
        pose = pose_on_route(world, path, float(distance), profile.footprint_half_x, profile.footprint_half_y,
                             profile.base_height)
        count = int(np.count_nonzero(small.render(pose)[1] == WATER))
        if count > best_count:
            best, best_count = float(distance), count
    return best


def write_preview(out_dir: str | Path, scenario: str, seed: int, robot: str = "jackal",
                  distance: float | None = None) -> dict:
    """Write <scenario>_frame.png, <scenario>_gt_overlay.png and <scenario>_map.png; return their paths.

    The frame is taken `distance` metres along the expert route; None picks the view with most water.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    profile = load_robot(robot)
    world = make_world(scenario, seed)
    path = expert_route(world, profile)
    if distance is None:
        distance = _most_water_distance(world, path, profile)
    pose = pose_on_route(world, path, distance, profile.footprint_half_x, profile.footprint_half_y, profile.base_height)
    rgb, classes = CameraRenderer(world, profile.camera, profile.camera_mount).render(pose)
    groups = groups_from_classes(classes)
    files = {
        "frame": out_dir / f"{scenario}_frame.png",
        "gt_overlay": out_dir / f"{scenario}_gt_overlay.png",
        "map": out_dir / f"{scenario}_map.png",
    }
    cv2.imwrite(str(files["frame"]), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    cv2.imwrite(str(files["gt_overlay"]), cv2.cvtColor(overlay(rgb, groups), cv2.COLOR_RGB2BGR))
    top = top_down_map(world, path)
    cam = (int(round(pose.x * 10)), int(round((world.extent[3] - pose.y) * 10)))
    cv2.circle(top, cam, 6, (255, 255, 0), -1, cv2.LINE_AA)
    cv2.imwrite(str(files["map"]), cv2.cvtColor(top, cv2.COLOR_RGB2BGR))
    return {**{k: str(v) for k, v in files.items()}, "distance_m": float(distance)}
