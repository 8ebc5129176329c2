"""The compiled OpenCRG sampler (model/kernels/crg.py, crg_eval.py; rows.KIND_CRG) against pycrg
(the ASAM C API) and the numpy reference section (test/crg_section_reference.py): heights,
sections as the tick samples them, the nearest node, and the 3D tick on it."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pycrg
import pytest

from crg_capi import reference_api
from crg_section_reference import geometry as reference_geometry
from crg_section_reference import section as reference_section
from helpers import thesis_params
from tire_enveloping.io import _crg_kernel
from tire_enveloping.io.crg import CrgSurface, load_crg
from tire_enveloping.model.kernels import crg as K
from tire_enveloping.model.kernels import crg_eval as E
from tire_enveloping.model.kernels import rows as R
from tire_enveloping.model.tandem3d import Tandem3D

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / 'data' / 'opencrg'
BELGIAN = DATA / 'crg-bin' / 'belgian_block.crg'
CIRCLE = DATA / 'crg-txt' / 'handmade_circle.crg'
SAMPLES = sorted(p for p in (DATA / 'crg-txt').glob('*.crg') if p.name != 'testOptionBorderMode.crg') + [BELGIAN]
# the border modes test_crg_reference holds pycrg to the C API in, and the file's own
MODES = [(None, None), ('repeat', 'repeat'), ('reflect', 'ex_zero'), ('none', 'none'), ('ex_keep', 'reflect')]
# numbered long sections, and a v range the C API keeps empty (0 .. 0 m): repeat / reflect in v
# divide by zero there (undefined in C); the kernel gives no height beyond it
EMPTY_V = {('handmade_straight_minimalist.crg', 'repeat'), ('handmade_straight_minimalist.crg', 'reflect')}
TOL = 1e-9  # [m]


def assert_same(ours: np.ndarray, ref: np.ndarray, what: str) -> None:
    assert np.array_equal(np.isnan(ours), np.isnan(ref)), f'{what}: NaN where the other has a height'
    err = np.abs(ours - ref)[~np.isnan(ref)]
    assert err.size == 0 or err.max() <= TOL, f'{what}: max |dz| {err.max():.3g} m'


def heights(road: CrgSurface, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    _, fp, ip, va, vb, z2 = road.kernel_spec()
    out = np.empty(x.size)
    K.crg_heights(fp, ip, va, vb, z2, np.ascontiguousarray(x, float), np.ascontiguousarray(y, float), out)
    return out


def uv_heights(road: CrgSurface, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    _, fp, ip, va, _, z2 = road.kernel_spec()
    out = np.empty(u.size)
    K.crg_uv_heights(fp, ip, va, z2, np.ascontiguousarray(u, float), np.ascontiguousarray(v, float), out)
    return out


def kernel_section(road: CrgSurface, line: tuple[float, ...], room: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The section as the tick samples it: into preallocated arrays, grown when it says so."""
    _, fp, ip, va, vb, z2 = road.kernel_spec()
    m = room or int(K.crg_section_size(fp, ip, line[4], line[5]))
    s, z = np.full(m, np.nan), np.full(m, np.nan)
    k = K.crg_section(fp, ip, va, vb, z2, *line, s, z)
    if k > m:  # it says how much room it needs
        return kernel_section(road, line, k)
    return s[:k].copy(), z[:k].copy()


def test_every_sample_packs_once_closed_tracks_included() -> None:
    for p in SAMPLES:
        road = load_crg(p)
        kind, fp, ip, va, vb, z2 = road.kernel_spec()
        assert kind == R.KIND_CRG and z2.shape == (road.n, road.v_nodes.size)
        assert road.kernel_spec()[1] is fp  # built once, at load
        assert ip[E.I_CLOSED] == (p.name == CIRCLE.name) == road.closed
        assert not any(a.flags.writeable for a in (fp, ip, va, vb, z2))


def test_an_empty_c_api_v_range_repeated_in_v_gives_no_height_beyond_it() -> None:
    """The minimalist file numbers its long sections and the C API keeps its v range empty:
    repeating or reflecting that range divides by zero in C; the kernel answers NaN there, and
    the road's heights on the range itself."""
    for mode in ('repeat', 'reflect'):
        road = load_crg(DATA / 'crg-txt' / 'handmade_straight_minimalist.crg', border_mode_v=mode)
        _, fp, *_ = road.kernel_spec()
        v0 = float(fp[E.F_VI_FIRST])
        assert fp[E.F_VI_LAST] == v0
        z = uv_heights(road, np.array([5.0, 5.0, 5.0]), np.array([v0, v0 + 0.7, v0 - 0.3]))
        assert math.isfinite(z[0]) and np.isnan(z[1:]).all()
        assert z[0] == pytest.approx(float(road.uv_height(5.0, v0)), abs=TOL)


def cases(modes: list[tuple[str | None, str | None]]) -> list:
    """(path, modes) of every sample in every mode combination the C API defines."""
    return [
        pytest.param(p, m, id=f'{p.name}-{m[0]}/{m[1]}')
        for p in SAMPLES
        for m in modes
        if (p.name, m[1]) not in EMPTY_V
    ]


@pytest.mark.parametrize(('path', 'modes'), cases(MODES))
def test_compiled_heights_equal_crg_surface_height(path: Path, modes: tuple) -> None:
    road = load_crg(path, border_mode_u=modes[0], border_mode_v=modes[1])
    rng = np.random.default_rng(len(path.name) + 7 * len(str(modes)))
    u = rng.uniform(road.u_first - 1.0, road.u_last + 1.0, 10_000)
    v = rng.uniform(road.v_first - 1.0, road.v_last + 1.0, 10_000)
    x, y = road.uv_to_xy(u, v)
    ours = heights(road, x, y)
    k = slice(0, 300)  # one fresh contact point per point: everywhere
    one = np.array([road.height(np.array([a]), np.array([b]))[0] for a, b in zip(x[k], y[k])])
    assert_same(ours[k], one, f'{path.name} {modes} xy -> z, fresh contact points')
    many = road.height(x, y)  # one contact point, its history carried along
    assert_same(ours, many, f'{path.name} {modes} xy -> z')
    assert_same(
        uv_heights(road, u[:2000], v[:2000]), road.uv_height(u[:2000], v[:2000]), f'{path.name} {modes} uv -> z'
    )


@pytest.mark.parametrize('path', SAMPLES, ids=[p.name for p in SAMPLES])
def test_on_road_is_a_fresh_c_api_contact_points_u_v_in_the_data(path: Path) -> None:
    road = load_crg(path)
    rng = np.random.default_rng(len(path.name))
    u = rng.uniform(road.u_first - 1.0, road.u_last + 1.0, 400)
    v = rng.uniform(road.v_first - 1.0, road.v_last + 1.0, 400)
    x, y = road.uv_to_xy(u, v)
    fresh = np.array([road.xy_to_uv(np.array([a]), np.array([b])) for a, b in zip(x, y)])[:, :, 0]
    want = (
        (fresh[:, 0] >= road.u_first)
        & (fresh[:, 0] <= road.u_last)
        & (fresh[:, 1] >= road.v_first)
        & (fresh[:, 1] <= road.v_last)
    )
    got = road.on_road(x, y)
    assert got.dtype == np.bool_ and got.shape == x.shape and np.array_equal(got, want)
    assert 0 < want.sum() < want.size  # both kinds of points were asked
    assert not road.on_road(np.array([np.nan]), np.array([0.0]))[0]
    assert road.on_road(x.reshape(20, 20), y.reshape(20, 20)).shape == (20, 20)


def test_border_offsets_and_smoothing_zones_are_evaluated_as_the_c_api_does() -> None:
    road = load_crg(
        DATA / 'crg-txt' / 'handmade_curved_banked_sloped.crg',
        border_mode_u='ex_keep',
        border_offset_u=0.25,
        border_offset_v=-0.5,
    )
    for opt, val in ((pycrg.CP_OPTION_SMOOTH_U_BEGIN, 3.0), (pycrg.CP_OPTION_SMOOTH_U_END, 2.5)):
        road._cp.option_set_double(opt, val)  # the C API's smoothing options on the road's
        road._opts_dbl[opt] = val  # contact points (load_crg does not set them)
    road._spec = _crg_kernel.pack(road)  # packed again with them
    rng = np.random.default_rng(3)
    u = rng.uniform(road.u_first - 2.0, road.u_last + 2.0, 5000)
    v = rng.uniform(road.v_first - 1.0, road.v_last + 1.0, 5000)
    _, fp, ip, va, _, z2 = road.kernel_spec()
    assert ip[E.I_SMOOTH_B] == 1 and ip[E.I_SMOOTH_E] == 1
    ref = road.uv_height(u, v)
    assert_same(uv_heights(road, u, v), ref, 'offsets and smoothing')
    flat = load_crg(DATA / 'crg-txt' / 'handmade_curved_banked_sloped.crg', border_mode_u='ex_keep')
    assert np.nanmax(np.abs(ref - flat.uv_height(u, v))) >= 0.25  # the options did act


def test_belgian_block_rows_along_the_reference_line_and_across_the_repeat_seam() -> None:
    """Ten rows 2 cm apart, 1.1 m long (the tick's reach), as the tick samples them: the
    reference section's breakpoints and heights, a 0.2 um step at the seam."""
    road = load_crg(BELGIAN, border_mode_u='repeat')
    u_seam = road.u_last
    for u0 in (730.3, 733.0, 736.7, u_seam - 0.5, u_seam - 0.05, u_seam + 0.3):
        for v0 in (0.8, -0.8):
            xr, yr, head = road.reference_line(np.array([u0]))
            hx, hy = math.cos(head[0]), math.sin(head[0])
            xs, ys = road.uv_to_xy(np.full(10, u0), v0 + np.linspace(-0.1, 0.1, 10))
            for x, y in zip(xs, ys):
                line = (float(x), float(y), hx, hy, -0.55, 0.55)
                so, zo = kernel_section(road, line)
                s1, z1 = reference_section(road, *line)
                assert so.size == s1.size and np.max(np.abs(so - s1)) <= 1e-12
                assert_same(zo, z1, f'u0 {u0} v0 {v0}')
                if u0 < u_seam < u0 + 0.55:  # the seam is a 0.2 um step in the section
                    assert np.any(np.abs(np.diff(so) - 2 * K.TWIN) < 1e-12)


def test_a_section_longer_than_its_room_says_how_much_it_needs() -> None:
    road = load_crg(BELGIAN)
    _, fp, ip, va, vb, z2 = road.kernel_spec()
    x, y = road.uv_to_xy(733.0, 0.3)
    head = float(road.reference_line(np.array([733.0]))[2][0]) + 0.7  # oblique: many crossings
    line = (float(x), float(y), math.cos(head), math.sin(head), -0.55, 0.55)
    s_ref, z_ref = reference_section(road, *line)
    small_s, small_z = np.full(8, -1.0), np.full(8, -1.0)
    need = K.crg_section(fp, ip, va, vb, z2, *line, small_s, small_z)
    assert need >= s_ref.size > 8
    so, zo = kernel_section(road, line, room=need)
    assert so.size == s_ref.size and np.max(np.abs(so - s_ref)) <= 1e-12
    assert_same(zo, z_ref, 'oblique')
    assert np.array_equal(so, road.section(*line)[0])  # CrgSurface.section grows the same way


def test_a_closed_tracks_sections_are_the_reference_sections() -> None:
    """Lines over the closed circle: exact crossings away from its seam, the sampled heights
    (with the contact point's history, as height() gives them) across it."""
    road = load_crg(CIRCLE)
    rng = np.random.default_rng(11)
    sampled = exact = 0
    for _ in range(60):
        u0 = rng.uniform(road.u_first - 8.0, road.u_last + 8.0)
        v0 = rng.uniform(road.v_first, road.v_last)
        x, y = road.uv_to_xy(u0, v0)
        head = float(road.reference_line(np.array([u0]))[2][0]) + rng.normal(0.0, 0.1)
        line = (float(x), float(y), math.cos(head), math.sin(head), -3.0, 3.0)
        so, zo = kernel_section(road, line)
        s1, z1 = reference_section(road, *line)
        assert so.size == s1.size and np.max(np.abs(so - s1)) <= 1e-12
        assert_same(zo, z1, f'circle {line}')
        even = so.size > 2 and np.ptp(np.diff(so)) < 1e-9
        sampled += even
        exact += not even
    assert sampled > 0 and exact > 0


@pytest.mark.parametrize(
    'path', [BELGIAN, DATA / 'crg-txt' / 'handmade_arc.crg', CIRCLE], ids=['belgian', 'arc', 'circle']
)
def test_a_section_starts_where_a_fresh_c_api_contact_point_maps_its_first_point(path: Path) -> None:
    """Near the road and far from it, where the mapping is unique and where not: the first
    breakpoint's height is the C API's xy -> z of it on a fresh contact point (the walk starts
    from the C API's own start node: every tenth node, from a grid)."""
    road = load_crg(path)
    ref = reference_api().load(path)
    assert ref is not None
    rng = np.random.default_rng(5)
    u = rng.uniform(road.u_first - 3.0, road.u_last + 3.0, 400)
    v = rng.uniform(road.v_first - 5.0, road.v_last + 5.0, 400)
    x, y = road.uv_to_xy(u, v)
    head = rng.uniform(-math.pi, math.pi, 400)
    first = np.array(
        [
            kernel_section(road, (float(a), float(b), math.cos(h), math.sin(h), 0.0, 0.3))[1][0]
            for a, b, h in zip(x, y, head)
        ]
    )
    assert_same(first, ref.xy2z(x, y), f'{path.name} first breakpoints')
    geo = reference_geometry(road)
    _, fp, ip, va, vb, _ = road.kernel_spec()
    assert all(
        E.capi_start(fp, ip, va, vb, float(a), float(b)) == geo.start_node(float(a), float(b)) for a, b in zip(x, y)
    )


class _ReferenceSections:
    """The same road without kernel_spec, its sections the numpy reference's: Tandem3D takes its
    Python path (row by row through ``section``)."""

    def __init__(self, road: CrgSurface) -> None:
        self.resolution = road.resolution
        self.height, self.on_road = road.height, road.on_road
        self.section = lambda *line: reference_section(road, *line)


def test_tandem3d_on_the_compiled_sampler_equals_it_on_the_reference_sections() -> None:
    road = load_crg(BELGIAN, border_mode_u='repeat')
    p = thesis_params('a', 3500, **{'softening.enabled': False, 'cam.n_width': 10, 'tire.width': 0.2})
    fast = Tandem3D(road, p.tire, p.cam, p.enveloping)
    slow = Tandem3D(_ReferenceSections(road), p.tire, p.cam, p.enveloping)
    assert fast._args is not None and slow._args is None
    r0 = p.tire.unloaded_radius
    for u0, v0, gamma in ((731.0, 0.8, 0.0), (733.2, -0.8, 0.03), (739.8, 0.8, -0.02), (735.5, 0.0, 0.0)):
        x, y = road.uv_to_xy(u0, v0)
        head = float(road.reference_line(np.array([u0]))[2][0])
        z = float(road.height(np.array([x]), np.array([y]))[0]) + r0 - 0.02
        a = fast.solve(float(x), float(y), z, head, gamma)
        b = slow.solve(float(x), float(y), z, head, gamma)
        assert a.iterations > 0 and abs(a.banking) < 0.2
        for name, fa, fb in zip(a._fields, a, b):  # every field of the plane, rows included
            assert np.allclose(fa, fb, rtol=0.0, atol=1e-12), name
