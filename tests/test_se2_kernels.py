"""The scalar SE(2) step the plants integrate with equals the vectorised one."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from triswerve.geometry import se2_exp_step, se2_exp_step_scalar

finite = st.floats(-50.0, 50.0, allow_nan=False, allow_infinity=False)
rates = st.one_of(st.floats(-20.0, 20.0, allow_nan=False),
                  st.floats(-1e-5, 1e-5, allow_nan=False))  # near the Taylor branch


@settings(max_examples=300, deadline=None)
@given(x=finite, y=finite, th=finite, vx=finite, vy=finite, om=rates,
       dt=st.sampled_from([1e-3, 2e-3, 1e-2, 0.05]))
def test_scalar_step_equals_the_vectorised_step(x, y, th, vx, vy, om, dt) -> None:
    vec = se2_exp_step(np.array([x, y, th]), np.array([vx, vy, om]), dt)
    sca = np.array(se2_exp_step_scalar(x, y, th, vx, vy, om, dt))
    # Same formulas; sin/cos of numpy and of math may differ by an ulp.
    np.testing.assert_allclose(sca, vec, rtol=1e-13, atol=1e-13)
