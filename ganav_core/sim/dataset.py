"""`ganav sim dataset`: synthetic image/label pairs in the RUGD directory layout.

    OUT/RUGD_frames-with-annotations/<scenario>/<scenario>_<00000>.png   RGB frames
    OUT/RUGD_annotations/<scenario>/<scenario>_<00000>.png               RUGD colour-coded labels
    OUT/ganav_sim_dataset.json                                           how it was made, counts

One folder per scenario, as RUGD has one per sequence. Each world serves `frames_per_world`
views: 60 % from the designed route (or anywhere in off_road) with jittered heading, the rest
from random passable places; camera height, pitch and field of view vary a little around the
Jackal and Husky mounts so the model does not learn one horizon line. Void (outside the map)
is black (0, 0, 0), RUGD's void colour.

With `shift` kinds (ganav_core.sim.shift) the same worlds and views come out with looks and
camera effects outside the training ranges: a held-out set whose labels and poses equal the
unshifted set of the same seed. With `looks="wide"` (ganav_core.sim.looks) the same worlds and
views come out with more varied lighting, skies and colours that stop short of the shifted ranges:
a training set for models that should not learn one look.
"""
from __future__ import annotations

import json
import math
import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from ..errors import GanavError
from ..robots import CameraMount, CameraSpec, load_robot
from .camera import CameraRenderer
from .looks import LOOKS, WIDE_LOOKS_VERSION, widen
from .preview import colour_labels
from .robot import footprint_samples, terrain_attitude
from .scenarios import SCENARIOS, make_world
from .shift import Shift, shift_kinds
from .transforms import Pose3D, raised
from .world import WATER, World

FRAMES_DIR = "RUGD_frames-with-annotations"
LABELS_DIR = "RUGD_annotations"
MANIFEST = "ganav_sim_dataset.json"


@dataclass
class DatasetReport:
    out: Path
    frames: dict[str, int] = field(default_factory=dict)
    class_pixels: list[int] = field(default_factory=lambda: [0] * 256)
    skipped: bool = False


def _pick_pose(world: World, rng: np.random.Generator, half_x: float, half_y: float, base_height: float) -> Pose3D:
    """A base_link pose (base_height above the ground) on the route or a random passable place."""
    circles = world.obstacles.footprint_circles()
    x0, x1, y0, y1 = world.extent
    for _ in range(200):
        if len(world.route) and rng.uniform() < 0.6:
            i = int(rng.integers(0, len(world.route) - 20))
            (x, y), ahead = world.route[i], world.route[i + 19]
            yaw = math.atan2(ahead[1] - y, ahead[0] - x) + (math.pi if rng.uniform() < 0.3 else 0.0)
            normal = yaw + math.pi / 2
            lateral = rng.normal(0.0, 0.8)
            x, y = x + lateral * math.cos(normal), y + lateral * math.sin(normal)
            yaw += rng.normal(0.0, 0.35)
        else:
            x, y = rng.uniform(x0 + 5, x1 - 5), rng.uniform(y0 + 5, y1 - 5)
            to_goal = math.atan2(world.goal.y - y, world.goal.x - x)
            yaw = to_goal + rng.normal(0.0, 1.2)
        if world.class_at(x, y) == WATER:
            continue
        if len(circles) and np.min(np.hypot(circles[:, 0] - x, circles[:, 1] - y) - circles[:, 2]) < 0.8:
            continue
        z, roll, pitch = terrain_attitude(world, x, y, yaw, footprint_samples(half_x, half_y))
        return raised(Pose3D(float(x), float(y), z, roll, pitch, float(yaw)), base_height)
    return raised(Pose3D(world.start.x, world.start.y, float(world.height_at(world.start.x, world.start.y)), 0.0, 0.0,
                         world.start.yaw), base_height)


def made_with(folder: str | Path) -> dict | None:
    """The recipe a `ganav sim dataset` folder was made with (its manifest's); None without a readable one."""
    manifest = Path(folder) / MANIFEST
    if not manifest.is_file():
        return None
    try:
        return json.loads(manifest.read_text()).get("recipe")
    except ValueError:
        return None


def _check_out(out: Path, recipe: dict) -> bool:
    if out.exists() and not out.is_dir():
        raise GanavError(f"--out {out} is a file, not a folder")
    if not out.exists() or not any(out.iterdir()):
        return False
    if not (out / MANIFEST).is_file():
        raise GanavError(f"--out {out} is not empty and holds no synthetic dataset; choose a new folder")
    if made_with(out) != recipe:
        raise GanavError(f"--out {out} already holds a different dataset; choose a new folder or remove it")
    return True


def _check_looks(looks: str) -> None:
    if looks not in LOOKS:
        raise GanavError(f"--looks {looks!r}: choose from {', '.join(LOOKS)}")


def render_frames(n: int, seed: int, scenarios=SCENARIOS, width: int = 688, height: int = 550,
                  frames_per_world: int = 20, shift=(), looks: str = "standard"):
    """(scenario, frame index within it, RGB uint8, class ids uint8) for `n` frames spread over
    `scenarios` in turn, scenario by scenario; the same arguments give the same frames. `shift`
    kinds and `looks="wide"` (ganav_core.sim.looks) change only the images: classes and poses are
    those of the standard frames."""
    scenarios = tuple(scenarios)
    kinds = shift_kinds(shift)
    _check_looks(looks)
    profiles = [load_robot("jackal"), load_robot("husky")]
    per_scenario = {s: [i for i in range(n) if i % len(scenarios) == k] for k, s in enumerate(scenarios)}
    for k, scenario in enumerate(scenarios):
        for frame in range(len(per_scenario[scenario])):
            world_index, view = divmod(frame, frames_per_world)
            if view == 0:
                world = make_world(scenario, seed * 1000 + world_index)
                rng = np.random.default_rng([seed, k, world_index, 11])
                renderers = {}
                if looks == "wide":  # its own stream too, apart from the poses' and the shift's
                    world = widen(world, np.random.default_rng([seed, k, world_index, 17]))
                if kinds:
                    # Its own stream: the pose stream `rng` must not see the shift.
                    world_shift = Shift(kinds, np.random.default_rng([seed, k, world_index, 13]))
                    world = world_shift.world(world)
            profile = profiles[int(rng.integers(0, 2))]
            mount = profile.camera_mount
            mount = CameraMount(x=mount.x, y=mount.y, z=mount.z * rng.uniform(0.85, 1.2),
                                pitch_down_deg=mount.pitch_down_deg + rng.uniform(-5.0, 6.0),
                                roll_deg=rng.normal(0.0, 1.0))
            fov = float(rng.choice([60.0, 70.0, 70.0, 80.0]))
            if fov not in renderers:
                renderers[fov] = CameraRenderer(world, CameraSpec(width=width, height=height, horizontal_fov_deg=fov))
            renderer = renderers[fov]
            renderer.mount = mount
            pose = _pick_pose(world, rng, profile.footprint_half_x, profile.footprint_half_y, profile.base_height)
            rgb, classes = renderer.render(pose)
            if kinds:
                rgb = world_shift.image(rgb)
            yield scenario, frame, rgb, classes


def write_dataset(out: str | Path, n: int, seed: int, scenarios=SCENARIOS, width: int = 688, height: int = 550,
                  frames_per_world: int = 20, progress=None, shift=(), looks: str = "standard") -> DatasetReport:
    """Render `n` frames (spread over `scenarios` in turn) with exact labels into `out`; `shift`:
    kinds of held-out looks and camera effects (ganav_core.sim.shift.SHIFT_KINDS)."""
    out = Path(out)
    scenarios = tuple(scenarios)
    if isinstance(n, bool) or not isinstance(n, int) or n <= 0:
        raise GanavError(f"--n must be a positive integer, got {n!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise GanavError(f"--seed must be a non-negative integer, got {seed!r}")
    unknown = [s for s in scenarios if s not in SCENARIOS]
    if unknown or not scenarios:
        raise GanavError(f"unknown scenario {unknown[0] if unknown else ''!r}; choose from {', '.join(SCENARIOS)}")
    if not (16 <= width <= 4096 and 16 <= height <= 4096):
        raise GanavError(f"image size {width}x{height} is outside 16..4096")
    if frames_per_world <= 0:
        raise GanavError("--frames-per-world must be positive")
    kinds = shift_kinds(shift)
    recipe = dict(n=n, seed=seed, scenarios=list(scenarios), width=width, height=height,
                  frames_per_world=frames_per_world)
    if kinds:  # only then, so that unshifted folders made before keep their recipe
        recipe["shift"] = list(kinds)
    _check_looks(looks)
    if looks != "standard":
        recipe["looks"], recipe["looks_version"] = looks, WIDE_LOOKS_VERSION
    if _check_out(out, recipe):
        return DatasetReport(out=out, skipped=True)
    tmp = out.parent / f".{out.name}.partial-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    report = DatasetReport(out=out)
    counts = np.zeros(256, np.int64)
    try:
        for scenario in scenarios:
            (tmp / FRAMES_DIR / scenario).mkdir(parents=True)
            (tmp / LABELS_DIR / scenario).mkdir(parents=True)
            report.frames[scenario] = 0
        for done, (scenario, frame, rgb, classes) in enumerate(
                render_frames(n, seed, scenarios, width, height, frames_per_world, kinds, looks), start=1):
            name = f"{scenario}_{frame:05d}.png"
            cv2.imwrite(str(tmp / FRAMES_DIR / scenario / name), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
            label_bgr = cv2.cvtColor(colour_labels(classes), cv2.COLOR_RGB2BGR)
            cv2.imwrite(str(tmp / LABELS_DIR / scenario / name), label_bgr)
            counts += np.bincount(classes.ravel(), minlength=256)
            report.frames[scenario] += 1
            if progress is not None:
                progress(done, n)
        report.class_pixels = counts.tolist()
        manifest = dict(recipe=recipe, frames=report.frames, layout=[FRAMES_DIR, LABELS_DIR],
                        class_pixels={str(i): int(c) for i, c in enumerate(counts) if c})
        (tmp / MANIFEST).write_text(json.dumps(manifest, indent=1, sort_keys=True))
        if out.exists():
            out.rmdir()
        tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return report
