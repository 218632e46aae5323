"""Extrude a `Grid` into a PyBullet warehouse: floor, shelves from blocked cells, border walls.

Blocked cells are merged into axis-aligned rectangles (greedy maximal rectangles: grow each run
of blocked cells right, then up while the whole run stays blocked), and all shelves become one
static multi-link body (a fixed link per rectangle); the four border walls are a second one.
Few bodies keep the per-step work cheap (one body per shelf box costs about 3x in step rate on
a 20 x 20 map), and the contacts with all shelves are one `getContactPoints` query.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from sim.bullet import p
from worlds.grid import Grid

SHELF_HEIGHT_M = 2.0  # pallet-rack height [m]
WALL_HEIGHT_M = 1.0
WALL_THICKNESS_M = 0.2
SHELF_RGBA = (0.93, 0.55, 0.10, 1.0)  # rack orange
WALL_RGBA = (0.55, 0.57, 0.60, 1.0)  # concrete grey
FLOOR_FRICTION = 1.0


@dataclass(frozen=True)
class Box:
    """An axis-aligned box: centre and half extents [m]."""

    centre: tuple[float, float, float]
    half_extents: tuple[float, float, float]


def merge_rectangles(blocked: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Cover the True cells of a (rows, cols) array with disjoint rectangles.

    Returns (col0, row0, cols, rows) tuples, 0-based, row 0 at the bottom. Greedy: scanning rows
    bottom-up, each uncovered blocked cell starts a run extended right, then up while every cell
    of the run is blocked and uncovered.
    """
    blocked = np.asarray(blocked, dtype=bool)
    covered = np.zeros_like(blocked)
    rects = []
    rows, cols = blocked.shape
    for r in range(rows):
        for c in range(cols):
            if not blocked[r, c] or covered[r, c]:
                continue
            w = 1
            while c + w < cols and blocked[r, c + w] and not covered[r, c + w]:
                w += 1
            h = 1
            while r + h < rows and blocked[r + h, c : c + w].all() and not covered[r + h, c : c + w].any():
                h += 1
            covered[r : r + h, c : c + w] = True
            rects.append((c, r, w, h))
    return rects


def shelf_boxes(grid: Grid, height_m: float = SHELF_HEIGHT_M) -> list[Box]:
    s = grid.cell_size_m
    out = []
    for c, r, w, h in merge_rectangles(grid.blocked):
        centre = ((c + w / 2) * s, (r + h / 2) * s, height_m / 2)
        out.append(Box(centre, (w * s / 2, h * s / 2, height_m / 2)))
    return out


def wall_boxes(grid: Grid, height_m: float = WALL_HEIGHT_M, t: float = WALL_THICKNESS_M) -> list[Box]:
    """Four walls just outside the map border (their inner faces on the border)."""
    w, h = grid.size_m
    z = height_m / 2
    return [
        Box((w / 2, -t / 2, z), (w / 2 + t, t / 2, z)),
        Box((w / 2, h + t / 2, z), (w / 2 + t, t / 2, z)),
        Box((-t / 2, h / 2, z), (t / 2, h / 2, z)),
        Box((w + t / 2, h / 2, z), (t / 2, h / 2, z)),
    ]


def _static_body(client: int, boxes: list[Box], rgba) -> int:
    """One static multi-link body, one fixed link per box (-1 when there are none).

    Not a compound shape: `createCollisionShapeArray` silently keeps only the first 16 child
    shapes in pybullet 3.2.7, which would drop shelves. Each link gets its own broadphase AABB.
    """
    if not boxes:
        return -1
    cols, viss = [], []
    for b in boxes:
        cols.append(
            p.createCollisionShape(p.GEOM_BOX, halfExtents=list(b.half_extents), physicsClientId=client)
        )
        viss.append(
            p.createVisualShape(
                p.GEOM_BOX, halfExtents=list(b.half_extents), rgbaColor=list(rgba), physicsClientId=client
            )
        )
    n = len(boxes)
    return p.createMultiBody(
        baseMass=0.0,
        baseCollisionShapeIndex=-1,
        baseVisualShapeIndex=-1,
        linkMasses=[0.0] * n,
        linkCollisionShapeIndices=cols,
        linkVisualShapeIndices=viss,
        linkPositions=[list(b.centre) for b in boxes],
        linkOrientations=[[0.0, 0.0, 0.0, 1.0]] * n,
        linkInertialFramePositions=[[0.0, 0.0, 0.0]] * n,
        linkInertialFrameOrientations=[[0.0, 0.0, 0.0, 1.0]] * n,
        linkParentIndices=[0] * n,
        linkJointTypes=[p.JOINT_FIXED] * n,
        linkJointAxis=[[0.0, 0.0, 1.0]] * n,
        physicsClientId=client,
    )


@dataclass(frozen=True)
class World:
    """Body ids of a built warehouse, its boxes, and what building it cost."""

    client: int
    grid: Grid
    floor: int
    shelves: int  # one multi-link body, a link per shelf box; -1 on a map with no blocked cell
    walls: int
    shelf_boxes: tuple[Box, ...]
    wall_boxes: tuple[Box, ...]
    build_time_s: float

    @property
    def body_count(self) -> int:
        return p.getNumBodies(physicsClientId=self.client)

    @property
    def obstacle_bodies(self) -> tuple[int, ...]:
        return tuple(b for b in (self.shelves, self.walls) if b >= 0)


def build_world(client: int, grid: Grid) -> World:
    """Floor, shelves and walls for `grid` in the PyBullet client (gravity set to -9.81)."""
    t0 = time.perf_counter()
    p.setGravity(0.0, 0.0, -9.81, physicsClientId=client)
    plane = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=client)
    floor = p.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=plane, physicsClientId=client)
    p.changeDynamics(floor, -1, lateralFriction=FLOOR_FRICTION, physicsClientId=client)
    shelves = shelf_boxes(grid)
    walls = wall_boxes(grid)
    shelf_id = _static_body(client, shelves, SHELF_RGBA)
    wall_id = _static_body(client, walls, WALL_RGBA)
    return World(
        client, grid, floor, shelf_id, wall_id, tuple(shelves), tuple(walls), time.perf_counter() - t0
    )
