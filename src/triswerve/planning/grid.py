"""Occupancy-grid maps (ROS / Nav2 ``map.yaml`` + PGM or PNG) and footprint tests on them.

The map server's conventions: ``image`` (relative to the YAML file), ``resolution``
[m/cell], ``origin`` ``[x, y, yaw]`` of the lower-left pixel's corner (yaw must be 0),
``negate``, ``occupied_thresh``, ``free_thresh`` and ``mode`` (``trinary``, the default,
or ``scale``; both read a pixel as occupancy ``p = (255 - v) / 255``, or ``v / 255`` with
``negate``, after averaging colour channels).  ``p > occupied_thresh`` is occupied,
``p < free_thresh`` free, anything between unknown -- occupied unless the caller asks
otherwise.  The image's first row is the map's top (largest y).

Collision and clearance are exact with respect to the cells: an occupied cell is the
closed square it covers, and the footprint's distance to the grid is its exact polygon
distance to the nearest occupied square.  Only *boundary* cells (occupied with a free
8-neighbour) can be nearest from outside; the candidates for one pose are found with a
distance transform (an upper bound on the distance from the footprint's centroid to the
nearest occupied square) and a k-d tree of boundary cells.  Beyond :data:`CLEARANCE_CAP_M`
the grid part reports the cap (a lower bound): nothing in planning needs more.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from triswerve.errors import ConfigError, MapError
from triswerve.planning.collision import point_segment_distance
from triswerve.types import FloatArray

CLEARANCE_CAP_M = 0.25
"""Largest grid clearance computed exactly by default [m]; larger values are reported as
this (a lower bound: planning compares clearances with margins of a few centimetres, and
the cost of the exact value grows with the square of the cap)."""

_SQUARE = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]])
_SQUARE_NORMALS = np.array([[0.0, -1.0], [1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]])


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """Occupied cells of a regular grid in {W} (axis-aligned)."""

    occupied: np.ndarray
    """Occupied (or unknown-treated-as-occupied) cells, boolean (rows, cols); row 0 is
    the lowest y, column 0 the lowest x."""
    resolution: float
    """Cell side [m]."""
    origin: tuple[float, float]
    """World position of the lower-left corner of cell (0, 0) [m]."""
    source: str = "<grid>"
    """Where the grid came from (the YAML path), for messages."""
    _cache: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        occ = np.asarray(self.occupied)
        if occ.ndim != 2 or occ.dtype != bool or min(occ.shape) < 1:
            raise MapError(f"{self.source}: occupied: expected a non-empty 2-D boolean array, "
                           f"got shape {occ.shape} of {occ.dtype}")
        if not (math.isfinite(self.resolution) and self.resolution > 0):
            raise MapError(f"{self.source}: resolution: expected a positive number [m/cell], "
                           f"got {self.resolution!r}")
        if not all(math.isfinite(v) for v in self.origin):
            raise MapError(f"{self.source}: origin: expected finite numbers, got {self.origin}")

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)`` of the grid [m]."""
        rows, cols = self.occupied.shape
        x0, y0 = self.origin
        return x0, x0 + cols * self.resolution, y0, y0 + rows * self.resolution

    def cell_of(self, xy: FloatArray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(row, col, inside)`` of the cells holding points (N, 2)."""
        x0, y0 = self.origin
        col = np.floor((xy[:, 0] - x0) / self.resolution).astype(int)
        row = np.floor((xy[:, 1] - y0) / self.resolution).astype(int)
        rows, cols = self.occupied.shape
        inside = (row >= 0) & (row < rows) & (col >= 0) & (col < cols)
        return row, col, inside

    def _boundary(self) -> tuple[FloatArray, cKDTree | None, FloatArray]:
        """Centres (B, 2) of the boundary cells, their k-d tree, and the distance [m]
        from each cell centre to the nearest occupied cell centre (rows, cols)."""
        if "boundary" not in self._cache:
            occ = self.occupied
            free = np.pad(~occ, 1, constant_values=True)
            near_free = ndimage.binary_dilation(free, structure=np.ones((3, 3), bool))[1:-1, 1:-1]
            r, c = np.nonzero(occ & near_free)
            centres = np.column_stack([self.origin[0] + (c + 0.5) * self.resolution,
                                       self.origin[1] + (r + 0.5) * self.resolution])
            tree = cKDTree(centres) if len(centres) else None
            if occ.any():
                edt = ndimage.distance_transform_edt(~occ) * self.resolution
            else:
                edt = np.full(occ.shape, np.inf)
            self._cache["boundary"] = (centres, tree, edt)
        out: tuple[FloatArray, cKDTree | None, FloatArray] = self._cache["boundary"]
        return out

    def _occupied_in_boxes(self, lo: FloatArray, hi: FloatArray) -> np.ndarray:
        """Number of occupied cells meeting each box ``[lo, hi]`` (N, 2) [m] (N,)."""
        if "integral" not in self._cache:
            self._cache["integral"] = np.pad(self.occupied.astype(np.int64).cumsum(0).cumsum(1),
                                             ((1, 0), (1, 0)))
        ii = self._cache["integral"]
        rows, cols = self.occupied.shape
        x0, y0 = self.origin
        c0 = np.clip(np.floor((lo[:, 0] - x0) / self.resolution).astype(int), 0, cols)
        c1 = np.clip(np.floor((hi[:, 0] - x0) / self.resolution).astype(int) + 1, 0, cols)
        r0 = np.clip(np.floor((lo[:, 1] - y0) / self.resolution).astype(int), 0, rows)
        r1 = np.clip(np.floor((hi[:, 1] - y0) / self.resolution).astype(int) + 1, 0, rows)
        out: np.ndarray = ii[r1, c1] - ii[r0, c1] - ii[r1, c0] + ii[r0, c0]
        return out

    def boundary_corners(self) -> FloatArray:
        """The corners (P, 2) [m] of the boundary cells (the samples a free-space
        triangulation of the grid needs)."""
        centres = self._boundary()[0]
        h = 0.5 * self.resolution
        pts = (centres[:, None, :] + 2 * h * _SQUARE[None]).reshape(-1, 2)
        return np.unique(np.round(pts, 9), axis=0)

    def signed_distance(self, polys: FloatArray, cap: float = CLEARANCE_CAP_M) -> FloatArray:
        """Signed distance (K,) [m] of convex CCW polygons (K, M, 2) to the occupied
        cells: exact when in [0, ``cap``) (``cap`` where it is at least that), negative
        when a polygon overlaps an occupied cell (the magnitude then is not the depth)."""
        centres, tree, edt = self._boundary()
        k = len(polys)
        out = np.full(k, float(cap))
        if tree is None or k == 0:
            return out
        # Polygons whose bounding box, grown by the cap, holds no occupied cell are at
        # least the cap away (an integral image counts the occupied cells of a box).
        lo = polys.min(axis=1) - cap
        hi = polys.max(axis=1) + cap
        todo = np.flatnonzero(self._occupied_in_boxes(lo, hi) > 0)
        h = 0.5 * math.sqrt(2.0) * self.resolution
        # Bounded memory: pose-cell pairs are evaluated in chunks.
        for part in np.array_split(todo, max(1, math.ceil(len(todo) / 4096))):
            if len(part) == 0:
                continue
            pp = polys[part]
            cen = pp.mean(axis=1)
            reach = np.linalg.norm(pp - cen[:, None], axis=-1).max(axis=1)
            row, col, inside = self.cell_of(cen)
            # Upper bound on the distance from the centroid to the nearest occupied
            # square: its cell centre's distance to an occupied centre plus the way there.
            bound = np.full(len(part), np.inf)
            bound[inside] = edt[row[inside], col[inside]] + h
            radius = reach + np.minimum(bound, cap) + h
            hits = tree.query_ball_point(cen, radius)
            lens = np.fromiter((len(x) for x in hits), int, len(part))
            sub = out[part]
            flat = np.concatenate([np.asarray(x, dtype=int) for x in hits if len(x)] or
                                  [np.zeros(0, dtype=int)])
            which = np.repeat(np.arange(len(part)), lens)
            for a in range(0, len(flat), 200_000):
                w = which[a:a + 200_000]
                d = _polygon_square_distance(pp[w], centres[flat[a:a + 200_000]],
                                             self.resolution)
                np.minimum.at(sub, w, d)
            centre_in = np.zeros(len(part), dtype=bool)
            centre_in[inside] = self.occupied[row[inside], col[inside]]
            sub[centre_in] = np.minimum(sub[centre_in], -0.5 * self.resolution)
            out[part] = sub
        return np.minimum(out, cap)


def _polygon_square_distance(p: FloatArray, c: FloatArray, side: float) -> FloatArray:
    """Signed distance (N,) between convex CCW polygons p (N, M, 2) and axis-aligned
    squares centred at c (N, 2) with ``side``: separating axes (both normal sets) when
    overlapping, vertex-edge distances both ways when apart (exact)."""
    q = c[:, None, :] + side * _SQUARE[None]  # (N, 4, 2)
    half = 0.5 * side
    # Along the square's normals: how far the polygon is beyond each face.
    rel = p - c[:, None, :]
    sep_q = np.maximum.reduce([rel[..., 0].min(axis=1) - half, -rel[..., 0].max(axis=1) - half,
                               rel[..., 1].min(axis=1) - half, -rel[..., 1].max(axis=1) - half])
    d = np.roll(p, -1, axis=1) - p
    n = np.stack([d[..., 1], -d[..., 0]], axis=-1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    bp = np.einsum("nmi,nmi->nm", n, p)
    sep_p = (np.einsum("nmi,nvi->nmv", n, q).min(axis=2) - bp).max(axis=1)
    sep = np.maximum(sep_q, sep_p)
    pa, pb = p, np.roll(p, -1, axis=1)
    qa, qb = q, np.roll(q, -1, axis=1)
    d1 = point_segment_distance(p[:, :, None, :], qa[:, None], qb[:, None]).min(axis=(1, 2))
    d2 = point_segment_distance(q[:, :, None, :], pa[:, None], pb[:, None]).min(axis=(1, 2))
    # Touching (separation zero up to rounding) is not overlap: the gap, ~0, then.
    return np.where(sep > -1e-12, np.minimum(d1, d2), sep)


def footprint_blocked(grid: OccupancyGrid, footprint_rot: FloatArray, xs: FloatArray,
                      ys: FloatArray, margin: float) -> np.ndarray | None:
    """Lattice nodes ``(ys, xs)`` where the (rotated) footprint comes closer than
    ``margin`` to an occupied cell (overlaps one when ``margin`` is 0), boolean (ny, nx),
    exact w.r.t. the cells; None when the nodes do not sit at one fixed offset in their
    cells (node spacing not a multiple of the cell size), where the caller must check
    nodes one by one.

    Every node then sees the same cell pattern around it: the cells near enough to block
    are one structuring element per heading, and the blocked nodes are the occupancy
    grid dilated by it (sampled at the nodes).
    """
    rg = grid.resolution
    x0, y0 = grid.origin
    fx, fy = (xs - x0) / rg - 0.5, (ys - y0) / rg - 0.5  # node in cell-centre units
    # Nearest cell centre; nodes exactly between two (cell corners, the usual case) go to
    # the upper one, whatever the rounding of fx (np.round would round halves to even).
    ix, iy = np.floor(fx + 0.5 + 1e-6), np.floor(fy + 0.5 + 1e-6)
    dx, dy = fx - ix, fy - iy
    if np.ptp(dx) > 1e-6 or np.ptp(dy) > 1e-6:
        return None
    step_x = np.diff(ix) if len(ix) > 1 else np.ones(1)
    step_y = np.diff(iy) if len(iy) > 1 else np.ones(1)
    if np.ptp(step_x) > 0 or np.ptp(step_y) > 0:
        return None
    delta = np.array([dx[0], dy[0]]) * rg  # node minus the nearest cell centre [m]
    reach = float(np.linalg.norm(footprint_rot, axis=1).max()) + margin + rg
    r = math.ceil(reach / rg)
    di, dj = np.meshgrid(np.arange(-r, r + 1), np.arange(-r, r + 1))
    # Square of cell offset (dj, di) relative to the node.
    centres = np.column_stack([di.ravel() * rg - delta[0], dj.ravel() * rg - delta[1]])
    polys = np.broadcast_to(footprint_rot, (len(centres), *footprint_rot.shape))
    d = _polygon_square_distance(np.ascontiguousarray(polys), centres, rg)
    element = (d < margin).reshape(di.shape)  # margin 0: overlap (touching is free)
    occ = np.pad(grid.occupied, r, constant_values=False)
    # out[n] = OR over offsets o in the element of occ[n + o]: a dilation by -element.
    blocked = ndimage.binary_dilation(occ, structure=element[::-1, ::-1])
    rows = (iy + r).astype(int)
    cols = (ix + r).astype(int)
    out = np.zeros((len(ys), len(xs)), dtype=bool)
    ok_r = (rows >= 0) & (rows < blocked.shape[0])
    ok_c = (cols >= 0) & (cols < blocked.shape[1])
    out[np.ix_(ok_r, ok_c)] = blocked[np.ix_(rows[ok_r], cols[ok_c])]
    return out


# --- map.yaml ------------------------------------------------------------------------


def _field(doc: dict[str, Any], key: str, where: str, default: Any = None) -> Any:
    if key not in doc:
        if default is None:
            raise MapError(f"{where}: {key}: missing required field")
        return default
    return doc[key]


def _num(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise MapError(f"{where}: expected a finite number, got {v!r}")
    return float(v)


def load_occupancy_grid(path: str | Path, *, unknown_occupied: bool = True) -> OccupancyGrid:
    """Read a ROS / Nav2 ``map.yaml`` and its image (PGM or PNG).

    Raises
    ------
    MapError
        Naming the file and the field: unreadable YAML or image, missing or bad fields,
        a non-zero origin yaw, ``mode: raw``.
    """
    import yaml
    from PIL import Image

    p = Path(path)
    where = str(p)
    try:
        doc = yaml.safe_load(p.read_text())
    except (OSError, yaml.YAMLError) as e:
        raise MapError(f"{where}: cannot read the map YAML ({e})") from None
    if not isinstance(doc, dict):
        raise MapError(f"{where}: expected a YAML mapping with image, resolution, origin, ...")
    image = _field(doc, "image", where)
    if not isinstance(image, str):
        raise MapError(f"{where}: image: expected a file name, got {image!r}")
    res = _num(_field(doc, "resolution", where), f"{where}: resolution")
    origin = _field(doc, "origin", where)
    if not (isinstance(origin, list) and len(origin) == 3):
        raise MapError(f"{where}: origin: expected [x, y, yaw], got {origin!r}")
    ox, oy, yaw = (_num(v, f"{where}: origin") for v in origin)
    if yaw != 0.0:
        raise MapError(f"{where}: origin: yaw {yaw!r} is not supported; expected 0 "
                       "(an axis-aligned grid)")
    negate = _field(doc, "negate", where, 0)
    if negate not in (0, 1, False, True):
        raise MapError(f"{where}: negate: expected 0 or 1, got {negate!r}")
    occ_t = _num(_field(doc, "occupied_thresh", where, 0.65), f"{where}: occupied_thresh")
    free_t = _num(_field(doc, "free_thresh", where, 0.25), f"{where}: free_thresh")
    if not 0.0 <= free_t <= occ_t <= 1.0:
        raise MapError(f"{where}: expected 0 <= free_thresh <= occupied_thresh <= 1, got "
                       f"free_thresh {free_t}, occupied_thresh {occ_t}")
    mode = _field(doc, "mode", where, "trinary")
    if mode not in ("trinary", "scale"):
        raise MapError(f"{where}: mode: {mode!r} is not supported; expected 'trinary' or "
                       "'scale'")
    img_path = p.parent / image
    try:
        with Image.open(img_path) as im:
            a = np.asarray(im.convert("RGBA" if im.mode in ("RGBA", "LA", "P") else "RGB"),
                           dtype=float)
    except OSError as e:
        raise MapError(f"{where}: image: cannot read {img_path} ({e})") from None
    v = a[..., :3].mean(axis=-1)  # the map server averages the colour channels
    occ_p = v / 255.0 if negate else (255.0 - v) / 255.0
    occupied = occ_p > occ_t
    unknown = ~occupied & ~(occ_p < free_t)
    if a.shape[-1] == 4:
        unknown |= a[..., 3] == 0  # fully transparent pixels say nothing: unknown
    if unknown_occupied:
        occupied |= unknown
    return OccupancyGrid(np.ascontiguousarray(occupied[::-1]), res, (ox, oy), source=where)


def split_grid_field(data: Mapping[str, object], source: str
                     ) -> tuple[dict[str, object], OccupancyGrid]:
    """A map document's ``grid`` field (``"map.yaml"``, relative to the document, or a
    table ``{file = "map.yaml", unknown = "occupied" | "free"}``) read; returns the rest of
    the document (bounds from the grid's extent when it gives none) and the grid."""
    rest = dict(data)
    spec = rest.pop("grid")
    where = f"{source}: grid"
    unknown = "occupied"
    if isinstance(spec, dict):
        extra = sorted(set(spec) - {"file", "unknown"})
        if extra:
            raise MapError(f"{where}.{extra[0]}: unknown field; expected file, unknown")
        unknown = spec.get("unknown", "occupied")
        spec = spec.get("file")
    if not isinstance(spec, str):
        raise MapError(f"{where}: expected a map.yaml file name or a table with 'file', "
                       f"got {spec!r}")
    if unknown not in ("occupied", "free"):
        raise MapError(f"{where}.unknown: expected 'occupied' or 'free', got {unknown!r}")
    path = Path(spec) if Path(spec).is_absolute() else Path(source).parent / spec
    grid = load_occupancy_grid(path, unknown_occupied=unknown == "occupied")
    if "bounds" not in rest:
        xmin, xmax, ymin, ymax = grid.extent
        rest["bounds"] = {"xmin": xmin, "xmax": xmax, "ymin": ymin, "ymax": ymax}
    return rest, grid


def parse_footprint(text: str, where: str = "footprint") -> FloatArray:
    """A Nav2 footprint string ``"[[x, y], [x, y], ...]"`` [m] in {B} as (M, 2)
    (ValueError naming ``where`` when it is not a list of at least 3 finite pairs)."""
    import yaml

    try:
        pts = yaml.safe_load(text)
        a = np.asarray(pts, dtype=float)
    except (yaml.YAMLError, TypeError, ValueError):
        a = np.zeros((0,))
    if a.ndim != 2 or a.shape[1] != 2 or len(a) < 3 or not np.all(np.isfinite(a)):
        raise ConfigError(f"{where}: expected a Nav2 footprint '[[x, y], [x, y], ...]' with at "
                          f"least 3 points [m], got {text!r}")
    return a
