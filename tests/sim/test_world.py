import numpy as np
import pytest

from sim.bullet import p
from sim.world import build_world, merge_rectangles, shelf_boxes, wall_boxes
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


def test_build_world_bodies_and_contacts():
    blocked = np.zeros((6, 6), bool)
    blocked[2:4, 2:4] = True
    grid = Grid(blocked)
    client = p.connect(p.DIRECT)
    try:
        world = build_world(client, grid)
        assert world.body_count == 3  # floor, shelves, walls
        assert world.build_time_s >= 0
        # a ball dropped on the shelf's centre lands on it, 2 m up
        ball = p.createMultiBody(
            0.1,
            p.createCollisionShape(p.GEOM_SPHERE, radius=0.1, physicsClientId=client),
            basePosition=[3.0, 3.0, 2.5],
            physicsClientId=client,
        )
        for _ in range(480):
            p.stepSimulation(physicsClientId=client)
        z = p.getBasePositionAndOrientation(ball, physicsClientId=client)[0][2]
        assert z == pytest.approx(2.1, abs=0.01)
        assert p.getContactPoints(bodyA=ball, bodyB=world.shelves, physicsClientId=client)
    finally:
        p.disconnect(physicsClientId=client)


def test_every_shelf_box_is_solid_on_a_map_with_many_boxes():
    blocked = np.zeros((12, 12), bool)
    blocked[::2, ::2] = True  # 36 separate boxes, more than a compound shape holds
    grid = Grid(blocked)
    boxes = shelf_boxes(grid)
    assert len(boxes) == 36
    client = p.connect(p.DIRECT)
    try:
        build_world(client, grid)
        sphere = p.createCollisionShape(p.GEOM_SPHERE, radius=0.1, physicsClientId=client)
        balls = [
            p.createMultiBody(
                0.1, sphere, basePosition=[b.centre[0], b.centre[1], 2.5], physicsClientId=client
            )
            for b in boxes
        ]
        for _ in range(480):
            p.stepSimulation(physicsClientId=client)
        heights = [p.getBasePositionAndOrientation(b, physicsClientId=client)[0][2] for b in balls]
        assert np.allclose(heights, 2.1, atol=0.01)
    finally:
        p.disconnect(physicsClientId=client)
