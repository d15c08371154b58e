"""Group masks onto the grid: oracle tests against the synthetic world's ground-truth class map."""
import dataclasses
import math

import numpy as np
import pytest

from ganav_core.costmap import NOT_SEEN, Costmap, CostmapConfig, InputRejected, TerrainCosts
from ganav_core.geometry import CameraModel
from ganav_core.groups import load_grouping
from ganav_core.robots import load_robot
from ganav_core.sim import CameraRenderer, make_world
from ganav_core.sim.camera import camera_pose
from ganav_core.sim.expert import expert_route
from ganav_core.sim.preview import pose_on_route
from ganav_core.sim.transforms import Pose3D
from ganav_core.sim.world import Obstacles, groups_from_classes

JACKAL = load_robot("jackal")
CAMERA = CameraModel.from_spec(JACKAL.camera)


@pytest.fixture(scope="module")
def flat_world():
    """The walkway world (pond, grass, concrete) with its ground made flat and no obstacles."""
    world = make_world("walkway", 3)
    return dataclasses.replace(world, height_map=np.zeros_like(world.height_map), obstacles=Obstacles.from_rows([]))


def _costmap(**overrides) -> Costmap:
    return Costmap(CostmapConfig(**overrides), robot=JACKAL, camera=CAMERA)


@pytest.mark.parametrize("x,y,yaw", [(13.4, 23.6, 0.79), (30.0, 30.0, 2.0), (10.0, 40.0, -1.0)])
def test_projected_mask_agrees_with_ground_truth_on_flat_ground_within_8_m(flat_world, x, y, yaw):
    pose = Pose3D(x, y, 0.0, yaw=yaw)
    renderer = CameraRenderer(flat_world, JACKAL.camera, JACKAL.camera_mount)
    mask = groups_from_classes(renderer.render(pose)[1])
    costmap = _costmap(max_range=8.0)
    costmap.update_mask(mask, 1_000_000_000, pose.matrix())
    semantic = costmap.layer("semantic")
    cx, cy = costmap.window.geometry.cell_centres()
    truth = groups_from_classes(flat_world.class_at(cx, cy))
    # Which cells the camera sees, by the simulator's own projection of each cell centre.
    optical = np.linalg.inv(camera_pose(pose, JACKAL.camera_mount)) @ np.stack(
        [cx.ravel(), cy.ravel(), np.zeros(cx.size), np.ones(cx.size)])
    depth = optical[2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = CAMERA.fx * optical[0] / depth + CAMERA.cx
        v = CAMERA.fy * optical[1] / depth + CAMERA.cy
    camera_xy = camera_pose(pose, JACKAL.camera_mount)[:2, 3]
    reach = np.hypot(cx.ravel() - camera_xy[0], cy.ravel() - camera_xy[1])
    in_view = ((depth > 0.2) & (u > -0.5) & (u < CAMERA.width - 0.5) & (v > -0.5) & (v < CAMERA.height - 0.5)
               & (reach <= 8.0)).reshape(cx.shape) & (truth != 255)
    known = semantic >= 0
    assert in_view.sum() > 3000
    assert (known & in_view).sum() >= 0.99 * in_view.sum()
    assert (known & ~in_view).sum() <= 0.01 * in_view.sum()  # nothing beyond 8 m or outside the view
    agree = semantic[in_view] == costmap.cost_table[truth[in_view]]
    assert agree.mean() >= 0.95


def test_pixels_above_the_horizon_and_beyond_max_range_are_never_projected():
    costmap = _costmap(max_range=6.0)
    pitch = math.radians(JACKAL.camera_mount.pitch_down_deg)
    horizon_v = CAMERA.cy - CAMERA.fy * np.tan(pitch)  # level camera body, ground plane ahead
    mask = np.full((CAMERA.height, CAMERA.width), 1, np.uint8)  # smooth below the horizon
    mask[: int(np.ceil(horizon_v)) + 1] = 4  # forbidden on and above it
    pose = np.eye(4)
    costmap.update_mask(mask, 1, pose)
    semantic = costmap.layer("semantic")
    assert (semantic == 0).sum() > 1000
    assert not (semantic == 100).any()
    cx, cy = costmap.window.geometry.cell_centres()
    reach = np.hypot(cx - JACKAL.camera_mount.x, cy - JACKAL.camera_mount.y)
    assert not (semantic[reach > 6.0 + 0.1] >= 0).any()
    assert (semantic[(reach < 5.5) & (np.abs(cy) < 0.5) & (cx > 1.0)] == 0).all()


def test_group_names_decide_the_cost_of_each_mask_id():
    mask = np.full((CAMERA.height, CAMERA.width), 3, np.uint8)
    husky_names = load_grouping("rugd_6_husky").group_names  # five groups: id 3 is forbidden there
    six = _costmap()
    five = _costmap(group_names=husky_names)
    six.update_mask(mask, 1, np.eye(4))
    five.update_mask(mask, 1, np.eye(4))
    assert set(np.unique(six.layer("semantic"))) == {-1, 50}  # bumpy
    assert set(np.unique(five.layer("semantic"))) == {-1, 100}  # forbidden
    void = _costmap()
    void.update_mask(np.full_like(mask, 255), 1, np.eye(4))
    assert (void.layer("semantic") == -1).all()
    with pytest.raises(Exception, match="group 'navigable' has no cost"):
        TerrainCosts(group_costs={"background": -1}).cost_table(("background", "navigable"))


def test_unseen_in_view_option_marks_the_view_that_saw_no_ground():
    mask = np.zeros((CAMERA.height, CAMERA.width), np.uint8)  # all background
    mask[400:] = 1
    plain, marked = _costmap(), _costmap(unseen_in_view_cost=60)
    for costmap in (plain, marked):
        costmap.update_mask(mask, 1, np.eye(4))
    p, m = plain.layer("semantic"), marked.layer("semantic")
    assert set(np.unique(p)) == {-1, 0}
    assert set(np.unique(m)) == {-1, 0, 60}
    assert ((m == 0) == (p == 0)).all()
    assert (m == 60).sum() > (m == 0).sum()


def test_masks_of_another_size_than_the_camera_are_refused():
    costmap = _costmap()
    with pytest.raises(InputRejected) as err:
        costmap.update_mask(np.zeros((240, 320), np.uint8), 1, np.eye(4))
    assert err.value.kind == "mask_size"
    with pytest.raises(InputRejected, match="uint8"):
        costmap.update_mask(np.zeros((480, 640), np.int32), 1, np.eye(4))


@pytest.fixture(scope="module")
def hilly():
    world = dataclasses.replace(make_world("trail", 2), obstacles=Obstacles.from_rows([]))
    route = expert_route(world, JACKAL)
    pose = pose_on_route(world, route, 15.0, JACKAL.footprint_half_x, JACKAL.footprint_half_y)
    mask = groups_from_classes(CameraRenderer(world, JACKAL.camera, JACKAL.camera_mount).render(pose)[1])
    return world, pose, mask


def test_elevation_surface_projection_follows_hills_where_the_flat_plane_fails(hilly):
    world, pose, mask = hilly
    costmap = _costmap(max_range=8.0)
    costmap.window.recentre(pose.x, pose.y)
    geometry = costmap.window.geometry
    cx, cy = geometry.cell_centres()
    truth = groups_from_classes(world.class_at(cx, cy))
    heights = world.height_at(cx, cy).astype(np.float64)
    flat, flat_view = costmap.projector.flat(mask, geometry, pose.matrix())
    surface, surface_view = costmap.projector.on_surface(mask, geometry, pose.matrix(), heights)
    scored_flat, scored_surface = flat_view & (truth != 255), surface_view & (truth != 255)
    assert scored_surface.sum() > 1000
    flat_agree = (flat[scored_flat] == truth[scored_flat]).mean()
    surface_agree = (surface[scored_surface] == truth[scored_surface]).mean()
    assert flat_agree < 0.8 and surface_agree >= 0.95
    assert (surface[~surface_view] == NOT_SEEN).all()


def test_elevation_surface_projection_skips_cells_hidden_behind_a_ridge():
    costmap = _costmap(max_range=9.0)
    geometry = costmap.window.geometry
    cx, cy = geometry.cell_centres()
    heights = np.where((cx > 4.0) & (cx < 4.5), 1.0, 0.0)  # a 1 m ridge across the view, camera at 0.45 m
    mask = np.full((CAMERA.height, CAMERA.width), 2, np.uint8)
    _groups, in_view = costmap.projector.on_surface(mask, geometry, np.eye(4), heights)
    ahead = np.abs(cy) < 1.0
    assert in_view[ahead & (cx > 1.5) & (cx < 3.9)].all()
    assert in_view[ahead & (cx > 4.0) & (cx < 4.5)].any()  # the ridge's own face and top
    assert not in_view[ahead & (cx > 4.7)].any()  # hidden ground behind it
    _flat, flat_view = costmap.projector.flat(mask, geometry, np.eye(4))
    assert flat_view[ahead & (cx > 4.7) & (cx < 8.0)].all()  # the flat plane has no occlusion


def test_elevation_mode_costmap_uses_lidar_heights_and_beats_the_flat_plane(hilly):
    from ganav_core.sim import Lidar

    world = hilly[0]
    route = expert_route(world, JACKAL)
    lidar = Lidar(world, JACKAL.lidar, JACKAL.lidar_mount, seed=0, noise=False)
    pose = pose_on_route(world, route, 25.0, JACKAL.footprint_half_x, JACKAL.footprint_half_y)
    mask = groups_from_classes(CameraRenderer(world, JACKAL.camera, JACKAL.camera_mount).render(pose)[1])
    scores = {}
    for mode in ("flat", "elevation"):
        costmap = _costmap(max_range=8.0, projection=mode)
        stamp = 1_000_000_000
        for distance in (23.0, 24.0, 25.0):  # the robot drove up to here, scanning
            pose = pose_on_route(world, route, distance, JACKAL.footprint_half_x, JACKAL.footprint_half_y)
            costmap.update_scan(lidar.scan(pose), stamp, pose.matrix())
            stamp += 100_000_000
        costmap.update_mask(mask, stamp, pose.matrix())
        semantic = costmap.layer("semantic")
        cx, cy = costmap.window.geometry.cell_centres()
        truth = costmap.cost_table[groups_from_classes(world.class_at(cx, cy))]
        scored = (semantic >= 0) & (truth >= 0)
        scores[mode] = (semantic[scored] == truth[scored]).mean()
    assert scores["flat"] < 0.9 and scores["elevation"] >= 0.95


def test_obstacle_pixels_are_left_to_the_lidar_in_flat_projection():
    # A mask all "obstacle": on the flat plane every pixel below the horizon would become a lethal
    # ground cell, the shadow of a tree stretching to max_range. By default none is painted.
    obstacle = load_grouping("rugd_6").group_names.index("obstacle")
    mask = np.full((CAMERA.height, CAMERA.width), obstacle, np.uint8)
    default = _costmap()
    assert default.update_mask(mask, 1, np.eye(4)) == 0 and (default.layer("semantic") == -1).all()
    projected = _costmap(unprojected_groups=())
    assert projected.update_mask(mask, 1, np.eye(4)) > 1000
    assert set(np.unique(projected.layer("semantic"))) == {-1, 100}
