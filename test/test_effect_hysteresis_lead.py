"""The `lead` variant of hysteresis: rate-independent lead of the contact pressure,
F = F_in + k_in delta drho/ds (model/effects/hysteresis.py)."""

from __future__ import annotations

import numpy as np
import pytest

from tire_enveloping.model import load_params
from tire_enveloping.model.effects.hysteresis import lead_slope
from tire_enveloping.model.road import trapezoidal_cleat
from tire_enveloping.model.simulate import Model, fixed_axle_height

from helpers import CONFIG


def _params(lead: float):
    p = load_params(CONFIG / "tire_a.yaml")
    return p.with_values(
        **{
            "softening.enabled": False,
            "hysteresis.enabled": True,
            "hysteresis.variant": "lead",
            "hysteresis.lead": lead,
        }
    )


def _run(p, speed: float = 0.02, n: int = 1201):
    road = trapezoidal_cleat()
    x = np.linspace(-0.3, 0.3, n)
    return Model(p, road).simulate(x, np.full(n, fixed_axle_height(5000.0, p)), x / speed), x


def test_zero_lead_is_the_symmetric_model():
    r, _ = _run(_params(0.0))
    np.testing.assert_array_equal(r.fz, r.fz_symmetric)


def test_lead_is_a_forward_shift_of_the_force_to_first_order():
    delta = 1e-3
    r, x = _run(_params(delta))
    shifted = np.interp(x + delta, x, r.fz_symmetric)  # F_in evaluated delta ahead
    inner = (x > -0.25) & (x < 0.25)
    err = np.abs(r.fz - shifted)[inner]
    gain = np.abs(r.fz - r.fz_symmetric)[inner]
    assert gain.max() > 10.0  # a real effect over a 10 mm cleat (27 N)
    assert np.sqrt(np.mean(err**2)) < 0.25 * np.sqrt(np.mean(gain**2))


def test_lead_does_not_depend_on_the_speed():
    slow, _ = _run(_params(1e-3), speed=0.02)
    fast, _ = _run(_params(1e-3), speed=2.0)
    np.testing.assert_allclose(slow.fz, fast.fz, rtol=0, atol=1e-9)


def test_lead_points_in_the_direction_of_travel():
    rho = np.array([0.0, 1.0, 3.0])
    np.testing.assert_allclose(lead_slope(rho, np.array([0.0, 1.0, 2.0])), [0.0, 1.0, 2.0])
    np.testing.assert_allclose(lead_slope(rho, np.array([2.0, 1.0, 0.0])), [0.0, 1.0, 2.0])


def test_standing_still_keeps_the_last_slope():
    rho = np.array([0.0, 1.0, 1.5, 1.5, 2.0])
    x = np.array([0.0, 1.0, 2.0, 2.0, 3.0])
    np.testing.assert_allclose(lead_slope(rho, x), [0.0, 1.0, 0.5, 0.5, 0.5])


@pytest.mark.parametrize("speed", [0.02, 0.5])
def test_stepper_matches_batch(speed):
    p = _params(2e-3)
    road = trapezoidal_cleat()
    n = 500
    x = np.linspace(-0.3, 0.3, n)
    x[200:205] = x[200]  # a pause
    z = fixed_axle_height(5000.0, p) + 0.001 * np.sin(np.linspace(0, 7, n))
    t = np.arange(n) * (x[1] - x[0]) / speed
    batch = Model(p, road).simulate(x, z, t)
    st = Model(p, road).stepper()
    fz = [st.step(float(a), float(b), float(c)).fz for a, b, c in zip(x, z, t)]
    np.testing.assert_allclose(fz, batch.fz, rtol=0, atol=1e-9)


def test_noise_on_a_standing_or_creeping_wheel_does_not_blow_up_the_slope():
    """Found in review: with a 1e-9 m threshold, 1 um of noise on x and rho of a standing wheel
    gave a 91 kN lead term. The slope is now taken over 0.25 mm of travel."""
    rng = np.random.default_rng(3)
    n = 4000
    rho = 0.02 + rng.normal(0, 1e-6, n)
    standing = lead_slope(rho, rng.normal(0, 1e-6, n))
    creeping = lead_slope(rho, np.arange(n) * 2e-9)
    assert np.max(np.abs(standing)) < 0.05 and np.max(np.abs(creeping)) < 0.05  # k lead slope < 50 N at 2e5 N/m, 5 mm


def test_small_steps_use_the_anchor_rule_and_stepper_agrees():
    p = _params(2e-3)
    road = trapezoidal_cleat()
    n = 3000
    x = np.linspace(-0.3, 0.3, n) + np.random.default_rng(4).normal(0, 2e-5, n)  # 0.2 mm steps, noisy
    z = np.full(n, fixed_axle_height(5000.0, p))
    batch = Model(p, road).simulate(x, z, np.arange(n) * 1e-3)
    st = Model(p, road).stepper()
    fz = [st.step(float(a), float(b), i * 1e-3).fz for i, (a, b) in enumerate(zip(x, z))]
    np.testing.assert_allclose(fz, batch.fz, rtol=0, atol=1e-9)
    assert np.max(np.abs(batch.fz - batch.fz_symmetric)) < 200.0
