"""Heading profiles: which way the (holonomic) robot faces along its path."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from triswerve.errors import TrajectoryError
from triswerve.reference.path import PathGeometry
from triswerve.types import FloatArray

HeadingMode = Literal["tangent", "fixed", "given"]


@dataclass(frozen=True)
class HeadingProfile:
    """How the body heading theta(s) follows the path.

    * ``tangent``: theta = path tangent angle + ``value`` (0: the apex / body x points
      along the direction of travel, the paper's convention);
    * ``fixed``: theta = ``value`` everywhere (pure translation);
    * ``given``: theta interpolated from per-point headings (e.g. a planner's poses),
      stored in the :class:`~triswerve.reference.path.PathGeometry`.

    Headings are continuous (unwrapped) along the path.
    """

    mode: HeadingMode = "tangent"
    """Which rule applies."""
    value: float = 0.0
    """Offset from the tangent (``tangent``) or the heading itself (``fixed``) [rad]."""

    @classmethod
    def tangent(cls, offset: float = 0.0) -> HeadingProfile:
        """Face along the path, rotated by ``offset`` [rad]."""
        return cls("tangent", float(offset))

    @classmethod
    def fixed(cls, theta: float) -> HeadingProfile:
        """Keep the heading ``theta`` [rad] in {W}."""
        return cls("fixed", float(theta))

    @classmethod
    def given(cls) -> HeadingProfile:
        """Follow the per-point headings fitted into the path."""
        return cls("given", 0.0)

    def at(self, geometry: PathGeometry, s: ArrayLike) -> FloatArray:
        """Heading at arc lengths ``s`` [rad], continuous, same shape as ``s``."""
        s = np.asarray(s, dtype=float)
        if self.mode == "tangent":
            return geometry.tangent_angle(s) + self.value
        if self.mode == "fixed":
            return np.full(s.shape, self.value)
        if geometry.given_heading is None:
            raise TrajectoryError("heading 'given': the path has no headings")
        return geometry.heading(s)


def resolve_heading(
    heading: HeadingProfile | str | float | ArrayLike, n_points: int
) -> tuple[HeadingProfile, FloatArray | None]:
    """Turn the user's ``heading`` argument into a profile (and per-point headings).

    ``"tangent"`` or a :class:`HeadingProfile`; a number is a fixed heading [rad]; an
    array of ``n_points`` numbers gives a heading per path point [rad].
    """
    if isinstance(heading, HeadingProfile):
        return heading, None
    if isinstance(heading, str):
        if heading == "tangent":
            return HeadingProfile.tangent(), None
        raise TrajectoryError(
            f"heading: expected 'tangent', a number [rad] or one heading per point, "
            f"got '{heading}'"
        )
    a = np.asarray(heading, dtype=float)
    if a.ndim == 0:
        if not np.isfinite(a):
            raise TrajectoryError(f"heading: expected a finite number [rad], got {float(a)}")
        return HeadingProfile.fixed(float(a)), None
    a = a.reshape(-1)
    if a.shape[0] != n_points:
        raise TrajectoryError(
            f"heading: expected one heading per point ({n_points}), got {a.shape[0]}"
        )
    return HeadingProfile.given(), a
