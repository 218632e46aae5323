"""ROS map_server maps: a `.yaml` description plus the `.pgm` or `.png` image it names.

The image is read by `worlds.mapimage` (map_server's modes, negate, thresholds and alpha); the
summary below is the PGM case.

Pixel -> cell state follows map_server's rules (default mode "trinary"):

    p = (maxval - v) / maxval        (v / maxval when `negate: 1`; maxval 255 gives (255 - v)/255)
    p > occupied_thresh  -> occupied
    p < free_thresh      -> free
    otherwise            -> unknown  (counted as BLOCKED here: the planner never enters it)

Mode "scale" classifies the same way (its in-between values block in a binary grid); mode
"raw" reads v as map_server's occupancy value itself (0 free, 1..100 blocking, above 100
unknown), as map_server does (`classify_pixels` below still applies the thresholds to v / 100).
Image row 0 is the TOP of the map, so rows are flipped into `Grid.blocked` (row 0 = bottom).
`origin` [x, y, yaw] is the pose of the lower-left pixel corner; it is kept in `Grid.origin_m`,
and the grid's `frame` is "map" (only yaw 0 is supported: a rotated grid has no place in our cell convention).

Resampling to a coarser `cell_size_m` s >= resolution r is conservative. Coarse cell (c, k) is
the square [c*s, (c+1)*s] x [k*s, (k+1)*s] measured from the origin; it is blocked when ANY
pixel whose square overlaps it with positive area is occupied or unknown. This covers integer
ratios (s = n*r: exactly n x n pixels per cell) and non-integer ones alike (a pixel straddling
two cells counts for both). The coarse grid has ceil(W*r/s) x ceil(H*r/s) cells; the part of an
edge cell beyond the image (top and right edges) counts as blocked.
"""

from __future__ import annotations

import functools
import math
import re
from pathlib import Path

import numpy as np

from worlds.errors import MapFormatError
from worlds.grid import Grid
from worlds.mapimage import SUFFIXES, free_pixels
from worlds.pgm import read_pgm  # noqa: F401  (re-exported: the loader's PGM reader)
from worlds.textfile import irregular

_SNAP = 1e-9  # tolerance, in pixels, when a cell edge falls on a pixel edge


# --------------------------------------------------------------------------- yaml


@functools.cache
def _loader() -> type:
    """YAML 1.1's safe loader, plus numbers in scientific notation without a dot ("5e-2"): YAML
    1.1 reads those as strings, map_server's yaml-cpp as the numbers they are. Built on first use:
    importing yaml costs start-up time a command that reads no ROS map should not pay."""
    import yaml

    class _Loader(yaml.SafeLoader):
        pass

    _Loader.add_implicit_resolver(
        "tag:yaml.org,2002:float",
        re.compile(r"^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$"),
        list("-+0123456789."),
    )
    return _Loader


def _yaml_line(text: str, key: str) -> int:
    for k, line in enumerate(text.splitlines(), start=1):
        if line.lstrip().startswith(f"{key}:"):
            return k
    return 1


def _number(meta: dict, key: str, path: Path, text: str, default: float | None = None) -> float:
    if key not in meta:
        if default is None:
            raise MapFormatError(f"{path}: missing key '{key}'")
        return default
    value = meta[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise MapFormatError(f"{path}:{_yaml_line(text, key)}: '{key}' must be a number, got {value!r}")
    return float(value)


def read_map_yaml(yaml_path: str | Path) -> dict:
    """Parse and check a map_server yaml; returns image (Path), resolution, origin, negate,
    occupied_thresh, free_thresh, mode."""
    path = Path(yaml_path)
    why = irregular(path)
    if why:
        raise MapFormatError(f"{path}: {why}")
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise MapFormatError(f"{path}: no such map yaml") from None
    except IsADirectoryError:
        raise MapFormatError(f"{path}: is a directory, not a map yaml") from None
    except UnicodeDecodeError as exc:
        raise MapFormatError(
            f"{path}: not a text file (byte 0x{exc.object[exc.start]:02x} at offset {exc.start} is not UTF-8)"
        ) from None
    import yaml

    try:
        meta = yaml.load(text, Loader=_loader())  # a SafeLoader: no arbitrary objects
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f":{mark.line + 1}" if mark is not None else ""
        raise MapFormatError(f"{path}{where}: malformed yaml ({getattr(exc, 'problem', exc)})") from None
    if not isinstance(meta, dict):
        raise MapFormatError(f"{path}:1: a map yaml must be a mapping of keys, got {type(meta).__name__}")
    if not isinstance(meta.get("image"), str) or not meta["image"].strip():
        raise MapFormatError(f"{path}:{_yaml_line(text, 'image')}: 'image' must name the image file")
    resolution = _number(meta, "resolution", path, text)
    if resolution <= 0:
        raise MapFormatError(f"{path}:{_yaml_line(text, 'resolution')}: 'resolution' must be > 0")
    origin = meta.get("origin")
    ok = isinstance(origin, list) and len(origin) in (2, 3)
    ok = ok and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in origin
    )
    if not ok:
        raise MapFormatError(
            f"{path}:{_yaml_line(text, 'origin')}: 'origin' must be [x, y, yaw] numbers, got {origin!r}"
        )
    if len(origin) == 3 and abs(origin[2]) > 1e-12:
        raise MapFormatError(
            f"{path}:{_yaml_line(text, 'origin')}: origin yaw {origin[2]} not supported (only 0)"
        )
    negate = meta.get("negate", 0)
    if negate not in (0, 1) or isinstance(negate, float):
        raise MapFormatError(f"{path}:{_yaml_line(text, 'negate')}: 'negate' must be 0 or 1, got {negate!r}")
    occ = _number(meta, "occupied_thresh", path, text, default=0.65)
    free = _number(meta, "free_thresh", path, text, default=0.196)
    if not 0 <= free <= occ <= 1:
        raise MapFormatError(
            f"{path}:{_yaml_line(text, 'free_thresh')}: need 0 <= free_thresh ({free}) <= "
            f"occupied_thresh ({occ}) <= 1"
        )
    mode = meta.get("mode", "trinary")
    if mode not in ("trinary", "scale", "raw"):
        raise MapFormatError(
            f"{path}:{_yaml_line(text, 'mode')}: unknown mode {mode!r} (trinary, scale or raw)"
        )
    image = Path(meta["image"])
    if not image.is_absolute():
        image = path.parent / image
    if image.suffix.lower() not in SUFFIXES:
        raise MapFormatError(
            f"{path}:{_yaml_line(text, 'image')}: image {image.name} is not a .pgm or .png file"
        )
    return {
        "image": image, "resolution": resolution, "origin": (float(origin[0]), float(origin[1])),
        "negate": int(negate), "occupied_thresh": occ, "free_thresh": free, "mode": mode,
    }


# --------------------------------------------------------------------------- classification


def classify_pixels(
    img: np.ndarray, maxval: int, *, negate: int = 0, occupied_thresh: float = 0.65,
    free_thresh: float = 0.196, mode: str = "trinary",
) -> np.ndarray:
    """Per-pixel state: 1 occupied, 0 free, -1 unknown (same shape as `img`)."""
    v = img.astype(np.float64)
    if mode == "raw":
        p = v / 100.0
        unknown_raw = v > 100
    else:
        p = v / maxval if negate else (maxval - v) / maxval
        unknown_raw = np.zeros(v.shape, dtype=bool)
    state = np.full(v.shape, -1, dtype=np.int8)
    state[p < free_thresh] = 0
    state[p > occupied_thresh] = 1
    state[unknown_raw] = -1
    return state


def _cover_ranges(n_cells: int, ratio: float, n_pix: int) -> tuple[np.ndarray, np.ndarray]:
    """For coarse cells 0..n_cells-1 of `ratio` pixels each: first and last+1 pixel they overlap."""
    c = np.arange(n_cells, dtype=np.float64)
    lo = np.floor(c * ratio + _SNAP).astype(np.int64)
    hi = np.ceil((c + 1) * ratio - _SNAP).astype(np.int64)
    return np.clip(lo, 0, n_pix), hi  # hi may exceed n_pix: the cell runs past the image


def resample_blocked(fine: np.ndarray, ratio: float) -> np.ndarray:
    """Conservative down-sampling of a bottom-up blocked array by `ratio` >= 1 pixels per cell."""
    if ratio < 1 - _SNAP:
        raise ValueError(f"resampling ratio must be >= 1, got {ratio}")
    h, w = fine.shape
    nx = max(1, math.ceil(w / ratio - _SNAP))
    ny = max(1, math.ceil(h / ratio - _SNAP))
    x_lo, x_hi = _cover_ranges(nx, ratio, w)
    y_lo, y_hi = _cover_ranges(ny, ratio, h)
    # 2-D prefix sums: the number of blocked pixels in any rectangle in O(1).
    s = np.zeros((h + 1, w + 1), dtype=np.int64)
    s[1:, 1:] = np.cumsum(np.cumsum(fine, axis=0), axis=1)
    xh, yh = np.minimum(x_hi, w), np.minimum(y_hi, h)
    count = s[yh][:, xh] - s[y_lo][:, xh] - s[yh][:, x_lo] + s[y_lo][:, x_lo]
    out = count > 0
    out[:, x_hi > w] = True  # padding beyond the right edge
    out[y_hi > h, :] = True  # padding beyond the top edge
    return out


def load_ros_map(yaml_path: str | Path, cell_size_m: float | None = None) -> Grid:
    """Load a map_server yaml + pgm as a `Grid`; unknown pixels are blocked.

    `cell_size_m` None keeps the image resolution; a larger value resamples conservatively
    (see the module docstring). `Grid.origin_m` is the map origin (x, y) from the yaml.
    """
    path = Path(yaml_path)
    meta = read_map_yaml(path)
    free = free_pixels(
        meta["image"], negate=meta["negate"], occupied_thresh=meta["occupied_thresh"],
        free_thresh=meta["free_thresh"], mode=meta["mode"],
    )
    fine = ~free[::-1]  # image row 0 is the top; Grid row 0 is the bottom
    res = meta["resolution"]
    if cell_size_m is None or abs(cell_size_m - res) <= 1e-12 * res:
        return Grid(fine, cell_size_m=res, origin_m=meta["origin"], source=str(path), frame="map")
    if not (isinstance(cell_size_m, (int, float)) and math.isfinite(cell_size_m)) or cell_size_m < res:
        raise ValueError(
            f"cell_size_m must be a number >= the map resolution {res} m, got {cell_size_m!r}"
        )
    coarse = resample_blocked(fine, cell_size_m / res)
    return Grid(coarse, cell_size_m=cell_size_m, origin_m=meta["origin"], source=str(path), frame="map")
