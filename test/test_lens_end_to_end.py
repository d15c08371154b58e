"""A camera with a lens drives the costmap as its pinhole twin does: the same views rendered through a
plumb_bob lens and an equidistant fisheye and without one, turned into group masks from the
simulator's exact labels (no network), each projected by a Costmap with its own CameraModel
(CameraModel.from_spec). Their semantic layers agree cell for cell where both see the ground; the
lens's wider view adds cells of its own. Read as a pinhole's (the lens ignored), the same masks
disagree far more, so the agreement measures the lens handling, not the scene.

Measured (320x240, 70 degree field of view, the costmap's default 20 m window and 10 m range; 3 views):
  checkerboard of 1 m squares (smooth / rough):  the same cost on 95.4 % (plumb_bob) and 95.7 %
      (equidistant) of the cells both views see; seen by one only: 12.5 % / 10.2 % of the cells either
      sees, 0.0 % by the pinhole only; within 4 m of the robot the lens view's costs are the squares'
      own on 99.7 % / 99.8 % of cells (the pinhole's: 99.9 %); lens ignored: 81 % / 82 % the same.
  the trail scenario:  the same cost on 99.1 % / 99.1 %; seen by one only 14 % / 11 %, 0.4 % by the
      pinhole only; lens ignored: 97.8 % / 98.1 %.
The disagreements lie on class edges, most of them far out, where one pixel spans up to half a metre
of ground: each view samples the nearest traced ray, the lens view once more through its resampling.
The bounds below sit a little under those figures.
"""
from dataclasses import dataclass, replace

import numpy as np
import pytest
from test_sim_fixtures import make_test_world

from ganav_core.costmap import Costmap, CostmapConfig
from ganav_core.geometry import CameraModel
from ganav_core.robots import CameraSpec, load_robot
from ganav_core.sim.camera import CameraRenderer
from ganav_core.sim.expert import expert_route
from ganav_core.sim.preview import pose_on_route
from ganav_core.sim.scenarios import make_world
from ganav_core.sim.transforms import Pose3D, raised
from ganav_core.sim.world import groups_from_classes

PINHOLE = CameraSpec(320, 240, 70.0)
LENSES = {
    "plumb_bob": replace(PINHOLE, distortion_model="plumb_bob", distortion=(-0.3, 0.1, 0.0, 0.0, 0.0)),
    "equidistant": replace(PINHOLE, distortion_model="equidistant", distortion=(0.08, -0.02, 0.004, 0.0)),
}


@dataclass
class Agreement:
    both: int = 0  # cells both views give a cost
    same: int = 0  # of those, cells with the same cost
    either: int = 0  # cells either view gives a cost
    one_only: int = 0  # cells only one view gives a cost
    pinhole_only: int = 0
    ignored_both: int = 0  # the lens masks read as a pinhole's: cells both see ...
    ignored_same: int = 0  # ... with the same cost

    def add(self, pinhole: np.ndarray, lens: np.ndarray, ignored: np.ndarray) -> None:
        seen_p, seen_l, seen_i = pinhole >= 0, lens >= 0, ignored >= 0
        both = seen_p & seen_l
        self.both += int(both.sum())
        self.same += int((pinhole == lens)[both].sum())
        self.either += int((seen_p | seen_l).sum())
        self.one_only += int((seen_p ^ seen_l).sum())
        self.pinhole_only += int((seen_p & ~seen_l).sum())
        self.ignored_both += int((seen_p & seen_i).sum())
        self.ignored_same += int((pinhole == ignored)[seen_p & seen_i].sum())

    @property
    def shares(self) -> dict[str, float]:
        return {"same": self.same / self.both, "one_only": self.one_only / self.either,
                "pinhole_only": self.pinhole_only / self.either,
                "ignored_same": self.ignored_same / self.ignored_both}


def project(world, spec: CameraSpec, camera: CameraModel, profile, pose: Pose3D) -> Costmap:
    """A costmap holding one frame's ground-truth groups, projected with `camera`."""
    _, classes = CameraRenderer(world, spec, profile.camera_mount).render(pose)
    costmap = Costmap(CostmapConfig(robot=profile.name, projection="flat"), robot=profile, camera=camera)
    costmap.update_mask(groups_from_classes(classes), 1, pose.matrix())
    return costmap


def measure(world, poses, lens: str, profile) -> tuple[Agreement, list[Costmap]]:
    """The agreement of the lens's and the pinhole's semantic layers over `poses`, and the lens's costmaps."""
    spec = LENSES[lens]
    result, costmaps = Agreement(), []
    for pose in poses:
        pinhole = project(world, PINHOLE, CameraModel.from_spec(PINHOLE), profile, pose).layer("semantic")
        bent = project(world, spec, CameraModel.from_spec(spec), profile, pose)
        ignored = project(world, spec, CameraModel.from_spec(PINHOLE), profile, pose).layer("semantic")
        result.add(pinhole, bent.layer("semantic"), ignored)
        costmaps.append(bent)
    return result, costmaps


def true_costs(world, costmap: Costmap) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The cost of the class under each cell's centre, and the centres' odom x, y."""
    m = costmap.window.geometry.odom_from_cell()
    rows, cols = costmap.layer("semantic").shape
    col, row = np.meshgrid(np.arange(cols), np.arange(rows))
    x, y = m[0, 0] * col + m[0, 1] * row + m[0, 2], m[1, 0] * col + m[1, 1] * row + m[1, 2]
    return costmap.cost_table[groups_from_classes(world.class_at(x, y).astype(np.uint8))], x, y


def checker_poses(base_height: float) -> list[Pose3D]:
    return [raised(Pose3D(x, y, 0.0, 0.0, 0.0, yaw), base_height)
            for x, y, yaw in ((20.0, 30.0, 0.2), (30.0, 25.0, 1.9), (35.0, 35.0, -2.5))]


@pytest.mark.parametrize("lens", list(LENSES))
def test_a_lens_and_its_pinhole_cost_a_checkerboard_alike(lens):
    jackal, j100 = load_robot("jackal"), load_robot("jackal_j100")
    world = make_test_world()
    poses = checker_poses(0.0)
    agreement, costmaps = measure(world, poses, lens, jackal)
    s = agreement.shares
    assert s["same"] >= 0.94 and s["one_only"] <= 0.15 and s["pinhole_only"] <= 0.01
    assert s["ignored_same"] <= 0.88  # the lens matters here
    # Near the robot, where a pixel spans a few centimetres, the lens view costs each cell as its square.
    for pose, costmap in zip(poses, costmaps):
        truth, x, y = true_costs(world, costmap)
        layer = costmap.layer("semantic")
        near = (layer >= 0) & (np.hypot(x - pose.x, y - pose.y) < 4.0)
        assert near.sum() > 800 and (layer == truth)[near].mean() >= 0.995
    # base_link 0.0655 m up with the sensors at the same place above the ground: the very same layers.
    _, raised_costmaps = measure(world, checker_poses(j100.base_height), lens, j100)
    assert all(np.array_equal(a.layer("semantic"), b.layer("semantic")) for a, b in zip(costmaps, raised_costmaps))


@pytest.mark.parametrize("lens", list(LENSES))
def test_a_lens_and_its_pinhole_cost_a_trail_alike(lens):
    profile = load_robot("jackal")
    world = make_world("trail", 3)
    route = expert_route(world, profile)
    poses = [pose_on_route(world, route, distance, profile.footprint_half_x, profile.footprint_half_y)
             for distance in (6.0, 14.0, 22.0)]
    s = measure(world, poses, lens, profile)[0].shares
    assert s["same"] >= 0.98 and s["one_only"] <= 0.2 and s["pinhole_only"] <= 0.01
