"""The module model's unwrap kernel is numpy's ``unwrap(period=pi)``, exactly."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from triswerve.control.models import unwrap_pi

angles = st.floats(-20.0, 20.0, allow_nan=False, allow_infinity=False)


@settings(max_examples=200, deadline=None)
@given(seq=arrays(np.float64, st.tuples(st.integers(2, 12), st.integers(1, 4)), elements=angles),
       half_turn=st.booleans())
def test_unwrap_pi_equals_numpy(seq: np.ndarray, half_turn: bool) -> None:
    if half_turn:  # the ambiguous step of exactly +pi/2
        seq[1] = seq[0] + np.pi / 2
    assert np.array_equal(unwrap_pi(seq), np.unwrap(seq, period=np.pi, axis=0)[1:])
