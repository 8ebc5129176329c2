"""OpenCRG road evaluation compiled: the ASAM C API's uv -> z, xy -> uv and sections along lines.

The arrays come from ``tire_enveloping.io.crg.CrgSurface.kernel_spec`` (the file read and its
modifiers applied by the C API through pycrg); this module only computes, one for one with the
C API 1.2.0 sources (``third_party/opencrg-c-api/src``):

* :func:`uv_z` is ``crgDataEvaluv2z`` (border modes, offsets, smoothing zones, closed-track u,
  slope and banking, the constant- and variable-spacing v paths);
* :func:`xy_uv` is ``crgEvalxy2uvPtr`` for a fresh contact point, except that its search starts
  at the nearest reference-line node (a bucket grid) instead of the nearest of every 10th node:
  the same answer wherever the mapping is unique;
* :mod:`.crg_section` gives a straight line's breakpoints at every crossing of the road's
  cross sections and long sections, and the heights there.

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
    if (first <= u <= last and vfirst <= v <= vlast and ip[I_VCONST] == 1 and ip[I_SMB] == 0
            and ip[I_SME] == 0 and not (ip[I_CLOSED] == 1 and ip[I_CLOSE_TRACK] == 1)):
        # inside the data, the common case: the general path's operations without its branches
        fu = (u - first) / inc
        iu = int(fu)
        if iu >= n - 1:
            iu = n - 2
            fu = 1.0
        else:
            fu -= iu
        fv = (v - vfirst) / vinc
        iv = int(fv)
        if iv >= nv - 1:
            iv = nv - 2
            fv = 1.0
        else:
            fv -= iv
        z00 = z2[iu, iv]
        z10 = z2[iu + 1, iv] - z00
        z01 = z2[iu, iv + 1]
        z11 = z2[iu + 1, iv + 1] - (z10 + z01)
        z01 -= z00
        z = (z11 * fv + z10) * fu + z01 * fv + z00
        z += refz[iu] + fu * (refz[iu + 1] - refz[iu])
        if ip[I_BANK] == 1:
            z += (bank_[iu] + fu * (bank_[iu + 1] - bank_[iu])) * v
        return z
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
