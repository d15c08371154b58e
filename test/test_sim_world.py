"""Synthetic worlds: lookups, scenario properties, determinism of worlds, images and scans."""
import numpy as np
import pytest
from test_sim_fixtures import RES, cell_centres, make_test_world

from ganav_core.errors import GanavError
from ganav_core.groups import IGNORE_INDEX, RUGD_6_GROUPS, RUGD_CLASS_ID
from ganav_core.robots import CameraSpec, load_robot
from ganav_core.sim import SCENARIOS, CameraRenderer, Lidar, Pose3D, expert_route, groups_from_classes, make_world
from ganav_core.sim.expert import path_length

C = RUGD_CLASS_ID


@pytest.fixture(scope="module")
def worlds():
    return {s: make_world(s, 3) for s in SCENARIOS}


def test_height_at_is_bilinear_between_cell_centres_and_flat_beyond_the_edge():
    n = int(60 / RES)
    x = cell_centres(n)
    heights = (0.3 * x[None, :] - 0.2 * x[:, None] + 1.0).astype(np.float32)  # a plane through the centres
    world = make_test_world(heights=heights)
    rng = np.random.default_rng(0)
    px, py = rng.uniform(1, 59, 500), rng.uniform(1, 59, 500)
    assert np.allclose(world.height_at(px, py), 0.3 * px - 0.2 * py + 1.0, atol=1e-4)
    # Beyond the map the edge value continues.
    assert world.height_at(-5.0, 30.0) == pytest.approx(world.height_at(x[0], 30.0), abs=1e-5)


def test_class_at_is_nearest_cell_and_void_outside():
    world = make_test_world()
    assert world.class_at(0.5 * RES, 0.5 * RES) == world.class_map[0, 0]
    assert world.class_at(59.99, 0.01) == world.class_map[0, -1]
    assert world.class_at(0.01, 59.99) == world.class_map[-1, 0]
    assert np.all(world.class_at([-0.01, 60.01, 30.0], [30.0, 30.0, -1.0]) == IGNORE_INDEX)


def test_groups_follow_the_rugd_6_group_list_and_void_stays_ignored():
    classes = np.array([[C["concrete"], C["water"], C["bush"], 255]], np.uint8)
    groups = groups_from_classes(classes)
    assert groups.tolist() == [[RUGD_6_GROUPS[C["concrete"]], 4, 5, IGNORE_INDEX]]


def test_unknown_scenario_and_bad_seed_are_clear_errors():
    with pytest.raises(GanavError, match="unknown scenario 'beach'; choose one of walkway, trail"):
        make_world("beach", 1)
    with pytest.raises(GanavError, match="seed"):
        make_world("trail", -1)


def test_same_seed_same_world_bit_for_bit(worlds):
    again = make_world("trail", 3)
    first = worlds["trail"]
    assert first.class_map.tobytes() == again.class_map.tobytes()
    assert first.height_map.tobytes() == again.height_map.tobytes()
    assert first.ground_texture.tobytes() == again.ground_texture.tobytes()
    assert all(np.array_equal(getattr(first.obstacles, f), getattr(again.obstacles, f)) for f in first.obstacles.FIELDS)
    other = make_world("trail", 4)
    assert first.class_map.tobytes() != other.class_map.tobytes()


def test_same_seed_same_image_and_scan_bytes(worlds):
    profile = load_robot("jackal")
    spec = CameraSpec(160, 120, 70.0)
    outputs = []
    for world in (worlds["dirt_road"], make_world("dirt_road", 3)):
        pose = Pose3D(world.start.x, world.start.y, float(world.height_at(world.start.x, world.start.y)), 0.01, 0.02,
                      world.start.yaw)
        rgb, classes = CameraRenderer(world, spec, profile.camera_mount).render(pose)
        scan = Lidar(world, profile.lidar, profile.lidar_mount, seed=7).scan(pose)
        outputs.append((rgb.tobytes(), classes.tobytes(), scan.tobytes()))
    assert outputs[0] == outputs[1]
    noisy = Lidar(worlds["dirt_road"], profile.lidar, profile.lidar_mount, seed=8).scan(pose)
    assert noisy.tobytes() != outputs[0][2]  # another scanner seed, other range noise


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_scenarios_have_the_papers_ingredients(worlds, scenario):
    world = worlds[scenario]
    x0, x1, y0, y1 = world.extent
    assert x1 - x0 >= 50 and y1 - y0 >= 50
    counts = np.bincount(world.class_map.ravel(), minlength=256)
    assert counts[C["water"]] > 0 and world.water_level is not None
    assert len(world.obstacles) > 50
    kinds = {world.obstacles.kind_name(i) for i in range(len(world.obstacles))}
    assert {"tree", "bush"} <= kinds
    # Water lies below its banks.
    water = world.class_map == C["water"]
    assert np.all(world.height_map[water] == np.float32(world.water_level))
    shore = np.zeros_like(water)
    shore[1:-1, 1:-1] = (water[:-2, 1:-1] | water[2:, 1:-1] | water[1:-1, :-2] | water[1:-1, 2:]) & ~water[1:-1, 1:-1]
    assert np.median(world.height_map[shore]) > world.water_level
    for pose in (world.start, world.goal):
        assert world.class_at(pose.x, pose.y) != C["water"]
        circles = world.obstacles.footprint_circles()
        assert np.min(np.hypot(circles[:, 0] - pose.x, circles[:, 1] - pose.y) - circles[:, 2]) > 1.0
    smooth = counts[C["concrete"]] + counts[C["asphalt"]]
    if scenario == "off_road":
        assert smooth == 0 and len(world.route) == 0
    else:
        assert len(world.route) > 0


@pytest.mark.parametrize("scenario,surface", [("walkway", "concrete"), ("trail", "dirt"), ("dirt_road", "dirt")])
def test_expert_keeps_to_the_most_navigable_route_while_water_sits_on_the_shortcut(worlds, scenario, surface):
    world = worlds[scenario]
    profile = load_robot("husky")
    path = expert_route(world, profile)
    on = world.class_at(path[:, 0], path[:, 1])
    assert np.mean(on == C[surface]) > 0.9
    assert not np.any(on == C["water"])
    straight = np.linspace([world.start.x, world.start.y], [world.goal.x, world.goal.y], 400)
    assert np.any(world.class_at(straight[:, 0], straight[:, 1]) == C["water"])  # the lure
    assert path_length(path) > np.hypot(world.goal.x - world.start.x, world.goal.y - world.start.y)
