"""Extrude a `Grid` into a PyBullet warehouse: a floor, and the shelves and border walls as one
static triangle mesh.

Blocked cells are merged into axis-aligned rectangles (greedy maximal rectangles: grow each run
of blocked cells right, then up while the whole run stays blocked). Each rectangle becomes a
shelf box, the four border walls four more boxes, and all boxes one static concave triangle mesh
(Bullet's `btBvhTriangleMeshShape`, a bounding-volume tree over the triangles): a contact query
costs O(log n) in the triangle count, so the step rate no longer depends on the size of the map.
CPU time per `stepSimulation` with the robot driving (240 Hz, 2 shared cores, one run each):

    obstacles as                          warehouse-20-40-10-2-2   400 x 400 racks
                                          (808 boxes)              (2,347 boxes)
    robot alone on the floor              33 us                    33 us
    one multi-link body, a link per box   122 us                   100 us     (the old world)
    one static rigid body per box         76 us                    364 us
    one static triangle mesh              30 us                    35 us

Every box of the map is in the mesh (no culling to a corridor around the path), so wherever a
disturbed robot goes it meets the real geometry. A mesh holds at most `MAX_BOXES_PER_MESH` boxes
(pybullet caps the vertices of one shape at 131,072); a larger map gets several mesh bodies.
The bodies carry no visual shapes: the run is headless, and the recording draws the boxes.

The physics step is not where a big map costs: on Nav2's warehouse (1,866 boxes) a step with the
mesh costs within a few per cent of one with the floor alone; Bullet's solver (cone friction on
the wheels' contacts, `ExecutionConfig.solver_iterations` times) is most of a step. What the map
does add is a contact query per step; `ObstacleProximity` lets the control loop skip it while
the robot is provably far from every box.
"""

from __future__ import annotations

import math
import time
import weakref
from dataclasses import dataclass

import numpy as np

from planner.geometry.jit import njit
from sim.bullet import p
from worlds.grid import Grid

SHELF_HEIGHT_M = 2.0  # pallet-rack height [m]
WALL_HEIGHT_M = 1.0
WALL_THICKNESS_M = 0.2
SHELF_RGBA = (0.93, 0.55, 0.10, 1.0)  # rack orange
WALL_RGBA = (0.55, 0.57, 0.60, 1.0)  # concrete grey
FLOOR_FRICTION = 1.0
MAX_BOXES_PER_MESH = 8192  # 65,536 vertices, half pybullet's limit for one mesh shape


@dataclass(frozen=True)
class Box:
    """An axis-aligned box: centre and half extents [m]."""

    centre: tuple[float, float, float]
    half_extents: tuple[float, float, float]


def merge_rectangles(blocked: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Cover the True cells of a (rows, cols) array with disjoint rectangles.

    Returns (col0, row0, cols, rows) tuples, 0-based, row 0 at the bottom. Greedy: scanning rows
    bottom-up, each uncovered blocked cell starts a run extended right, then up while every cell
    of the run is blocked and uncovered. Compiled (a Nav2 map of 1.7 M cells took ~0.5 s in
    Python, and a run with its recording merges the same grid three times).
    """
    rects = _merge(np.ascontiguousarray(blocked, dtype=np.bool_))
    return [(int(c), int(r), int(w), int(h)) for c, r, w, h in rects]


@njit(cache=True)
def _merge(blocked):
    rows, cols = blocked.shape
    covered = np.zeros((rows, cols), dtype=np.bool_)
    out = np.empty((16, 4), dtype=np.int64)
    n = 0
    for r in range(rows):
        for c in range(cols):
            if not blocked[r, c] or covered[r, c]:
                continue
            w = 1
            while c + w < cols and blocked[r, c + w] and not covered[r, c + w]:
                w += 1
            h = 1
            while r + h < rows:
                ok = True
                for q in range(c, c + w):
                    if not blocked[r + h, q] or covered[r + h, q]:
                        ok = False
                        break
                if not ok:
                    break
                h += 1
            covered[r : r + h, c : c + w] = True
            if n == out.shape[0]:
                grown = np.empty((2 * n, 4), dtype=np.int64)
                grown[:n] = out
                out = grown
            out[n, 0], out[n, 1], out[n, 2], out[n, 3] = c, r, w, h
            n += 1
    return out[:n]


_RECTANGLES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def grid_rectangles(grid: Grid) -> list[tuple[int, int, int, int]]:
    """`merge_rectangles(grid.blocked)`, merged once per grid: a recorded run needs them three
    times (the world's shelves, the recording's boxes and its clearance band), and a grid's
    `blocked` is read-only, so the answer cannot go stale."""
    rects = _RECTANGLES.get(grid)
    if rects is None:
        rects = _RECTANGLES[grid] = merge_rectangles(grid.blocked)
    return list(rects)


def shelf_boxes(grid: Grid, height_m: float = SHELF_HEIGHT_M) -> list[Box]:
    """One box per merged rectangle of blocked cells, in the grid frame [m]."""
    s = grid.cell_size_m
    out = []
    for c, r, w, h in grid_rectangles(grid):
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


# Corner k of a box is at (-1)^(1 + bit) along each axis: bit 0 of k is x, bit 1 y, bit 2 z.
_CORNERS = np.array([[(k >> a) & 1 for a in range(3)] for k in range(8)], dtype=float) * 2.0 - 1.0
# Five faces as quads (the bottom one rests on the floor and is never reached), each corner list
# counter-clockwise seen from outside, so every triangle's normal points out of the box.
_QUADS = ((4, 5, 7, 6), (0, 4, 6, 2), (1, 3, 7, 5), (0, 1, 5, 4), (2, 6, 7, 3))
_TRIANGLES = np.array([t for a, b, c, d in _QUADS for t in ((a, b, c), (a, c, d))], dtype=np.int64)


def box_mesh(boxes: list[Box]) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (8 per box, [m]) and triangle indices (10 per box, outward normals) of `boxes`."""
    centres = np.array([b.centre for b in boxes], dtype=float).reshape(-1, 1, 3)
    halves = np.array([b.half_extents for b in boxes], dtype=float).reshape(-1, 1, 3)
    vertices = (centres + halves * _CORNERS).reshape(-1, 3)
    indices = (_TRIANGLES[None, :, :] + 8 * np.arange(len(boxes))[:, None, None]).reshape(-1)
    return vertices, indices


def static_meshes(client: int, boxes: list[Box], per_mesh: int = MAX_BOXES_PER_MESH) -> tuple[int, ...]:
    """Static triangle-mesh bodies holding `boxes`, at most `per_mesh` boxes each."""
    bodies = []
    for k in range(0, len(boxes), per_mesh):
        vertices, indices = box_mesh(boxes[k : k + per_mesh])
        shape = p.createCollisionShape(
            p.GEOM_MESH, vertices=vertices.tolist(), indices=indices.tolist(), physicsClientId=client
        )
        bodies.append(p.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=shape, physicsClientId=client))
    return tuple(bodies)


@dataclass(frozen=True)
class ObstacleProximity:
    """Which tiles of the map lie within `reach_m` of any shelf or wall (conservatively).

    The map is cut into square tiles of `tile` cells; a tile is *near* when a blocked cell, or
    the outside of the map (the border walls), lies within `reach_m` of any point of it, counted
    in whole tiles: a tile is near when a blocked tile lies within ceil(reach / tile size) tiles
    of it (Chebyshev), and Euclidean distance >= Chebyshev distance, so a point in a tile that
    is not near is farther than `reach_m` from every obstacle. The control loop skips its
    per-step contact query while the robot's base is in such a tile: no shape of the robot can
    touch an obstacle there (`reach_m` = the robot's extent + its travel in one control tick +
    the contact threshold), so the contacts found are the same as with a query every step.
    """

    near: np.ndarray  # (tile rows, tile cols) bool
    tile_m: float  # a tile's side [m]
    reach_m: float

    def is_near(self, x_m: float, y_m: float) -> bool:
        """Could an obstacle lie within `reach_m` of (x, y) in the grid frame [m]? (Yes for a
        pose that is not finite: a robot thrown off by the physics is queried as before.)"""
        if not (math.isfinite(x_m) and math.isfinite(y_m)):
            return True
        i = math.floor(x_m / self.tile_m)
        j = math.floor(y_m / self.tile_m)
        rows, cols = self.near.shape
        if not (0 <= i < cols and 0 <= j < rows):
            return True  # off the map: beside or beyond a wall
        return bool(self.near[j, i])


# Side of an `ObstacleProximity` tile [m] (at least one cell). Any side is exact; a small one
# skips more queries in aisles: on Nav2's warehouse the robot's contact query is skipped on 9,267
# of 15,450 steps with 0.1 m tiles (3 x 3 cells there), 3,495 with 0.5 m.
TILE_M = 0.1


def tile_cells(grid: Grid, tile_m: float = TILE_M) -> int:
    """Cells per side of a tile of about `tile_m` on `grid`."""
    return max(1, int(tile_m / grid.cell_size_m))


def obstacle_proximity(grid: Grid, reach_m: float, tile_m: float = TILE_M) -> ObstacleProximity:
    """The `ObstacleProximity` of `grid` for a robot reaching `reach_m` from its base frame."""
    if not (math.isfinite(reach_m) and reach_m >= 0.0):
        raise ValueError(f"reach_m must be a finite number >= 0, got {reach_m!r}")
    s = grid.cell_size_m
    tile = tile_cells(grid, tile_m)
    blocked_tiles = occupied_tiles(grid, tile)
    rows, cols = blocked_tiles.shape
    k = math.ceil(reach_m / (tile * s))
    ring = np.ones((rows + 2 * (k + 1), cols + 2 * (k + 1)), dtype=bool)  # the walls around
    ring[k + 1 : k + 1 + rows, k + 1 : k + 1 + cols] = blocked_tiles
    # A point within reach of the tile lies at most k tiles away; one tile more covers a box
    # whose closed edge lies on a tile edge, and rounding.
    near = _dilate(ring, k + 1)[k + 1 : k + 1 + rows, k + 1 : k + 1 + cols]
    return ObstacleProximity(near, tile * s, reach_m)


_TILES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def occupied_tiles(grid: Grid, tile: int) -> np.ndarray:
    """(tile rows, tile cols) bool: which tiles of `tile` x `tile` cells hold a blocked cell or
    reach past the map's edge (where the walls are). Kept per grid (its `blocked` is read-only):
    `execute` asks for it before the physics client exists, so the map-sized temporary it needs
    does not add to the run's peak memory."""
    cached = _TILES.get(grid)
    if cached is not None and cached[0] == tile:
        return cached[1]
    rows = -(-grid.height // tile)
    cols = -(-grid.width // tile)
    padded = np.ones((rows * tile, cols * tile), dtype=bool)  # past the map's edge: walls
    padded[: grid.height, : grid.width] = grid.blocked
    tiles = padded.reshape(rows, tile, cols, tile).any(axis=(1, 3))
    _TILES[grid] = (tile, tiles)
    return tiles


def _dilate(a: np.ndarray, k: int) -> np.ndarray:
    """Chebyshev (square) dilation of a bool image by k (separable: rows, then columns)."""
    out = a.copy()
    for axis in (0, 1):
        for _ in range(k):
            prev = out.copy()
            if axis == 0:
                out[1:, :] |= prev[:-1, :]
                out[:-1, :] |= prev[1:, :]
            else:
                out[:, 1:] |= prev[:, :-1]
                out[:, :-1] |= prev[:, 1:]
    return out


@dataclass(frozen=True)
class World:
    """Body ids of a built warehouse, its boxes, and what building it cost."""

    client: int
    grid: Grid
    floor: int
    obstacles: tuple[int, ...]  # static mesh bodies holding every shelf and wall box
    shelf_boxes: tuple[Box, ...]
    wall_boxes: tuple[Box, ...]
    build_time_s: float

    @property
    def body_count(self) -> int:
        return p.getNumBodies(physicsClientId=self.client)

    @property
    def obstacle_bodies(self) -> tuple[int, ...]:
        return self.obstacles


def build_world(client: int, grid: Grid) -> World:
    """Floor, shelves and walls for `grid` in the PyBullet client (gravity set to -9.81)."""
    t0 = time.perf_counter()
    p.setGravity(0.0, 0.0, -9.81, physicsClientId=client)
    plane = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=client)
    floor = p.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=plane, physicsClientId=client)
    p.changeDynamics(floor, -1, lateralFriction=FLOOR_FRICTION, physicsClientId=client)
    shelves = shelf_boxes(grid)
    walls = wall_boxes(grid)
    obstacles = static_meshes(client, shelves + walls)
    return World(client, grid, floor, obstacles, tuple(shelves), tuple(walls), time.perf_counter() - t0)
