"""Hypothesis strategies for random smooth paths and heading modes (shared by tests)."""

import numpy as np
from hypothesis import strategies as st

from triswerve.reference import HeadingProfile


@st.composite
def smooth_paths(draw, max_points=6):
    """(xy (M, 2), heading argument): waypoints joined smoothly by the path spline."""
    n = draw(st.integers(2, max_points))
    lengths = np.array(draw(st.lists(st.floats(0.3, 2.0), min_size=n - 1, max_size=n - 1)))
    turns = np.array(draw(st.lists(st.floats(-1.5, 1.5), min_size=n - 1, max_size=n - 1)))
    ang = np.cumsum(turns) + draw(st.floats(-np.pi, np.pi))
    steps = np.column_stack([lengths * np.cos(ang), lengths * np.sin(ang)])
    xy = np.vstack([[draw(st.floats(-5, 5)), draw(st.floats(-5, 5))],
                    np.zeros((n - 1, 2))])
    xy[1:] = xy[0] + np.cumsum(steps, axis=0)
    mode = draw(st.sampled_from(["tangent", "offset", "fixed", "given"]))
    if mode == "tangent":
        heading = "tangent"
    elif mode == "offset":
        heading = HeadingProfile.tangent(draw(st.floats(-np.pi, np.pi)))
    elif mode == "fixed":
        heading = draw(st.floats(-4.0, 4.0))
    else:
        incs = np.array(draw(st.lists(st.floats(-2.0, 2.0), min_size=n, max_size=n)))
        heading = np.cumsum(incs)
    return xy, heading
