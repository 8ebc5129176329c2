"""The ASAM OpenCRG C API's evaluation compiled (numba): uv -> z and xy -> uv of a packed road.

Pure numpy + numba, no file format: ``tire_enveloping.io.crg.CrgSurface.kernel_spec`` packs a
loaded road into the arrays below (``io/_crg_kernel.py``). One for one with the C API 1.2.0
sources (``third_party/opencrg-c-api/src``):

* :func:`crg_uv2z` is ``crgDataEvaluv2z`` (``crgEvalz.c``) branch for branch: a closed track's
  u wrapped into its range (``crgEvalu2uvalid``), bilinear in (u, v) over the grid (channel
  means included), the reference line's z, banking with v clipped to the v range, border modes
  ``none`` (NaN), ``ex_zero``, ``ex_keep``, ``repeat``, ``reflect`` and their border offsets,
  the smoothing zones, and both v axes (long sections numbered: constant spacing; positioned:
  the index table's first guess, bisection and the 1e-8 m snap at the border). Where the C API
  repeats or reflects an empty v range (undefined behaviour in C) it answers NaN.
  :func:`uv2z_core` is its plainest path alone (inside the core area, no smoothing).
* :func:`capi_start` and :func:`capi_walk` are ``crgEvalxy2uvPtr``: a fresh contact point's
  start at the nearest of every tenth reference node (a contact point's history gives the
  start otherwise: ``kernels/crg.py`` carries one along a sampled line), the walk over the
  node lines (a closed track's wrap included), v as the distance from the chord, u = u_c + du
  ta / (ta + tb), the straight continuation beyond the ends (a closed track's range where
  the C API tests for it); :func:`crg_xy2uv` and :func:`crg_height` (``crgEvalxy2z``) are
  them on a fresh contact point (a function of (x, y) alone).

The per-point functions run without numba's reference counting (``_nrt=False``; they allocate
nothing): numba 0.68 increfs every array argument of a branching function on entry and decrefs
it on exit, atomic operations that cost more than the evaluation itself.
"""

from __future__ import annotations

import math
from typing import Any, Callable, TypeVar, cast

import numpy as np
import numpy.typing as npt
from numba import njit

_F = TypeVar("_F", bound=Callable[..., Any])


def nrt_free(**options: Any) -> Callable[[_F], _F]:
    """``njit(cache=True, _nrt=False, **options)``, typed as keeping the function's signature
    (numba's stubs know neither ``_nrt`` nor what the dispatcher returns)."""
    options["_nrt"] = False
    return cast(Callable[[_F], _F], njit(cache=True, **options))


F1 = npt.NDArray[np.float64]
F2 = npt.NDArray[np.float64]
I1 = npt.NDArray[np.int64]

# border modes (dCrgBorderMode*); UNSET: the contact point has no such option
NONE, EX_ZERO, EX_KEEP, REPEAT, REFLECT = 0, 1, 2, 3, 4
UNSET = -1

MAX_BORDER_ERROR = 1.0e-8  # [m] crgEvalz.c dMaxBorderError
VTAB = 200  # dCrgVTableStdSize: the v index table (positioned long sections)

# --- fp: floats -------------------------------------------------------------------------------
(
    F_U_FIRST,
    F_U_LAST,
    F_DU,  # channelU.info first, last, inc
    F_VI_FIRST,
    F_VI_LAST,
    F_VI_INC,  # channelV.info first, last, inc (the C API's v range)
    F_OFF_U,
    F_OFF_V,  # border offsets (0 when unset)
    F_SMOOTH_B,
    F_SMOOTH_E,  # smoothing zones (valid per I_SMOOTH_*)
    F_RES,  # CrgSurface.resolution
    F_CF,
    F_SF,
    F_CL,
    F_SL,  # cos/sin of the first and last heading
    F_BUCKET10,  # bucket size of the grid of every tenth node
    F_V_FIRST,
    F_V_LAST,  # first and last long section (CrgSurface.v_range)
    F_CLOSE2,
    F_FAR2,  # the contact point's history radii, squared
    F_DV_MIN,  # smallest long-section spacing
    F_UC_MIN,
    F_UC_MAX,  # a closed track's u range (util.uCloseMin/Max)
    F_TAB_MIN,
    F_TAB_RANGE,
) = range(25)  # the v index table's minVal and range
N_FP = 25

# --- ip: ints: a header, the v index table, then the bucket grid's int arrays -----------------
(
    I_N,
    I_NV,  # nodes of the reference line, long sections
    I_MODE_U,
    I_MODE_V,  # border modes (UNSET when the option is not set)
    I_SMOOTH_B,
    I_SMOOTH_E,  # smoothing zone options set (0/1)
    I_VPOS,  # 1: long sections by position (bisection in v)
    I_HAS_BANK,  # the road has banking (util.hasBank)
    I_CLOSED,  # the reference line is closed (util.uIsClosed)
    I_WRAP,  # ... and u wraps (option ref_line_continue: close track)
    I_VTAB,
) = range(11)  # the v index table is valid
(
    G_DENSE,
    G_KX0,
    G_KY0,
    G_NX,
    G_NY,  # a dense cell table over nx x ny buckets from (kx0, ky0)
    G_NB,
    G_KEYS,  # ... or nb sorted keys (x at ip[keys:], y at ip[keys + nb:])
    G_STARTS,
    G_MEMBERS,  # bucket b holds members starts[b] .. starts[b + 1]
    G_MXY,
    G_COUNT,
) = range(11)  # member coordinates in vb (x, then y), their number
GRID_INTS = 11
I_G1 = 11  # the grid of the nodes a fresh C API contact point scans
N_IP = I_G1 + GRID_INTS
I_TAB = N_IP  # ip[I_TAB:I_TAB + VTAB]: the v index table

# --- va: 1D floats, in this order: 7 node arrays (n), 12 cell arrays (n - 1), v nodes (nv) -------
NODE_ARRAYS = ('px', 'py', 'tx', 'ty', 'pt', 'ref_z', 'bank')
CELL_ARRAYS = ('ex', 'ey', 'ce', 'cx', 'cy', 'clen', 'ax', 'ay', 'da', 'bx', 'by', 'db')
# node k: P_k, T_k = P_{k+1} - P_{k-1} (end indices clipped), P_k . T_k, the reference z and bank;
# cell c (nodes c, c + 1): the chord's unit vector e and e x P_c, the chord C and |C|, the C API's
# A = P_{c+1} - P_{c-1}, A . C, B = P_{c+2} - P_c, B . C (ends clipped)
# --- vb: 1D floats: the grid's member coordinates ---------------------------------------------
# --- z2: the z grid (n, nv), channel means included (pycrg's CrgGrid.z) -------------------------
VA_REF_Z = 5  # va[5 n:6 n], va[6 n:7 n]: the reference z and bank


@nrt_free(inline="always")
def va_cells(n: int) -> int:
    """Offset in va of the cell arrays."""
    return 7 * n


@nrt_free(inline="always")
def va_vnodes(n: int) -> int:
    """Offset in va of the long sections' v."""
    return 7 * n + 12 * (n - 1)


# ================================================================================ uv -> z
@nrt_free(inline="always", error_model="numpy")
def uv2z_core(fp: F1, ip: I1, va: F1, z2: F2, u: float, v: float) -> tuple[bool, float]:
    """(True, z) where :func:`crg_uv2z` takes its plainest path (inside the core area of a
    numbered v axis, no smoothing, no wrap: the same operations), else (False, 0)."""
    n = ip[I_N]
    nv = ip[I_NV]
    u_first = fp[F_U_FIRST]
    u_inc = fp[F_DU]
    v_first = fp[F_VI_FIRST]
    v_inc = fp[F_VI_INC]
    if not (
        u_first <= u <= fp[F_U_LAST]
        and v_first <= v <= fp[F_VI_LAST]
        and ip[I_VPOS] == 0
        and ip[I_SMOOTH_B] == 0
        and ip[I_SMOOTH_E] == 0
        and (ip[I_WRAP] == 0 or fp[F_UC_MIN] <= u <= fp[F_UC_MAX])
    ):
        return False, 0.0
    frac_u = (u - u_first) / u_inc
    if not frac_u < n - 1.0:
        index_u = n - 2
        frac_u = 1.0
    else:
        index_u = int(frac_u)
        frac_u -= index_u
    frac_v = (v - v_first) / v_inc
    if not frac_v < nv - 1.0:
        index_v = nv - 2
        frac_v = 1.0
    else:
        index_v = int(frac_v)
        frac_v -= index_v
    z00 = z2[index_u, index_v]
    z10 = z2[index_u + 1, index_v] - z00
    z01 = z2[index_u, index_v + 1]
    z11 = z2[index_u + 1, index_v + 1] - (z10 + z01)
    z01 -= z00
    z = (z11 * frac_v + z10) * frac_u + z01 * frac_v + z00
    rz = VA_REF_Z * n
    z += va[rz + index_u] + frac_u * (va[rz + index_u + 1] - va[rz + index_u])
    if ip[I_HAS_BANK] != 0:
        bk = rz + n
        z += (va[bk + index_u] + frac_u * (va[bk + index_u + 1] - va[bk + index_u])) * v
    return True, z


@nrt_free(inline="always", error_model="numpy")
def _fold(frac: float, offset: float, size: float, inc: float, mode: int) -> float:
    """frac (of first + frac inc) folded into [0, size / inc] by repeat or reflect."""
    max_frac = size / inc
    if mode == REPEAT:
        frac = np.fmod(offset / inc, max_frac)
        if frac < 0.0:
            frac += max_frac
        return frac
    rep = math.floor(abs(offset / size))  # C: (int) of the quotient, then abs()
    frac = abs(frac) - rep * max_frac
    if np.fmod(rep, 2.0) != 0.0:
        frac = max_frac - frac
    return frac


@nrt_free(inline="always", error_model="numpy")
def _index(frac: float, size: int) -> tuple[int, float]:
    """The cell index and fraction of frac >= 0 on an axis of size nodes, the last cell closed
    ((size_t) of a NaN is past the end too, x86-64)."""
    if not frac < size - 1.0:
        return size - 2, 1.0
    i = int(frac)
    if i >= size - 1:
        return size - 2, 1.0
    return i, frac - i


@nrt_free(error_model="numpy")
def _v_positioned(fp: F1, ip: I1, va: F1, v_pos: float) -> tuple[int, float]:
    """The cell and fraction of v_pos on a positioned v axis: the index table's first guess,
    then the C API's bisection."""
    n = ip[I_N]
    nv = ip[I_NV]
    vb0 = va_vnodes(n)
    lo = 0
    hi = nv - 1
    if ip[I_VTAB] != 0:
        look = 0
        if v_pos > fp[F_TAB_MIN]:
            look = int((v_pos - fp[F_TAB_MIN]) / fp[F_TAB_RANGE] * (VTAB - 1))
        if look > VTAB - 1:
            look = VTAB - 1
        ctr = ip[I_TAB + look]
        if va[vb0 + ctr] <= v_pos:
            ctr += 1
        if ctr > VTAB - 1:  # sic: the table's size, not the axis'
            ctr = VTAB - 1
        if look > 0:
            lo = ip[I_TAB + look - 1]
            if lo >= ctr and lo > 0:
                lo -= 1
        if look < VTAB - 1:
            hi = ip[I_TAB + look + 1]
            if hi <= ctr and hi < nv - 1:
                hi += 1
    while True:
        mid = (hi + lo) // 2
        if mid <= lo:
            break
        if v_pos < va[vb0 + mid]:
            hi = mid
        else:
            lo = mid
    frac_v = (v_pos - va[vb0 + lo]) / (va[vb0 + lo + 1] - va[vb0 + lo])
    if frac_v > 1.0:
        frac_v = 1.0
    elif frac_v < 0.0:
        frac_v = 0.0
    return lo, frac_v


@nrt_free(error_model="numpy")
def crg_uv2z(fp: F1, ip: I1, va: F1, z2: F2, u: float, v: float) -> float:
    """z [m] at road coordinates (u, v) [m]: ``crgDataEvaluv2z`` (NaN where it returns 0)."""
    n = ip[I_N]
    nv = ip[I_NV]
    u_first = fp[F_U_FIRST]
    u_last = fp[F_U_LAST]
    u_inc = fp[F_DU]
    v_first = fp[F_VI_FIRST]
    v_last = fp[F_VI_LAST]
    v_inc = fp[F_VI_INC]
    ok, z = uv2z_core(fp, ip, va, z2, u, v)
    if ok:
        return z
    if u != u or v != v:
        return np.nan
    if ip[I_WRAP] != 0:  # crgEvalu2uvalid
        uc0 = fp[F_UC_MIN]
        uc1 = fp[F_UC_MAX]
        if u < uc0 or u > uc1:
            u = np.fmod(u - uc0, uc1 - uc0)
            u = u + uc0 if u > 0.0 else u + uc1
    index_u = 0
    index_v = 0
    calc_index = True
    in_core_u = True
    in_core_v = True
    calc_value = True
    calc_bank = True
    calc_smooth_base = 0
    calc_smooth = False
    z_offset = 0.0
    smooth_scale = 1.0
    smooth_base = 0.0
    mode_u = ip[I_MODE_U]
    if mode_u == UNSET:
        mode_u = NONE
    mode_v_opt = ip[I_MODE_V]
    border_v = EX_KEEP
    z = 0.0
    frac_u = (u - u_first) / u_inc
    if u < u_first or u > u_last:
        in_core_u = False
        if mode_u == NONE:
            return np.nan
        elif mode_u == EX_KEEP:
            if frac_u < 0.0:
                frac_u = 0.0
                calc_index = False
                calc_smooth_base = 1
            else:
                calc_smooth_base = 2
        elif mode_u == EX_ZERO:
            calc_value = False
            calc_bank = False
            calc_smooth_base = 1 if frac_u < 0.0 else 2
        elif mode_u == REPEAT or mode_u == REFLECT:
            frac_u = _fold(frac_u, u - u_first, u_last - u_first, u_inc, mode_u)
            in_core_u = True
            u = u_first + frac_u * u_inc
        z_offset += fp[F_OFF_U]
    if calc_index:
        if frac_u < 0.0:
            frac_u = 0.0
        index_u, frac_u = _index(frac_u, n)
    calc_index = True
    if ip[I_VPOS] == 0:
        # constantly spaced v axis (long sections numbered)
        frac_v = (v - v_first) / v_inc
        if v < v_first or v > v_last:
            in_core_v = False
            if mode_v_opt != UNSET:
                border_v = mode_v_opt
            if border_v == NONE:
                return np.nan
            elif border_v == EX_KEEP:
                if frac_v < 0.0:
                    frac_v = 0.0
                    calc_index = False
            elif border_v == EX_ZERO:
                calc_value = False
            elif border_v == REPEAT or border_v == REFLECT:
                if not v_last > v_first:  # an empty range (C: undefined behaviour)
                    return np.nan
                frac_v = _fold(frac_v, v - v_first, v_last - v_first, v_inc, border_v)
                in_core_v = True
                v = v_first + frac_v * v_inc
            z_offset += fp[F_OFF_V]
        if calc_index:
            if frac_v < 0.0:
                frac_v = 0.0
            index_v, frac_v = _index(frac_v, nv)
    else:
        # variably spaced v axis (long sections by position)
        v_pos = v
        if v_pos < v_first or v_pos > v_last:
            in_core_v = False
            border_v = EX_KEEP
            if abs(v_pos - v_first) < MAX_BORDER_ERROR:
                v_pos = v_first
            elif abs(v_pos - v_last) < MAX_BORDER_ERROR:
                v_pos = v_last
            else:
                if mode_v_opt != UNSET:
                    border_v = mode_v_opt
                if border_v == NONE:
                    return np.nan
                if border_v == EX_ZERO:
                    calc_value = False
            v_range = v_last - v_first
            if (border_v == REPEAT or border_v == REFLECT) and not v_range > 0.0:
                return np.nan
            if border_v == REPEAT:
                if v_pos > v_last:
                    v_pos = v_first + np.fmod(v_pos - v_last, v_range)
                elif v_pos < v_first:
                    v_pos = v_last + np.fmod(v_pos - v_first, v_range)
                in_core_v = True
                if abs(v_pos - v_first) < MAX_BORDER_ERROR:
                    v_pos = v_first
                elif abs(v_pos - v_last) < MAX_BORDER_ERROR:
                    v_pos = v_last
            elif border_v == REFLECT:
                if v_pos > v_last:
                    rem = np.fmod(v_pos - v_last, v_range)
                    rep = math.floor(abs((v_pos - v_last) / v_range))
                    v_pos = v_last - rem if np.fmod(rep, 2.0) == 0.0 else v_first + rem
                elif v_pos < v_first:
                    rem = np.fmod(v_pos - v_first, v_range)
                    rep = math.floor(abs((v_pos - v_first) / v_range))
                    v_pos = v_last + rem if np.fmod(rep, 2.0) != 0.0 else v_first - rem
                in_core_v = True
            z_offset += fp[F_OFF_V]
        index_v, frac_v = _v_positioned(fp, ip, va, v_pos)
    if calc_value:
        z00 = z2[index_u, index_v]
        z10 = z2[index_u + 1, index_v] - z00
        z01 = z2[index_u, index_v + 1]
        z11 = z2[index_u + 1, index_v + 1] - (z10 + z01)
        z01 -= z00
        z = (z11 * frac_v + z10) * frac_u + z01 * frac_v + z00
    rz = VA_REF_Z * n
    if ip[I_SMOOTH_B] != 0 or ip[I_SMOOTH_E] != 0:
        if in_core_u or calc_smooth_base != 0:
            if ip[I_SMOOTH_B] != 0:
                zone = fp[F_SMOOTH_B]
                if u - u_first <= zone:
                    smooth_scale = 0.0 if u < u_first else (u - u_first) / zone
                    calc_smooth_base = 1
                    calc_smooth = True
            if ip[I_SMOOTH_E] != 0:
                zone = fp[F_SMOOTH_E]
                if u_last - u <= zone:
                    smooth_scale = 0.0 if u > u_last else (u_last - u) / zone
                    calc_smooth_base = 2
                    calc_smooth = True
        if calc_smooth_base == 1:
            smooth_base += va[rz]
        elif calc_smooth_base == 2:
            smooth_base += va[rz + n - 1]
    if frac_u < 0.0:
        frac_u = 0.0
    elif frac_u > 1.0:
        frac_u = 1.0
    z += va[rz + index_u] + frac_u * (va[rz + index_u + 1] - va[rz + index_u])
    if calc_bank and ip[I_HAS_BANK] != 0:
        bk = rz + n
        b = va[bk + index_u] + frac_u * (va[bk + index_u + 1] - va[bk + index_u])
        if v < v_first:
            v = v_first
        elif v > v_last:
            v = v_last
        z += b * v
    if not in_core_u:
        if mode_u == EX_ZERO:
            z = z_offset
        elif mode_u == EX_KEEP:
            z += z_offset
    elif not in_core_v:
        if border_v == EX_ZERO:
            z = z_offset
        elif border_v == EX_KEEP:
            z += z_offset
    if calc_smooth:
        z = smooth_base + (z - smooth_base) * smooth_scale
    return z


# ================================================================================ the start node
@nrt_free(error_model="numpy")
def _bucket(ip: I1, G: int, kx: int, ky: int) -> tuple[int, int]:
    """The members (start, end) of bucket (kx, ky) of grid G (empty when it has none)."""
    st = ip[G + G_STARTS]
    if ip[G + G_DENSE] != 0:
        i = kx - ip[G + G_KX0]
        j = ky - ip[G + G_KY0]
        if i < 0 or j < 0 or i >= ip[G + G_NX] or j >= ip[G + G_NY]:
            return 0, 0
        c = i * ip[G + G_NY] + j
        return ip[st + c], ip[st + c + 1]
    nb = ip[G + G_NB]
    kxs = ip[G + G_KEYS]
    kys = kxs + nb
    lo = 0
    hi = nb
    while lo < hi:
        mid = (lo + hi) >> 1
        a = ip[kxs + mid]
        if a < kx or (a == kx and ip[kys + mid] < ky):
            lo = mid + 1
        else:
            hi = mid
    if lo < nb and ip[kxs + lo] == kx and ip[kys + lo] == ky:
        return ip[st + lo], ip[st + lo + 1]
    return 0, 0


@nrt_free(error_model="numpy")
def _grid_nearest(ip: I1, vb: F1, G: int, B: float, x: float, y: float) -> tuple[int, float]:
    """(node, d2) nearest to (x, y) among the members of the 3 x 3 buckets around it, the
    lowest index on a tie (-1, inf when they hold none). Buckets that cannot hold a node as
    near as the best so far are skipped."""
    ix = int(math.floor(x / B))
    iy = int(math.floor(y / B))
    mem = ip[G + G_MEMBERS]
    cnt = ip[G + G_COUNT]
    mx = ip[G + G_MXY]
    my = mx + cnt
    best = -1
    bd = np.inf
    for t in range(9):
        o = 4 if t == 0 else (t - 1 if t <= 4 else t)  # the centre bucket first
        kx = ix + o // 3 - 1
        ky = iy + o % 3 - 1
        gx = max(kx * B - x, 0.0, x - (kx + 1) * B)
        gy = max(ky * B - y, 0.0, y - (ky + 1) * B)
        if best >= 0 and gx * gx + gy * gy > bd * (1.0 + 1e-9) + 1e-300:
            continue
        a, b = _bucket(ip, G, kx, ky)
        for q in range(a, b):
            ex = vb[mx + q] - x
            ey = vb[my + q] - y
            d2 = ex * ex + ey * ey
            if d2 < bd or (d2 == bd and ip[mem + q] < best):
                bd = d2
                best = ip[mem + q]
    return best, bd


@nrt_free(error_model="numpy")
def capi_start(fp: F1, ip: I1, va: F1, vb: F1, x: float, y: float) -> int:
    """The node a fresh C API contact point starts its walk from: the nearest of the nodes
    0, 10, 20, ... (and the last), the lowest index on a tie; from the grid of those nodes
    when one is certainly nearest, else the C API's own scan."""
    n = ip[I_N]
    B = fp[F_BUCKET10]
    best, bd = _grid_nearest(ip, vb, I_G1, B, x, y)
    lim = 0.999 * B
    if best >= 0 and bd < lim * lim:
        return best
    index_min = 0
    dist2_min = 0.0
    i = 0
    while i < n:  # crgEvalxy2uvPtr's scan (size_t: fewer than 10 nodes -> node 0 only)
        ddx = x - va[i]
        ddy = y - va[n + i]
        d2 = ddx * ddx + ddy * ddy
        if d2 < dist2_min or i == 0:
            index_min = i
            dist2_min = d2
        if n >= 10 and i < n - 10:
            i += 10
        elif n < 10:
            break
        elif i < n - 1:
            i = n - 1
        else:
            break
    return index_min


# ================================================================================ xy -> uv
@nrt_free(error_model="numpy")
def capi_walk(fp: F1, ip: I1, va: F1, index_min: int, x: float, y: float) -> tuple[float, float, int]:
    """(u, v, indexP1) from the start node on: the rest of ``crgEvalxy2uvPtr``."""
    n = ip[I_N]
    closed = ip[I_CLOSED] != 0
    if index_min < 1:
        index_min = 1
    t_dprod = 0.0
    while True:
        ip1 = index_min + 1 if index_min + 1 < n else n - 1
        d = (x - va[index_min]) * (va[ip1] - va[index_min - 1]) + (y - va[n + index_min]) * (
            va[n + ip1] - va[n + index_min - 1]
        )
        if not d > 0.0:
            break
        if index_min < n - 1:
            index_min += 1
        elif closed:
            t_dprod = (x - va[0]) * (va[1] - va[0]) + (y - va[n]) * (va[n + 1] - va[n])
            if t_dprod <= 0.0:
                break
            index_min = 1
        else:
            break
    while True:
        im2 = index_min - 2 if index_min > 1 else 0
        x0 = va[im2]
        x1 = va[index_min - 1]
        x2 = va[index_min]
        y0 = va[n + im2]
        y1 = va[n + index_min - 1]
        y2 = va[n + index_min]
        xxx1 = x - x1
        x2x0 = x2 - x0
        yyy1 = y - y1
        y2y0 = y2 - y0
        d_prod = xxx1 * x2x0 + yyy1 * y2y0
        if not d_prod < 0.0:
            break
        if index_min > 1:
            index_min -= 1
        elif closed:
            if t_dprod != 0.0:
                break  # the last reference point already checked
            li = n - 1
            t_dprod = (x - va[li]) * (va[li] - va[li - 1]) + (y - va[n + li]) * (va[n + li] - va[n + li - 1])
            if t_dprod >= 0.0:
                break
            index_min = li
        else:
            break
    x2x1 = x2 - x1
    y2y1 = y2 - y1
    v = (x2x1 * yyy1 - y2y1 * xxx1) / math.sqrt(x2x1 * x2x1 + y2y1 * y2y1)
    ip1 = index_min + 1
    if ip1 >= n:
        ip1 = n - 1
    x3x1 = va[ip1] - x1
    y3y1 = va[n + ip1] - y1
    x2xx = x2 - x
    y2yy = y2 - y
    ta = d_prod / (x2x0 * x2x1 + y2y0 * y2y1)
    tb = (x3x1 * x2xx + y3y1 * y2yy) / (x3x1 * x2x1 + y3y1 * y2y1)
    du = ta / (ta + tb) * fp[F_DU]
    u = (index_min - 1) * fp[F_DU] + du + fp[F_U_FIRST]
    if closed and ip[I_MODE_U] == EX_ZERO:
        # sic: the C API asks whether option 1 (border mode u) has the value 1 (ex_zero) where it
        # means "ref line continue = close track"; the first and last continuations swapped too
        from_first = u > fp[F_UC_MAX]
        from_last = not from_first and u < fp[F_UC_MIN]
    else:
        from_first = u < fp[F_U_FIRST]
        from_last = not from_first and u > fp[F_U_LAST]
    if from_first:
        dx1 = x - va[0]
        dy1 = y - va[n]
        u = fp[F_U_FIRST] + dx1 * fp[F_CF] + dy1 * fp[F_SF]
        v = dy1 * fp[F_CF] - dx1 * fp[F_SF]
    elif from_last:
        dx1 = x - va[n - 1]
        dy1 = y - va[2 * n - 1]
        u = fp[F_U_LAST] + dx1 * fp[F_CL] + dy1 * fp[F_SL]
        v = dy1 * fp[F_CL] - dx1 * fp[F_SL]
    return u, v, ip1


@nrt_free(error_model="numpy")
def crg_xy2uv(fp: F1, ip: I1, va: F1, vb: F1, x: float, y: float) -> tuple[float, float]:
    """(u, v) [m] of (x, y) [m]: ``crgEvalxy2uvPtr`` on a fresh contact point (NaN for a
    non-finite point)."""
    if not (math.isfinite(x) and math.isfinite(y)):
        return np.nan, np.nan
    u, v, _ = capi_walk(fp, ip, va, capi_start(fp, ip, va, vb, x, y), x, y)
    return u, v


@nrt_free(error_model="numpy")
def crg_height(fp: F1, ip: I1, va: F1, vb: F1, z2: F2, x: float, y: float) -> float:
    """z [m] at inertial (x, y) [m]: ``crgEvalxy2z`` on a fresh contact point (NaN where the
    border mode gives none, or for a non-finite point)."""
    if not (math.isfinite(x) and math.isfinite(y)):
        return np.nan
    u, v, _ = capi_walk(fp, ip, va, capi_start(fp, ip, va, vb, x, y), x, y)
    return crg_uv2z(fp, ip, va, z2, u, v)
