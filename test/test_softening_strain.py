"""The strain variants of softening (model/effects/softening_strain.py): Ogden-Roxburgh's
pseudo-elastic law on each tread point's own compression, memory per point or shared."""

from __future__ import annotations

import numpy as np
import pytest

from tire_enveloping.model import ModelParams, load_params
from tire_enveloping.model.road import flat, trapezoidal_cleat
from tire_enveloping.model.simulate import Model, fixed_axle_height
from tire_enveloping.model.effects.softening_strain import StrainStepper, _Geometry

from helpers import CONFIG  # noqa: F401  (the repository's config folder)


def _params(variant: str, ratio: float = 0.05, c: float = 2.0, **extra) -> ModelParams:
    p = load_params(CONFIG / "tire_a.yaml")
    return p.with_values(
        **{
            "softening.enabled": True,
            "softening.form": "nested",
            "softening.variant": variant,
            "softening.a": 1.0,
            "softening.b": ratio,
            "softening.c": c,
            **extra,
        }
    )


def _run(params: ModelParams, road=None, load: float = 5000.0, n: int = 1601, span: float = 0.4):
    road = road or trapezoidal_cleat(height=0.010, base_length=0.050, x_start=-1.0, x_end=1.0)
    x = np.linspace(-span, span, n)
    z = np.full(n, fixed_axle_height(load, params))
    t = x / 0.02
    return Model(params, road).simulate(x, z, t), x, z, t, road


@pytest.mark.parametrize("variant", ["strain_rolling", "strain_global"])
def test_zero_strength_is_the_symmetric_model(variant):
    r, *_ = _run(_params(variant, ratio=0.0))
    np.testing.assert_array_equal(r.fz, r.fz_symmetric)


@pytest.mark.parametrize("variant", ["strain_rolling", "strain_global"])
def test_flat_road_leaves_no_damage(variant):
    p = _params(variant, ratio=0.3, c=5.0)
    r, *_ = _run(p, road=flat(-1.0, 1.0))
    np.testing.assert_allclose(r.fz, r.fz_symmetric, rtol=0, atol=1e-9)


@pytest.mark.parametrize("variant", ["strain_rolling", "strain_global"])
def test_no_change_before_the_cleat_is_under_the_centre_of_rolling_variant_and_before_first_contact(variant):
    r, x, *_ = _run(_params(variant))
    diff = r.fz - r.fz_symmetric
    # before the tyre circle reaches the cleat nothing changes, for either memory
    assert np.all(diff[x < -0.2] == 0.0)
    assert np.min(diff) < -5.0  # a real effect over the cleat


def test_rolling_memory_returns_to_the_baseline_after_the_cleat_global_memory_stays_low():
    r_roll, x, *_ = _run(_params("strain_rolling"))
    r_glob, *_ = _run(_params("strain_global"))
    after = x > 0.3
    d_roll = (r_roll.fz - r_roll.fz_symmetric)[after]
    d_glob = (r_glob.fz - r_glob.fz_symmetric)[after]
    assert np.max(np.abs(d_roll)) < 1e-9  # the cleat's points have left the contact
    assert np.all(d_glob < -5.0)  # the whole tread is below its largest strain: negative residual


def test_rolling_softening_lowers_the_force_behind_the_centre_not_ahead_of_it():
    """Points are damaged as they unload behind the contact centre: the force drops only once
    the cleat's leading edge has passed under the wheel centre (x > -25 mm)."""
    r, x, *_ = _run(_params("strain_rolling"))
    diff = r.fz - r.fz_symmetric
    assert np.all(diff[x < -0.025] > -1e-9)
    assert np.min(diff[x > 0.0]) < -5.0


@pytest.mark.parametrize("variant", ["strain_rolling", "strain_global"])
@pytest.mark.parametrize("tau", [0.0, 3.0])
def test_stepper_matches_batch(variant, tau):
    p = _params(variant, ratio=0.08, c=1.5, **{"softening.recovery_time": tau})
    road = trapezoidal_cleat(height=0.012, base_length=0.045, x_start=-1.0, x_end=1.0)
    n = 600
    x = np.linspace(-0.3, 0.3, n)
    z = fixed_axle_height(5000.0, p) + 0.002 * np.sin(np.linspace(0, 9, n))  # a moving axle
    t = x / 0.05
    batch = Model(p, road).simulate(x, z, t)
    st = Model(p, road).stepper()
    ticks = [st.step(float(a), float(b), float(c)) for a, b, c in zip(x, z, t)]
    np.testing.assert_allclose([tk.fz for tk in ticks], batch.fz, rtol=0, atol=1e-9)
    np.testing.assert_allclose([tk.stiffness_scale for tk in ticks], batch.stiffness_scale, rtol=0, atol=1e-9)


def test_recovery_lets_the_global_memory_relax_towards_the_conditioning_level():
    slow = _run(_params("strain_global", **{"softening.recovery_time": 1.0}))[0]
    never = _run(_params("strain_global"))[0]
    assert abs(slow.fz[-1] - slow.fz_symmetric[-1]) < 0.2 * abs(never.fz[-1] - never.fz_symmetric[-1])


def test_batch_of_a_run_longer_than_a_revolution_uses_the_stepper_and_agrees():
    p = _params("strain_rolling", ratio=0.08)
    road = trapezoidal_cleat(height=0.010, base_length=0.050, x_start=-3.0, x_end=3.0)
    n = 1200
    x = np.linspace(-2.4, 0.3, n)  # 2.7 m: more than 2 pi R0
    z = np.full(n, fixed_axle_height(5000.0, p))
    batch = Model(p, road).simulate(x, z, x / 0.1)
    st = Model(p, road).stepper()
    fz = [st.step(float(a), float(b), float(a / 0.1)).fz for a, b in zip(x, z)]
    np.testing.assert_allclose(fz, batch.fz, rtol=0, atol=1e-9)
    assert np.min(batch.fz - batch.fz_symmetric) < -5.0


def test_point_compression_is_the_circle_interference_with_the_real_road():
    p = _params("strain_rolling")
    road = trapezoidal_cleat(height=0.010, base_length=0.050, x_start=-1.0, x_end=1.0)
    geo = _Geometry(p.tire, road)
    z = p.tire.unloaded_radius - 0.02  # 20 mm flat deflection
    j, u = geo.points(0.0, z)  # cleat under the centre
    assert u.max() == pytest.approx(0.030, abs=1e-6)  # 20 mm + the 10 mm cleat top
    j, u = geo.points(-0.5, z)  # flat road
    assert u.max() == pytest.approx(0.020, abs=1e-6)
    half = np.sqrt(p.tire.unloaded_radius**2 - z**2)
    assert (j.max() - j.min()) * geo.ds == pytest.approx(2 * half, abs=3 * geo.ds)


def test_strain_variants_need_the_road():
    from tire_enveloping.model.effects import Softening
    from tire_enveloping.model.paramspec import ParameterError

    p = _params("strain_rolling")
    with pytest.raises(ParameterError, match="road profile"):
        Softening(p.softening, tire=p.tire)


def test_reset_forgets_the_memory():
    p = _params("strain_global")
    road = trapezoidal_cleat(height=0.010, base_length=0.050, x_start=-1.0, x_end=1.0)
    st = StrainStepper(p.softening, p.tire, road)
    z = fixed_axle_height(5000.0, p)
    for xi in np.linspace(-0.3, 0.3, 300):
        st.step(0.02, float(xi), float(xi), 5000.0, 2e5, z)
    assert st.g < 1.0
    st.reset()
    assert st.ref is None and st.step(0.02, 0.3, 0.0, 5000.0, 2e5, z) == (5000.0, 2e5)


@pytest.mark.parametrize("variant", ["strain_rolling", "strain_global"])
def test_a_lifted_wheel_recovers_too(variant):
    """Recovery runs on time, not on contact: over a cleat, then lifted off the road for 20 s
    (tau 2 s), then back on the flat at the same height: the force is the virgin one again."""
    p = _params(variant, ratio=0.1, c=2.0, **{"softening.recovery_time": 2.0})
    road = trapezoidal_cleat(height=0.010, base_length=0.050, x_start=-1.0, x_end=3.0)
    z0 = fixed_axle_height(5000.0, p)
    x = np.concatenate([np.linspace(-0.3, 0.3, 600), np.linspace(0.3, 0.6, 50), np.linspace(0.6, 2.5, 200)])
    z = np.concatenate([np.full(600, z0), np.full(50, z0 + 0.2), np.full(200, z0)])
    t = np.concatenate([np.linspace(0, 6, 600), np.linspace(6.1, 26, 50), np.linspace(26.1, 45, 200)])
    r = Model(p, road).simulate(x, z, t)
    d = r.fz - r.fz_symmetric
    assert np.min(d[:600]) < -5.0  # softened over the cleat
    if variant == "strain_global":
        assert d[599] < -5.0  # and still soft before the lift
    # back on the flat after 20 s = 10 tau in the air: recovered like exp(-10) (1e-3 leaves margin)
    assert abs(d[650]) < 1e-3 * max(1.0, abs(np.min(d[:600])))
