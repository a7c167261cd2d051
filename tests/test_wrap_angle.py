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
