"""Road profiles: validation messages and the obstacle generators."""

from __future__ import annotations

import numpy as np
import pytest

from tire_enveloping.model import ProfileError, RoadProfile, rectangular_cleat, step, trapezoidal_cleat


@pytest.mark.parametrize(
    "x,z,msg",
    [
        ([0.0, 1.0, 0.5], [0, 0, 0], r"strictly increasing, but x\[2\]=0.5 <= x\[1\]=1.0"),
        ([0.0, 1.0, 1.0], [0, 0, 0], "strictly increasing"),
        ([0.0, 1.0], [0.0], "x has 2 points but z has 1"),
        ([0.0], [0.0], "at least 2 points, got 1"),
        ([], [], "at least 2 points, got 0"),
        ([0.0, np.nan, 2.0], [0, 0, 0], "non-finite value at index 1"),
        ([0.0, 1.0], [0.0, np.inf], "non-finite value at index 1"),
    ],
)
def test_bad_profile_is_rejected_with_a_reason(x, z, msg):
    with pytest.raises(ProfileError, match=msg):
        RoadProfile(np.array(x, dtype=float), np.array(z, dtype=float))


def test_trapezoidal_cleat_has_the_figure_2_5_geometry():
    c = trapezoidal_cleat()
    assert c.z.max() == 0.010
    top = c.x[c.z == 0.010]
    assert top[-1] - top[0] == pytest.approx(0.030)
    base = c.x[1:-1][[0, -1]]
    assert base[1] - base[0] == pytest.approx(0.050)


def test_rectangular_cleat_and_step_are_valid_profiles():
    r = rectangular_cleat(0.015, 0.020)
    assert r.height(0.0) == 0.015 and r.height(0.011) == 0.0
    s = step(0.01)
    assert s.height(-0.1) == 0.0 and s.height(0.1) == 0.01


def test_height_beyond_the_ends_is_flat_at_the_end_heights():
    p = RoadProfile(np.array([0.0, 1.0]), np.array([0.1, 0.2]))
    assert p.height(-5.0) == 0.1 and p.height(7.0) == 0.2


def test_profile_arrays_are_read_only():
    p = trapezoidal_cleat()
    with pytest.raises(ValueError):
        p.z[0] = 1.0


def test_cleat_that_does_not_fit_its_base_is_rejected():
    with pytest.raises(ProfileError, match="base"):
        trapezoidal_cleat(height=0.03, base_length=0.05, bevel_deg=45.0)
