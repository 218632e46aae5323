"""Draw the six paper maps (paper Sec. V-A, Fig. 8) and write them as MovingAI `.map` files.

The paper gives only each map's obstacle coverage (22%, 41.75%, 45.75%, 48.5%, 45.25%, 24% of a
20 x 20 grid), not the maps themselves, so these are our own warehouse floors with exactly that
many blocked cells. The committed files in worlds/maps/ are the data; this script documents how
they were drawn and checks that they still match.

    python scripts/design_maps.py           # rewrite worlds/maps/map1.map ... map6.map
    python scripts/design_maps.py --check   # exit 1 when a committed file differs

Layouts are drawn with `rect(i0, j0, i1, j1)`: 1-indexed cells, i the column from the left, j the
row from the bottom, both corners included (DESIGN.md's cell convention).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

SIZE = 20
MAPS_DIR = Path(__file__).resolve().parent.parent / "worlds" / "maps"
BLOCKED = {"map1": 88, "map2": 167, "map3": 183, "map4": 194, "map5": 181, "map6": 96}


class Floor:
    """A SIZE x SIZE occupancy array drawn with rectangles; `cells[j-1, i-1]` is cell (i, j)."""

    def __init__(self) -> None:
        self.cells = np.zeros((SIZE, SIZE), dtype=bool)

    def rect(self, i0: int, j0: int, i1: int, j1: int, blocked: bool = True) -> None:
        i0, i1 = max(i0, 1), min(i1, SIZE)
        j0, j1 = max(j0, 1), min(j1, SIZE)
        if i1 < i0 or j1 < j0:
            return  # wholly off the floor
        self.cells[j0 - 1 : j1, i0 - 1 : i1] = blocked

    def clear(self, i0: int, j0: int, i1: int, j1: int) -> None:
        self.rect(i0, j0, i1, j1, blocked=False)


def map1(f: Floor) -> None:
    """Sparse floor: two long racks from opposite walls force a zig-zag; pallets in the open."""
    f.rect(1, 7, 14, 8)  # rack from the left wall, passage on the right
    f.rect(7, 13, 20, 14)  # rack from the right wall, passage on the left
    for i, j in [(5, 3), (10, 2), (15, 4), (3, 10), (10, 10), (16, 10), (4, 17), (12, 17)]:
        f.rect(i, j, i + 1, j + 1)  # 2 x 2 pallets


def map2(f: Floor) -> None:
    """Five double-depth shelf rows across the hall, each with two staggered cross-aisle gaps."""
    gaps = {3: (5, 14), 6: (8, 17), 9: (2, 11), 12: (6, 15), 15: (9, 18)}
    for j, (g1, g2) in gaps.items():
        f.rect(1, j, SIZE, j + 1)
        f.clear(g1, j, g1 + 1, j + 1)
        f.clear(g2, j, g2 + 1, j + 1)
    f.rect(4, 18, 10, 18)  # packing benches in the open top strip


def map3(f: Floor) -> None:
    """Six vertical racks cut by one rising diagonal cross-aisle (a fishbone-style layout)."""
    for k, i in enumerate((2, 5, 8, 11, 14, 17)):
        f.rect(i, 1, i + 1, 18)
        g = 2 + 2 * k  # the cross-aisle rises two rows per rack
        f.clear(i, g, i + 1, g + 2)
    f.rect(1, 20, 3, 20)  # charging station in the top-left corner


def map4(f: Floor) -> None:
    """Three dense storage bands with 2-wide doors at alternating ends: a long S-shaped detour."""
    f.rect(1, 4, SIZE, 7)
    f.clear(17, 4, 18, 7)
    f.rect(1, 10, SIZE, 13)
    f.clear(2, 10, 3, 13)
    f.rect(1, 16, SIZE, 18)
    f.clear(15, 16, 16, 18)
    for i in (5, 9, 13):  # dead-end picking slots cut into the bands
        f.clear(i, 4, i, 5)
    for i in (8, 12, 16):
        f.clear(i, 12, i, 13)
    f.rect(18, 1, 20, 2)  # dock equipment in the bottom-right corner
    f.rect(1, 20, 2, 20)


def map5(f: Floor) -> None:
    """Block stacking: 3 x 2 pallet blocks in a brick pattern with 1-wide aisles (many turns)."""
    for r, j in enumerate(range(2, SIZE, 3)):
        offset = 2 * (r % 2)
        for i in range(offset - 3, SIZE + 1, 4):
            f.rect(i, j, i + 2, j + 1)
    f.rect(1, 20, 1, 20)


def map6(f: Floor) -> None:
    """Open hall with twelve 2 x 4 rack islands in four staggered columns."""
    for col, i in enumerate((3, 8, 13, 18)):
        lift = 2 * (col % 2)
        for j in (3, 9, 15):
            f.rect(i, j + lift, i + 1, j + lift + 3)


LAYOUTS: dict[str, Callable[[Floor], None]] = {
    "map1": map1, "map2": map2, "map3": map3, "map4": map4, "map5": map5, "map6": map6,
}


def draw(name: str) -> np.ndarray:
    floor = Floor()
    LAYOUTS[name](floor)
    return floor.cells


def map_text(cells: np.ndarray) -> str:
    """MovingAI octile text: rows run top to bottom, '@' blocked, '.' free."""
    h, w = cells.shape
    rows = ["".join("@" if cells[r, c] else "." for c in range(w)) for r in range(h - 1, -1, -1)]
    return f"type octile\nheight {h}\nwidth {w}\nmap\n" + "\n".join(rows) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare with the committed files")
    args = parser.parse_args(argv)
    status = 0
    for name in LAYOUTS:
        cells = draw(name)
        if int(cells.sum()) != BLOCKED[name]:
            print(f"{name}: {int(cells.sum())} blocked cells, want {BLOCKED[name]}", file=sys.stderr)
            status = 1
        if cells[0, 0] or cells[-1, -1]:
            print(f"{name}: start (1,1) or goal (20,20) is blocked", file=sys.stderr)
            status = 1
        path = MAPS_DIR / f"{name}.map"
        text = map_text(cells)
        if args.check:
            if not path.exists() or path.read_text() != text:
                print(f"{name}: {path} differs from the layout", file=sys.stderr)
                status = 1
        elif status == 0:
            path.write_text(text)
    return status


if __name__ == "__main__":
    sys.exit(main())
