"""tire_enveloping.io.crg against the ASAM OpenCRG C API 1.2.0 (compiled from third_party/), on
every sample road that loads: 10,000 (u, v) over the road and a 1 m band around it."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

from crg_capi import reference_api
from tire_enveloping.io.crg import CrgSurface, load_crg

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / 'data' / 'opencrg'
REFUSED = {'testOptionBorderMode.crg'}  # names a file that does not exist: bad input
SAMPLES = sorted(p for p in (DATA / 'crg-txt').glob('*.crg') if p.name not in REFUSED) + [
    DATA / 'crg-bin' / 'belgian_block.crg'
]
IDS = [p.name for p in SAMPLES]
TOL = 1e-6  # [m]
N = 10_000
MODES = [('repeat', 'repeat'), ('reflect', 'ex_zero'), ('none', 'none'), ('ex_keep', 'reflect')]


@dataclass(frozen=True)
class Ref:
    u: np.ndarray
    v: np.ndarray
    z: np.ndarray  # crgEvaluv2z
    x: np.ndarray  # crgEvaluv2xy
    y: np.ndarray
    uu: np.ndarray  # crgEvalxy2uv of (x, y), a fresh contact point each
    vv: np.ndarray
    zxy: np.ndarray  # crgEvalxy2z of (x, y), a fresh contact point each

    @property
    def unique(self) -> np.ndarray:
        """Points whose (x, y) the C API maps back to their own (u, v): the mapping is unique
        there (inside a tight curve, or where the straight continuation beyond an end meets
        the road again, it is not)."""
        return np.hypot(self.uu - self.u, self.vv - self.v) < TOL


@lru_cache(maxsize=None)
def reference(name: str) -> Ref:
    path = next(p for p in SAMPLES if p.name == name)
    ds = reference_api().load(path)
    assert ds is not None, f'the C API refuses {name}'
    (u0, u1), (v0, v1) = ds.u_range(), ds.v_range()
    rng = np.random.default_rng(sum(name.encode()))
    u = rng.uniform(u0 - 1.0, u1 + 1.0, N)
    v = rng.uniform(v0 - 1.0, v1 + 1.0, N)
    x, y = ds.uv2xy(u, v)
    uu, vv = ds.xy2uv(x, y)
    return Ref(u, v, ds.uv2z(u, v), x, y, uu, vv, ds.xy2z(x, y))


@lru_cache(maxsize=None)
def surface(name: str, modes: tuple[str | None, str | None] = (None, None)) -> CrgSurface:
    path = next(p for p in SAMPLES if p.name == name)
    return load_crg(path, border_mode_u=modes[0], border_mode_v=modes[1])


def assert_close(ours: np.ndarray, ref: np.ndarray, tol: float, what: str) -> None:
    nan_ours, nan_ref = np.isnan(ours), np.isnan(ref)
    assert np.array_equal(nan_ours, nan_ref), (
        f'{what}: no height at {int((nan_ours & ~nan_ref).sum())} points where the C API has one, '
        f'a height at {int((~nan_ours & nan_ref).sum())} where it has none'
    )
    err = np.abs(ours - ref)[~nan_ref]
    assert err.size == 0 or err.max() <= tol, f'{what}: max |error| {err.max():.3g} m'


def test_every_sample_but_the_broken_reference_loads_in_the_c_api_and_here() -> None:
    assert len(SAMPLES) == 17
    for p in SAMPLES:
        assert surface(p.name).u_range == reference_api().load(p).u_range()  # type: ignore[union-attr]


@pytest.mark.parametrize('name', IDS)
def test_uv_to_z_matches_the_c_api(name: str) -> None:
    r = reference(name)
    assert_close(surface(name).uv_height(r.u, r.v), r.z, TOL, f'{name} uv -> z')


@pytest.mark.parametrize('name', IDS)
def test_uv_to_xy_matches_the_c_api(name: str) -> None:
    r = reference(name)
    x, y = surface(name).uv_to_xy(r.u, r.v)
    assert np.max(np.hypot(x - r.x, y - r.y)) <= TOL


@pytest.mark.parametrize('name', IDS)
def test_xy_to_uv_matches_a_fresh_c_api_contact_point_where_unique(name: str) -> None:
    r = reference(name)
    ok = r.unique
    assert ok.mean() > 0.8, f'{name}: only {ok.mean():.0%} of the points map back uniquely'
    u, v = surface(name).xy_to_uv(r.x, r.y)
    assert np.max(np.hypot(u - r.uu, v - r.vv)[ok]) <= TOL


@pytest.mark.parametrize('name', IDS)
def test_xy_to_z_matches_a_fresh_c_api_contact_point_where_unique(name: str) -> None:
    r = reference(name)
    ok = r.unique
    assert_close(surface(name).height(r.x[ok], r.y[ok]), r.zxy[ok], TOL, f'{name} xy -> z')


# pycrg's C library (OpenCRG 2.0.1 + patches, among them one to the reflect border mode) and
# the 1.2.0 reference disagree on one combination: the minimalist file declares no long-section
# positions, both C versions keep a v range of half the data there (so even repeat gives
# heights unlike the data's inside the road, identically in both), and with reflect in v they
# fold differently. Kept strict: it fails (and must be revisited) once they agree.
_KNOWN = {
    ('handmade_straight_minimalist.crg', 'ex_keep', 'reflect'): 'pycrg 2.0.1 vs C API 1.2.0: '
    'reflect in v on a file without long-section positions'
}
BORDER_CASES = [
    pytest.param(
        name,
        m,
        id=f'{name}-{m[0]}/{m[1]}',
        marks=[pytest.mark.xfail(strict=True, reason=_KNOWN[(name, *m)])] if (name, *m) in _KNOWN else [],
    )
    for name in IDS
    for m in MODES
]


@pytest.mark.slow
@pytest.mark.parametrize(('name', 'modes'), BORDER_CASES)
def test_border_modes_set_at_load_match_the_c_api_options(name: str, modes: tuple[str, str]) -> None:
    r = reference(name)
    k = slice(0, 2000)
    ds = reference_api().load(next(p for p in SAMPLES if p.name == name))
    assert ds is not None
    ref = ds.with_options(border_u=modes[0], border_v=modes[1]).uv2z(r.u[k], r.v[k])
    road = surface(name, modes)
    assert (road.border_mode_u, road.border_mode_v) == modes
    assert_close(road.uv_height(r.u[k], r.v[k]), ref, TOL, f'{name} {modes} uv -> z')


def test_border_offsets_set_at_load_match_the_c_api_options() -> None:
    name = 'handmade_curved_banked_sloped.crg'
    r = reference(name)
    ds = reference_api().load(next(p for p in SAMPLES if p.name == name))
    assert ds is not None
    ref = ds.with_options(offset_u=0.25, offset_v=-0.5).uv2z(r.u[:3000], r.v[:3000])
    road = load_crg(DATA / 'crg-txt' / name, border_offset_u=0.25, border_offset_v=-0.5)
    assert_close(road.uv_height(r.u[:3000], r.v[:3000]), ref, TOL, 'border offsets')
    assert np.nanmax(np.abs(ref - reference(name).z[:3000])) >= 0.25  # the offsets did act


def test_belgian_block_reference_height() -> None:
    """The figure data/opencrg's source quotes: z(u = 735, v = 0) = -0.05342 m."""
    assert surface('belgian_block.crg').uv_height(735.0, 0.0) == pytest.approx(-0.05342, abs=1e-5)


def test_file_references_resolve_from_the_referencing_files_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)  # not the data folder: pycrg's own resolution
    a = load_crg(DATA / 'crg-txt' / 'fileref_mods.crg')
    b = surface('fileref_mods.crg')
    r = reference('fileref_mods.crg')
    assert np.array_equal(a.uv_height(r.u[:500], r.v[:500]), b.uv_height(r.u[:500], r.v[:500]))


def test_reference_line_follows_uv_to_xy_and_its_heading() -> None:
    road = surface('handmade_curved.crg')
    u = np.linspace(road.u_first - 2.0, road.u_last + 2.0, 2001)
    x, y, head = road.reference_line(u)
    xr, yr = road.uv_to_xy(u, np.zeros_like(u))
    assert np.array_equal(x, xr) and np.array_equal(y, yr)
    # the heading is the direction of travel along the reference line (mid-cell differences)
    d = np.arctan2(np.diff(y), np.diff(x))
    um = 0.5 * (u[1:] + u[:-1])
    _, _, hm = road.reference_line(um)
    inner = np.abs(np.remainder((um - road.u_first) / road.du + 0.5, 1.0) - 0.5) > 0.01
    assert np.max(np.abs(np.angle(np.exp(1j * (d - hm)))[inner])) < 1e-9


def test_on_road_is_the_data_area() -> None:
    road = surface('handmade_arc.crg')
    r = reference('handmade_arc.crg')
    inside = (r.u >= road.u_first) & (r.u <= road.u_last) & (r.v >= road.v_first) & (r.v <= road.v_last)
    ok = r.unique
    assert np.array_equal(road.on_road(r.x, r.y)[ok], inside[ok])


# --- the compiled kernel (model/kernels/crg_eval.py) the 3D tick runs, against the same reference
def _kernel(road: CrgSurface):
    from tire_enveloping.model.kernels import crg as ks
    from tire_enveloping.model.kernels import crg_eval as ke

    _, fp, ip, va, vb, z2 = road.kernel_spec()

    def uvz(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        out = np.empty(u.size)
        ks.crg_uv_heights(fp, ip, va, z2, np.ascontiguousarray(u, float), np.ascontiguousarray(v, float), out)
        return out

    def xyz(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        out = np.empty(x.size)
        ks.crg_heights(fp, ip, va, vb, z2, np.ascontiguousarray(x, float), np.ascontiguousarray(y, float), out)
        return out

    def xyuv(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return np.array([ke.crg_xy2uv(fp, ip, va, vb, float(a), float(b)) for a, b in zip(x, y)]).T

    return uvz, xyz, xyuv


_UB = (
    'the C API 1.2.0 keeps an empty v range [0, 0] for files that number their long sections; '
    'repeating or reflecting it is undefined behaviour (the kernel answers NaN)'
)
KERNEL_MODES = [(None, None)] + MODES
KERNEL_CASES = [
    pytest.param(
        name,
        m,
        id=f'{name}-{m[0]}/{m[1]}',
        marks=[pytest.mark.xfail(strict=True, reason=_UB)]
        if name == 'handmade_straight_minimalist.crg' and m[1] in ('repeat', 'reflect')
        else [],
    )
    for name in IDS
    for m in KERNEL_MODES
]


@pytest.mark.parametrize(('name', 'modes'), KERNEL_CASES)
def test_the_compiled_uv_to_z_matches_the_c_api(name: str, modes: tuple) -> None:
    r = reference(name)
    k = slice(0, 3000)
    ds = reference_api().load(next(p for p in SAMPLES if p.name == name))
    assert ds is not None
    ref = ds.with_options(border_u=modes[0], border_v=modes[1]).uv2z(r.u[k], r.v[k]) if modes[0] else r.z[k]
    uvz, _, _ = _kernel(surface(name, modes))
    assert_close(uvz(r.u[k], r.v[k]), ref, TOL, f'{name} {modes} compiled uv -> z')


@pytest.mark.parametrize('name', IDS)
def test_the_compiled_xy_to_uv_and_z_match_a_fresh_c_api_contact_point_where_unique(name: str) -> None:
    r = reference(name)
    ok = r.unique
    _, xyz, xyuv = _kernel(surface(name))
    u, v = xyuv(r.x[ok], r.y[ok])
    assert np.max(np.hypot(u - r.uu[ok], v - r.vv[ok])) <= TOL
    assert_close(xyz(r.x[ok], r.y[ok]), r.zxy[ok], TOL, f'{name} compiled xy -> z')


def test_a_closed_tracks_xy_to_uv_with_u_ex_zero_is_the_c_apis_on_every_point() -> None:
    """crgEvalxy2uvPtr tests option 1 (border mode u) for the value 1 (ex_zero) where it means
    "close the track": it then keeps u up to the closed track's range instead of continuing the
    reference line straight beyond its ends. The kernel keeps the quirk, at every point (the
    same start and walk as the C API: unique mapping or not)."""
    name = 'handmade_circle.crg'
    r = reference(name)
    ds = reference_api().load(next(p for p in SAMPLES if p.name == name))
    assert ds is not None
    k = slice(0, 3000)
    uu, vv = ds.with_options(border_u='ex_zero').xy2uv(r.x[k], r.y[k])
    _, _, xyuv = _kernel(surface(name, ('ex_zero', None)))
    u, v = xyuv(r.x[k], r.y[k])
    assert np.max(np.hypot(u - uu, v - vv)) <= TOL
    assert np.sum(np.abs(uu - r.uu[k]) > 1e-3) > 10  # the quirk acts (ex_keep maps them elsewhere)
