"""Sections of an OpenCRG road along straight lines, compiled (the 3D tick's road sampler).

The C API's geometry (``crgEvalxy2uv.c``, ``crgEvaluv2xy.c``) in an extended node index k: the
reference line's nodes 0..n-1 and, beyond its ends, virtual nodes u_first + k du on its
straight continuation. Node k's line is {P : (P - P_k) . T_k = 0}, T_k = P_{k+1} - P_{k-1};
cell c lies between node lines c and c + 1, where v is the distance from the chord P_c P_{c+1}
and u = u_c + du ta / (ta + tb). Along a straight line L(s) = L0 + s h, node line k is crossed
at s_k = (P_k - L0) . T_k / (h . T_k), and inside a cell v(s) is linear, so every crossing of a
long section is closed-form too. ``test/crg_section_reference.py`` is a numpy implementation
of the same crossings that the tests hold this one to; heights come from :func:`.crg.uv_z`.
Arrays as :mod:`.crg` lays them out.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .crg import (EX_ZERO, F1, F2, F_CF, F_CL, F_DU, F_OFFU, F_OFFV, F_RES, F_SF, F_SL, F_U0, F_U1,
                  F_V0, F_V1, I1, I_CLOSED, I_MU, I_MV, I_N, I_NV, I_OFFU, I_OFFV, NONE, REFLECT,
                  REPEAT, uv_z, xy_uv, xy_z)

TWIN = 1e-7          # [m] half width of the step a section puts at a height jump
DEDUP = 1e-9         # [m] breakpoints closer than this are one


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
