"""Road sections for the 3D tick: the road along a straight line as a piecewise-linear function.

A row of the 3D tandem cam (``rows.py``) runs over the road along the straight line through its
origin in the heading direction; its section is that road as breakpoints (s, z): a profile's
vertices, a grid's cell edges, an OpenCRG road's data lines (``crg.py``), ends included. Between
breakpoints the section is linear, exact wherever the road is piecewise linear along the line.
:meth:`tire_enveloping.model.surface.Surface.section` of those roads calls these kernels, so the
model and any check of it see the same section. :func:`height_bound` bounds a road's heights
from above (the 3D tick's section reach, ``rows.tick``).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

from . import crg as _crg
from . import crg_eval as _ce

__all__ = [
    "KIND_CRG",
    "KIND_GRID",
    "KIND_PROFILE",
    "grid_height",
    "grid_section_size",
    "height_bound",
    "section_grid",
    "section_profile",
    "section_size",
    "surface_height",
    "surface_on_road",
    "surface_section",
]

F1 = npt.NDArray[np.float64]
F2 = npt.NDArray[np.float64]
I1 = npt.NDArray[np.int64]

KIND_PROFILE = 0
KIND_GRID = 1
KIND_CRG = 2  # an OpenCRG road (kernels/crg.py; io/crg.py packs it)

DEDUP = 1e-9  # [m] breakpoints closer than this are merged


@njit(cache=True)
def _dedup_sorted(s: F1, n: int) -> int:
    """Sort s[:n] in place, drop points within DEDUP of their predecessor (keep both ends)."""
    s[:n] = np.sort(s[:n])
    if n <= 2:
        return n
    last = s[n - 1]
    k = 1
    for i in range(1, n - 1):
        if s[i] - s[k - 1] > DEDUP and last - s[i] > DEDUP:
            s[k] = s[i]
            k += 1
    s[k] = last
    return k + 1


@njit(cache=True)
def section_profile(vx: F1, vz: F1, x0: float, hx: float, s_lo: float, s_hi: float, s_out: F1, z_out: F1) -> int:
    """A profile z(x) (uniform across y) along x = x0 + s hx: its vertices and both ends."""
    n = 0
    s_out[n] = s_lo
    n += 1
    s_out[n] = s_hi
    n += 1
    if abs(hx) >= 1e-15:
        for k in range(vx.size):
            s = (vx[k] - x0) / hx
            if s_lo < s < s_hi:
                s_out[n] = s
                n += 1
    n = _dedup_sorted(s_out, n)
    for i in range(n):
        z_out[i] = np.interp(x0 + s_out[i] * hx, vx, vz)
    return n


@njit(cache=True, inline="always")
def grid_height(ox: float, oy: float, dx: float, dy: float, nx: int, ny: int, z: F2, x: float, y: float) -> float:
    """Bilinear height of a regular grid (GridSurface.height), edge heights beyond it."""
    u = (x - ox) / dx
    v = (y - oy) / dy
    if u < 0.0:
        u = 0.0
    elif u > nx - 1.0:
        u = nx - 1.0
    if v < 0.0:
        v = 0.0
    elif v > ny - 1.0:
        v = ny - 1.0
    i = int(math.floor(u))
    j = int(math.floor(v))
    if i > nx - 2:
        i = nx - 2
    if j > ny - 2:
        j = ny - 2
    fu = u - i
    fv = v - j
    z00 = z[j, i]
    z10 = z[j, i + 1]
    z01 = z[j + 1, i]
    z11 = z[j + 1, i + 1]
    lo = z00 + fu * (z10 - z00)
    hi = z01 + fu * (z11 - z01)
    return float(lo + fv * (hi - lo))


@njit(cache=True)
def _crossing_range(
    p0: float, d: float, origin: float, step: float, n: int, s_lo: float, s_hi: float
) -> tuple[int, int, int]:
    """Grid lines k = first..last (stepping by ``inc``) crossed by p0 + s d for s in (s_lo, s_hi),
    in increasing s; an empty range (first > last for inc = 1) when the line runs parallel."""
    if abs(d) < 1e-15:
        return 1, 0, 1
    a = (p0 + s_lo * d - origin) / step
    b = (p0 + s_hi * d - origin) / step
    lo = min(a, b)
    hi = max(a, b)
    first = max(0, int(math.floor(lo)) + 1)
    last = min(n - 1, int(math.ceil(hi)) - 1)
    if d > 0.0:
        return first, last, 1
    return last, first, -1


@njit(cache=True)
def grid_section_size(dx: float, dy: float, s_lo: float, s_hi: float) -> int:
    """An upper bound of the breakpoints of a grid section of length s_hi - s_lo."""
    length = s_hi - s_lo
    return int(length / dx) + int(length / dy) + 8


@njit(cache=True)
def section_grid(
    ox: float,
    oy: float,
    dx: float,
    dy: float,
    nx: int,
    ny: int,
    z: F2,
    x0: float,
    y0: float,
    hx: float,
    hy: float,
    s_lo: float,
    s_hi: float,
    s_out: F1,
    z_out: F1,
) -> int:
    """A grid along (x0 + s hx, y0 + s hy): both ends and every crossing of a grid line, in
    order (two monotonic sequences merged), points closer than DEDUP merged. Between
    breakpoints the section is linear: exact where the grid varies along one axis only (a
    bilinear cell is quadratic along an oblique line; its curvature inside one cell is not
    resolved, as the road's own resolution does not resolve it either)."""
    i0, i1, di = _crossing_range(x0, hx, ox, dx, nx, s_lo, s_hi)
    j0, j1, dj = _crossing_range(y0, hy, oy, dy, ny, s_lo, s_hi)
    ni = (i1 - i0) * di + 1 if (i1 - i0) * di >= 0 else 0
    nj = (j1 - j0) * dj + 1 if (j1 - j0) * dj >= 0 else 0
    n = 0
    s_out[0] = s_lo
    n = 1
    a = 0
    b = 0
    while a < ni or b < nj:
        sa = (ox + (i0 + a * di) * dx - x0) / hx if a < ni else np.inf
        sc = (oy + (j0 + b * dj) * dy - y0) / hy if b < nj else np.inf
        if sa <= sc:
            v = sa
            a += 1
        else:
            v = sc
            b += 1
        if v - s_out[n - 1] > DEDUP and s_hi - v > DEDUP:
            s_out[n] = v
            n += 1
    s_out[n] = s_hi
    n += 1
    for i in range(n):
        z_out[i] = grid_height(ox, oy, dx, dy, nx, ny, z, x0 + s_out[i] * hx, y0 + s_out[i] * hy)
    return n


@njit(cache=True)
def surface_height(kind: int, fp: F1, ip: I1, va: F1, vb: F1, z2: F2, x: float, y: float) -> float:
    if kind == KIND_PROFILE:
        return float(np.interp(x, va, vb))
    if kind == KIND_CRG:
        return _crg.crg_height(fp, ip, va, vb, z2, x, y)
    return grid_height(fp[0], fp[1], fp[2], fp[3], ip[0], ip[1], z2, x, y)


@njit(cache=True)
def section_size(kind: int, fp: F1, ip: I1, va: F1, s_lo: float, s_hi: float) -> int:
    if kind == KIND_PROFILE:
        return va.size + 4
    if kind == KIND_CRG:
        return _crg.crg_section_size(fp, ip, s_lo, s_hi)
    return grid_section_size(fp[2], fp[3], s_lo, s_hi)


@njit(cache=True)
def surface_section(
    kind: int,
    fp: F1,
    ip: I1,
    va: F1,
    vb: F1,
    z2: F2,
    x0: float,
    y0: float,
    hx: float,
    hy: float,
    s_lo: float,
    s_hi: float,
    s_out: F1,
    z_out: F1,
) -> int:
    if kind == KIND_PROFILE:
        return section_profile(va, vb, x0, hx, s_lo, s_hi, s_out, z_out)
    if kind == KIND_CRG:
        return _crg.crg_section(fp, ip, va, vb, z2, x0, y0, hx, hy, s_lo, s_hi, s_out, z_out)
    return section_grid(fp[0], fp[1], fp[2], fp[3], ip[0], ip[1], z2, x0, y0, hx, hy, s_lo, s_hi, s_out, z_out)


@njit(cache=True)
def surface_on_road(kind: int, fp: F1, ip: I1, va: F1, vb: F1, z2: F2, x: float, y: float) -> bool:
    """Whether (x, y) lies on the road's own data (``Surface.on_road`` of one point)."""
    if kind == KIND_PROFILE:
        return bool(va[0] <= x <= va[va.size - 1] and math.isfinite(y))
    if kind == KIND_CRG:
        u, v = _ce.crg_xy2uv(fp, ip, va, vb, x, y)
        return bool(fp[_ce.F_U_FIRST] <= u <= fp[_ce.F_U_LAST] and fp[_ce.F_V_FIRST] <= v <= fp[_ce.F_V_LAST])
    ox, oy, dx, dy = fp[0], fp[1], fp[2], fp[3]
    return bool(ox <= x <= ox + (ip[0] - 1) * dx and oy <= y <= oy + (ip[1] - 1) * dy)


def height_bound(kind: int, fp: F1, ip: I1, va: F1, vb: F1, z2: F2) -> float:
    """An upper bound [m] of the road's height anywhere (inf when there is none): a profile's
    or a grid's highest node; an OpenCRG road's highest node with its reference z, the most its
    banking can add over the v range, the smoothing zones' base heights and any positive border
    offset (the C API's heights beyond the data are values of the data, offsets or 0)."""
    with np.errstate(invalid="ignore"):
        if kind == KIND_PROFILE:
            top = float(np.nanmax(vb)) if vb.size else np.inf
        elif kind == KIND_GRID:
            top = float(np.nanmax(z2)) if z2.size else np.inf
        else:
            n = int(ip[_ce.I_N])
            r = _ce.VA_REF_Z * n
            ref_z, bank = va[r : r + n], va[r + n : r + 2 * n]
            v_lo, v_hi = fp[_ce.F_VI_FIRST], fp[_ce.F_VI_LAST]
            top = float(np.nanmax(z2 + ref_z[:, None]))
            if ip[_ce.I_HAS_BANK] != 0:
                top += float(np.nanmax(np.maximum(bank * v_lo, bank * v_hi)))
            top = max(top, float(np.nanmax(ref_z)))
            off = max(0.0, float(fp[_ce.F_OFF_U])) + max(0.0, float(fp[_ce.F_OFF_V]))
            top = max(top + off, off)
    return top if math.isfinite(top) else np.inf
