import math

import numpy as np
import pytest

from sim.bullet import p
from sim.world import (
    box_mesh,
    build_world,
    merge_rectangles,
    obstacle_proximity,
    shelf_boxes,
    static_meshes,
    wall_boxes,
)
from worlds.grid import Grid


def random_grid(rng, shape=(12, 15), density=0.35):
    return rng.random(shape) < density


@pytest.mark.parametrize("seed", range(20))
def test_rectangles_cover_exactly_the_blocked_cells(seed):
    blocked = random_grid(np.random.default_rng(seed))
    cover = np.zeros(blocked.shape, dtype=int)
    for c, r, w, h in merge_rectangles(blocked):
        cover[r : r + h, c : c + w] += 1
    assert np.array_equal(cover, blocked.astype(int))  # disjoint and exact


def test_rows_of_shelves_merge_into_few_boxes():
    blocked = np.zeros((10, 10), bool)
    blocked[2:8, 2] = True
    blocked[2:8, 5:7] = True
    assert len(merge_rectangles(blocked)) == 2


def test_boxes_in_metres_follow_grid_convention():
    blocked = np.zeros((4, 5), bool)
    blocked[1, 3] = True  # cell (i=4, j=2): x in [1.5, 2.0], y in [0.5, 1.0] at s = 0.5
    (box,) = shelf_boxes(Grid(blocked, cell_size_m=0.5))
    assert box.centre[:2] == pytest.approx((1.75, 0.75))
    assert box.half_extents[:2] == pytest.approx((0.25, 0.25))
    walls = wall_boxes(Grid(blocked, cell_size_m=0.5))
    inner = sorted(
        [walls[0].centre[1] + walls[0].half_extents[1], walls[1].centre[1] - walls[1].half_extents[1]]
    )
    assert inner == pytest.approx([0.0, 2.0])


def test_mesh_triangles_face_out_and_span_each_box():
    boxes = shelf_boxes(Grid(random_grid(np.random.default_rng(7))))
    vertices, indices = box_mesh(boxes)
    assert vertices.shape == (8 * len(boxes), 3) and indices.shape == (30 * len(boxes),)
    tri = vertices[indices.reshape(-1, 3)]
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    centres = np.repeat([b.centre for b in boxes], 10, axis=0)
    assert np.all(np.einsum("ij,ij->i", normals, tri.mean(axis=1) - centres) > 0)  # outward
    # the five faces of each box: its lateral area and its top, no bottom
    area = 0.5 * np.linalg.norm(normals, axis=1).reshape(len(boxes), 10).sum(axis=1)
    half = np.array([b.half_extents for b in boxes])
    expected = 4 * half[:, 0] * half[:, 1] + 8 * half[:, 2] * (half[:, 0] + half[:, 1])
    assert np.allclose(area, expected)


def drop_balls(client, xy, z=2.5, radius=0.1):
    sphere = p.createCollisionShape(p.GEOM_SPHERE, radius=radius, physicsClientId=client)
    balls = [p.createMultiBody(0.1, sphere, basePosition=[x, y, z], physicsClientId=client) for x, y in xy]
    for _ in range(480):
        p.stepSimulation(physicsClientId=client)
    return balls, [p.getBasePositionAndOrientation(b, physicsClientId=client)[0] for b in balls]


def test_build_world_bodies_and_contacts():
    blocked = np.zeros((6, 6), bool)
    blocked[2:4, 2:4] = True
    grid = Grid(blocked)
    client = p.connect(p.DIRECT)
    try:
        world = build_world(client, grid)
        assert world.body_count == 2  # floor, one mesh of shelves and walls
        assert world.build_time_s >= 0
        # a ball dropped on the shelf's centre lands on it, 2 m up
        (ball,), (pos,) = drop_balls(client, [(3.0, 3.0)])
        assert pos[2] == pytest.approx(2.1, abs=0.01)
        assert p.getContactPoints(bodyA=ball, bodyB=world.obstacles[0], physicsClientId=client)
    finally:
        p.disconnect(physicsClientId=client)


def test_shelf_and_wall_sides_stop_a_pushed_ball():
    blocked = np.zeros((6, 6), bool)
    blocked[2:4, 2:4] = True  # shelf faces at x = 2 and x = 4
    client = p.connect(p.DIRECT)
    try:
        build_world(client, Grid(blocked))
        sphere = p.createCollisionShape(p.GEOM_SPHERE, radius=0.1, physicsClientId=client)
        # frictionless, so a spinning ball cannot climb the face; thrown at it and pushed for 2 s
        balls = {
            "shelf": (p.createMultiBody(1.0, sphere, basePosition=[0.8, 3.0, 0.1], physicsClientId=client),
                      [3.0, 0.0, 0.0]),
            "wall": (p.createMultiBody(1.0, sphere, basePosition=[5.0, 0.8, 0.1], physicsClientId=client),
                     [0.0, -3.0, 0.0]),
        }
        for ball, v in balls.values():
            p.changeDynamics(ball, -1, lateralFriction=0.0, physicsClientId=client)
            p.resetBaseVelocity(ball, v, physicsClientId=client)
        for _ in range(480):
            for ball, v in balls.values():
                force = [20.0 * c / 3.0 for c in v]
                p.applyExternalForce(ball, -1, force, [0, 0, 0], p.WORLD_FRAME, physicsClientId=client)
            p.stepSimulation(physicsClientId=client)
        shelf = p.getBasePositionAndOrientation(balls["shelf"][0], physicsClientId=client)[0]
        wall = p.getBasePositionAndOrientation(balls["wall"][0], physicsClientId=client)[0]
        assert shelf == pytest.approx((2.0 - 0.1, 3.0, 0.1), abs=0.005)  # against the shelf face
        assert wall == pytest.approx((5.0, 0.1, 0.1), abs=0.005)  # against the wall's inner face, y = 0
    finally:
        p.disconnect(physicsClientId=client)


@pytest.mark.parametrize("per_mesh", [None, 5])  # one mesh, or the boxes split over eight meshes
def test_every_shelf_box_is_solid_on_a_map_with_many_boxes(per_mesh):
    blocked = np.zeros((12, 12), bool)
    blocked[::2, ::2] = True  # 36 separate boxes
    grid = Grid(blocked)
    boxes = shelf_boxes(grid)
    assert len(boxes) == 36
    client = p.connect(p.DIRECT)
    try:
        if per_mesh is None:
            assert len(build_world(client, grid).obstacles) == 1
        else:
            p.setGravity(0.0, 0.0, -9.81, physicsClientId=client)
            assert len(static_meshes(client, boxes, per_mesh)) == 8
        _, positions = drop_balls(client, [b.centre[:2] for b in boxes])
        assert np.allclose([pos[2] for pos in positions], 2.1, atol=0.01)
    finally:
        p.disconnect(physicsClientId=client)


def test_grid_rectangles_are_merged_once_per_grid():
    from sim.world import grid_rectangles

    grid = Grid(random_grid(np.random.default_rng(11)))
    first = grid_rectangles(grid)
    assert first == merge_rectangles(grid.blocked)
    first.append((0, 0, 1, 1))  # a caller's list is its own
    assert grid_rectangles(grid) == merge_rectangles(grid.blocked)
    other = Grid(~grid.blocked)
    assert grid_rectangles(other) == merge_rectangles(other.blocked)


def _distance_to_obstacles(grid: Grid, x: float, y: float) -> float:
    """Brute force: the distance from (x, y) to the nearest blocked cell's square or the
    outside of the map (where the walls are)."""
    s = grid.cell_size_m
    w, h = grid.size_m
    best = min(x, y, w - x, h - y)
    rows, cols = np.nonzero(grid.blocked)
    if len(rows):
        dx = np.maximum(np.maximum(cols * s - x, x - (cols + 1) * s), 0.0)
        dy = np.maximum(np.maximum(rows * s - y, y - (rows + 1) * s), 0.0)
        best = min(best, float(np.hypot(dx, dy).min()))
    return best


@pytest.mark.parametrize(
    "shape, cell, density, reach",
    [((60, 85), 0.03, 0.002, 0.38), ((37, 23), 0.1, 0.01, 0.2), ((9, 14), 1.0, 0.05, 0.38),
     ((50, 50), 0.05, 0.0, 0.0), ((1, 1), 0.03, 0.0, 0.38), ((41, 33), 0.07, 0.003, 1.3),
     ((200, 160), 0.05, 0.001, 0.38)],
)
def test_obstacle_proximity_never_calls_a_point_within_reach_far(shape, cell, density, reach):
    rng = np.random.default_rng(len(shape) * 1000 + shape[0])
    grid = Grid(rng.random(shape) < density, cell_size_m=cell)
    prox = obstacle_proximity(grid, reach)
    w, h = grid.size_m
    # A point this far from every obstacle is called far: its tile and any blocked tile are more
    # than ceil(reach / tile) + 1 tiles apart (Chebyshev), the margin the gate adds.
    clear_m = (math.ceil(reach / prox.tile_m) + 2) * prox.tile_m * math.sqrt(2.0)
    far = clear = 0
    for x, y in rng.uniform((-0.2, -0.2), (w + 0.2, h + 0.2), size=(3000, 2)):
        inside = 0 <= x < w and 0 <= y < h
        distance = _distance_to_obstacles(grid, x, y) if inside else 0.0
        if not prox.is_near(x, y):
            far += 1
            assert inside and distance > reach
        elif inside and distance > clear_m:
            raise AssertionError(f"({x}, {y}) is {distance} m clear (> {clear_m}) but called near")
        clear += inside and distance > clear_m
    assert far >= clear
    if shape[0] * cell > 3 * (reach + 2 * prox.tile_m) and density == 0.0:
        assert clear > 0  # an empty map of a few metres has points well clear of its walls


def test_obstacle_proximity_calls_an_odd_pose_near():
    prox = obstacle_proximity(Grid(np.zeros((200, 200), bool), cell_size_m=0.05), 0.3)
    assert not prox.is_near(5.0, 5.0)
    for x, y in ((float("nan"), 5.0), (5.0, float("inf")), (-1e300, 5.0), (10.0, 5.0)):
        assert prox.is_near(x, y)


def test_obstacle_proximity_refuses_a_bad_reach():
    with pytest.raises(ValueError, match="reach_m"):
        obstacle_proximity(Grid(np.zeros((3, 3), bool)), float("nan"))
