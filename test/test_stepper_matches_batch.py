"""The node's one-tick path (Stepper) and the batch path (Model.simulate) give the same numbers."""

from __future__ import annotations

import numpy as np
import pytest

from tire_enveloping.model import Model, fixed_axle_height, trapezoidal_cleat

from helpers import crossing, thesis_params

CONFIGS = {
    "thesis_verbatim": {"softening.deadband": 0.0},
    "thesis_deadband": {},
    "nested": {"softening.form": "nested"},
    "recovery": {"softening.recovery_time": 1.5},
    "lowpass": {"enveloping.loop": "lowpass", "enveloping.lowpass_cutoff": 500.0},
    "penetration": {"enveloping.deflection": "penetration"},
    "no_softening": {"softening.enabled": False},
}


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_stepper_equals_batch_sample_for_sample(name):
    p = thesis_params("a", 5000, **CONFIGS[name])
    x = crossing(dx=2e-4)
    rng = np.random.default_rng(1)
    z = fixed_axle_height(5000, p) + rng.normal(0, 2e-6, x.size)  # a rig's axle noise
    t = x / 0.02
    m = Model(p, trapezoidal_cleat())
    batch = m.simulate(x, z, t)
    st = m.stepper()
    ticks = [st.step(float(a), float(b), float(c)) for a, b, c in zip(x, z, t)]
    fz = np.array([k.fz for k in ticks])
    assert np.max(np.abs(fz - batch.fz)) < 1e-9
    assert np.array_equal(np.array([k.cycle_count for k in ticks]), batch.cycle_count)
    for field in ("height", "slope", "curvature", "deflection", "contact_half_length", "tandem_base"):
        got = np.array([getattr(k.plane, field) for k in ticks])
        assert np.max(np.abs(got - getattr(batch.plane, field))) < 1e-12, field
    assert np.max(np.abs(np.array([k.stiffness for k in ticks]) - batch.stiffness)) < 1e-6


def test_stepper_reset_restores_the_virgin_tyre():
    p = thesis_params("a", 5000)
    x = crossing(dx=5e-4)
    z = fixed_axle_height(5000, p)
    st = Model(p, trapezoidal_cleat()).stepper()
    first = [st.step(float(v), z, i * 0.01).fz for i, v in enumerate(x)]
    second = [st.step(float(v), z, 100 + i * 0.01).fz for i, v in enumerate(x)]
    st.reset()
    third = [st.step(float(v), z, 200 + i * 0.01).fz for i, v in enumerate(x)]
    assert first == third
    assert max(abs(a - b) for a, b in zip(first, second)) > 10.0  # memory without reset


def test_new_road_keeps_the_softening_memory():
    p = thesis_params("a", 5000)
    z = fixed_axle_height(5000, p)
    st = Model(p, trapezoidal_cleat()).stepper()
    for i, v in enumerate(crossing(dx=5e-4)):
        st.step(float(v), z, i * 0.01)
    n_before = st.step(0.3, z, 1e4).cycle_count
    st.set_road(trapezoidal_cleat(x_center=0.5, x_end=2.0))
    assert st.step(0.3, z, 1e4 + 1).cycle_count == n_before


@pytest.mark.parametrize("algorithm", ["fast", "reference"])
def test_a_new_stepper_has_its_per_tick_tables_built_before_the_first_tick(algorithm):
    """Built when the stepper is made or the road replaced, not inside the first tick (on a
    60 m road that tick took ~10 ms: a stall in a 1 kHz loop)."""
    from tire_enveloping.model.road import RoadProfile

    p = thesis_params("a", 5000, **{"enveloping.algorithm": algorithm})
    z = fixed_axle_height(5000, p)
    m = Model(p, trapezoidal_cleat())
    st = m.stepper()
    if algorithm == "fast":
        assert m.cam._lists is not None
    on_cleat = st.step(0.0, z, 0.0)
    assert on_cleat.fz == pytest.approx(Model(p, trapezoidal_cleat()).simulate([0.0], [z], [0.0]).fz[0], abs=1e-9)
    long_flat = RoadProfile(np.array([-60.0, 60.0]), np.zeros(2))
    st.set_road(long_flat)
    if algorithm == "fast":
        assert m.cam._lists is not None
    st.reset()
    tick = st.step(0.0, z, 0.0)  # the ticks run on the new road, as the batch does
    batch = Model(p, long_flat).simulate([0.0], [z], [0.0])
    assert tick.fz == pytest.approx(batch.fz[0], abs=1e-9)
    assert tick.plane.height == batch.plane.height[0] == 0.0
    assert on_cleat.fz > tick.fz + 500.0 and tick.fz > 1000.0  # the cleat was under the tyre before
