"""The 3D tandem cam per tick, compiled: road sections under n rows, exact cam heights, the loop.

Notation as docs/enveloping_3d.md. For each tick the wheel pose gives the heading psi, the
inclination gamma and n row origins p_i across the tread; each row's road section is the road
along the straight line through p_i in the heading direction h (the wheel plane's direction),
as a piecewise-linear function of the path parameter s. A cam at position X on that line has
the exact height

    Z(X) = max_s [ section(X + s) + z_e(s) ],   |s| <= a_e                 (App. E.2, exact)

evaluated segment by segment: on a segment of slope m the concave function section + z_e is
largest at the tangent offset s*(m) (z_e'(s*) = -m) when it lies on the segment, else at the
segment's nearer end. Segments are scanned outward from the cam apex and the scan stops when
no remaining vertex, raised by the contour depth at its distance, can beat the best value
(prefix/suffix maxima of the section heights): a handful of segments per cam on real roads.
The result is a function of the pose and the road alone (no memory between ticks).

Sections come from the road's own data: a profile's vertices, a grid's cell edges (and cell
midpoints on oblique lines, where a bilinear cell is quadratic). ``section_*`` kernels give the
breakpoints; :meth:`tire_enveloping.model.surface.Surface.section` of those roads calls them, so
the model and any check of it see the same section.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

from . import crg as _crg
from .tandem2d import BISECT_MAX, LS_MIN, RESTART_QUANTUM, contact_half_length

__all__ = [
    "KIND_GRID",
    "KIND_PROFILE",
    "STATUS_NO_HEIGHT",
    "STATUS_OK",
    "cam_height",
    "contact_half_length",
    "contour",
    "contour_slope_table",
    "contour_table",
    "row_lines",
    "section_grid",
    "section_profile",
    "surface_height",
    "surface_section",
    "tick",
    "tick_on_sections",
]

F1 = npt.NDArray[np.float64]
F2 = npt.NDArray[np.float64]
I1 = npt.NDArray[np.int64]

KIND_PROFILE = 0
KIND_GRID = 1
KIND_CRG = 2  # an OpenCRG road (kernels/crg.py; io/crg.py packs it)

STATUS_OK = 0
STATUS_NO_HEIGHT = 1  # the road gives no height (NaN) somewhere under the tyre

DEDUP = 1e-9  # [m] breakpoints closer than this are merged


# --- the cam contour (ch. 2.1) ---------------------------------------------------------------
@njit(cache=True, inline="always")
def contour(a: float, b: float, c: float, s: float) -> float:
    """z_e(s) = b (1 - (|s|/a)^c)^(1/c) [m], 0 beyond |s| = a."""
    u = abs(s) / a
    if u >= 1.0:
        return 0.0
    return float(b * (1.0 - u**c) ** (1.0 / c))


@njit(cache=True, inline="always")
def contour_slope(a: float, b: float, c: float, s: float) -> float:
    """dz_e/ds [-] (|s| kept a hair inside a, as CamShape.slope)."""
    u = abs(s) / a
    if u > 1.0 - 1e-12:
        u = 1.0 - 1e-12
    sg = 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)
    return float(-(b / a) * sg * u ** (c - 1.0) * (1.0 - u**c) ** (1.0 / c - 1.0))


@njit(cache=True, inline="always")
def tangent_offset(a: float, b: float, c: float, m: float) -> float:
    """s* [m] where the contour has slope -m (CamShape.tangent_offset)."""
    r = (abs(m) * a / b) ** (1.0 / (c - 1.0))
    v = (1.0 + r**c) ** (-1.0 / c)
    q = r * v
    if q > 1.0:
        q = 1.0
    sg = 1.0 if m > 0.0 else (-1.0 if m < 0.0 else 0.0)
    return float(sg * a * q)


# --- sections ----------------------------------------------------------------------------------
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


# --- the cam on a section ---------------------------------------------------------------------
CONTOUR_TABLE = 32768  # intervals of the contour table over u = |s|/a in [0, 1]
TABLE_EXACT_FROM = 0.98  # beyond this u the contour is evaluated exactly (steep near the edge)


def contour_table(a: float, b: float, c: float) -> F1:
    """z_e at u = |s|/a = k / CONTOUR_TABLE (the cam's depth profile, for :func:`cam_height`):
    linear interpolation in it is within 2.5e-8 m of the exact contour for c >= 1.1."""
    u = np.linspace(0.0, 1.0, CONTOUR_TABLE + 1)
    return np.asarray(b * np.clip(1.0 - u**c, 0.0, 1.0) ** (1.0 / c), dtype=np.float64)


@njit(cache=True, inline="always")
def _ze(tab: F1, a: float, b: float, c: float, s: float) -> float:
    """z_e(s) [m] from the table (exact near the edge, 0 beyond it)."""
    u = abs(s) / a
    if u >= TABLE_EXACT_FROM:
        return contour(a, b, c, s)
    f = u * CONTOUR_TABLE
    k = int(f)
    t0 = tab[k]
    return float(t0 + (f - k) * (tab[k + 1] - t0))


FD_H = 1e-4  # [m] the curvature's central difference (the 2D basic curve's grid step)
BLOCK = 8  # segments per block of the scan's block maxima (bmax)
SLOPE_MARGIN = 1e-3  # [-] the tabulated contour slope decides a segment's peak beyond this margin


def contour_slope_table(a: float, b: float, c: float) -> F1:
    """z_e'(s) at s = u a, u = k / CONTOUR_TABLE (for s >= 0; odd in s), steep end clipped."""
    u = np.minimum(np.linspace(0.0, 1.0, CONTOUR_TABLE + 1), 1.0 - 1e-12)
    return np.asarray(-(b / a) * u ** (c - 1.0) * (1.0 - u**c) ** (1.0 / c - 1.0), dtype=np.float64)


@njit(cache=True, inline="always")
def _zs(dtab: F1, a: float, b: float, c: float, s: float) -> float:
    """z_e'(s) [-] from the table (exact near the edge)."""
    u = abs(s) / a
    if u >= TABLE_EXACT_FROM:
        return contour_slope(a, b, c, s)
    f = u * CONTOUR_TABLE
    k = int(f)
    t0 = dtab[k]
    v = t0 + (f - k) * (dtab[k + 1] - t0)
    return float(v if s >= 0.0 else -v)


@njit(cache=True, inline="always")
def _ze_upper(tab: F1, a: float, d: float) -> float:
    """An upper bound of z_e at distance d >= 0 (the table node before d: z_e decreases)."""
    u = d / a
    if u >= 1.0:
        return 0.0
    return float(tab[int(u * CONTOUR_TABLE)])


@njit(cache=True)
def cam_height(
    sb: F1,
    zb: F1,
    n: int,
    slope: F1,
    sstar: F1,
    lift: F1,
    pmax: F1,
    smax: F1,
    bmax: F1,
    tab: F1,
    dtab: F1,
    a: float,
    b: float,
    c: float,
    x: float,
) -> tuple[float, float, float]:
    """(Z(X), dZ/dX, d2Z/dX2) of one cam centred at X = x on the section (sb, zb)[:n] (module doc).

    ``sstar``/``lift`` cache the tangent offset and contour depth per segment (NaN = not yet
    computed this tick); ``pmax``/``smax`` are the prefix/suffix maxima of zb; ``tab`` is
    :func:`contour_table`. Beyond the section's ends the road continues flat at its end heights.
    dZ/dX is that of the winning term: the segment's slope for a tangent contact (or a window
    edge), -z_e'(s) for a vertex at offset s."""
    if x <= sb[0]:
        j = 0
    elif x >= sb[n - 1]:
        j = n - 2
    else:
        lo, hi = 0, n - 1
        while hi - lo > 1:
            mid = (lo + hi) >> 1
            if sb[mid] <= x:
                lo = mid
            else:
                hi = mid
        j = lo
    best = -np.inf
    kind = 0  # 0: flat/tangent/edge with slope dslope; 1: vertex at offset s_win
    dslope = 0.0
    s_win = 0.0
    # flat run-outs at the end heights beyond the section
    if x - a < sb[0]:
        if x <= sb[0]:
            best, kind, dslope = zb[0] + b, 0, 0.0
        else:
            best, kind, s_win = zb[0] + _ze(tab, a, b, c, sb[0] - x), 1, sb[0] - x
    if x + a > sb[n - 1]:
        if x >= sb[n - 1]:
            v = zb[n - 1] + b
            if v > best:
                best, kind, dslope = v, 0, 0.0
        else:
            v = zb[n - 1] + _ze(tab, a, b, c, sb[n - 1] - x)
            if v > best:
                best, kind, s_win = v, 1, sb[n - 1] - x
    # scan right from segment j, then left from j-1, while a segment can still win
    for side in range(2):
        k = j if side == 0 else j - 1
        step = 1 if side == 0 else -1
        while 0 <= k < n - 1:
            s0 = sb[k] - x
            s1 = sb[k + 1] - x
            if s0 >= a or s1 <= -a:
                break
            if side == 0:
                zup = smax[k] + (b if s0 <= 0.0 else _ze_upper(tab, a, s0))
            else:
                zup = pmax[k + 1] + (b if s1 >= 0.0 else _ze_upper(tab, a, -s1))
            if zup + 1e-12 < best:
                break
            # a whole block of BLOCK segments that cannot win is stepped over in one test
            if side == 0 and k % BLOCK == 0 and k > j:
                if bmax[k // BLOCK] + (b if s0 <= 0.0 else _ze_upper(tab, a, s0)) + 1e-12 < best:
                    k += BLOCK
                    continue
            elif side == 1 and k % BLOCK == BLOCK - 1 and k < j - 1:
                if bmax[k // BLOCK] + (b if s1 >= 0.0 else _ze_upper(tab, a, -s1)) + 1e-12 < best:
                    k -= BLOCK
                    continue
            # this segment alone: its higher vertex raised by the contour at its nearest point
            zseg = zb[k] if zb[k] > zb[k + 1] else zb[k + 1]
            if side == 0:
                useg = b if s0 <= 0.0 else _ze_upper(tab, a, s0)
            else:
                useg = b if s1 >= 0.0 else _ze_upper(tab, a, -s1)
            if zseg + useg + 1e-12 < best:
                k += step
                continue
            m = slope[k]
            lo_s = s0 if s0 > -a else -a
            hi_s = s1 if s1 < a else a
            # phi(s) = line + z_e(s) is concave on the segment: phi' = m + z_e'(s) decreases, so
            # it peaks at lo_s when phi'(lo_s) <= 0, at hi_s when phi'(hi_s) >= 0, else at the
            # tangent offset s*. The tabulated slope decides the clear cases; s* (exact) only
            # where it may lie on the segment.
            d_lo = m + _zs(dtab, a, b, c, lo_s)
            d_hi = m + _zs(dtab, a, b, c, hi_s)
            if d_lo <= -SLOPE_MARGIN:
                ss = lo_s
            elif d_hi >= SLOPE_MARGIN:
                ss = hi_s
            else:
                if sstar[k] != sstar[k]:  # NaN: not computed yet this tick
                    sstar[k] = tangent_offset(a, b, c, m)
                    lift[k] = contour(a, b, c, sstar[k])
                ss = sstar[k]
                if lo_s <= ss <= hi_s:
                    v = zb[k] + m * (x + ss - sb[k]) + lift[k]
                    if v > best:
                        best, kind, dslope = v, 0, m
                    k += step
                    continue
                ss = lo_s if ss < lo_s else hi_s
            if ss == s0:
                v = zb[k] + _ze(tab, a, b, c, s0)
                if v > best:
                    best, kind, s_win = v, 1, s0
            elif ss == s1:
                v = zb[k + 1] + _ze(tab, a, b, c, s1)
                if v > best:
                    best, kind, s_win = v, 1, s1
            else:  # a window edge inside the segment (z_e = 0 there)
                v = zb[k] + m * (x + ss - sb[k])
                if v > best:
                    best, kind, dslope = v, 0, m
            k += step
    if kind == 1:  # a vertex at offset s_win: d2Z/dX2 = z_e''(s_win), over +-FD_H (the 2D grid step)
        return (
            best,
            -contour_slope(a, b, c, s_win),
            (contour_slope(a, b, c, s_win + FD_H) - contour_slope(a, b, c, s_win - FD_H)) / (2.0 * FD_H),
        )
    return best, dslope, 0.0


# --- the n-row tandem loop -------------------------------------------------------------------------
@njit(cache=True)
def _rows_eval(
    sb: F2,
    zb: F2,
    npts: I1,
    slope: F2,
    sstar: F2,
    lift: F2,
    pmax: F2,
    smax: F2,
    bmax: F2,
    tab: F1,
    dtab: F1,
    lat: F1,
    lat_mean: float,
    lat_ss: float,
    a_e: float,
    b_e: float,
    c_e: float,
    p2: float,
    r0: float,
    pen: bool,
    cg: float,
    sg: float,
    z: float,
    a: float,
    zf_out: F1,
    zr_out: F1,
    df_out: F1,
    dr_out: F1,
    cf_out: F1,
    cr_out: F1,
) -> tuple[float, float, float, float, float, float, float, float]:
    """One evaluation of the plane for a half contact length a [m]: (rho, l_s, mean Z_f, mean
    Z_r, w, tan(beta), tan(phi), d rho / d a); the rows' cam heights and slopes dZ/dX in
    zf_out/zr_out and df_out/dr_out (the winning terms' slopes: d rho / d a for Newton's step)."""
    ls = p2 * a
    dls = p2
    if ls < LS_MIN:
        ls = LS_MIN
        dls = 0.0
    n = lat.size
    sw = 0.0
    st = 0.0
    sf = 0.0
    sr = 0.0
    dsw = 0.0
    dst = 0.0
    for i in range(n):
        zf, df, cf = cam_height(
            sb[i],
            zb[i],
            npts[i],
            slope[i],
            sstar[i],
            lift[i],
            pmax[i],
            smax[i],
            bmax[i],
            tab,
            dtab,
            a_e,
            b_e,
            c_e,
            0.5 * ls,
        )
        zr, dr, cr = cam_height(
            sb[i],
            zb[i],
            npts[i],
            slope[i],
            sstar[i],
            lift[i],
            pmax[i],
            smax[i],
            bmax[i],
            tab,
            dtab,
            a_e,
            b_e,
            c_e,
            -0.5 * ls,
        )
        cf_out[i] = cf
        cr_out[i] = cr
        zf_out[i] = zf
        zr_out[i] = zr
        df_out[i] = df
        dr_out[i] = dr
        sf += zf
        sr += zr
        sw += 0.5 * (zf + zr) - b_e
        st += (zf - zr) / ls
        dzf = 0.5 * df * dls
        dzr = -0.5 * dr * dls
        dsw += 0.5 * (dzf + dzr)
        dst += ((dzf - dzr) * ls - (zf - zr) * dls) / (ls * ls)
    w = sw / n
    tb = st / n
    dw = dsw / n
    dtb = dst / n
    tphi = 0.0
    dtphi = 0.0
    if n > 1:
        num = 0.0
        dnum = 0.0
        for i in range(n):
            num += (lat[i] - lat_mean) * (0.5 * (zf_out[i] + zr_out[i]) - b_e - w)
            dwi = 0.25 * dls * (df_out[i] - dr_out[i])
            dnum += (lat[i] - lat_mean) * (dwi - dw)
        tphi = num / lat_ss
        dtphi = dnum / lat_ss
    gap = z - w + lat_mean * tphi  # (C - P0) . (-tan(beta) h - tan(phi) l + e_z)
    dgap = -dw + lat_mean * dtphi
    if pen:
        nn = math.sqrt(1.0 + tb * tb + tphi * tphi)
        rho = r0 - gap / nn
        drho = -(dgap - gap * (tb * dtb + tphi * dtphi) / (nn * nn)) / nn
    else:
        den = cg + sg * tphi
        sec = math.sqrt(1.0 + tb * tb)
        rho = (r0 - gap / den) * sec
        drho = -(dgap * den - gap * sg * dtphi) / (den * den) * sec + (r0 - gap / den) * tb * dtb / sec
    return rho, ls, sf / n, sr / n, w, tb, tphi, drho


@njit(cache=True)
def row_lines(
    x: float,
    y: float,
    z: float,
    z_under: float,
    psi: float,
    gamma: float,
    r0: float,
    q1: float,
    q2: float,
    a_e: float,
    p2: float,
    width: float,
    n: int,
) -> tuple[F1, F1, F1, float, float]:
    """The rows' lines for a pose (docs/enveloping_3d.md "Rows"): (lateral positions lat_i,
    line origins x0_i, y0_i, the section reach [m] on either side, the flat-road deflection)."""
    ch = math.cos(psi)
    sh = math.sin(psi)
    cg = math.cos(gamma)
    sg = math.sin(gamma)
    r = (z - z_under) * cg
    if r < 0.0:
        r = 0.0
    elif r > r0:
        r = r0
    rho0 = r0 - r
    a_hi = contact_half_length(q1, q2, r0, min(r0, rho0 + 0.05))
    reach = 0.5 * p2 * a_hi + a_e + 0.01
    lat = np.empty(n)
    x0 = np.empty(n)
    y0 = np.empty(n)
    for i in range(n):
        eta = -0.5 * width + (i + 0.5) * width / n if n > 1 else 0.0
        lat[i] = eta * cg + r * sg
        x0[i] = x - lat[i] * sh
        y0[i] = y + lat[i] * ch
    return lat, x0, y0, reach, rho0


_FAIL = (STATUS_NO_HEIGHT, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0, False, 0.0)


@njit(cache=True)
def tick(
    kind: int,
    fp: F1,
    ip: I1,
    va: F1,
    vb: F1,
    z2: F2,
    x: float,
    y: float,
    z: float,
    psi: float,
    gamma: float,
    r0: float,
    q1: float,
    q2: float,
    a_e: float,
    b_e: float,
    c_e: float,
    p2: float,
    pen: bool,
    tol: float,
    max_it: int,
    a_cap: float,
    width: float,
    fd_h: float,
    tab: F2,
    row_heights: F1,
    front_z: F1,
    rear_z: F1,
) -> tuple[int, float, float, float, float, float, float, float, float, float, float, float, float, int, bool, float]:
    """The 3D tandem cam for the wheel centre (x, y, z) [m] at heading psi and inclination
    gamma [rad] on a surface (docs/enveloping_3d.md): its rows' sections sampled here, then
    :func:`tick_on_sections`. Fills ``row_heights`` (w_i, right to left), ``front_z``/``rear_z``
    (each row's Z_f, Z_r) and returns (status, a_c, rho, l_s, Z_f, Z_r, w, tan(beta),
    curvature, tan(phi), n_x, n_y, n_z, iterations, converged, lateral offset of the contact
    centre)."""
    n = row_heights.size
    z_under = surface_height(kind, fp, ip, va, vb, z2, x, y)
    if z_under != z_under:
        return _FAIL
    lat, x0, y0, reach, rho0 = row_lines(x, y, z, z_under, psi, gamma, r0, q1, q2, a_e, p2, width, n)
    ch = math.cos(psi)
    sh = math.sin(psi)
    m = section_size(kind, fp, ip, va, -reach, reach)
    sb = np.empty((n, m))
    zb = np.empty((n, m))
    npts = np.empty(n, dtype=np.int64)
    for i in range(n):
        k = surface_section(kind, fp, ip, va, vb, z2, x0[i], y0[i], ch, sh, -reach, reach, sb[i], zb[i])
        if k > m:  # (OpenCRG) longer than section_size: it said how long; grow
            sb2 = np.empty((n, k))
            zb2 = np.empty((n, k))
            sb2[:i, :m] = sb[:i]
            zb2[:i, :m] = zb[:i]
            sb, zb, m = sb2, zb2, k
            k = surface_section(kind, fp, ip, va, vb, z2, x0[i], y0[i], ch, sh, -reach, reach, sb[i], zb[i])
        npts[i] = k
    return tick_on_sections(
        sb,
        zb,
        npts,
        lat,
        rho0,
        z,
        psi,
        gamma,
        r0,
        q1,
        q2,
        a_e,
        b_e,
        c_e,
        p2,
        pen,
        tol,
        max_it,
        a_cap,
        fd_h,
        tab,
        row_heights,
        front_z,
        rear_z,
    )


@njit(cache=True)
def tick_on_sections(
    sb: F2,
    zb: F2,
    npts: I1,
    lat: F1,
    rho0: float,
    z: float,
    psi: float,
    gamma: float,
    r0: float,
    q1: float,
    q2: float,
    a_e: float,
    b_e: float,
    c_e: float,
    p2: float,
    pen: bool,
    tol: float,
    max_it: int,
    a_cap: float,
    fd_h: float,
    tab: F2,
    row_heights: F1,
    front_z: F1,
    rear_z: F1,
) -> tuple[int, float, float, float, float, float, float, float, float, float, float, float, float, int, bool, float]:
    """The loop and the plane on given row sections (sb, zb)[i, :npts[i]] (:func:`tick`; a road
    without a compiled sampler hands its sections in from Python)."""
    n = lat.size
    ztab = tab[0]
    dtab = tab[1]
    ch = math.cos(psi)
    sh = math.sin(psi)
    cg = math.cos(gamma)
    sg = math.sin(gamma)
    lat_mean = 0.0
    for i in range(n):
        lat_mean += lat[i]
    lat_mean /= n
    lat_ss = 0.0
    for i in range(n):
        lat_ss += (lat[i] - lat_mean) ** 2
    m = sb.shape[1]
    slope = np.empty((n, m))
    sstar = np.full((n, m), np.nan)
    lift = np.empty((n, m))
    pmax = np.empty((n, m))
    smax = np.empty((n, m))
    bmax = np.full((n, m // BLOCK + 2), -np.inf)
    for i in range(n):
        k = npts[i]
        for j in range(k):
            if zb[i, j] != zb[i, j]:
                return _FAIL
        for j in range(k - 1):
            slope[i, j] = (zb[i, j + 1] - zb[i, j]) / (sb[i, j + 1] - sb[i, j])
        pmax[i, 0] = zb[i, 0]
        for j in range(1, k):
            pmax[i, j] = max(pmax[i, j - 1], zb[i, j])
        smax[i, k - 1] = zb[i, k - 1]
        for j in range(k - 2, -1, -1):
            smax[i, j] = max(smax[i, j + 1], zb[i, j])
        for j in range(k):  # block q holds segments qB..qB+B-1: vertices qB..qB+B
            q = j // BLOCK
            if zb[i, j] > bmax[i, q]:
                bmax[i, q] = zb[i, j]
            if j % BLOCK == 0 and q > 0 and zb[i, j] > bmax[i, q - 1]:
                bmax[i, q - 1] = zb[i, j]

    # The a_c loop g(a) = a_c(rho(a)) - a = 0 (5.1, 5.2): Newton's step with the rows' own
    # dZ/dX (a secant step where Newton's is not a descent), from the flat-road a_c at this
    # height, then restarted from its result rounded to RESTART_QUANTUM (equal local geometry,
    # bit-equal output), bisection as the fallback; as the 2D loop (kernels/tandem2d.py) but
    # quadratic.
    df = np.empty(n)
    dr = np.empty(n)
    c2f = np.empty(n)
    c2r = np.empty(n)
    a0 = contact_half_length(q1, q2, r0, rho0)
    best_a = a0
    ok = False
    it_total = 0
    start = a0
    for phase in range(2):
        a = start
        a_prev = a
        g_prev = 0.0
        it = 0
        a_eval = a
        while it < max_it:
            ev = _rows_eval(
                sb,
                zb,
                npts,
                slope,
                sstar,
                lift,
                pmax,
                smax,
                bmax,
                ztab,
                dtab,
                lat,
                lat_mean,
                lat_ss,
                a_e,
                b_e,
                c_e,
                p2,
                r0,
                pen,
                cg,
                sg,
                z,
                a,
                front_z,
                rear_z,
                df,
                dr,
                c2f,
                c2r,
            )
            a_eval = a
            rho_a = ev[0]
            g = contact_half_length(q1, q2, r0, rho_a) - a
            it += 1
            if abs(g) <= tol:
                ok = True
                break
            dac = q2 + 0.5 * q1 * math.sqrt(r0 / rho_a) if rho_a > 0.0 else 0.0
            dg = dac * ev[7] - 1.0
            if dg < -1e-12:
                a_new = a - g / dg
            elif it > 1 and g != g_prev:
                a_new = a - g * (a - a_prev) / (g - g_prev)
            else:
                a_new = a + g
            if not (0.0 <= a_new <= a_cap):
                a_new = a + g
                if a_new < 0.0:
                    a_new = 0.0
            a_prev = a
            g_prev = g
            a = a_new
        it_total += it
        best_a = a if ok else a_eval
        if phase == 0:
            if it <= 1:
                break
            start = math.floor(best_a / RESTART_QUANTUM + 0.5) * RESTART_QUANTUM
            ok = False
    if not ok:  # bisection on g(a) = a_c(rho(a)) - a
        lo = 0.0
        hi = a0
        g0 = (
            contact_half_length(
                q1,
                q2,
                r0,
                _rows_eval(
                    sb,
                    zb,
                    npts,
                    slope,
                    sstar,
                    lift,
                    pmax,
                    smax,
                    bmax,
                    ztab,
                    dtab,
                    lat,
                    lat_mean,
                    lat_ss,
                    a_e,
                    b_e,
                    c_e,
                    p2,
                    r0,
                    pen,
                    cg,
                    sg,
                    z,
                    a0,
                    front_z,
                    rear_z,
                    df,
                    dr,
                    c2f,
                    c2r,
                )[0],
            )
            - a0
        )
        it_total += 1
        done = False
        if g0 >= 0.0:
            lo = a0
            hi = a_cap
            it_total += 1
            ghi = (
                contact_half_length(
                    q1,
                    q2,
                    r0,
                    _rows_eval(
                        sb,
                        zb,
                        npts,
                        slope,
                        sstar,
                        lift,
                        pmax,
                        smax,
                        bmax,
                        ztab,
                        dtab,
                        lat,
                        lat_mean,
                        lat_ss,
                        a_e,
                        b_e,
                        c_e,
                        p2,
                        r0,
                        pen,
                        cg,
                        sg,
                        z,
                        hi,
                        front_z,
                        rear_z,
                        df,
                        dr,
                        c2f,
                        c2r,
                    )[0],
                )
                - hi
            )
            if ghi >= 0.0:
                best_a = hi
                done = True
        if not done:
            cnt = 0
            while hi - lo > tol and cnt < BISECT_MAX:
                mid = 0.5 * (lo + hi)
                cnt += 1
                gm = (
                    contact_half_length(
                        q1,
                        q2,
                        r0,
                        _rows_eval(
                            sb,
                            zb,
                            npts,
                            slope,
                            sstar,
                            lift,
                            pmax,
                            smax,
                            bmax,
                            ztab,
                            dtab,
                            lat,
                            lat_mean,
                            lat_ss,
                            a_e,
                            b_e,
                            c_e,
                            p2,
                            r0,
                            pen,
                            cg,
                            sg,
                            z,
                            mid,
                            front_z,
                            rear_z,
                            df,
                            dr,
                            c2f,
                            c2r,
                        )[0],
                    )
                    - mid
                )
                if gm >= 0.0:
                    lo = mid
                else:
                    hi = mid
            it_total += cnt
            best_a = lo
            ok = hi - lo <= tol
    rho, ls, zf, zr, w, tb, tphi, _d = _rows_eval(
        sb,
        zb,
        npts,
        slope,
        sstar,
        lift,
        pmax,
        smax,
        bmax,
        ztab,
        dtab,
        lat,
        lat_mean,
        lat_ss,
        a_e,
        b_e,
        c_e,
        p2,
        r0,
        pen,
        cg,
        sg,
        z,
        best_a,
        front_z,
        rear_z,
        df,
        dr,
        c2f,
        c2r,
    )
    # curvature along h: the rows' mean dZ/dX and d2Z/dX2 of the winning contacts at the two cams
    w1 = 0.0
    w2 = 0.0
    for i in range(n):
        row_heights[i] = 0.5 * (front_z[i] + rear_z[i]) - b_e
        w1 += 0.5 * (df[i] + dr[i]) / n
        w2 += 0.5 * (c2f[i] + c2r[i]) / n
    kappa = w2 / (1.0 + w1 * w1) ** 1.5
    nn = math.sqrt(1.0 + tb * tb + tphi * tphi)
    nx = (-tb * ch + tphi * sh) / nn
    ny = (-tb * sh - tphi * ch) / nn
    nz = 1.0 / nn
    return (STATUS_OK, best_a, rho, ls, zf, zr, w, tb, kappa, tphi, nx, ny, nz, it_total, ok, lat_mean)
