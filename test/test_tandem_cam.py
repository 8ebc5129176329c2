"""Tandem cam effective road: exact basic curve, reference (App. E.2) agreement, invariants."""

from __future__ import annotations

import numpy as np
import pytest

from tire_enveloping.model import (
    BasicCurve,
    CamShape,
    Model,
    RoadProfile,
    flat,
    fixed_axle_height,
    load_params,
    rectangular_cleat,
    step,
    trapezoidal_cleat,
)

from helpers import CONFIG, crossing

TIRE_A = load_params(CONFIG / "tire_a.yaml").with_values(**{"softening.enabled": False})


@pytest.mark.parametrize("algorithm", ["fast", "reference"])
def test_flat_road_gives_zero_effective_height_slope_and_curvature(algorithm):
    p = TIRE_A.with_values(**{"enveloping.algorithm": algorithm})
    x = np.linspace(-0.5, 0.5, 21)
    r = Model(p, flat(-1, 1, 0.0)).simulate(x, np.full_like(x, 0.28))
    assert np.all(r.plane.height == 0.0) and np.all(r.plane.slope == 0.0)
    assert np.all(r.plane.curvature == 0.0)
    assert np.allclose(r.plane.front_cam_z, p.cam.b_e, atol=0) and np.allclose(r.plane.rear_cam_z, p.cam.b_e, atol=0)
    assert np.allclose(r.plane.deflection, 0.3 - 0.28, rtol=1e-15)


def test_basic_curve_is_the_exact_max_over_the_cam_contour():
    rng = np.random.default_rng(7)
    xs = np.sort(rng.uniform(-0.3, 0.3, 12))
    road = RoadProfile(np.concatenate(([-1.0], xs, [1.0])), np.concatenate(([0.0], rng.uniform(0, 0.02, 12), [0.0])))
    shape = CamShape(0.43, 0.25, 1.5)
    curve = BasicCurve(road, shape, 1e-4)
    dense = np.linspace(-shape.a, shape.a, 200_001)  # 4.3 um contour grid
    for X in curve.grid[::250]:
        # the dense grid plus the offsets of every road vertex, where the cam may rest exactly
        s = np.concatenate((dense, np.clip(road.x - X, -shape.a, shape.a)))
        brute = np.max(road.height(X + s) + shape.height(s))
        assert curve.z(X) >= brute - 1e-12  # the closed form is the supremum
        assert curve.z(X) - brute < 1e-9  # and the brute force reaches it


def test_basic_curve_is_the_exact_max_on_a_densely_sampled_smooth_road():
    """A smoothed road (geometry.tread_length) is hundreds of crest vertices, each the winner
    only over a short range: the tabulation skips a crest where it cannot win, and must still
    be the max everywhere."""
    x = np.linspace(-0.3, 0.3, 601)
    z = 0.01 * np.exp(-((x / 0.03) ** 2)) + 0.002 * np.sin(40.0 * x)
    road = RoadProfile(np.concatenate(([-1.0], x, [1.0])), np.concatenate(([z[0]], z, [z[-1]])))
    for shape in (CamShape(0.43, 0.25, 1.5), CamShape(0.3, 0.3, 3.0), CamShape(0.6, 0.1, 1.1)):
        curve = BasicCurve(road, shape, 1e-4)
        dense = np.linspace(-shape.a, shape.a, 100_001)
        for X in curve.grid[::211]:
            s = np.concatenate((dense, np.clip(road.x - X, -shape.a, shape.a)))
            brute = np.max(road.height(X + s) + shape.height(s))
            assert curve.z(X) >= brute - 1e-12  # no crest that wins was skipped
            assert curve.z(X) - brute < 1e-7  # the 6 um brute grid on a steep flank


def test_basic_curve_slope_is_the_derivative_of_its_height():
    road = trapezoidal_cleat()
    curve = BasicCurve(road, CamShape(0.432, 0.2497, 1.5183), 1e-5)
    X = np.linspace(-0.4, 0.4, 801)
    h = 1e-6
    fd = (curve.z_array(X + h) - curve.z_array(X - h)) / (2 * h)
    d1, _ = curve.derivatives_array(X)
    assert np.max(np.abs(fd - d1)) < 1e-3


TABLE_5_1 = [
    (6000, 0.050, 0.005),
    (6000, 0.050, 0.015),
    (6000, 0.020, 0.010),
    (6000, 0.040, 0.010),
    (4000, 0.025, 0.010),
    (2000, 0.050, 0.005),
    (2000, 0.050, 0.015),
    (2000, 0.010, 0.010),
    (2000, 0.040, 0.010),
]


@pytest.mark.slow
@pytest.mark.parametrize("load,length,height", TABLE_5_1)
def test_fast_agrees_with_reference_within_5_n_on_table_5_1_obstacles(load, length, height):
    road = rectangular_cleat(height, length)
    x = crossing(-0.25, 0.25, 1e-3)
    z = np.full_like(x, fixed_axle_height(load, TIRE_A))
    fast = Model(TIRE_A, road).simulate(x, z)
    ref = Model(TIRE_A.with_values(**{"enveloping.algorithm": "reference"}), road).simulate(x, z)
    assert np.max(np.abs(fast.fz - ref.fz)) < 5.0


@pytest.mark.slow
@pytest.mark.parametrize("load", [2000, 4000, 6000])
def test_fast_agrees_with_reference_within_5_n_on_a_step(load):
    road = step(0.010)
    x = crossing(-0.25, 0.25, 1e-3)
    z = np.full_like(x, fixed_axle_height(load, TIRE_A))
    fast = Model(TIRE_A, road).simulate(x, z)
    ref = Model(TIRE_A.with_values(**{"enveloping.algorithm": "reference"}), road).simulate(x, z)
    assert np.max(np.abs(fast.fz - ref.fz)) < 5.0


def test_step_up_raises_the_effective_road_monotonically_with_positive_slope():
    x = crossing(-0.5, 0.5, 1e-3)
    r = Model(TIRE_A, step(0.010)).simulate(x, np.full_like(x, fixed_axle_height(3500, TIRE_A)))
    w = r.plane.height
    assert w[0] == pytest.approx(0.0, abs=1e-12) and w[-1] == pytest.approx(0.010, abs=1e-12)
    assert np.all(np.diff(w) >= -1e-12)
    assert np.all(r.plane.slope >= -1e-12) and r.plane.slope.max() > 0.01


def test_effective_road_over_a_cleat_is_a_crest_with_negative_curvature_on_top():
    x = crossing(-0.3, 0.3, 1e-3)
    r = Model(TIRE_A, trapezoidal_cleat()).simulate(x, np.full_like(x, fixed_axle_height(3500, TIRE_A)))
    i0 = np.argmin(np.abs(x))
    assert r.plane.curvature[i0] < 0.0
    assert r.plane.curvature.max() > 0.0  # concave up where the road starts to rise


def test_pose_beyond_the_profile_sees_flat_road_at_the_end_height():
    short = RoadProfile(np.array([-0.2, 0.0, 0.2]), np.array([0.004, 0.004, 0.004]))
    x = np.array([-2.0, 0.0, 3.0])
    r = Model(TIRE_A, short).simulate(x, np.full_like(x, 0.28))
    assert np.allclose(r.plane.height, 0.004, atol=1e-15)
    assert list(r.off_profile) == [True, False, True]
    assert any("beyond the road profile" in w for w in r.warnings)


def test_loop_is_deterministic_and_converges_everywhere_on_the_cleat():
    x = crossing(-0.3, 0.3, 1e-4)
    z = np.full_like(x, fixed_axle_height(6000, TIRE_A))
    m = Model(TIRE_A, trapezoidal_cleat())
    a, b = m.simulate(x, z), m.simulate(x[::-1].copy(), z)
    assert a.plane.converged.all()
    assert np.array_equal(a.plane.deflection, b.plane.deflection[::-1])
    assert a.plane.iterations.max() < TIRE_A.enveloping.max_iterations


def test_loop_solution_satisfies_the_contact_length_equation():
    x = crossing(-0.3, 0.3, 1e-3)
    p = TIRE_A
    r = Model(p, trapezoidal_cleat()).simulate(x, np.full_like(x, fixed_axle_height(5000, p)))
    rho, ac = r.plane.deflection, r.plane.contact_half_length
    expected = p.tire.q_ra2 * rho + p.tire.q_ra1 * np.sqrt(rho * p.tire.unloaded_radius)  # eq. 5.1
    assert np.max(np.abs(ac - expected)) <= 2 * p.enveloping.loop_tolerance
    assert np.allclose(r.plane.tandem_base, 2 * ac * p.cam.p_ls)  # eq. 5.2


def test_thesis_lowpass_loop_approaches_the_fixed_point_at_high_cutoff():
    x = crossing(-0.3, 0.3, 1e-4)
    t = x / 0.01  # 10 mm/s
    z = np.full_like(x, fixed_axle_height(3500, TIRE_A))
    fp = Model(TIRE_A, trapezoidal_cleat()).simulate(x, z, t)
    lp = Model(
        TIRE_A.with_values(**{"enveloping.loop": "lowpass", "enveloping.lowpass_cutoff": 1e4}), trapezoidal_cleat()
    ).simulate(x, z, t)
    assert np.max(np.abs(lp.fz - fp.fz)) < 5.0


def test_penetration_deflection_differs_from_the_axle_formula_only_on_the_obstacle():
    x = crossing(-0.3, 0.3, 1e-3)
    z = np.full_like(x, fixed_axle_height(5000, TIRE_A))
    ax = Model(TIRE_A, trapezoidal_cleat()).simulate(x, z)
    pen = Model(TIRE_A.with_values(**{"enveloping.deflection": "penetration"}), trapezoidal_cleat()).simulate(x, z)
    assert ax.fz[0] == pytest.approx(pen.fz[0], abs=1e-9)
    assert 1.0 < np.max(np.abs(ax.fz - pen.fz)) < 200.0


def test_a_curve_tabulated_on_a_range_gives_the_same_forces_and_widens_when_needed():
    x = crossing(-0.3, 0.3, 1e-3)
    z = np.full_like(x, fixed_axle_height(5000, TIRE_A))
    full = Model(TIRE_A, trapezoidal_cleat()).simulate(x, z)
    ranged = Model(TIRE_A, trapezoidal_cleat(), x_range=(-0.3, 0.3))
    assert ranged.cam.x_hi - ranged.cam.x_lo <= 1.0 + 1e-9  # the road spans 2.86 m of cam positions
    assert np.max(np.abs(ranged.simulate(x, z).fz - full.fz)) < 0.05  # other grid nodes, same curve
    x2 = crossing(-0.9, 0.9, 1e-3)
    far = ranged.simulate(x2, np.full_like(x2, z[0]))  # beyond the declared range
    assert ranged.cam.x_hi - ranged.cam.x_lo > 2.0
    assert np.array_equal(far.fz, Model(TIRE_A, trapezoidal_cleat()).simulate(x2, np.full_like(x2, z[0])).fz)


def test_equal_roads_share_one_basic_curve_and_the_cache_stays_bounded():
    """A fit's runs read one obstacle from several bags: equal roads (other objects), the same
    shape and range get the same curve; any change of road, shape or range gets its own."""
    from tire_enveloping.model import cam as cam_mod

    shape = CamShape(0.43, 0.25, 1.5)
    r1, r2 = trapezoidal_cleat(), trapezoidal_cleat()
    assert r1 is not r2
    c1 = cam_mod.make_cam(r1, shape, "fast", 1e-4, 1e-4, (-0.3, 0.3))
    assert cam_mod.make_cam(r2, shape, "fast", 1e-4, 1e-4, (-0.3, 0.3)) is c1
    other = RoadProfile(r1.x, r1.z + np.where(r1.z > 0, 1e-6, 0.0))
    assert cam_mod.make_cam(other, shape, "fast", 1e-4, 1e-4, (-0.3, 0.3)) is not c1
    assert cam_mod.make_cam(r1, CamShape(0.43, 0.25, 1.6), "fast", 1e-4, 1e-4, (-0.3, 0.3)) is not c1
    assert cam_mod.make_cam(r1, shape, "fast", 1e-4, 1e-4, (-0.3, 0.31)) is not c1
    fresh = BasicCurve(r2, shape, 1e-4, (-0.3, 0.3))
    assert np.array_equal(fresh.z_tab, c1.z_tab) and np.array_equal(fresh.dz_tab, c1.dz_tab)
    for k in range(cam_mod.CURVE_CACHE + 5):
        cam_mod.make_cam(r1, CamShape(0.43, 0.25, 1.2 + 0.01 * k), "fast", 1e-3, 1e-3, None)
    assert len(cam_mod._CURVES) == cam_mod.CURVE_CACHE
    # and by bytes: long roads' curves are not all kept (the newest always is)
    big = RoadProfile(np.array([-30.0, 0.0, 0.005, 30.0]), np.array([0.0, 0.0, 0.01, 0.01]))
    for k in range(4):
        newest = cam_mod.make_cam(big, CamShape(0.43, 0.25, 1.3 + 0.01 * k), "fast", 1e-4, 1e-4, None)
    assert sum(c.nbytes for c in cam_mod._CURVES.values()) <= cam_mod.CURVE_CACHE_BYTES
    assert next(reversed(cam_mod._CURVES.values())) is newest
