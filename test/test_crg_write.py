"""Written OpenCRG test roads load back (here and in the ASAM C API) as the road they describe."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from crg_capi import reference_api
from tire_enveloping.io.crg import load_crg
from tire_enveloping.io.crg_write import write_banked_crg, write_crg, write_profile_crg
from tire_enveloping.model import trapezoidal_cleat


def points(road, n: int = 3000, band: float = 1.0, seed: int = 0):
    rng = np.random.default_rng(seed)
    return (
        rng.uniform(road.u_first - band, road.u_last + band, n),
        rng.uniform(road.v_first - band, road.v_last + band, n),
    )


@pytest.mark.parametrize('heading_deg', [0.0, 30.0, 90.0, 180.0, -135.0])
def test_a_cleat_crg_is_the_cleat_along_its_heading(tmp_path: Path, heading_deg: float) -> None:
    cleat = trapezoidal_cleat(0.010, 0.050, 45.0)
    psi = math.radians(heading_deg)
    path = write_profile_crg(tmp_path / 'cleat.crg', cleat, du=0.001, heading=psi, x0=4.0, y0=-7.0)
    road = load_crg(path)
    assert road.u_range == (-1.0, 1.0) and road.border_mode_u == 'ex_keep'
    x, y, head = road.reference_line(np.array([0.0]))
    assert (x[0], y[0]) == pytest.approx((4.0, -7.0), abs=1e-12)
    assert math.cos(head[0] - psi) == pytest.approx(1.0, abs=1e-12)
    rng = np.random.default_rng(1)
    s, lat = rng.uniform(-1.5, 1.5, 5000), rng.uniform(-3.0, 3.0, 5000)  # beyond the ends too
    X = 4.0 + s * math.cos(psi) - lat * math.sin(psi)
    Y = -7.0 + s * math.sin(psi) + lat * math.cos(psi)
    assert np.max(np.abs(road.height(X, Y) - cleat.height(s))) < 1e-9
    ref = reference_api().load(path)
    assert ref is not None
    u, v = points(road)
    assert np.max(np.abs(road.uv_height(u, v) - ref.uv2z(u, v))) < 1e-6
    assert np.max(np.abs(road.height(X[:1000], Y[:1000]) - ref.xy2z(X[:1000], Y[:1000]))) < 1e-6


def test_a_banked_plane_crg_rises_to_the_left_by_tan_phi(tmp_path: Path) -> None:
    phi, psi = math.radians(6.0), math.radians(120.0)
    path = write_banked_crg(tmp_path / 'bank.crg', phi, length=10.0, width=3.0, heading=psi, x0=-2.0, y0=1.0)
    road = load_crg(path)
    u, v = points(road, band=0.0)
    x, y = road.uv_to_xy(u, v)
    assert np.max(np.abs(road.height(x, y) - v * math.tan(phi))) < 1e-8
    ref = reference_api().load(path)
    assert ref is not None
    assert np.max(np.abs(ref.xy2z(x[:1000], y[:1000]) - v[:1000] * math.tan(phi))) < 1e-8


def test_a_general_grid_reads_back_as_written(tmp_path: Path) -> None:
    rng = np.random.default_rng(4)
    z = 0.02 * rng.standard_normal((51, 7))
    heading = 1.0 - np.cumsum(np.full(50, 0.01))  # a right-hand curve
    v = np.array([-1.5, -1.0, -0.4, 0.0, 0.3, 1.0, 1.5])  # uneven long sections
    path = write_crg(
        tmp_path / 'grid.crg',
        z,
        du=0.1,
        v=v,
        u_start=100.0,
        x0=3.0,
        y0=4.0,
        heading=heading,
        z0=0.5,
        slope=0.03,
        banking=0.02,
        border_mode_u='repeat',
        border_mode_v='none',
    )
    road = load_crg(path)
    assert (road.border_mode_u, road.border_mode_v) == ('repeat', 'none')
    assert road.u_range == pytest.approx((100.0, 105.0)) and np.allclose(road.v_nodes, v)
    g = road._ds.grid()
    assert np.array_equal(g.z, z.astype(np.float32).astype(float))
    x, y, _ = road.reference_line(np.array([100.0]))
    assert (x[0], y[0]) == pytest.approx((3.0, 4.0), abs=1e-12)
    ref = reference_api().load(path)
    assert ref is not None
    u, vv = points(road, seed=2)
    zr = ref.with_options().uv2z(u, vv)
    zo = road.uv_height(u, vv)
    assert np.array_equal(np.isnan(zo), np.isnan(zr)) and np.isnan(zr).any()  # v beyond: none
    assert np.nanmax(np.abs(zo - zr)) < 1e-6
    assert road.uv_height(100.0, 0.0) == pytest.approx(0.5 + z[0, 3], abs=1e-7)
