"""CrgSurface.section: breakpoints at the road's own data lines, heights as height() gives them,
exact where the road is piecewise linear along the line."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from crg_capi import reference_api
from crg_section_reference import section as reference_section
from tire_enveloping.io.crg import CrgSurface, load_crg
from tire_enveloping.io.crg_write import write_banked_crg, write_crg, write_profile_crg
from tire_enveloping.model import trapezoidal_cleat

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / 'data' / 'opencrg'
SAMPLES = sorted(p for p in (DATA / 'crg-txt').glob('*.crg') if p.name != 'testOptionBorderMode.crg') + [
    DATA / 'crg-bin' / 'belgian_block.crg'
]


def random_lines(road: CrgSurface, n: int, seed: int, spread: float = 0.3):
    """Lines starting anywhere over the road and a 1 m band, roughly along the road."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        u0 = rng.uniform(road.u_first - 1.0, road.u_last + 1.0)
        v0 = rng.uniform(road.v_first - 1.0, road.v_last + 1.0)
        x, y = road.uv_to_xy(u0, v0)
        head = float(road.reference_line(np.array([u0]))[2][0]) + rng.normal(0.0, spread)
        half = rng.uniform(0.25, 1.5)
        yield float(x), float(y), math.cos(head), math.sin(head), -half, half


def on_a_data_line(road: CrgSurface, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Points within 1 nm of a cross or long section (where a NaN neighbour may or may not
    count, depending on the last bit of xy -> uv)."""
    u, v = road.xy_to_uv(x, y)
    k = (u - road.u_first) / road.du
    return (np.abs(k - np.round(k)) * road.du < 1e-9) | (
        np.min(np.abs(v[:, None] - road.v_nodes[None, :]), axis=1) < 1e-9
    )


# The C API keeps the v range [0, 0] for files that number their long sections instead of
# placing them (the 'minimalist' samples): every v != 0 lies beyond the border there, and a v
# border mode of repeat or reflect divides by that empty range (undefined behaviour in C; the
# kernel answers NaN). Strict: these fail, and must be revisited, once they agree.
MINIMALIST_V_REPEAT = (
    'the C API 1.2.0 keeps an empty v range [0, 0] for files that number their long '
    'sections; repeating it is undefined behaviour there (the kernel answers NaN)'
)
HEIGHT_CASES = [
    pytest.param(
        p,
        m,
        id=f'{p.name}-{tag}',
        marks=[pytest.mark.xfail(strict=True, reason=MINIMALIST_V_REPEAT)]
        if p.name == 'handmade_straight_minimalist.crg' and m[1] == 'repeat'
        else [],
    )
    for p in SAMPLES
    for m, tag in (((None, None), 'file'), (('repeat', 'repeat'), 'repeat'), (('none', 'ex_zero'), 'none-ex_zero'))
]


@pytest.mark.parametrize(('path', 'modes'), HEIGHT_CASES)
def test_section_breakpoints_carry_the_heights_height_gives(path: Path, modes: tuple) -> None:
    road = load_crg(path, border_mode_u=modes[0], border_mode_v=modes[1])
    for x0, y0, hx, hy, lo, hi in random_lines(road, 25, seed=len(path.name)):
        s, z = road.section(x0, y0, hx, hy, lo, hi)
        assert s[0] == lo and s[-1] == hi and np.all(np.diff(s) > 0)
        X, Y = x0 + s * hx, y0 + s * hy
        zh = road.height(X, Y)
        nan_differs = np.isnan(z) != np.isnan(zh)
        assert not np.any(nan_differs & ~on_a_data_line(road, X, Y))
        both = ~np.isnan(z) & ~np.isnan(zh)
        assert np.max(np.abs(z - zh)[both], initial=0.0) < 1e-9


@pytest.mark.parametrize('path', SAMPLES, ids=[p.name for p in SAMPLES])
def test_section_breakpoints_agree_with_the_c_api(path: Path) -> None:
    road = load_crg(path)
    ref = reference_api().load(path)
    assert ref is not None
    for x0, y0, hx, hy, lo, hi in random_lines(road, 4, seed=7, spread=0.1):
        s, z = road.section(x0, y0, hx, hy, lo, hi)
        X, Y = x0 + s * hx, y0 + s * hy
        u, v = ref.xy2uv(X, Y)
        back_x, back_y = ref.uv2xy(u, v)
        unique = np.hypot(back_x - X, back_y - Y) < 1e-9
        zr = ref.xy2z(X, Y)
        ok = unique & ~np.isnan(zr) & ~np.isnan(z)
        assert np.max(np.abs(z - zr)[ok], initial=0.0) < 1e-6


def test_section_puts_a_breakpoint_on_every_cross_and_long_section_crossed() -> None:
    road = load_crg(DATA / 'crg-bin' / 'belgian_block.crg')
    u0, v0 = 733.0, 0.8
    x, y = road.uv_to_xy(u0, v0)
    head = float(road.reference_line(np.array([u0]))[2][0]) + 0.2  # oblique: crosses both
    s, _ = road.section(float(x), float(y), math.cos(head), math.sin(head), 0.0, 2.0)
    u, v = road.xy_to_uv(x + s * math.cos(head), y + s * math.sin(head))
    on_u = np.abs((u - road.u_first) / road.du - np.round((u - road.u_first) / road.du)) < 1e-6
    on_v = np.min(np.abs(v[:, None] - road.v_nodes[None, :]), axis=1) < 1e-9
    assert np.all((on_u | on_v)[1:-1])  # every inner breakpoint is a crossing
    n_u = int(np.floor((u.max() - road.u_first) / road.du) - np.ceil((u.min() - road.u_first) / road.du)) + 1
    assert on_u.sum() >= n_u - 1 and on_v.sum() >= 2  # ... and none is missing


@pytest.mark.parametrize('heading_deg', [0.0, 30.0, 90.0, 180.0])
def test_section_of_a_cleat_crg_is_exact_along_and_across_any_line(tmp_path: Path, heading_deg: float) -> None:
    cleat = trapezoidal_cleat(0.010, 0.050, 45.0)
    psi = math.radians(heading_deg)
    road = load_crg(write_profile_crg(tmp_path / 'cleat.crg', cleat, du=0.001, heading=psi, x0=2.0, y0=-1.0))
    for dpsi, lateral in ((0.0, 0.0), (0.0, 0.4), (math.radians(40.0), -0.2), (math.pi, 0.1)):
        hx, hy = math.cos(psi + dpsi), math.sin(psi + dpsi)
        x0, y0 = 2.0 - lateral * math.sin(psi), -1.0 + lateral * math.cos(psi)
        s, z = road.section(x0, y0, hx, hy, -0.2, 0.25)
        q = np.linspace(-0.2, 0.25, 9001)
        along = q * math.cos(dpsi)  # the profile coordinate of each point
        assert np.max(np.abs(np.interp(q, s, z) - cleat.height(along))) < 1e-9


def test_section_of_a_banked_plane_is_exact_for_any_line(tmp_path: Path) -> None:
    phi, psi = math.radians(4.0), math.radians(-60.0)
    road = load_crg(write_banked_crg(tmp_path / 'bank.crg', phi, heading=psi, x0=5.0, y0=5.0))
    rng = np.random.default_rng(2)
    for _ in range(20):
        u0, v0, ang = rng.uniform(2, 18), rng.uniform(-1.5, 1.5), rng.uniform(-math.pi, math.pi)
        x0, y0 = road.uv_to_xy(u0, v0)
        s, z = road.section(float(x0), float(y0), math.cos(ang), math.sin(ang), -0.4, 0.4)
        q = np.linspace(-0.4, 0.4, 801)
        _, v = road.xy_to_uv(x0 + q * math.cos(ang), y0 + q * math.sin(ang))
        assert np.max(np.abs(np.interp(q, s, z) - np.clip(v, -2, 2) * math.tan(phi))) < 1e-8


def test_a_repeat_seam_is_a_step_in_the_section() -> None:
    road = load_crg(DATA / 'crg-bin' / 'belgian_block.crg', border_mode_u='repeat')
    x, y, head = road.reference_line(np.array([739.5]))
    px, py = road.uv_to_xy(739.5, -0.8)
    hx, hy = math.cos(head[0]), math.sin(head[0])
    s, z = road.section(float(px), float(py), hx, hy, 0.0, 3.0)
    q = np.linspace(0.0, 3.0, 30001)
    zq = road.height(px + q * hx, py + q * hy)
    u, _ = road.xy_to_uv(px + s * hx, py + s * hy)
    i = int(np.argmin(np.abs(u - road.u_last)))  # the seam, crossed 0.5 m in
    assert s[i + 1] - s[i] == pytest.approx(2e-7, abs=1e-9) or s[i] - s[i - 1] == pytest.approx(2e-7, abs=1e-9)
    step = abs(road.uv_height(road.u_last, -0.8) - road.uv_height(road.u_first, -0.8))
    assert step > 1e-3  # the block does not repeat smoothly
    err = np.abs(np.interp(q, s, z) - zq)
    near_seam = np.abs(q - s[i]) < 1e-6
    assert np.max(err[~near_seam]) < 2e-4  # only the cells' bilinear twist remains
    assert np.max(err[~near_seam]) > 1e-7  # (which is there: the line is oblique)
    # driving 3 further lengths of the block: the data lines go on at the road's spacing
    s, z = road.section(float(px), float(py), hx, hy, 0.0, 30.0)
    assert s.size > 0.9 * 30.0 / road.du


def test_a_closed_track_seam_is_sampled_at_the_resolution() -> None:
    road = load_crg(DATA / 'crg-txt' / 'handmade_circle.crg')
    x, y, head = road.reference_line(np.array([road.u_last - 1.0]))
    s, z = road.section(float(x[0]), float(y[0]), math.cos(head[0]), math.sin(head[0]), 0.0, 8.0)
    assert np.allclose(np.diff(s), 8.0 / math.ceil(8.0 / road.resolution))
    assert np.array_equal(z, road.height(x + s * math.cos(head[0]), y + s * math.sin(head[0])))


def test_a_section_of_a_general_grid_written_here_matches_the_c_api(tmp_path: Path) -> None:
    rng = np.random.default_rng(5)
    z = 0.01 * rng.standard_normal((201, 11))
    heading = 0.3 + np.cumsum(np.full(200, 0.002))  # a gentle left curve
    path = write_crg(
        tmp_path / 'grid.crg',
        z,
        du=0.05,
        v=np.linspace(-1.0, 1.0, 11),
        heading=heading,
        x0=10.0,
        y0=-3.0,
        slope=0.02,
        banking=-0.01,
    )
    road, ref = load_crg(path), reference_api().load(path)
    assert ref is not None
    for x0, y0, hx, hy, lo, hi in random_lines(road, 10, seed=3, spread=0.5):
        s, zs = road.section(x0, y0, hx, hy, lo, hi)
        zr = ref.xy2z(x0 + s * hx, y0 + s * hy)
        assert np.max(np.abs(zs - zr)) < 1e-6


KERNEL_CASES = [
    pytest.param(
        p,
        m,
        id=f'{p.name}-{tag}',
        marks=[pytest.mark.xfail(strict=True, reason=MINIMALIST_V_REPEAT)]
        if p.name == 'handmade_straight_minimalist.crg' and m[1] == 'repeat'
        else [],
    )
    for p in SAMPLES
    for m, tag in (
        ((None, None), 'file'),
        (('repeat', 'repeat'), 'repeat'),
        (('none', 'ex_zero'), 'none-ex_zero'),
        (('reflect', 'none'), 'reflect-none'),
    )
]


@pytest.mark.parametrize(('path', 'modes'), KERNEL_CASES)
def test_the_compiled_section_equals_the_numpy_reference(path: Path, modes: tuple) -> None:
    """Two implementations of the same crossings (model/kernels/crg.py and
    test/crg_section_reference.py: loops vs vectorised closed forms) agree point for point."""
    road = load_crg(path, border_mode_u=modes[0], border_mode_v=modes[1])
    sampled = 0
    for spread in (0.3, 1.5):  # roughly along the road, and any direction
        for x0, y0, hx, hy, lo, hi in random_lines(road, 30, seed=len(path.name) + 11, spread=spread):
            s1, z1 = road.section(x0, y0, hx, hy, lo, hi)
            s2, z2 = reference_section(road, x0, y0, hx, hy, lo, hi)
            assert s1.size == s2.size and np.max(np.abs(s1 - s2)) < 1e-11
            assert np.array_equal(np.isnan(z1), np.isnan(z2))
            assert np.nanmax(np.abs(z1 - z2), initial=0.0) < 1e-11
            step = np.diff(s1)
            sampled += bool(
                s1.size > 2 and np.ptp(step[:-1]) < 1e-12 and abs(step[0] - road.resolution) < 0.05 * road.resolution
            )
    if path.name == 'handmade_arc.crg':  # lines across its tight curve: the sampled fallback
        assert sampled > 0


def test_a_crg_surface_is_a_model_surface() -> None:
    from tire_enveloping.model.surface import Surface

    road = load_crg(DATA / 'crg-txt' / 'handmade_curved_banked_sloped.crg')
    assert isinstance(road, Surface)
    assert road.resolution == pytest.approx(0.25)  # its narrowest long-section spacing
    with road:
        pass
    road.close()  # closing twice is fine
