"""The node's warm-up (ros/roads.warm_up): ticks of a spare tyre on each accepted road leave the
running tyre's answers exactly as they would be without them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tire_enveloping.model import Model, fixed_axle_height, load_params, trapezoidal_cleat
from tire_enveloping.model.road import RoadProfile
from tire_enveloping.ros.roads import Road, point_on, warm_up

ROOT = Path(__file__).resolve().parents[1]


def road_of(profile: RoadProfile) -> Road:
    return Road(profile, "profile", "test profile", profile.x_min, profile.x_max)


@pytest.mark.parametrize("n_width", [1, 10])
def test_a_warm_up_after_a_road_change_mid_run_leaves_the_running_tyre_as_it_was(n_width):
    """A tyre with a load-dependent cam (law 2 writes the first tick's static load to the model)
    runs over the cleat, the road changes to a higher cleat, the node warms up on it: every
    tick after that equals a tyre that got the same road change without the warm-up (the spare
    once re-took the load at its rig-orientation tick and the running tyre kept a cam built at
    the spare's load)."""
    p = load_params(ROOT / "config" / "tire_a.yaml").with_values(
        **{"geometry.cam_load_a": 0.5, "cam.n_width": n_width, "tire.width": 0.2}
    )
    first, second = trapezoidal_cleat(), trapezoidal_cleat(height=0.015)
    warmed, plain = Model(p, first).stepper(), Model(p, first).stepper()
    warm_up(warmed, road_of(first))
    z = fixed_axle_height(3000.0, p)
    xs = np.linspace(-0.25, 0.25, 120)
    for k, x in enumerate(xs[:60]):
        args = (float(x), 0.0, z, 0.0, 0.0, k * 1e-3)
        assert warmed.step_pose(*args) == plain.step_pose(*args)
    warmed.set_road(second)
    plain.set_road(second)
    warm_up(warmed, road_of(second))
    for k, x in enumerate(xs[60:], start=60):
        args = (float(x), 0.0, z, 0.0, 0.0, k * 1e-3)
        assert warmed.step_pose(*args) == plain.step_pose(*args), k
    assert warmed.model.load == plain.model.load


def test_the_warm_up_point_lies_on_the_road_it_warms():
    prof = trapezoidal_cleat()
    x, y, z = point_on(road_of(prof))
    assert prof.x_min < x < prof.x_max and y == 0.0 and z == pytest.approx(float(prof.height(x)))
