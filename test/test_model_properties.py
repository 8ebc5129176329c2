"""Property-based tests (hypothesis) of the model core: random roads, poses and parameter
sets never crash it, never give NaN, and keep the invariants."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pathlib import Path

from tire_enveloping.model import (
    Model,
    ModelParams,
    RoadProfile,
    fixed_axle_height,
    flat,
    load_params,
    trapezoidal_cleat,
)
from tire_enveloping.model.effects.softening import Softening, SofteningParams, cycle_starts

ROOT = Path(__file__).resolve().parents[1]

VARIANTS = next(i.spec.choices for i in SofteningParams.infos() if i.key == "softening.variant")
SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def tyres(draw, softening: bool = True) -> ModelParams:
    r0 = draw(st.floats(0.2, 0.5))
    flat_ = {
        "tire.unloaded_radius": r0,
        "tire.vertical_stiffness": draw(st.floats(1e5, 5e5)),
        "tire.nominal_load": draw(st.floats(2000, 9000)),
        "tire.q_fz1": draw(st.floats(5, 20)),
        "tire.q_fz2": draw(st.floats(0, 30)),
        "tire.q_ra1": draw(st.floats(0.3, 1.0)),
        "tire.q_ra2": draw(st.floats(0.0, 1.0)),
        "cam.a_e": draw(st.floats(0.8, 2.0)) * r0,
        "cam.b_e": draw(st.floats(0.5, 1.2)) * r0,
        "cam.c_e": draw(st.floats(1.2, 3.0)),
        "cam.p_ls": draw(st.floats(0.4, 1.1)),
    }
    if softening:
        a = draw(st.floats(1.0, 6.0))
        flat_.update(
            {
                "softening.enabled": True,
                "softening.form": draw(st.sampled_from(["thesis", "nested"])),
                "softening.a": a,
                "softening.b": draw(st.floats(0.0, 0.9)) * a,
                "softening.c": draw(st.floats(0.1, 4.0)),
                "softening.d_kz": draw(st.floats(1e5, 4e5)),
                "softening.deadband": draw(st.sampled_from([0.0, 1e-5, 2e-5])),
                "softening.variant": draw(st.sampled_from(VARIANTS)),
            }
        )
        if draw(st.booleans()):
            flat_.update(
                {
                    "hysteresis.enabled": True,
                    "hysteresis.variant": draw(st.sampled_from(["residual", "lead"])),
                    "hysteresis.residual_deflection": draw(st.floats(0.0, 2e-3)),
                    "hysteresis.lead": draw(st.floats(0.0, 0.01)),
                }
            )
        if draw(st.booleans()):
            flat_.update({"damping.enabled": True, "damping.alpha": draw(st.floats(0.0, 0.1))})
    return ModelParams.from_flat(flat_)


@st.composite
def roads(draw) -> RoadProfile:
    n = draw(st.integers(2, 25))
    dx = np.array(draw(st.lists(st.floats(1e-4, 0.2), min_size=n - 1, max_size=n - 1)))
    x = np.concatenate(([-0.5], -0.5 + np.cumsum(dx)))
    z = np.array(draw(st.lists(st.floats(-0.03, 0.03), min_size=n, max_size=n)))
    return RoadProfile(x, z)


@SETTINGS
@given(p=tyres(), road=roads(), seed=st.integers(0, 2**31))
def test_random_roads_poses_and_tyres_never_crash_nor_give_nan(p, road, seed):
    rng = np.random.default_rng(seed)
    x = np.sort(rng.uniform(road.x_min - 1.0, road.x_max + 1.0, 60))
    z = p.tire.unloaded_radius - rng.uniform(-0.01, 0.08, x.size)  # some poses lift off
    r = Model(p, road).simulate(x, z, np.arange(x.size) * 0.01)
    for arr in (
        r.fz,
        r.fz_symmetric,
        r.stiffness,
        r.cycle_count,
        r.plane.height,
        r.plane.slope,
        r.plane.curvature,
        r.plane.deflection,
        r.plane.tandem_base,
    ):
        assert np.all(np.isfinite(arr))
    assert np.all(r.fz >= 0.0) and np.all(r.fz_symmetric >= 0.0)
    st_ = Model(p, road).stepper()
    for i in range(0, x.size, 7):
        tk = st_.step(float(x[i]), float(z[i]), i * 0.01)
        assert np.isfinite(tk.fz) and np.isfinite(tk.plane.curvature)


@SETTINGS
@given(p=tyres(softening=False), h=st.floats(-0.05, 0.05), seed=st.integers(0, 2**31))
def test_flat_road_gives_zero_effective_height_and_slope_at_any_height_datum(p, h, seed):
    x = np.random.default_rng(seed).uniform(-3, 3, 30)
    r = Model(p, flat(-1, 1, h)).simulate(x, np.full_like(x, h + p.tire.unloaded_radius - 0.02))
    assert np.allclose(r.plane.height, h, atol=1e-12) and np.all(r.plane.slope == 0.0)
    assert np.allclose(r.plane.deflection, 0.02, atol=1e-12)


@SETTINGS
@given(p=tyres(softening=False), road=roads())
def test_symmetric_model_is_mirror_symmetric_for_a_mirrored_obstacle(p, road):
    mirror = road.mirrored(0.0)
    x = np.linspace(-0.4, 0.4, 81)
    z = np.full_like(x, p.tire.unloaded_radius - 0.02)
    a = Model(p, road).simulate(x, z)
    b = Model(p, mirror).simulate(-x, z)
    # the tabulation grids of the two curves differ, hence the small tolerance
    assert np.max(np.abs(a.fz_symmetric - b.fz_symmetric)) < 1e-3 * max(1.0, a.fz_symmetric.max())
    assert np.allclose(a.plane.slope, -b.plane.slope, atol=1e-4)


@SETTINGS
@given(seed=st.integers(0, 2**31), nested=st.booleans(), deadband=st.sampled_from([0.0, 1e-5]))
def test_softening_force_is_continuous_across_every_cycle_start(seed, nested, deadband):
    rng = np.random.default_rng(seed)
    rho = 0.02 + np.cumsum(rng.normal(0, 2e-4, 400))
    p = SofteningParams(
        enabled=True,
        form="nested" if nested else "thesis",
        a=5.0,
        b=float(rng.uniform(0, 4.5)),
        c=float(rng.uniform(0.1, 3)),
        d_kz=2e5,
        deadband=deadband,
    )
    f_in = 2e5 * rho + 3e6 * rho**2
    k_in = 2e5 + 6e6 * rho
    tr = Softening(p).apply(rho, np.zeros_like(rho), np.arange(rho.size, dtype=float), f_in, k_in)
    for i in cycle_starts(rho, deadband):
        # the force at a cycle start is the old law's value there (App. E.1)
        if nested:
            g_old = tr.kz[i - 1] / k_in[i - 1]
            d_old = tr.fz[i - 1] - g_old * f_in[i - 1]
            assert abs(tr.fz[i] - (g_old * f_in[i] + d_old)) < 1e-6
        else:
            d_old = tr.fz[i - 1] - tr.kz[i - 1] * rho[i - 1]
            assert abs(tr.fz[i] - (tr.kz[i - 1] * rho[i] + d_old)) < 1e-6


def test_near_tangent_fixed_point_at_a_pit_edge_converges_and_stays_mirror_symmetric():
    """Found by the mirror property at 600 examples: at the edge of a 27 mm pit the a_c loop
    has a near-tangent fixed point beside the lift-off one (a_c = 0), the secant iteration ran
    out of iterations on one side of the mirror and gave 132 N against 0. The bisection
    fallback (TandemSolver._bisect) makes the answer a function of the pose alone."""
    p = ModelParams.from_flat(
        {
            "tire.unloaded_radius": 0.203125,
            "tire.vertical_stiffness": 1e5,
            "tire.nominal_load": 2000.0,
            "tire.q_fz1": 5.0,
            "tire.q_fz2": 0.0,
            "tire.q_ra1": 0.875,
            "tire.q_ra2": 0.0,
            "cam.a_e": 0.203125,
            "cam.b_e": 0.2412109375,
            "cam.c_e": 2.0,
            "cam.p_ls": 0.75,
        }
    )
    road = RoadProfile(
        np.array([-0.5, -0.375, -0.25, -0.125, 0.0, 0.125, 0.1640625, 0.232421875, 0.373046875]),
        np.array([0, 0, 0, 0, 0, 0, -0.015625, -0.02734375, 0.01953125]),
    )
    x = np.linspace(-0.4, 0.4, 81)
    z = np.full_like(x, p.tire.unloaded_radius - 0.02)
    a = Model(p, road).simulate(x, z)
    b = Model(p, road.mirrored(0.0)).simulate(-x, z)
    assert a.plane.converged.all() and b.plane.converged.all()
    assert np.max(np.abs(a.fz_symmetric - b.fz_symmetric)) < 1e-6
    st_ = Model(p, road.mirrored(0.0)).stepper()
    fz = [st_.step(float(xi), float(zi), 0.0).fz for xi, zi in zip(-x, z)]
    np.testing.assert_allclose(fz, b.fz, rtol=0, atol=1e-9)


@pytest.mark.parametrize("case", ["belgian block 3D", "cleat 2D", "cleat 2D, load-dependent cam"])
def test_a_spare_tyre_ticking_on_the_same_model_changes_nothing_of_the_first(case):
    """The node's warm-up ticks a spare tyre (``Stepper.spare``) on its own model: a tick carries
    nothing over to the next, and the spare never takes the static load that load-dependent
    geometry (law 2) writes to the shared model at a tyre's first tick, so a tyre's answers are
    bit for bit those of a tyre alone, with spare ticks (the rig's orientation, then turned and
    inclined) between every two of its own."""
    from tire_enveloping.io.crg import load_crg

    p = load_params(ROOT / "config" / "tire_a.yaml")
    if case.startswith("belgian"):
        road = load_crg(ROOT / "data" / "opencrg" / "crg-bin" / "belgian_block.crg", border_mode_u="repeat")
        p = p.with_values(**{"cam.n_width": 10, "tire.width": 0.2})
        u = 739.5 + 0.004 * np.arange(250)  # across the repeat seam at 740 m
        xs, ys = road.uv_to_xy(u, np.full(u.size, 0.8))
        hs = road.reference_line(u)[2]
        zs = road.height(xs, ys) + p.tire.unloaded_radius - 3500.0 / p.tire.vertical_stiffness
    else:
        road = trapezoidal_cleat()
        if "load" in case:
            p = p.with_values(**{"geometry.cam_load_a": 0.5})
        xs = np.linspace(-0.3, 0.3, 250)
        ys = hs = 0.0 * xs
        zs = np.full(xs.size, fixed_axle_height(3500.0, p))
    shared = Model(p, road)
    mine, alone = shared.stepper(), Model(p, road).stepper()
    for k in range(xs.size):
        j = xs.size - 1 - k
        spare = mine.spare()
        spare.step_pose(float(xs[j]), float(ys[j]), float(zs[j]) + 0.003, 0.0, 0.0, 0.0)
        spare.step_pose(float(xs[j]), float(ys[j]), float(zs[j]) + 0.003, 0.1, 0.02, 1e-3)
        args = (float(xs[k]), float(ys[k]), float(zs[k]), float(hs[k]), 0.0, k * 1e-3)
        assert mine.step_pose(*args) == alone.step_pose(*args), k
    assert shared.load == alone.model.load  # the load the tyre's own first pose set (law 2)
