"""LiDAR elevation cost against scenes with known geometry, scanned by an analytic ray caster
(flat ground, a ramp, axis-aligned boxes) written here, independent of the simulator."""
import dataclasses
import math

import numpy as np
import pytest

from ganav_core.costmap import Costmap, CostmapConfig, TerrainCosts
from ganav_core.geometry import base_from_lidar, planar_pose_matrix
from ganav_core.robots import load_robot, load_robot_section

JACKAL = load_robot("jackal")
HUSKY = load_robot("husky")


def cast(odom_T_lidar, boxes=(), ramp=None, domes=(), beams=16, azimuth_step_deg=0.5, max_range=30.0):
    """(N, 3) lidar-frame returns of a 16-beam +-15 degree scanner. Ground z = 0, or with
    `ramp=(x0, angle)` z = tan(angle) (x - x0) beyond x0; boxes are (x0, x1, y0, y1, height); domes
    (x, y, radius, height) are the upper halves of ellipsoids standing on the ground (a rock)."""
    elevation = np.radians(np.linspace(-15.0, 15.0, beams))
    azimuth = np.radians(np.arange(0.0, 360.0, azimuth_step_deg))
    az, el = np.meshgrid(azimuth, elevation, indexing="ij")
    local = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], -1).reshape(-1, 3)
    d = local @ odom_T_lidar[:3, :3].T
    o = odom_T_lidar[:3, 3]
    t = np.full(len(d), np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        flat = np.where(d[:, 2] < 0, -o[2] / d[:, 2], np.inf)
        if ramp is not None:
            x0, angle = ramp
            n = np.array([-math.tan(angle), 0.0, 1.0])
            on_ramp = (n @ np.array([x0, 0.0, 0.0]) - n @ o) / (d @ n)
            ok = (on_ramp > 0) & (o[0] + on_ramp * d[:, 0] >= x0)
            t = np.where(ok, on_ramp, t)
            flat = np.where(o[0] + flat * d[:, 0] < x0, flat, np.inf)
        t = np.minimum(t, flat)
        for x_lo, x_hi, y_lo, y_hi, height in boxes:
            lo = (np.array([x_lo, y_lo, 0.0]) - o) / d
            hi = (np.array([x_hi, y_hi, height]) - o) / d
            near = np.minimum(lo, hi).max(1)
            far = np.maximum(lo, hi).min(1)
            hit = (far >= np.maximum(near, 0.0)) & (near > 0)
            t = np.where(hit, np.minimum(t, near), t)
        for cx, cy, radius, height in domes:  # a sphere after scaling z by radius / height
            scale = np.array([1.0, 1.0, radius / height])
            oc, ds = (o - np.array([cx, cy, 0.0])) * scale, d * scale
            a, b, c = (ds * ds).sum(1), 2.0 * (ds @ oc), oc @ oc - radius * radius
            disc = b * b - 4.0 * a * c
            near = (-b - np.sqrt(np.maximum(disc, 0.0))) / (2.0 * a)
            hit = (disc >= 0) & (near > 0) & (o[2] + near * d[:, 2] >= 0.0)
            t = np.where(hit, np.minimum(t, near), t)
    keep = t <= max_range
    return (local[keep] * t[keep, None]).astype(np.float32)


def scan_from(costmap, robot, poses, **scene):
    stamp = 1_000_000_000
    for x, y, yaw in poses:
        odom_T_base = planar_pose_matrix(x, y, yaw)
        points = cast(odom_T_base @ base_from_lidar(robot.lidar_mount), **scene)
        costmap.update_scan(points, stamp, odom_T_base)
        stamp += 100_000_000
    return costmap


def footprint_cells(costmap, x_lo, x_hi, y_lo, y_hi):
    """Bool grid of the cells whose square overlaps the box footprint."""
    g = costmap.window.geometry
    cx, cy = g.cell_centres()
    half = g.resolution / 2 - 1e-6  # cells that only touch an edge do not overlap
    return (cx + half > x_lo) & (cx - half < x_hi) & (cy + half > y_lo) & (cy - half < y_hi)


def dilate(mask):
    out = mask.copy()
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            out |= np.roll(np.roll(mask, dr, 0), dc, 1)
    return out


BOX = (2.75, 3.35, 0.35, 1.05, 0.3)  # x0, x1, y0, y1, height: a 0.3 m box, its top below the LiDAR
AROUND_BOX = [(0.5, 0.7, 0.0), (1.8, 0.7, 0.0), (4.4, 0.7, math.pi), (6.0, 0.7, math.pi), (3.05, -0.8, math.pi / 2),
              (3.05, -2.0, math.pi / 2), (3.05, 2.2, -math.pi / 2), (3.05, 3.5, -math.pi / 2)]


def test_a_box_is_lethal_exactly_over_its_footprint_and_nowhere_else():
    costmap = scan_from(Costmap(CostmapConfig(), robot=JACKAL), JACKAL, AROUND_BOX, boxes=[BOX])
    cost = costmap.layer("elevation")
    lethal = cost == 100
    box = footprint_cells(costmap, *BOX[:4])
    seen_box = box & (cost >= 0)
    heights = costmap.heights()
    top = box & (heights > BOX[4] - 0.02)  # cells whose returns all came from the top face
    assert seen_box.sum() >= 0.9 * box.sum() and top.sum() >= 8
    assert lethal[seen_box].all()  # faces and top alike
    assert not (lethal & ~dilate(box)).any()
    assert (cost >= 0).sum() > 20 * box.sum()  # plenty of ground around was seen and judged passable
    assert np.median(cost[(cost >= 0) & ~dilate(box)]) <= 5


def test_a_box_wider_than_the_obstacle_radius_stays_lethal_at_its_rim():
    wide = (2.5, 4.5, -1.0, 1.5, 0.3)
    poses = [(0.8, 0.0, 0.0), (6.2, 0.0, math.pi), (3.5, -2.7, math.pi / 2), (3.5, 3.2, -math.pi / 2)]
    costmap = scan_from(Costmap(CostmapConfig(), robot=JACKAL), JACKAL, poses, boxes=[wide])
    cost = costmap.layer("elevation")
    box = footprint_cells(costmap, *wide[:4])
    rim = box & ~footprint_cells(costmap, wide[0] + 0.1, wide[1] - 0.1, wide[2] + 0.1, wide[3] - 0.1)
    seen_rim = rim & (cost >= 0)
    assert seen_rim.sum() > 0.5 * rim.sum()
    w = costmap.window
    face = seen_rim & (w["zmax"] - w["zmin"] > 0.2)  # cells whose returns run up the face
    assert face.sum() > 30 and (cost[face] == 100).all()
    assert (cost[seen_rim] == 100).mean() > 0.85  # the others saw only the top, no drop beside it
    assert not ((cost == 100) & ~dilate(box)).any()


def test_a_wide_smooth_rock_is_lethal_where_it_stands_above_the_ground_clearance():
    # A rock of the off-road world: 1.72 m across and 0.6 m tall, a half ellipsoid. Its flanks are
    # smooth (no step between neighbouring cells near the top, a slope under the limit), yet a
    # Jackal (0.065 m clearance) cannot drive onto it: it is narrower than the opening square.
    rock = (3.5, 0.3, 0.86, 0.6)
    poses = [(0.8, 0.3, 0.0), (1.8, 0.3, 0.0), (6.2, 0.3, math.pi), (3.5, -2.7, math.pi / 2), (3.5, 3.3, -math.pi / 2)]
    costmap = scan_from(Costmap(CostmapConfig(), robot=JACKAL), JACKAL, poses, domes=[rock])
    cost = costmap.layer("elevation")
    cx, cy = costmap.window.geometry.cell_centres()
    rho = np.hypot(cx - rock[0], cy - rock[1])
    above_clearance = rho < rock[2] * math.sqrt(1.0 - (JACKAL.limits.ground_clearance / rock[3]) ** 2) - 0.1
    seen = above_clearance & (cost >= 0)
    assert seen.sum() > 0.8 * above_clearance.sum()
    assert (cost[seen] == 100).mean() > 0.95
    assert not ((cost == 100) & (rho > rock[2] + 0.25)).any()  # the ground round it stays passable


@pytest.mark.parametrize("angle", [0.2, 0.45])
def test_a_slope_under_the_limit_is_costed_by_its_angle_and_never_lethal(angle):
    terrain = TerrainCosts(max_point_height_m=5.0)
    poses = [(0.0, y, 0.0) for y in (-1.0, 0.0, 1.0)] + [(1.0, y, 0.0) for y in (-0.5, 0.5)]
    costmap = scan_from(Costmap(CostmapConfig(), robot=JACKAL, terrain=terrain), JACKAL, poses, ramp=(2.0, angle))
    terms = costmap.elevation_terms()
    cost = terms.cost
    cx, _cy = costmap.window.geometry.cell_centres()
    on_ramp = (cost >= 0) & (cx > 2.3) & (cx < 7.0)
    assert on_ramp.sum() > 300
    assert not (cost == 100).any()
    assert abs(np.median(terms.slope[on_ramp]) - angle) < 0.03
    assert np.percentile(terms.step[on_ramp], 95) < 0.3 * terrain.step_critical_m
    expected = 99 * terrain.weights[0] * angle / terrain.slope_critical_rad
    assert abs(np.median(cost[on_ramp]) - expected) <= 6


def test_a_slope_over_the_limit_is_lethal():
    terrain = TerrainCosts(max_point_height_m=5.0)
    poses = [(0.0, y, 0.0) for y in (-0.5, 0.0, 0.5)]
    costmap = scan_from(Costmap(CostmapConfig(), robot=JACKAL, terrain=terrain), JACKAL, poses, ramp=(2.5, 1.2))
    cost = costmap.layer("elevation")
    cx, _cy = costmap.window.geometry.cell_centres()
    ramp = (cost >= 0) & (cx > 2.7)
    flat = (cost >= 0) & (cx < 2.3)
    assert ramp.sum() > 20 and flat.sum() > 300
    assert (cost[ramp] == 100).mean() > 0.9
    assert not (cost[flat] == 100).any()


def test_a_jackal_is_stopped_by_a_step_a_husky_drives_over():
    jackal_costs = load_robot_section("jackal", TerrainCosts, "costmap")
    husky_costs = load_robot_section("husky", TerrainCosts, "costmap")
    kerb = (2.75, 3.35, 0.35, 1.05, 0.12)  # the recipe's critical step: a Jackal's is lower, a Husky's higher
    assert jackal_costs.step_critical_m + 0.02 < kerb[4] < husky_costs.step_critical_m  # 0.02: the noise band
    # A Husky's LiDAR sits higher: its nearest ring lands 3.4 m out, so it scans from further too.
    poses = AROUND_BOX + [(3.05 + 3.8 * math.cos(a), 0.7 + 3.8 * math.sin(a), a + math.pi)
                          for a in np.radians(np.arange(0, 360, 30))]
    results = {}
    for robot in (JACKAL, HUSKY):
        costmap = scan_from(Costmap(CostmapConfig(robot=robot.name), robot=robot), robot, poses, boxes=[kerb])
        cost = costmap.layer("elevation")
        # Kerb cells whose returns reach its full height (edge cells may show only part of a face).
        full = footprint_cells(costmap, *kerb[:4]) & (costmap.window["zmax"] > kerb[4] - 0.01)
        results[robot.name] = (cost, full)
    cost, kerb_cells = results["jackal"]
    assert kerb_cells.sum() >= 10
    assert (cost[kerb_cells] == 100).all()
    cost, kerb_cells = results["husky"]
    assert kerb_cells.sum() >= 10
    assert not (cost == 100).any()
    assert np.median(cost[kerb_cells]) >= 15  # a 0.12 m step still costs a Husky something


def test_nan_empty_far_and_own_body_points_are_discarded():
    costmap = Costmap(CostmapConfig(), robot=JACKAL)
    lidar_T_base = np.linalg.inv(base_from_lidar(JACKAL.lidar_mount))
    on_body = (lidar_T_base @ np.array([0.2, 0.1, 0.3, 1.0]))[:3]  # a point on the chassis
    ground = (lidar_T_base @ np.array([3.0, 1.0, 0.0, 1.0]))[:3]
    points = np.array([[np.nan, 1.0, 0.0], [np.inf, 0.0, 0.0], [50.0, 0.0, -0.5], on_body, ground, [0.1, 0.1, 0.1]])
    summary = costmap.update_scan(points, 1, np.eye(4))
    assert (summary.received, summary.non_finite, summary.kept) == (6, 2, 1)
    known = costmap.layer("elevation") >= 0
    row, col = costmap.window.geometry.cell_of(3.0, 1.0)
    assert known.sum() == 1 and known[row, col]
    assert costmap.update_scan(np.zeros((0, 3), np.float32), 2, np.eye(4)).kept == 0
    assert costmap.update_scan(np.full((100, 4), np.nan, np.float32), 3, np.eye(4)).non_finite == 100
    assert (costmap.layer("elevation") >= 0).sum() == 1  # cells without returns stay unknown


def test_cell_statistics_equal_numpy_over_all_scans_merged():
    rng = np.random.default_rng(4)
    costmap = Costmap(CostmapConfig(decay_time=0.0), robot=JACKAL)
    all_points = []
    for i in range(3):
        xy = rng.uniform(2.0, 2.4, (500, 2))  # four cells
        z = rng.normal(0.3 * i, 0.05, (500, 1))
        world = np.hstack([xy, z])
        lidar = (np.linalg.inv(base_from_lidar(JACKAL.lidar_mount)) @ np.c_[world, np.ones(500)].T).T[:, :3]
        costmap.update_scan(lidar, 10 + i, np.eye(4))
        all_points.append(world)
    points = np.vstack(all_points)
    w = costmap.window
    rows, cols = w.geometry.cell_of(points[:, 0], points[:, 1])
    for r, c in set(zip(rows.tolist(), cols.tolist())):
        z = points[(rows == r) & (cols == c), 2]
        assert w["count"][r, c] == z.size
        assert w["mean"][r, c] == pytest.approx(z.mean(), abs=1e-9)
        assert w["m2"][r, c] == pytest.approx(((z - z.mean()) ** 2).sum(), rel=1e-7)
        assert w["zmin"][r, c] == pytest.approx(z.min(), abs=1e-6)
        assert w["zmax"][r, c] == pytest.approx(z.max(), abs=1e-6)


def test_a_canopy_above_the_clearance_is_left_out_and_a_trunk_is_kept():
    rng = np.random.default_rng(7)
    lidar_T_base = np.linalg.inv(base_from_lidar(JACKAL.lidar_mount))
    clearance = Costmap(CostmapConfig(), robot=JACKAL).terrain.max_point_height_m

    def scan(world):
        return (lidar_T_base @ np.c_[world, np.ones(len(world))].T).T[:, :3]

    ground = np.c_[rng.uniform(3.0, 3.4, (400, 2)), rng.normal(0.0, 0.005, 400)]  # 16 cells of flat ground
    canopy = np.c_[rng.uniform(3.0, 3.4, (400, 2)), np.full(400, clearance + 0.3)]  # a crown over them
    trunk = np.c_[np.full((50, 2), 3.55), np.linspace(0.0, 0.9 * clearance, 50)]  # rises from the ground
    costmap = Costmap(CostmapConfig(), robot=JACKAL)
    costmap.update_scan(scan(np.vstack([ground, canopy, trunk])), 1, np.eye(4))
    w = costmap.window
    rows, cols = w.geometry.cell_of(ground[:, 0], ground[:, 1])
    cells = sorted(set(zip(rows.tolist(), cols.tolist())))
    assert sum(w["count"][r, c] for r, c in cells) == 400  # the ground's points, no crown point
    assert np.abs(w["mean"][rows, cols]).max() < 0.02
    # The crown seen again alone, its cells' ground still fresh: still out.
    costmap.update_scan(scan(canopy), 2, np.eye(4))
    assert np.abs(w["mean"][rows, cols]).max() < 0.02
    r, c = w.geometry.cell_of(3.55, 3.55)
    assert w["count"][r, c] == 50 and w["zmax"][r, c] == pytest.approx(0.9 * clearance, abs=1e-5)
    assert costmap.layer("elevation")[r, c] == 100  # the trunk is a step


def test_a_crown_over_cells_no_ring_reached_the_ground_in_is_left_out():
    """A 16-beam LiDAR hits the ground in rings: under a crown between two rings no cell has a
    ground return, so the crown's points are their cells' lowest. The floor is the lowest point
    within overhead_floor_radius (the rings' ground), so they stay out; a trunk rising from the
    ground between the rings stays in (1 m, the Husky's setting). With a radius of 0 (each cell's own
    lowest point, the Jackal's) the crown
    reads as terrain standing above the rings' ground. The scene lies 1 m below the robot (it looks
    down a hill), so the ceiling over base_link does not take the crown out either."""
    rng = np.random.default_rng(11)
    lidar_T_base = np.linalg.inv(base_from_lidar(JACKAL.lidar_mount))
    terrain = dataclasses.replace(load_robot_section("jackal", TerrainCosts, "costmap"), overhead_floor_radius=1.0)
    clearance = terrain.max_point_height_m

    def scan(world):
        return (lidar_T_base @ np.c_[world, np.ones(len(world))].T).T[:, :3]

    rings = [np.c_[rng.uniform(lo, lo + 0.3, 600), rng.uniform(2.0, 4.0, 600), rng.normal(0.0, 0.005, 600)]
             for lo in (2.0, 4.2)]  # ground returns in two strips 1.9 m apart
    crown = np.c_[rng.uniform(2.6, 4.0, 800), rng.uniform(2.4, 3.6, 800),
                  rng.uniform(clearance + 0.2, clearance + 0.4, 800)]
    trunk = np.c_[np.full(60, 3.35), np.full(60, 2.15), np.linspace(0.0, 0.9 * clearance, 60)]
    below = np.array([0.0, 0.0, -1.0])
    cloud = scan(np.vstack(rings + [crown, trunk]) + below)
    layers = {}
    for radius in (terrain.overhead_floor_radius, 0.0):
        floor_terrain = dataclasses.replace(terrain, overhead_floor_radius=radius)
        costmap = Costmap(CostmapConfig(), robot=JACKAL, terrain=floor_terrain)
        costmap.update_scan(cloud, 1, np.eye(4))
        layers[radius] = costmap.window
    assert load_robot_section("husky", TerrainCosts, "costmap").overhead_floor_radius == 1.0  # the Husky's file
    w = layers[terrain.overhead_floor_radius]
    rows, cols = w.geometry.cell_of(crown[:, 0], crown[:, 1])
    under = np.hypot(crown[:, 0] - 3.35, crown[:, 1] - 2.15) > 0.1  # the crown's cells but the trunk's
    assert (w["count"][rows[under], cols[under]] == 0).all()  # no crown point is terrain
    r, c = w.geometry.cell_of(3.35, 2.15)
    assert w["count"][r, c] == 60 and w["zmax"][r, c] == pytest.approx(0.9 * clearance - 1.0, abs=1e-5)
    # Each cell's own lowest point keeps them, as terrain standing above the rings' ground.
    own = layers[0.0]
    assert (own["count"][rows[under], cols[under]] > 0).mean() > 0.9
    assert own["zmin"][rows[under], cols[under]].min() > clearance + 0.19 - 1.0


def test_a_cloud_in_another_frame_gives_the_same_layer_with_that_frame_in_base_link():
    from ganav_core.costmap import InputRejected
    from ganav_core.geometry import invert_rigid, rigid

    odom_T_base = planar_pose_matrix(1.0, 0.5, 0.3)
    base_T_lidar = base_from_lidar(JACKAL.lidar_mount)
    lidar = cast(odom_T_base @ base_T_lidar, boxes=[BOX]).astype(np.float64)
    # Beside the robot, nearer the LiDAR than its min_range (0.4 m) but 0.65 m from base_link's origin:
    # ranges count from the LiDAR whatever frame the cloud is in.
    near = np.array([[0.0, 0.35, 0.0], [0.05, -0.36, 0.02], [-0.1, 0.37, -0.05]])
    lidar = np.vstack([lidar, near])
    # A frame half a turn about z from the LiDAR's and 38.195 mm below it: Ouster's os_sensor holds
    # os_lidar so (ouster-lidar/ouster-sdk, lidar_to_sensor_transform).
    sensor_T_lidar = rigid(np.diag([-1.0, -1.0, 1.0]), [0.0, 0.0, 0.038195])

    def apply(matrix, points):
        return (matrix[:3, :3] @ points.T).T + matrix[:3, 3]

    clouds = {
        "lidar frame, the profile's mount": (lidar, None),
        "base_link, identity": (apply(base_T_lidar, lidar), np.eye(4)),
        "os_sensor-like frame": (apply(sensor_T_lidar, lidar), base_T_lidar @ invert_rigid(sensor_T_lidar)),
    }
    results = {}
    for name, (points, base_T_sensor) in clouds.items():
        costmap = Costmap(CostmapConfig(), robot=JACKAL)
        summary = costmap.update_scan(points, 1, odom_T_base, base_T_sensor=base_T_sensor)
        results[name] = (summary.kept, costmap.window, costmap.layer("elevation"))
    kept, window, cost = results["lidar frame, the profile's mount"]
    without_near = Costmap(CostmapConfig(), robot=JACKAL).update_scan(lidar[:-len(near)], 1, odom_T_base)
    assert kept == without_near.kept  # the near points are dropped
    assert (cost == 100).any() and (cost >= 0).sum() > 500
    for name in list(clouds)[1:]:
        other_kept, other, other_cost = results[name]
        assert other_kept == kept, name
        assert (other["count"] == window["count"]).all(), name
        known = window["count"] > 0
        for layer in ("mean", "zmin", "zmax"):
            np.testing.assert_allclose(other[layer][known], window[layer][known], atol=1e-6, err_msg=name)
        assert (other_cost == cost).all(), name
    costmap = Costmap(CostmapConfig(), robot=JACKAL)
    for bad in (np.eye(3), np.full((4, 4), np.nan), np.zeros((4, 4))):
        with pytest.raises(InputRejected) as err:
            costmap.update_scan(lidar, 1, odom_T_base, base_T_sensor=bad)
        assert err.value.kind == "sensor_pose"


def _terms_of(heights: np.ndarray, obstacle_radius: int = 9, bump_radius: int = 4, terrain: TerrainCosts | None = None):
    """terrain_terms of a grid of exact heights (one point per cell, every cell known), 0.1 m cells;
    the Jackal's terrain costs unless `terrain` is given."""
    from ganav_core.costmap.elevation import terrain_terms

    ones = np.ones_like(heights)
    terrain = terrain or load_robot_section("jackal", TerrainCosts, "costmap")
    return terrain_terms(ones, heights, np.zeros_like(heights), heights, heights, np.ones(heights.shape, bool),
                         0.1, terrain, 1, obstacle_radius, bump_radius=bump_radius)


@pytest.mark.parametrize("height, lethal", [(0.05, False), (0.12, True)])
def test_what_stands_above_the_ground_is_lethal_at_the_step_limit_and_free_below_it(height, lethal):
    # 10 m x 10 m, flat: a graded walkway 1.6 m wide crossing the whole grid and a 1.2 m square lump,
    # each `height` above the ground, both narrower than the 1.9 m obstacle window. The Jackal's step
    # limit is 0.08 m: at 0.12 m both are lethal all over (as a wide smooth rock is); at 0.05 m a
    # wheel on top meets no step, and both are wider than the 0.9 m bump square, so away from their
    # edges they cost about what flat ground costs (0).
    strip = np.zeros((100, 100), np.float32)
    strip[42:58, :] = height
    lump = np.zeros((100, 100), np.float32)
    lump[44:56, 44:56] = height
    inside_strip = _terms_of(strip).cost[45:55, 10:90]
    inside_lump = _terms_of(lump).cost[46:54, 46:54]
    if lethal:
        assert (inside_strip == 100).all() and (inside_lump == 100).all()
    else:
        # Flush, the step term would price them at 99 x 0.4 x 0.05 / 0.08 = 25; what is left comes
        # from the bump square's trend plane tilting towards the curb and fades to 0 mid-way.
        assert inside_strip.max() <= 10 and inside_lump.max() <= 10
        assert inside_strip[4:6].max() == 0 and inside_lump[3:5, 3:5].max() == 0
        # The curb itself is still a step a wheel meets (read low: the ground plane there tilts).
        edges = _terms_of(strip).step[[41, 42, 57, 58], 10:90]
        assert 0.02 < edges.max() < height + 0.01


def test_a_rock_a_wheel_climbs_but_the_chassis_cannot_clear_is_lethal():
    # A 0.6 m square rock 0.072 m tall on flat ground: below the Jackal's 0.08 m step limit (its
    # wheel meets no lethal step at the edge), above its 0.065 m ground clearance, so a Jackal
    # straddling it would strand on it. Lethal with the obstacle height limit at the clearance;
    # with the limit left at the step limit (the Jackal file's choice) it only costs its height.
    jackal = dataclasses.replace(load_robot_section("jackal", TerrainCosts, "costmap"),
                                 obstacle_height_critical_m=JACKAL.limits.ground_clearance)
    assert jackal.obstacle_critical_m == JACKAL.limits.ground_clearance < 0.072 < jackal.step_critical_m
    rock = np.zeros((60, 60), np.float32)
    rock[27:33, 27:33] = 0.072
    terms = _terms_of(rock, terrain=jackal)
    assert (terms.cost[27:33, 27:33] == 100).all()
    assert not (terms.cost[:26] == 100).any() and not (terms.cost[34:] == 100).any()
    assert terms.step[27:33, 27:33].max() < jackal.step_critical_m  # lethal by height, not by step
    at_step = dataclasses.replace(jackal, obstacle_height_critical_m=None)
    assert not (_terms_of(rock, terrain=at_step).cost == 100).any()


@pytest.mark.parametrize("robot, limit", [("jackal", "step"), ("jackal_j100", "step"), ("husky", "clearance")])
def test_the_robot_files_limit_narrow_obstacles_to_the_clearance_or_the_step(robot, limit):
    # The Husky's narrow obstacles are lethal from its ground clearance (0.13 m, below its 0.15 m
    # step); the Jackal keeps its step limit (its clearance would make grass bumps lethal).
    terrain = load_robot_section(robot, TerrainCosts, "costmap")
    expected = load_robot(robot).limits.ground_clearance if limit == "clearance" else terrain.step_critical_m
    assert terrain.obstacle_critical_m == expected <= terrain.step_critical_m


def test_an_obstacle_limit_above_the_step_limit_is_refused():
    from ganav_core.errors import ConfigError

    with pytest.raises(ConfigError, match=r"obstacle_height_critical_m: 0\.2 is above step_critical_m"):
        TerrainCosts(step_critical_m=0.15, obstacle_height_critical_m=0.2)



def test_bare_ground_beside_tall_obstacles_is_not_read_as_standing_above_the_ground():
    # A hollow (0.1 m/m^2 of curvature, rising 2.5 m over 5 m) with a 2 m x 0.4 m rock 2 m tall
    # 2.5 m from its centre, nothing else: every other cell is bare ground. Fitted with the rock in
    # its window, the trend plane is lifted and tilted towards it, the ground near the rock sinks
    # below the plane, and ground a little further off reads as standing 0.13 m above it (lethal
    # for a Jackal). Fitted without the cells far above the first plane, it does not.
    cy, cx = np.mgrid[0:100, 0:100] * 0.1
    hollow = (0.1 * ((cx - 5.0) ** 2 + (cy - 5.0) ** 2)).astype(np.float32)
    heights = hollow.copy()
    heights[75:79, 40:60] += 2.0
    terms = _terms_of(heights)
    rock = np.zeros(heights.shape, bool)
    rock[75:79, 40:60] = True
    near = np.hypot(cx - np.clip(cx, 4.0, 5.95), cy - np.clip(cy, 7.5, 7.85))  # metres to the rock
    assert (terms.cost[rock] == 100).all()
    # Past the cells whose own neighbour step is the rock's face, and short of the hollow's rim,
    # which is steeper than a Jackal may climb.
    ground = ~rock & (near > 0.25) & (near < 3.0)
    assert terms.step[ground].max() < 0.03
    assert not (terms.cost[ground] == 100).any()
