"""The curvature law rounds to the nearest horizon (halves up), checked against the
unrounded law rather than against the same rounding."""

from __future__ import annotations

import numpy as np

from triswerve.control.horizon import HorizonLaw


def test_horizon_is_the_nearest_integer_of_the_continuous_law() -> None:
    law = HorizonLaw(b0=0.9, b1=1.3, np_min=5, np_max=15, kappa_max=4.0)
    kappa = np.linspace(0.0, 4.0, 2001)
    cont = law.continuous(kappa)
    hz = law.horizon(kappa)
    inside = (cont >= law.np_min) & (cont <= law.np_max)
    assert inside.sum() > 1000
    assert np.all(np.abs(hz[inside] - cont[inside]) <= 0.5 + 1e-12)
    # Both directions occur: values above a half round up, below round down.
    frac = cont[inside] - np.floor(cont[inside])
    assert np.all(hz[inside][frac > 0.5 + 1e-9] == np.ceil(cont[inside][frac > 0.5 + 1e-9]))
    assert np.all(hz[inside][frac < 0.5 - 1e-9] == np.floor(cont[inside][frac < 0.5 - 1e-9]))
    assert (frac > 0.5 + 1e-9).any() and (frac < 0.5 - 1e-9).any()
