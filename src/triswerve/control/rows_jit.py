"""The body model's limit rows compiled with numba (optional: ``triswerve[fast]``).

:meth:`~triswerve.control.constraints.BodyLimitRows.build` is a dozen numpy calls on
arrays of a few hundred numbers; at 1-2 µs per call they were 45 µs of a 150 µs control
step on a loaded 2-core machine, most of it call overhead.  The same rows written as
loops and compiled take a few microseconds.  :func:`body_rows_kernel` returns the
compiled function, or None where numba is not installed or ``TRISWERVE_JIT=0`` is set
(the numpy path is then used; a test checks the two equal to round-off).
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable

from triswerve.types import FloatArray

JIT_ENV = "TRISWERVE_JIT"
"""Set to ``0`` to use the numpy path even where numba is installed."""


@functools.lru_cache(maxsize=1)
def body_rows_kernel() -> Callable[..., tuple[FloatArray, FloatArray]] | None:
    """The compiled row kernel (see the module doc), compiled or loaded from numba's
    cache on first use; None without numba or with ``TRISWERVE_JIT=0``."""
    if os.environ.get(JIT_ENV, "1").strip() == "0":
        return None
    try:
        import numba
    except ImportError:
        return None
    from triswerve.control import rows_kernel

    return numba.njit(cache=True, fastmath=False)(rows_kernel.body_rows)
