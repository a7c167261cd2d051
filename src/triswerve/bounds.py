"""Documented bounds on how much work one input may ask for.

Every loader and command computes the size of what it is about to build (samples,
grid nodes, lattice cells, boundary points, frames) and calls :func:`check_size` before
allocating it, so that nothing an input file says can make a command allocate more than
a few GB or run for minutes on a mistake (times in nanoseconds, a path in micrometres,
a limit of 1e-9).  The bounds are generous for real robots: 2 million samples is 5.5 h
at 10 ms, 2 million grid nodes is 10 km of path at 5 mm.
"""

from __future__ import annotations

import math

from triswerve.errors import TriswerveError

MAX_SAMPLES = 2_000_000
"""Samples of one trajectory or run (time steps of ``dt``)."""
MAX_GRID_NODES = 2_000_000
"""Nodes of a speed profile's arc-length grid (10 km at the default 5 mm)."""
MAX_TABLE_ROWS = 2_000_000
"""Data rows of one CSV file (trajectory, path, pose log, table)."""
MAX_LATTICE_CELLS = 50_000_000
"""Cells of the planner's SE(2) lattice (x cells * y cells * heading bins): 50 MB of
occupancy flags, about a 60 m x 60 m map at 5 cm and 36 bins (more memory for costs)."""
MAX_BOUNDARY_POINTS = 1_000_000
"""Boundary samples of the free-space triangulation (walls and obstacle outlines)."""
MAX_SUBSTEPS = 10_000
"""Internal steps of a simulated plant per control period (10 s at a 1 ms substep)."""
MAX_COORDINATE = 1e7
"""Largest coordinate of a path point or pose [m] (UTM northings are below 1e7 m;
beyond it a micrometre is below the resolution of a double)."""
MAX_MAP_EXTENT = 10_000.0
"""Largest coordinate of a map's walls (and so of everything inside) [m]: 10 km."""


def check_size(count: float, limit: int, what: str, error: type[TriswerveError],
               hint: str = "") -> int:
    """``count`` as an int, or ``error`` naming ``what`` and ``limit`` when it exceeds it.

    ``count`` may be a float computed from the input (a duration over ``dt``); NaN or
    infinity counts as too many.
    """
    if not math.isfinite(count) or count > limit:
        shown = f"{count:.3g}" if math.isfinite(count) else str(count)
        raise error(f"{what}: {shown} is more than the limit of {limit:,}"
                    + (f"; {hint}" if hint else ""))
    return int(count)
