"""The control step's loop kernels compiled with numba (optional: ``triswerve[fast]``).

Parts of the control step are a dozen numpy calls on arrays of a few dozen numbers; at
1-2 µs per call they were most of a 150 µs body step and a sixth of the module step on a
loaded 2-core machine, nearly all of it numpy's per-call cost.  :mod:`.kernels` writes
them as loops; :func:`kernel` returns one compiled (loaded from numba's on-disk cache
after the first run), or None where numba is not installed or ``TRISWERVE_JIT=0`` is set:
the numpy code then runs (tests check the two equal to round-off, running the loops as
plain Python where numba is missing).
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable
from typing import cast

from triswerve.types import FloatArray

JIT_ENV = "TRISWERVE_JIT"
"""Set to ``0`` to use the numpy paths even where numba is installed."""

KERNELS = ("body_rows", "module_controls", "body_increment_shift", "body_bounds")
"""The functions of :mod:`.kernels` that :func:`kernel` compiles."""


def enabled() -> bool:
    """Whether compiled kernels are used: numba importable and ``TRISWERVE_JIT`` not 0."""
    return _numba() is not None


@functools.lru_cache(maxsize=1)
def _numba() -> object | None:
    if os.environ.get(JIT_ENV, "1").strip() == "0":
        return None
    try:
        import numba
    except ImportError:
        return None
    return numba


@functools.cache
def kernel(name: str) -> Callable[..., object] | None:
    """The compiled kernel ``name`` of :data:`KERNELS`, or None (see the module doc)."""
    if name not in KERNELS:
        raise ValueError(f"kernel: expected one of {list(KERNELS)}, got {name!r}")
    numba = _numba()
    if numba is None:
        return None
    from triswerve.control import kernels

    return cast(Callable[..., object], numba.njit(cache=True)(  # type: ignore[attr-defined]
        getattr(kernels, name)))


def body_rows() -> Callable[..., tuple[FloatArray, FloatArray]] | None:
    """:func:`triswerve.control.kernels.body_rows` compiled, or None."""
    return cast("Callable[..., tuple[FloatArray, FloatArray]] | None", kernel("body_rows"))


def module_controls() -> Callable[..., FloatArray] | None:
    """:func:`triswerve.control.kernels.module_controls` compiled, or None."""
    return cast("Callable[..., FloatArray] | None", kernel("module_controls"))


def clear() -> None:
    """Forget the compiled kernels and the environment check (for tests)."""
    _numba.cache_clear()
    kernel.cache_clear()


def body_increment_shift() -> Callable[..., FloatArray] | None:
    """:func:`triswerve.control.kernels.body_increment_shift` compiled, or None."""
    return cast("Callable[..., FloatArray] | None", kernel("body_increment_shift"))


def body_bounds() -> Callable[..., tuple[FloatArray, FloatArray]] | None:
    """:func:`triswerve.control.kernels.body_bounds` compiled, or None."""
    return cast("Callable[..., tuple[FloatArray, FloatArray]] | None", kernel("body_bounds"))
