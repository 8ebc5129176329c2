"""OpenCRG road evaluation compiled: the ASAM C API's uv -> z, xy -> uv and sections along lines.

The arrays come from ``tire_enveloping.io.crg.CrgSurface.kernel_spec`` (the file read and its
modifiers applied by the C API through pycrg); this module only computes, one for one with the
C API 1.2.0 sources (``third_party/opencrg-c-api/src``):

* :func:`uv_z` is ``crgDataEvaluv2z`` (border modes, offsets, smoothing zones, closed-track u,
  slope and banking, the constant- and variable-spacing v paths);
* :func:`xy_uv` is ``crgEvalxy2uvPtr`` for a fresh contact point, except that its search starts
  at the nearest reference-line node (a bucket grid) instead of the nearest of every 10th node:
  the same answer wherever the mapping is unique;
* :func:`section` gives a straight line's breakpoints at every crossing of the road's cross
  sections (node lines, continued beyond the ends where u repeats) and long sections, in
  closed form from that geometry, and the heights there (see ``io/_crg_section.py``, the
  numpy reference of the same algorithm, and ``docs/enveloping_3d.md``).

Layout (``KIND_CRG``): ``fp`` floats (F_* below), ``ip`` ints (I_* below, then the bucket grid's
CSR: starts, node indices), ``va`` = [x, y, z_ref, bank of the n nodes, v of the nv long
sections], ``z2`` the (n, nv) grid relative to the reference line.
"""
from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

F1 = npt.NDArray[np.float64]
F2 = npt.NDArray[np.float64]
I1 = npt.NDArray[np.int64]

NONE, EX_ZERO, EX_KEEP, REPEAT, REFLECT = 0, 1, 2, 3, 4
(F_U0, F_U1, F_DU, F_V0, F_V1, F_VINC, F_CF, F_SF, F_CL, F_SL, F_OFFU, F_OFFV, F_SMB, F_SME,
 F_UCMIN, F_UCMAX, F_B, F_BX, F_BY, F_RES, F_TMIN, F_TRANGE) = range(22)
N_F = 22
(I_N, I_NV, I_MU, I_MV, I_CLOSED, I_CLOSE_TRACK, I_BANK, I_VCONST, I_NBX, I_NBY, I_OFFU, I_OFFV,
 I_SMB, I_SME, I_VTAB) = range(15)
VTAB = 200           # the C API's v index table (dCrgVTableStdSize), after the header in ip
N_I = 15 + VTAB
TWIN = 1e-7          # [m] half width of the step a section puts at a height jump
DEDUP = 1e-9         # [m] breakpoints closer than this are one
MAX_BORDER_ERROR = 1e-8


@njit(cache=True)
def _trunc(x: float) -> int:
    return int(x)          # C's (int) conversion: towards zero


@njit(cache=True)
def uv_z(fp: F1, ip: I1, va: F1, z2: F2, u: float, v: float) -> float:
    """z [m] at (u, v) [m]: ``crgDataEvaluv2z``; NaN where the C API returns no value."""
    n = ip[I_N]
    nv = ip[I_NV]
    refz = va[2 * n:3 * n]
    bank_ = va[3 * n:4 * n]
    vd = va[4 * n:4 * n + nv]
    first, last, inc = fp[F_U0], fp[F_U1], fp[F_DU]
    vfirst, vlast, vinc = fp[F_V0], fp[F_V1], fp[F_VINC]
    if u != u or v != v:
        return math.nan
    index_u = 0
    index_v = 0
    calc_index = True
    in_u = True
    in_v = True
    calc_value = True
    calc_bank = True
    calc_smooth_base = 0
    calc_smooth = False
    z_offset = 0.0
    smooth_scale = 1.0
    smooth_base = 0.0
    mode_u = NONE
    mode_v = EX_KEEP
    z = 0.0
    if ip[I_CLOSED] == 1 and ip[I_CLOSE_TRACK] == 1:
        umin, umax = fp[F_UCMIN], fp[F_UCMAX]
        if u < umin or u > umax:
            u = np.fmod(u - umin, umax - umin)
            u = u + umin if u > 0.0 else u + umax
    frac_u = (u - first) / inc
    if u < first or u > last:
        in_u = False
        mode_u = ip[I_MU]
        if mode_u == NONE:
            return math.nan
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
        elif mode_u == REPEAT:
            max_frac = (last - first) / inc
            frac_u = np.fmod((u - first) / inc, max_frac)
            if frac_u < 0.0:
                frac_u += max_frac
            in_u = True
            u = first + frac_u * inc
        elif mode_u == REFLECT:
            size = last - first
            max_frac = size / inc
            rep = _trunc((u - first) / size)
            frac_u = abs(frac_u)
            frac_u -= abs(rep) * max_frac
            if abs(rep) % 2 == 1:
                frac_u = max_frac - frac_u
            in_u = True
            u = first + frac_u * inc
        if ip[I_OFFU] == 1:
            z_offset += fp[F_OFFU]
    if calc_index:
        if frac_u < 0.0:
            frac_u = 0.0
        index_u = int(frac_u)
        if index_u >= n - 1:
            index_u = n - 2
            frac_u = 1.0
        else:
            frac_u -= index_u
    calc_index = True
    frac_v = 0.0
    if ip[I_VCONST] == 1:
        frac_v = (v - vfirst) / vinc
        if v < vfirst or v > vlast:
            in_v = False
            mode_v = ip[I_MV]
            if mode_v == NONE:
                return math.nan
            elif mode_v == EX_KEEP:
                if frac_v < 0.0:
                    frac_v = 0.0
                    calc_index = False
            elif mode_v == EX_ZERO:
                calc_value = False
            elif mode_v == REPEAT:
                max_frac = (vlast - vfirst) / vinc
                if not max_frac > 0.0:         # an empty core (C: undefined behaviour)
                    return math.nan
                frac_v = np.fmod((v - vfirst) / vinc, max_frac)
                if frac_v < 0.0:
                    frac_v += max_frac
                in_v = True
                v = vfirst + frac_v * vinc
            elif mode_v == REFLECT:
                size = vlast - vfirst
                if not size > 0.0:
                    return math.nan
                max_frac = size / vinc
                rep = _trunc((v - vfirst) / size)
                frac_v = abs(frac_v)
                frac_v -= abs(rep) * max_frac
                if abs(rep) % 2 == 1:
                    frac_v = max_frac - frac_v
                in_v = True
                v = vfirst + frac_v * vinc
            if ip[I_OFFV] == 1:
                z_offset += fp[F_OFFV]
        if calc_index:
            if frac_v < 0.0:
                frac_v = 0.0
            index_v = int(frac_v)
            if index_v >= nv - 1:
                index_v = nv - 2
                frac_v = 1.0
            else:
                frac_v -= index_v
    else:
        vpos = v
        if vpos < vfirst or vpos > vlast:
            in_v = False
            mode_v = EX_KEEP
            if abs(vpos - vfirst) < MAX_BORDER_ERROR:
                vpos = vfirst
            elif abs(vpos - vlast) < MAX_BORDER_ERROR:
                vpos = vlast
            else:
                mode_v = ip[I_MV]
                if mode_v == NONE:
                    return math.nan
                if mode_v == EX_ZERO:
                    calc_value = False
            if (mode_v == REPEAT or mode_v == REFLECT) and not vlast > vfirst:
                return math.nan
            if mode_v == REPEAT:
                vr = vlast - vfirst
                if vpos > vlast:
                    vpos = vfirst + np.fmod(vpos - vlast, vr)
                elif vpos < vfirst:
                    vpos = vlast + np.fmod(vpos - vfirst, vr)
                in_v = True
                if abs(vpos - vfirst) < MAX_BORDER_ERROR:
                    vpos = vfirst
                elif abs(vpos - vlast) < MAX_BORDER_ERROR:
                    vpos = vlast
            elif mode_v == REFLECT:
                vr = vlast - vfirst
                if vpos > vlast:
                    rem = np.fmod(vpos - vlast, vr)
                    rep = _trunc((vpos - vlast) / vr)
                    vpos = vlast - rem if abs(rep) % 2 == 0 else vfirst + rem
                elif vpos < vfirst:
                    rem = np.fmod(vpos - vfirst, vr)
                    rep = _trunc((vpos - vfirst) / vr)
                    vpos = vlast + rem if abs(rep) % 2 == 1 else vfirst - rem
                in_v = True
            if ip[I_OFFV] == 1:
                z_offset += fp[F_OFFV]
        lo = 0
        hi = nv - 1
        if ip[I_VTAB] == 1:                    # the C API's first guess from its index table
            tab = ip[15:15 + VTAB]
            look = 0
            if vpos > fp[F_TMIN]:
                look = int((vpos - fp[F_TMIN]) / fp[F_TRANGE] * (VTAB - 1))
            if look > VTAB - 1:
                look = VTAB - 1
            ctr = tab[look]
            if vd[ctr] <= vpos:
                ctr += 1
            if ctr > VTAB - 1:
                ctr = VTAB - 1
            if look > 0:
                lo = tab[look - 1]
                if lo >= ctr and lo > 0:
                    lo -= 1
            if look < VTAB - 1:
                hi = tab[look + 1]
                if hi <= ctr and hi < nv - 1:
                    hi += 1
        while True:
            ctr = (hi + lo) // 2
            if ctr <= lo:
                break
            if vpos < vd[ctr]:
                hi = ctr
            else:
                lo = ctr
        index_v = lo
        frac_v = (vpos - vd[lo]) / (vd[lo + 1] - vd[lo])
        if frac_v > 1.0:
            frac_v = 1.0
        elif frac_v < 0.0:
            frac_v = 0.0
    if calc_value:
        z00 = z2[index_u, index_v]
        z10 = z2[index_u + 1, index_v] - z00
        z01 = z2[index_u, index_v + 1]
        z11 = z2[index_u + 1, index_v + 1] - (z10 + z01)
        z01 -= z00
        z = (z11 * frac_v + z10) * frac_u + z01 * frac_v + z00
    if ip[I_SMB] == 1 or ip[I_SME] == 1:
        if in_u or calc_smooth_base != 0:
            if ip[I_SMB] == 1:
                zone = fp[F_SMB]
                if u - first <= zone:
                    smooth_scale = 0.0 if u < first else (u - first) / zone
                    calc_smooth_base = 1
                    calc_smooth = True
            if ip[I_SME] == 1:
                zone = fp[F_SME]
                if last - u <= zone:
                    smooth_scale = 0.0 if u > last else (last - u) / zone
                    calc_smooth_base = 2
                    calc_smooth = True
        if calc_smooth_base == 1:
            smooth_base += refz[0]
        elif calc_smooth_base == 2:
            smooth_base += refz[n - 1]
    if frac_u < 0.0:
        frac_u = 0.0
    elif frac_u > 1.0:
        frac_u = 1.0
    z += refz[index_u] + frac_u * (refz[index_u + 1] - refz[index_u])
    if ip[I_BANK] == 1 and calc_bank:
        b = bank_[index_u] + frac_u * (bank_[index_u + 1] - bank_[index_u])
        if v < vfirst:
            v = vfirst
        elif v > vlast:
            v = vlast
        z += b * v
    if not in_u:
        if mode_u == EX_ZERO:
            z = z_offset
        elif mode_u == EX_KEEP:
            z += z_offset
    elif not in_v:
        if mode_v == EX_ZERO:
            z = z_offset
        elif mode_v == EX_KEEP:
            z += z_offset
    if calc_smooth:
        z = smooth_base + (z - smooth_base) * smooth_scale
    return z


@njit(cache=True)
def nearest_node(fp: F1, ip: I1, va: F1, x: float, y: float) -> int:
    """The reference-line node nearest to (x, y): the bucket grid's 3 x 3 neighbourhood (the
    answer when it lies within one bucket size), else all nodes."""
    n = ip[I_N]
    px = va[0:n]
    py = va[n:2 * n]
    B, nbx, nby = fp[F_B], ip[I_NBX], ip[I_NBY]
    starts = ip[N_I:N_I + nbx * nby + 1]
    idx = ip[N_I + nbx * nby + 1:]
    bx = int(math.floor((x - fp[F_BX]) / B))
    by = int(math.floor((y - fp[F_BY]) / B))
    best = -1
    best_d = math.inf
    r_max = max(nbx, nby)
    for r in range(0, r_max + 1):      # rings of buckets around the point's own
        for i in range(bx - r, bx + r + 1):
            if i < 0 or i >= nbx:
                continue
            ring_only = i != bx - r and i != bx + r
            j = by - r
            while j <= by + r:
                if 0 <= j < nby:
                    cell = i * nby + j
                    for q in range(starts[cell], starts[cell + 1]):
                        k = idx[q]
                        d = (px[k] - x) ** 2 + (py[k] - y) ** 2
                        if d < best_d or (d == best_d and k < best):
                            best_d = d
                            best = k
                j = j + 2 * r if (ring_only and r > 0 and j == by - r) else j + 1
        if best >= 0 and best_d <= (r * B) ** 2:
            return best        # nothing beyond r buckets' distance can be nearer
        if r >= 8:
            break
    for k in range(n):
        d = (px[k] - x) ** 2 + (py[k] - y) ** 2
        if d < best_d:
            best_d = d
            best = k
    return best


@njit(cache=True)
def xy_uv(fp: F1, ip: I1, va: F1, x: float, y: float) -> tuple[float, float, int]:
    """(u, v) [m] of (x, y) [m] and the C API's final interval index (``indexMin``):
    ``crgEvalxy2uvPtr`` of a fresh contact point, its search started at the nearest node."""
    n = ip[I_N]
    px = va[0:n]
    py = va[n:2 * n]
    if x != x or y != y:
        return math.nan, math.nan, -1
    closed = ip[I_CLOSED] == 1
    index_min = nearest_node(fp, ip, va, x, y)
    if index_min < 1:
        index_min = 1
    t_dprod = 0.0
    guard = 0
    while guard < 4 * n:
        guard += 1
        ip1 = index_min + 1 if index_min + 1 < n else n - 1
        dprod = ((x - px[index_min]) * (px[ip1] - px[index_min - 1])
                 + (y - py[index_min]) * (py[ip1] - py[index_min - 1]))
        if dprod > 0.0:
            if index_min < n - 1:
                index_min += 1
            elif closed:
                t_dprod = (x - px[0]) * (px[1] - px[0]) + (y - py[0]) * (py[1] - py[0])
                if t_dprod <= 0.0:
                    break
                index_min = 1
            else:
                break
        else:
            break
    x0 = x1 = x2 = y0 = y1 = y2 = 0.0
    dprod = 0.0
    guard = 0
    while guard < 4 * n:
        guard += 1
        m2 = index_min - 2 if index_min > 1 else 0
        x0, x1, x2 = px[m2], px[index_min - 1], px[index_min]
        y0, y1, y2 = py[m2], py[index_min - 1], py[index_min]
        dprod = (x - x1) * (x2 - x0) + (y - y1) * (y2 - y0)
        if dprod < 0.0:
            if index_min > 1:
                index_min -= 1
            elif closed:
                if t_dprod != 0.0:
                    break
                li = n - 1
                t_dprod = (x - px[li]) * (px[li] - px[li - 1]) + (y - py[li]) * (py[li] - py[li - 1])
                if t_dprod >= 0.0:
                    break
                index_min = li
            else:
                break
        else:
            break
    x2x1 = x2 - x1
    y2y1 = y2 - y1
    xxx1 = x - x1
    yyy1 = y - y1
    v = (x2x1 * yyy1 - y2y1 * xxx1) / math.sqrt(x2x1 * x2x1 + y2y1 * y2y1)
    ip1 = index_min + 1 if index_min + 1 < n else n - 1
    x3x1 = px[ip1] - x1
    y3y1 = py[ip1] - y1
    ta = dprod / ((x2 - x0) * x2x1 + (y2 - y0) * y2y1)
    tb = (x3x1 * (x2 - x) + y3y1 * (y2 - y)) / (x3x1 * x2x1 + y3y1 * y2y1)
    du = ta / (ta + tb) * fp[F_DU]
    u = (index_min - 1) * fp[F_DU] + du + fp[F_U0]
    lo, hi = fp[F_U0], fp[F_U1]
    if ip[I_MU] == EX_ZERO and closed:   # sic: the C API tests option 1 (border mode u) for the
        lo, hi = fp[F_UCMIN], fp[F_UCMAX]  # value 1 (ex_zero) where it means "close the track"
    if u < lo:
        dx1, dy1 = x - px[0], y - py[0]
        u = fp[F_U0] + dx1 * fp[F_CF] + dy1 * fp[F_SF]
        v = dy1 * fp[F_CF] - dx1 * fp[F_SF]
    elif u > hi:
        dx1, dy1 = x - px[n - 1], y - py[n - 1]
        u = fp[F_U1] + dx1 * fp[F_CL] + dy1 * fp[F_SL]
        v = dy1 * fp[F_CL] - dx1 * fp[F_SL]
    return u, v, index_min


@njit(cache=True)
def xy_z(fp: F1, ip: I1, va: F1, z2: F2, x: float, y: float) -> float:
    """z [m] at (x, y) [m]: ``crgEvalxy2z`` (a fresh contact point); NaN where there is none."""
    u, v, _ = xy_uv(fp, ip, va, x, y)
    return uv_z(fp, ip, va, z2, u, v)


# --- sections -------------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _node(fp: F1, ip: I1, va: F1, k: int) -> tuple[float, float, float, float]:
    """P_k and T_k of extended node index k (virtual nodes continue the line straight)."""
    n = ip[I_N]
    if 0 <= k <= n - 1:
        kp = k + 1 if k + 1 < n else n - 1
        km = k - 1 if k > 0 else 0
        return va[k], va[n + k], va[kp] - va[km], va[n + kp] - va[n + km]
    if k < 0:
        d = k * fp[F_DU]
        return va[0] + d * fp[F_CF], va[n] + d * fp[F_SF], fp[F_CF], fp[F_SF]
    d = (k - (n - 1)) * fp[F_DU]
    return va[n - 1] + d * fp[F_CL], va[2 * n - 1] + d * fp[F_SL], fp[F_CL], fp[F_SL]


@njit(cache=True, inline="always")
def _frame(fp: F1, ip: I1, va: F1, c: int) -> tuple[float, float, float, float]:
    """Origin and unit chord of extended cell c (v is the signed distance from it)."""
    n = ip[I_N]
    if 0 <= c <= n - 2:
        cx = va[c + 1] - va[c]
        cy = va[n + c + 1] - va[n + c]
        ln = math.sqrt(cx * cx + cy * cy)
        return va[c], va[n + c], cx / ln, cy / ln
    if c < 0:
        return va[0], va[n], fp[F_CF], fp[F_SF]
    return va[n - 1], va[2 * n - 1], fp[F_CL], fp[F_SL]


@njit(cache=True)
def _uv_cell(fp: F1, ip: I1, va: F1, c: int, x: float, y: float) -> tuple[float, float]:
    """(u, v) of a point in extended cell c, by the C API's formulas for that interval."""
    n = ip[I_N]
    if 0 <= c <= n - 2:
        i0 = c - 1 if c > 0 else 0
        i3 = c + 2 if c + 2 < n else n - 1
        x1, y1, x2, y2 = va[c], va[n + c], va[c + 1], va[n + c + 1]
        xxx1, yyy1 = x - x1, y - y1
        x2x1, y2y1 = x2 - x1, y2 - y1
        v = (x2x1 * yyy1 - y2y1 * xxx1) / math.sqrt(x2x1 * x2x1 + y2y1 * y2y1)
        x2x0, y2y0 = x2 - va[i0], y2 - va[n + i0]
        x3x1, y3y1 = va[i3] - x1, va[n + i3] - y1
        ta = (xxx1 * x2x0 + yyy1 * y2y0) / (x2x0 * x2x1 + y2y0 * y2y1)
        tb = (x3x1 * (x2 - x) + y3y1 * (y2 - y)) / (x3x1 * x2x1 + y3y1 * y2y1)
        u = c * fp[F_DU] + ta / (ta + tb) * fp[F_DU] + fp[F_U0]
        if not ((c == 0 and u < fp[F_U0]) or (c == n - 2 and u > fp[F_U1])):
            return u, v
    if c <= 0:
        dx, dy = x - va[0], y - va[n]
        return fp[F_U0] + dx * fp[F_CF] + dy * fp[F_SF], dy * fp[F_CF] - dx * fp[F_SF]
    dx, dy = x - va[n - 1], y - va[2 * n - 1]
    return fp[F_U1] + dx * fp[F_CL] + dy * fp[F_SL], dy * fp[F_CL] - dx * fp[F_SL]


@njit(cache=True, inline="always")
def _vrep(fp: F1, ip: I1) -> bool:
    """Whether the long sections repeat beyond the border (a v border mode repeating a
    non-empty core range)."""
    return (ip[I_MV] == REPEAT or ip[I_MV] == REFLECT) and fp[F_V1] > fp[F_V0]


@njit(cache=True, inline="always")
def _vline(fp: F1, ip: I1, vd: F1, j: int) -> float:
    """v of long-section line j: the nodes, and their images where v repeats or reflects."""
    nv, mode = ip[I_NV], ip[I_MV]
    W = fp[F_V1] - fp[F_V0]
    if not _vrep(fp, ip):
        return vd[j]
    if mode == REPEAT:
        nb = nv - 1
        p = j // nb
        return vd[j - p * nb] + p * W
    if mode == REFLECT:
        nb = 2 * (nv - 1)
        p = j // nb
        loc = j - p * nb
        base = vd[loc] if loc <= nv - 1 else 2.0 * fp[F_V1] - vd[nb - loc]
        return base + p * 2.0 * W
    return vd[j]


@njit(cache=True)
def _vline_above(fp: F1, ip: I1, vd: F1, lo: float) -> int:
    """Smallest j whose line lies above lo (for non-repeating modes, in 0..nv)."""
    nv, mode = ip[I_NV], ip[I_MV]
    rep = _vrep(fp, ip)
    if rep:
        nb = nv - 1 if mode == REPEAT else 2 * (nv - 1)
        period = (fp[F_V1] - fp[F_V0]) * (1.0 if mode == REPEAT else 2.0)
        p = int(math.floor((lo - fp[F_V0]) / period))
        a, b = (p - 1) * nb, (p + 2) * nb
    else:
        a, b = 0, nv
    while a < b:                       # first j in [a, b) with line(j) > lo
        mid = (a + b) // 2
        if (rep or mid < nv) and _vline(fp, ip, vd, mid) > lo:
            b = mid
        else:
            a = mid + 1
    return a


@njit(cache=True, inline="always")
def _u_jump(fp: F1, ip: I1, k: int) -> bool:
    n, mode = ip[I_N], ip[I_MU]
    if mode == REPEAT:
        return k % (n - 1) == 0
    if mode == NONE or mode == EX_ZERO or (ip[I_OFFU] == 1 and fp[F_OFFU] != 0.0):
        return k == 0 or k == n - 1
    return False


@njit(cache=True, inline="always")
def _v_jump(fp: F1, ip: I1, j: int, vj: float) -> bool:
    nv, mode = ip[I_NV], ip[I_MV]
    if mode == REPEAT:
        return j % (nv - 1) == 0
    if mode == NONE or mode == EX_ZERO or (ip[I_OFFV] == 1 and fp[F_OFFV] != 0.0):
        return abs(vj - fp[F_V0]) < 1e-9 or abs(vj - fp[F_V1]) < 1e-9   # the C API's core edges
    return False


@njit(cache=True)
def section_size(fp: F1, s_lo: float, s_hi: float) -> int:
    """Room for a section of [s_lo, s_hi]: node lines at >= du/4 apart along the line, long
    sections, a twin per crossing; the sampled fallback fits too."""
    L = max(s_hi - s_lo, 0.0)
    return 3 * (int(math.ceil(L / (0.25 * fp[F_DU]))) + int(math.ceil(L / fp[F_RES])) + 8) + 8


@njit(cache=True)
def _sampled(fp: F1, ip: I1, va: F1, z2: F2, x0: float, y0: float, hx: float, hy: float,
             s_lo: float, s_hi: float, s_out: F1, z_out: F1) -> int:
    m = max(2, int(math.ceil((s_hi - s_lo) / fp[F_RES])) + 1)
    for i in range(m):
        s = s_lo + (s_hi - s_lo) * i / (m - 1) if i < m - 1 else s_hi
        s_out[i] = s
        z_out[i] = xy_z(fp, ip, va, z2, x0 + s * hx, y0 + s * hy)
    return m


@njit(cache=True)
def section(fp: F1, ip: I1, va: F1, z2: F2, x0: float, y0: float, hx: float, hy: float,
            s_lo: float, s_hi: float, s_out: F1, z_out: F1) -> int:
    """The road along (x0 + s hx, y0 + s hy), s in [s_lo, s_hi]: breakpoints at every crossing
    of its cross and long sections into s_out, the heights into z_out; returns their number.
    Sampled at the resolution where the crossings do not form one monotone run (a region where
    xy -> uv is not unique, a closed track's seam) or a point is not finite."""
    n, nv = ip[I_N], ip[I_NV]
    cap = s_out.size
    if not (s_hi > s_lo) or x0 != x0 or y0 != y0 or hx != hx or hy != hy:
        s_out[0] = s_lo
        z_out[0] = xy_z(fp, ip, va, z2, x0 + s_lo * hx, y0 + s_lo * hy)
        return 1
    xs, ys = x0 + s_lo * hx, y0 + s_lo * hy
    u0_, v0_, index_min = xy_uv(fp, ip, va, xs, ys)
    if u0_ != u0_:
        return _sampled(fp, ip, va, z2, x0, y0, hx, hy, s_lo, s_hi, s_out, z_out)
    c = index_min - 1
    if u0_ < fp[F_U0]:
        c = min(-1, int(math.floor((u0_ - fp[F_U0]) / fp[F_DU])))
    elif u0_ > fp[F_U1]:
        c = n - 1 + max(0, int(math.floor((u0_ - fp[F_U1]) / fp[F_DU])))
    closed = ip[I_CLOSED] == 1
    if closed and (c <= 0 or c >= n - 2):
        return _sampled(fp, ip, va, z2, x0, y0, hx, hy, s_lo, s_hi, s_out, z_out)
    repeat_u = ip[I_MU] == REPEAT or ip[I_MU] == REFLECT
    vd = va[4 * n:4 * n + nv]
    u_buf = np.empty(cap)
    v_buf = np.empty(cap)
    # which way the line leaves cell c
    pxf, pyf, txf, tyf = _node(fp, ip, va, c + 1)
    pxb, pyb, txb, tyb = _node(fp, ip, va, c)
    htf = txf * hx + tyf * hy
    htb = txb * hx + tyb * hy
    sf = ((pxf - x0) * txf + (pyf - y0) * tyf) / htf if htf != 0.0 else math.inf
    sb = ((pxb - x0) * txb + (pyb - y0) * tyb) / htb if htb != 0.0 else math.inf
    fwd = htf > 0.0 and sf < s_hi
    bwd = htb < 0.0 and sb < s_hi
    d = 0
    if fwd or bwd:
        d = 1 if fwd and (not bwd or sf <= sb) else -1
    k = c + 1 if d >= 0 else c
    np_ = 0
    s_out[0] = s_lo
    u_buf[0], v_buf[0] = _uv_cell(fp, ip, va, c, xs, ys)
    np_ = 1
    s_enter = s_lo
    j_cur = 0
    have_j = False
    while True:
        s_k = math.inf
        if d != 0:
            pxk, pyk, txk, tyk = _node(fp, ip, va, k)
            htk = txk * hx + tyk * hy
            if d * htk <= 0.0:
                return _sampled(fp, ip, va, z2, x0, y0, hx, hy, s_lo, s_hi, s_out, z_out)
            s_k = ((pxk - x0) * txk + (pyk - y0) * tyk) / htk
            if s_k < s_enter - 1e-9:
                return _sampled(fp, ip, va, z2, x0, y0, hx, hy, s_lo, s_hi, s_out, z_out)
        s_exit = s_k if s_k < s_hi else s_hi
        # long sections crossed inside cell c, in s order
        ox, oy, ex, ey = _frame(fp, ip, va, c)
        v0 = ex * (y0 - oy) - ey * (x0 - ox)
        g = ex * hy - ey * hx
        va_, vb_ = v0 + s_enter * g, v0 + s_exit * g
        if va_ != vb_:
            lo, hi = min(va_, vb_), max(va_, vb_)
            rep_v = _vrep(fp, ip)
            if not have_j:
                j_cur = _vline_above(fp, ip, vd, lo)
                have_j = True
            else:                      # from the last cell's: first line above lo
                while (rep_v or j_cur > 0) and _vline(fp, ip, vd, j_cur - 1) > lo:
                    j_cur -= 1
                while (rep_v or j_cur < nv) and _vline(fp, ip, vd, j_cur) <= lo:
                    j_cur += 1
            j_lo = j_cur
            j_hi = j_lo
            while (rep_v or j_hi < nv) and _vline(fp, ip, vd, j_hi) < hi:
                j_hi += 1
            cnt = j_hi - j_lo
            if np_ + 3 * cnt + 8 > cap:
                return _sampled(fp, ip, va, z2, x0, y0, hx, hy, s_lo, s_hi, s_out, z_out)
            for q in range(cnt):
                j = j_lo + q if g > 0.0 else j_hi - 1 - q
                vj = _vline(fp, ip, vd, j)
                sq = (vj - v0) / g
                if _v_jump(fp, ip, j, vj):
                    for sgn in (-1.0, 1.0):
                        st = sq + sgn * TWIN
                        if s_lo < st < s_hi:
                            s_out[np_] = st
                            u_buf[np_], v_buf[np_] = _uv_cell(fp, ip, va, c, x0 + st * hx, y0 + st * hy)
                            np_ += 1
                else:
                    s_out[np_] = sq
                    u_buf[np_] = _uv_cell(fp, ip, va, c, x0 + sq * hx, y0 + sq * hy)[0]
                    v_buf[np_] = vj
                    np_ += 1
        if s_k >= s_hi:
            break
        if closed and (k <= 0 or k >= n - 1):
            return _sampled(fp, ip, va, z2, x0, y0, hx, hy, s_lo, s_hi, s_out, z_out)
        if np_ + 8 > cap:
            return _sampled(fp, ip, va, z2, x0, y0, hx, hy, s_lo, s_hi, s_out, z_out)
        c_next = c + d
        if repeat_u or 0 <= k <= n - 1:
            if _u_jump(fp, ip, k):
                st = s_k - TWIN
                if st > s_lo:
                    s_out[np_] = st
                    u_buf[np_], v_buf[np_] = _uv_cell(fp, ip, va, c, x0 + st * hx, y0 + st * hy)
                    np_ += 1
                st = s_k + TWIN
                if st < s_hi:
                    s_out[np_] = st
                    u_buf[np_], v_buf[np_] = _uv_cell(fp, ip, va, c_next, x0 + st * hx, y0 + st * hy)
                    np_ += 1
            else:
                s_out[np_] = s_k
                u_buf[np_] = fp[F_U0] + k * fp[F_DU]
                v_buf[np_] = v0 + s_k * g
                np_ += 1
        c = c_next
        k += d
        s_enter = s_k
    s_out[np_] = s_hi
    u_buf[np_], v_buf[np_] = _uv_cell(fp, ip, va, c, x0 + s_hi * hx, y0 + s_hi * hy)
    np_ += 1
    # in order (a twin may pass a crossing within TWIN of it), one point per DEDUP
    ordered = True
    for i in range(1, np_):
        if s_out[i] < s_out[i - 1]:
            ordered = False
            break
    if not ordered:
        o = np.argsort(s_out[:np_], kind='mergesort')
        s_out[:np_] = s_out[:np_][o]
        u_buf[:np_] = u_buf[:np_][o]
        v_buf[:np_] = v_buf[:np_][o]
    m = 1
    for i in range(1, np_ - 1):
        if s_out[i] - s_out[m - 1] > DEDUP and s_hi - s_out[i] > DEDUP:
            s_out[m], u_buf[m], v_buf[m] = s_out[i], u_buf[i], v_buf[i]
            m += 1
    s_out[m], u_buf[m], v_buf[m] = s_out[np_ - 1], u_buf[np_ - 1], v_buf[np_ - 1]
    m += 1
    for i in range(m):
        z_out[i] = uv_z(fp, ip, va, z2, u_buf[i], v_buf[i])
    return m
