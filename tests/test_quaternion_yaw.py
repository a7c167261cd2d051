"""The scalar unit-quaternion yaw that the MuJoCo plant reads its pose with equals the
vectorised :func:`~triswerve.geometry.yaw_from_quaternion`."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from triswerve.geometry import (
    quaternion_from_yaw,
    wrap_angle,
    yaw_from_quaternion,
    yaw_from_unit_quaternion_scalar,
)

component = st.floats(-1.0, 1.0, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(a=component, b=component, c=component, d=component)
def test_scalar_yaw_equals_the_vectorised_yaw_on_unit_quaternions(a, b, c, d) -> None:
    norm = math.sqrt(a * a + b * b + c * c + d * d)
    assume(norm > 1e-3)
    qx, qy, qz, qw = a / norm, b / norm, c / norm, d / norm
    # Near pitch = +-90 degrees yaw is undefined (both atan2 arguments vanish).
    assume(math.hypot(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz)) > 1e-6)
    vec = float(yaw_from_quaternion(qx, qy, qz, qw))
    sca = yaw_from_unit_quaternion_scalar(qx, qy, qz, qw)
    assert abs(float(wrap_angle(sca - vec))) < 1e-9


def test_scalar_yaw_of_a_tilted_yaw_rotation() -> None:
    for theta in np.linspace(-3.1, 3.1, 13):
        qx, qy, qz, qw = quaternion_from_yaw(theta)
        assert yaw_from_unit_quaternion_scalar(qx, qy, qz, qw) == \
            pytest.approx(theta, abs=1e-14)
        # A small roll about the body x axis after the yaw leaves the yaw unchanged.
        r = 0.05
        cr, sr = math.cos(r / 2), math.sin(r / 2)
        # q = q_yaw * q_roll (Hamilton product, x y z w order)
        tx, ty, tz, tw = qw * sr + qx * cr, qy * cr + qz * sr, qz * cr - qy * sr, qw * cr - qx * sr
        assert yaw_from_unit_quaternion_scalar(tx, ty, tz, tw) == \
            pytest.approx(theta, abs=1e-12)
