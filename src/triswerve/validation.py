"""Validators shared by every loader (robot, map, run config, CSV tables).

Each takes the error path (``where``, e.g. ``"limits.max_yaw_rate"`` or
``"obstacles[2].vertices"``) and the error class to raise, so that each file kind keeps
its own exception (:class:`~triswerve.errors.ConfigError`, :class:`MapError`, ...) and
every message names the field, the value and what was expected.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import TypeGuard

import numpy as np

from triswerve.errors import ConfigError, TriswerveError
from triswerve.types import FloatArray


def is_real(value: object) -> TypeGuard[int | float]:
    """Whether ``value`` is an int or float (not a bool, a string or anything else)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def number(value: object, where: str, *, error: type[TriswerveError] = ConfigError,
           minimum: float = -math.inf, strict: bool = False, maximum: float | None = None,
           allow_inf: bool = False) -> float:
    """A validated float: a real number, finite (or +inf when ``allow_inf``), ``>=
    minimum`` (``>`` when ``strict``) and ``< maximum`` when given."""
    if not is_real(value):
        raise error(f"{where}: expected a number, got {value!r}")
    v = float(value)
    if math.isnan(v) or (math.isinf(v) and not (allow_inf and v > 0)):
        raise error(f"{where}: expected a finite number, got {value!r}")
    if v < minimum or (strict and v == minimum):
        rel = ">" if strict else ">="
        raise error(f"{where}: expected a number {rel} {minimum:g}, got {value!r}")
    if maximum is not None and v >= maximum:
        raise error(f"{where}: expected a number < {maximum:g}, got {value!r}")
    return v


def integer(value: object, where: str, *, error: type[TriswerveError] = ConfigError,
            minimum: int = 1) -> int:
    """A validated int (not a bool or a float) ``>= minimum``."""
    if not isinstance(value, int) or isinstance(value, bool):
        raise error(f"{where}: expected an integer, got {value!r}")
    if value < minimum:
        raise error(f"{where}: expected an integer >= {minimum}, got {value!r}")
    return int(value)


def known_keys(table: object, known: Iterable[str], where: str, *,
               error: type[TriswerveError] = ConfigError) -> dict[str, object]:
    """``table`` if it is a dict whose keys are all in ``known``; else ``error`` naming
    the first unknown key (``where.key``) and the known ones."""
    if not isinstance(table, dict):
        raise error(f"{where}: expected a table, got {table!r}")
    names = sorted(known)
    for key in table:
        if key not in names:
            raise error(f"{where + '.' if where else ''}{key}: unknown field; "
                        f"expected one of {names}")
    return table


def text(value: object, where: str, *, error: type[TriswerveError] = ConfigError) -> str:
    """A non-empty string (a TOML ``name = nan`` is a float, not a name)."""
    if not isinstance(value, str) or not value.strip() or not value.isprintable():
        raise error(f"{where}: expected a non-empty string, got {value!r}")
    return value


def number_array(value: object, where: str, shape: tuple[int | None, ...], *,
                 error: type[TriswerveError] = ConfigError) -> FloatArray:
    """Nested lists of real, finite numbers (no strings, no bools) of ``shape`` (None:
    any length) as a float array."""
    def walk(v: object, depth: int) -> object:
        if depth == len(shape):
            if not is_real(v):
                raise error(f"{where}: expected numbers, got {v!r} in {value!r}")
            return float(v)
        if not isinstance(v, (list, tuple)):
            raise error(f"{where}: expected numbers of shape {shape}, got {value!r}")
        return [walk(x, depth + 1) for x in v]

    a = np.asarray(walk(value, 0), dtype=float)
    ok = a.ndim == len(shape) and all(s is None or s == d
                                      for s, d in zip(shape, a.shape, strict=False))
    if not ok:
        raise error(f"{where}: expected shape {shape}, got {list(a.shape)} ({value!r})")
    if not np.all(np.isfinite(a)):
        raise error(f"{where}: expected finite numbers, got {value!r}")
    return a


def convex_polygon_ccw(poly: FloatArray, where: str, *,
                       error: type[TriswerveError] = ConfigError) -> FloatArray:
    """Validate a convex simple polygon (V, 2) and return it counter-clockwise.

    Raises ``error`` for fewer than 3 vertices, zero area, repeated vertices, non-convex
    or self-intersecting (winding more than once, a pentagram) polygons.  Shared by robot
    footprints and map obstacles.
    """
    if poly.shape[0] < 3:
        raise error(f"{where}: expected at least 3 vertices, got {poly.shape[0]}")
    d = np.roll(poly, -1, axis=0) - poly
    lengths = np.linalg.norm(d, axis=1)
    scale = max(float(np.ptp(poly, axis=0).max()), 1e-12)
    if np.any(lengths < 1e-9 * scale):
        i = int(np.argmin(lengths))
        raise error(f"{where}: vertices {i} and {(i + 1) % len(poly)} coincide")
    area2 = float(np.sum(poly[:, 0] * np.roll(poly[:, 1], -1)
                         - np.roll(poly[:, 0], -1) * poly[:, 1]))
    if abs(area2) < 1e-9 * scale * scale:
        raise error(f"{where}: degenerate polygon (zero area)")
    if area2 < 0:
        poly = poly[::-1].copy()
        d = np.roll(poly, -1, axis=0) - poly
    dn = np.roll(d, -1, axis=0)
    cross = d[:, 0] * dn[:, 1] - d[:, 1] * dn[:, 0]
    if np.any(cross < -1e-12 * scale * scale):
        i = int(np.argmin(cross))
        raise error(
            f"{where}: polygon is not convex (turns the other way at vertex "
            f"{(i + 1) % len(poly)}); expected a convex polygon"
        )
    # All turns one way but winding more than once (a pentagram) is self-intersecting.
    turning = np.sum(np.arctan2(cross, np.einsum("ij,ij->i", d, dn)))
    if turning > 2.0 * math.pi + 1e-6:
        raise error(f"{where}: polygon is self-intersecting "
                    f"(winds {turning / (2 * math.pi):.0f} times)")
    return poly


def distance_outside(points: FloatArray, poly: FloatArray) -> FloatArray:
    """How far each point (K, 2) lies beyond the farthest edge line of the convex CCW
    polygon (V, 2) [m]: 0 inside; outside, at most the true distance (equal to it where
    an edge, not a vertex, is nearest)."""
    d = np.roll(poly, -1, axis=0) - poly
    normals = np.stack([d[:, 1], -d[:, 0]], axis=1) / np.linalg.norm(d, axis=1)[:, None]
    signed = np.einsum("kvj,vj->kv", points[:, None, :] - poly[None, :, :], normals)
    return np.asarray(np.maximum(np.max(signed, axis=1), 0.0), dtype=float)
