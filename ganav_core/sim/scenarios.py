"""The four test scenarios of the paper as procedural worlds: walkway, trail, dirt_road, off_road.

Each world is 60 m x 60 m at 5 cm cells. Walkway, trail and dirt road have a most-navigable
route (concrete walkway, dirt trail, dirt road) that bows away from the straight line between
start and goal; the straight shortcut crosses rougher ground and water that lures a
colour-blind planner (water is flat and smooth to a LiDAR). Off-road has no smooth route, only an
unmarked passage of plain ground that a Jackal or a Husky can drive.
The canonical layout is then turned by one of the 8 square symmetries. Same (scenario, seed),
same world, bit for bit.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import GanavError
from .appearance import random_look
from .layout import (
    C,
    Canvas,
    add_bumps,
    add_bush,
    add_log,
    add_pole,
    add_pond,
    add_rock,
    add_tree,
    border_trees,
    curved_route,
    paint_patches,
    rasterise_route,
    scatter,
    smoothstep,
    symmetry,
    taken_circles,
)
from .transforms import Pose2D
from .world import SCENARIOS, Obstacles, World

WORLD_SIZE = 60.0
RESOLUTION = 0.05


def make_world(scenario: str, seed: int, size: float = WORLD_SIZE, resolution: float = RESOLUTION) -> World:
    """Build the world of a scenario and seed (deterministic)."""
    if scenario not in SCENARIOS:
        raise GanavError(f"unknown scenario {scenario!r}; choose one of {', '.join(SCENARIOS)}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise GanavError(f"seed must be a non-negative integer, got {seed!r}")
    if size < 50.0:
        raise GanavError(f"world size must be at least 50 m, got {size}")
    rng = np.random.default_rng([int(seed), SCENARIOS.index(scenario), 3])
    canvas = Canvas(size, resolution, rng)
    start = np.array([rng.uniform(5.0, 9.0), rng.uniform(5.0, 9.0)])
    goal = np.array([size - rng.uniform(5.0, 9.0), size - rng.uniform(5.0, 9.0)])
    canvas.height += _terrain(canvas, scenario)
    route = _BUILDERS[scenario](canvas, start, goal)
    keep_clear = [(start[0], start[1], 2.5), (goal[0], goal[1], 2.5)]
    _clear_obstacles(canvas, keep_clear)
    return _finish(canvas, scenario, int(seed), start, goal, route)


# -- terrain ------------------------------------------------------------------------------------
def _terrain(canvas: Canvas, scenario: str) -> np.ndarray:
    relief = {"walkway": 0.35, "trail": 0.9, "dirt_road": 0.5, "off_road": 1.4}[scenario]
    rng = canvas.rng
    tilt = rng.uniform(-0.012, 0.012, 2)
    hills = relief * canvas.noise(22.0, 4)
    grain = 0.015 * canvas.noise(0.4, 2)
    return (hills + grain + tilt[0] * canvas.x + tilt[1] * canvas.y).astype(np.float32)


def _shortcut_pond(canvas: Canvas, start, goal, route_distance, radius_range, clearance: float):
    """A pond across the straight line start-goal, kept `clearance` metres off the route."""
    rng = canvas.rng
    elongation = rng.uniform(1.2, 2.0)
    for _ in range(30):
        s = rng.uniform(0.4, 0.6)
        centre = start + s * (goal - start) + rng.normal(0.0, 1.5, 2)
        radius = rng.uniform(*radius_range)
        i = int(centre[1] / canvas.resolution)
        j = int(centre[0] / canvas.resolution)
        if route_distance is None or route_distance[i, j] > radius * elongation * 1.2 + clearance:
            break
        radius_range = (radius_range[0] * 0.9, radius_range[1] * 0.9)
    angle = math.atan2(goal[1] - start[1], goal[0] - start[0]) + math.pi / 2 + rng.normal(0, 0.3)
    exclude = None if route_distance is None else route_distance < clearance
    return add_pond(canvas, centre, radius, elongation=elongation, angle=angle, exclude=exclude)


# -- scenarios ----------------------------------------------------------------------------------
def _walkway(canvas: Canvas, start, goal):
    rng = canvas.rng
    points = curved_route(rng, start, goal, bulge=rng.choice([-1, 1]) * rng.uniform(11, 15),
                          wiggle=1.5, spacing=canvas.resolution)
    route = rasterise_route(canvas, points, corridor=6.0)
    half = rng.uniform(1.0, 1.35)
    paint_patches(canvas, [(C["mulch"], 0.08, 4.0), (C["sand"], 0.03, 6.0), (C["dirt"], 0.05, 3.0)],
                  protect=route.distance < half + 1.0)
    add_bumps(canvas, canvas.classes == C["grass"], 0.03, 0.5)
    _shortcut_pond(canvas, start, goal, route.distance, (3.0, 5.0), clearance=2.0)
    walk = route.distance < half
    canvas.height = np.where(route.distance < half + 1.0, _flatten(canvas, route, half + 1.0), canvas.height)
    canvas.height[walk] += 0.08  # a curb step onto the walkway
    canvas.classes[walk] = C["concrete"]
    joints = walk & (np.mod(route.along, 1.6) < 0.04)
    canvas.shade[joints] *= 0.7
    # Gravel strips beside the concrete on some stretches (a known confusion).
    edge = (route.distance >= half) & (route.distance < half + 0.5) & (np.sin(route.along / 6.0) > 0.2)
    canvas.classes[edge & (canvas.classes != C["water"])] = C["gravel"]
    # An asphalt service road crossing the map.
    service = rasterise_route(canvas, curved_route(rng, (0.0, rng.uniform(35, 50)), (canvas.size, rng.uniform(35, 50)),
                                                    0.0, 1.0, canvas.resolution), corridor=3.0)
    canvas.classes[(service.distance < 1.8) & ~walk & (canvas.classes != C["water"])] = C["asphalt"]
    for k, p in enumerate(points[:: int(14.0 / canvas.resolution)][1:]):
        side = 1 if k % 2 else -1
        tangent = _tangent(points, p)
        normal = np.array([-tangent[1], tangent[0]])
        q = p + normal * side * (half + 0.7)
        add_pole(canvas, float(q[0]), float(q[1]))
    _forest(canvas, route.distance, min_route=half + 1.5, trees=45, bushes=35, rocks=4, logs=0)
    return route.points


def _trail(canvas: Canvas, start, goal):
    rng = canvas.rng
    points = curved_route(rng, start, goal, bulge=rng.choice([-1, 1]) * rng.uniform(10, 14),
                          wiggle=3.0, spacing=canvas.resolution)
    route = rasterise_route(canvas, points, corridor=5.0)
    half = rng.uniform(0.6, 0.9)
    paint_patches(canvas, [(C["mulch"], 0.35, 5.0), (C["dirt"], 0.12, 2.5), (C["rock-bed"], 0.05, 3.0)],
                  protect=route.distance < half + 0.2)
    add_bumps(canvas, canvas.classes == C["rock-bed"], 0.12, 0.35)
    add_bumps(canvas, canvas.classes == C["grass"], 0.04, 0.5)
    pond = _shortcut_pond(canvas, start, goal, route.distance, (3.0, 4.5), clearance=2.0)
    banks = (~pond) & (np.hypot(*np.gradient(pond.astype(np.float32))) > 0)
    canvas.classes[_dilate(banks, 0.8 / canvas.resolution) & ~pond] = C["rock-bed"]
    trail = route.distance < half
    canvas.height = np.where(route.distance < half + 0.6, _flatten(canvas, route, half + 0.6), canvas.height)
    canvas.height[trail] -= 0.04
    canvas.classes[trail] = C["dirt"]
    strip = (route.distance >= half) & (route.distance < half + 0.35)
    canvas.classes[strip & (canvas.classes == C["grass"])] = C["mulch"]
    _forest(canvas, route.distance, min_route=half + 1.0, trees=110, bushes=60, rocks=15, logs=7)
    return route.points


def _dirt_road(canvas: Canvas, start, goal):
    rng = canvas.rng
    points = curved_route(rng, start, goal, bulge=rng.choice([-1, 1]) * rng.uniform(12, 16),
                          wiggle=1.0, spacing=canvas.resolution)
    route = rasterise_route(canvas, points, corridor=7.0)
    half = rng.uniform(1.6, 2.1)
    paint_patches(canvas, [(C["sand"], 0.08, 5.0), (C["gravel"], 0.05, 3.0), (C["rock-bed"], 0.06, 4.0),
                           (C["dirt"], 0.08, 3.0)], protect=route.distance < half + 0.8)
    add_bumps(canvas, canvas.classes == C["rock-bed"], 0.10, 0.4)
    add_bumps(canvas, canvas.classes == C["grass"], 0.04, 0.5)
    _shortcut_pond(canvas, start, goal, route.distance, (3.5, 6.0), clearance=3.0)
    road = route.distance < half
    canvas.height = np.where(route.distance < half + 1.6, _flatten(canvas, route, half + 1.6), canvas.height)
    ditch = (route.distance > half + 0.6) & (route.distance < half + 1.6)
    canvas.height[ditch] -= (0.15 * np.sin(np.pi * (route.distance[ditch] - half - 0.6))).astype(np.float32)
    canvas.classes[road] = C["dirt"]
    canvas.classes[(route.distance >= half) & (route.distance < half + 0.6)] = C["gravel"]
    # Wheel tracks: two darker, compacted bands.
    tracks = road & (np.abs(np.abs(route.distance) - 0.75) < 0.22)
    canvas.shade[tracks] *= 0.82
    canvas.classes[_shore(canvas)] = C["dirt"]
    for p in points[:: int(18.0 / canvas.resolution)][1:]:
        normal = np.array([-_tangent(points, p)[1], _tangent(points, p)[0]])
        q = p + normal * (half + 2.0)
        add_pole(canvas, float(q[0]), float(q[1]))
    _forest(canvas, route.distance, min_route=half + 1.2, trees=40, bushes=45, rocks=10, logs=2)
    return route.points


def _off_road(canvas: Canvas, start, goal):
    paint_patches(canvas, [(C["dirt"], 0.2, 4.0), (C["rock-bed"], 0.2, 5.0), (C["mulch"], 0.08, 3.0),
                           (C["sand"], 0.08, 5.0), (C["gravel"], 0.05, 2.0)],
                  protect=np.zeros(canvas.classes.shape, bool))
    passage = _passage(canvas, start, goal)
    inside = passage.distance < PASSAGE_HALF_WIDTH
    canvas.classes[inside & (canvas.classes == C["rock-bed"])] = C["dirt"]
    add_bumps(canvas, canvas.classes == C["rock-bed"], 0.18, 0.4)
    add_bumps(canvas, canvas.classes != C["rock-bed"], 0.05, 0.6,
              weight=smoothstep((passage.distance - PASSAGE_HALF_WIDTH + 0.5) / 1.0))
    _shortcut_pond(canvas, start, goal, passage.distance, (3.5, 6.0), clearance=PASSAGE_CLEARANCE + 1.5)
    canvas.classes[_shore(canvas)] = C["dirt"]
    far = np.full(canvas.classes.shape, 100.0, np.float32)
    _forest(canvas, far, min_route=0.0, trees=55, bushes=70, rocks=60, logs=8,
            rock_density=(canvas.classes == C["rock-bed"]))
    _clear_passage(canvas, passage.distance, PASSAGE_CLEARANCE)
    return np.zeros((0, 2))  # the passage is not marked: the robot has to find it


# Off-road ground without a way through is no test site: a real trial starts where the robot can
# reach the goal. Each off-road world keeps one wandering passage of plain ground (no rock bed,
# whose bumps stop a Jackal, no water, no obstacle within PASSAGE_CLEARANCE of its centre line:
# room for a Husky); it is left unmarked, so the planner has to find it.
PASSAGE_HALF_WIDTH = 1.5
PASSAGE_CLEARANCE = 1.8


def _passage(canvas: Canvas, start, goal):
    # Its own random stream (spawned, so the draws of the rest of the world are the ones they were
    # before the passage existed): the same world, with a way through it.
    rng = canvas.rng.spawn(1)[0]
    points = curved_route(rng, start, goal, bulge=rng.choice([-1, 1]) * rng.uniform(9.0, 13.0),
                          wiggle=2.5, spacing=canvas.resolution)
    return rasterise_route(canvas, points, corridor=1.0)


def _clear_passage(canvas: Canvas, distance: np.ndarray, clearance: float) -> None:
    """Drop obstacles reaching within `clearance` of the passage's centre line (logs by their ends
    and middle, everything else by its centre and radius)."""
    n = distance.shape[0]

    def gap(x, y) -> float:
        i = min(max(int(y / canvas.resolution), 0), n - 1)
        j = min(max(int(x / canvas.resolution), 0), n - 1)
        return float(distance[i, j])

    keep = []
    for o in canvas.obstacles:
        half = 0.5 * o.get("length", 0.0)
        c, s = math.cos(o.get("yaw", 0.0)), math.sin(o.get("yaw", 0.0))
        reach = min(gap(o["x"] + t * c, o["y"] + t * s) for t in np.linspace(-half, half, 5))
        if reach > clearance + o["radius"]:
            keep.append(o)
    canvas.obstacles = keep


_BUILDERS = {"walkway": _walkway, "trail": _trail, "dirt_road": _dirt_road, "off_road": _off_road}


# -- helpers ------------------------------------------------------------------------------------
def _flatten(canvas: Canvas, route, width: float) -> np.ndarray:
    """Terrain smoothed across a route corridor (roads are graded), blended back at the edge."""
    import cv2

    sigma = 1.5 / canvas.resolution
    smooth = cv2.GaussianBlur(canvas.height, (0, 0), sigma)
    blend = smoothstep((route.distance - width * 0.6) / (width * 0.4)).astype(np.float32)
    return smooth * (1 - blend) + canvas.height * blend


def _dilate(mask: np.ndarray, cells: float) -> np.ndarray:
    import cv2

    k = max(1, int(round(cells)))
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * k + 1, 2 * k + 1))
    return cv2.dilate(mask.astype(np.uint8), kernel) > 0


def _shore(canvas: Canvas) -> np.ndarray:
    if canvas.water is None:
        return np.zeros(canvas.classes.shape, bool)
    return _dilate(canvas.water, 0.6 / canvas.resolution) & ~canvas.water


def _tangent(points: np.ndarray, p: np.ndarray) -> np.ndarray:
    i = int(np.argmin(np.hypot(points[:, 0] - p[0], points[:, 1] - p[1])))
    a, b = points[max(0, i - 5)], points[min(len(points) - 1, i + 5)]
    d = b - a
    return d / (np.linalg.norm(d) + 1e-9)


def _forest(canvas: Canvas, route_distance, min_route: float, trees: int, bushes: int, rocks: int, logs: int,
            rock_density=None) -> None:
    rng = canvas.rng
    water = canvas.water if canvas.water is not None else np.zeros(canvas.classes.shape, bool)
    free = (~_dilate(water, 1.0 / canvas.resolution)).astype(np.float32)
    off_route = (route_distance > min_route).astype(np.float32)
    border_trees(canvas)
    clump = np.clip(0.5 + 0.5 * canvas.noise(8.0, 3), 0, 1)
    tree_density = free * smoothstep((route_distance - min_route - 1.5) / 3.0) * (0.2 + 0.8 * clump)
    for x, y in scatter(canvas, trees, tree_density, 3.0, taken_circles(canvas)):
        add_tree(canvas, float(x), float(y))
    # Bushes next to grass and at tree edges (grass beside bush is a known confusion).
    bush_density = free * off_route * (0.3 + 0.7 * (1 - clump))
    for x, y in scatter(canvas, bushes, bush_density, 1.8, taken_circles(canvas)):
        add_bush(canvas, float(x), float(y))
    rock_map = free * off_route * (0.2 + 0.8 * (rock_density if rock_density is not None else
                                                 (canvas.classes == C["rock-bed"])))
    for k, (x, y) in enumerate(scatter(canvas, rocks, rock_map, 0.9, taken_circles(canvas))):
        add_rock(canvas, float(x), float(y), big=(k % 4 == 0))
    for x, y in scatter(canvas, logs, free * off_route, 4.0, taken_circles(canvas)):
        add_log(canvas, float(x), float(y), float(rng.uniform(-np.pi, np.pi)))


def _clear_obstacles(canvas: Canvas, circles) -> None:
    keep = []
    for o in canvas.obstacles:
        reach = o["radius"] + 0.5 * o.get("length", 0.0)
        if all(math.hypot(o["x"] - x, o["y"] - y) > r + reach for x, y, r in circles):
            keep.append(o)
    canvas.obstacles = keep


def _finish(canvas: Canvas, scenario: str, seed: int, start, goal, route_points) -> World:
    rng = canvas.rng
    variant = int(rng.integers(0, 8))
    grid, point, angle = symmetry(canvas.n, canvas.size, variant)
    classes, height, shade = grid(canvas.classes), grid(canvas.height), grid(canvas.shade)
    obs = canvas.obstacles
    xs, ys = point([o["x"] for o in obs], [o["y"] for o in obs])
    yaws = angle(np.array([o.get("yaw", 0.0) for o in obs], float))
    rows = []
    for k, o in enumerate(obs):
        row = dict(o)
        row.update(x=float(xs[k]), y=float(ys[k]), yaw=float(yaws[k]))
        rows.append(row)
    sx, sy = point(start[0], start[1])
    gx, gy = point(goal[0], goal[1])
    if len(route_points):
        rx, ry = point(route_points[:, 0], route_points[:, 1])
        route = np.stack([rx, ry], 1)
        start_yaw = math.atan2(route[min(40, len(route) - 1), 1] - sy, route[min(40, len(route) - 1), 0] - sx)
        goal_yaw = math.atan2(gy - route[-40, 1], gx - route[-40, 0])
    else:
        route = np.zeros((0, 2))
        start_yaw = goal_yaw = math.atan2(float(gy - sy), float(gx - sx))
    look = random_look(rng)
    tints = np.array([r.pop("tint", np.ones(3)) for r in rows]).reshape(-1, 3)
    world = World(
        scenario=scenario, seed=seed, resolution=canvas.resolution, origin=(0.0, 0.0),
        class_map=classes, height_map=height, obstacles=Obstacles.from_rows([]),
        start=Pose2D(float(sx), float(sy), start_yaw),
        goal=Pose2D(float(gx), float(gy), goal_yaw), look=look, water_level=canvas.water_level, route=route,
        ground_shade=shade,
    )
    for r in rows:
        r["z"] = float(world.height_at(r["x"], r["y"]))
    world.obstacles = Obstacles.from_rows(rows, tints)
    return world
