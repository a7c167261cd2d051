"""``geometry.wrap_angle`` wraps to (-pi, pi]: +pi stays, -pi becomes +pi."""

from __future__ import annotations

import numpy as np

from triswerve.geometry import wrap_angle


def test_wrap_angle_range_and_the_pi_convention() -> None:
    assert float(wrap_angle(np.pi)) == np.pi
    assert float(wrap_angle(-np.pi)) == np.pi
    assert float(wrap_angle(3 * np.pi)) == np.pi
    a = np.linspace(-20.0, 20.0, 10001)
    w = wrap_angle(a)
    assert np.all((w > -np.pi) & (w <= np.pi))
    # Same angle: differs by a whole number of turns.
    turns = (a - w) / (2 * np.pi)
    assert np.all(np.abs(turns - np.round(turns)) < 1e-9)


def test_the_scalar_wrap_equals_the_vectorised_one() -> None:
    # geometry.wrap_angle_scalar (per-period module and actuator code) against
    # wrap_angle, on random angles and on the edges of the convention.
    import math

    from hypothesis import given, settings
    from hypothesis import strategies as st

    from triswerve.geometry import wrap_angle_scalar

    for a in (math.pi, -math.pi, 3 * math.pi, -3 * math.pi, 0.0, -0.0, 2 * math.pi,
              math.nextafter(math.pi, 4.0), math.nextafter(-math.pi, -4.0)):
        assert wrap_angle_scalar(a) == float(wrap_angle(a))

    @settings(max_examples=500, deadline=None)
    @given(st.floats(min_value=-1e4, max_value=1e4, allow_nan=False))
    def same(a: float) -> None:
        assert wrap_angle_scalar(a) == float(wrap_angle(a))

    same()
