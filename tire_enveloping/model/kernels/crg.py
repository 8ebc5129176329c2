"""OpenCRG roads in the compiled 3D tick (``rows.KIND_CRG``): their heights and their sections.

:func:`crg_height` is the C API's xy -> z on a fresh contact point (``kernels/crg_eval.py``
holds the C API's evaluation, ``io/_crg_kernel.py`` the packing). :func:`crg_section` is the
road along a straight line L(s) = (x0, y0) + s h with a breakpoint at every crossing of its
data lines, the algorithm ``test/crg_section_reference.py`` implements in numpy:

* the cell of the start point as a fresh C API contact point finds it (the nearest of every
  tenth reference node, then the walk over the node lines of ``crgEvalxy2uvPtr``), in an
  extended node index (virtual nodes u_first + k du continue the reference line straight
  beyond its ends);
* from there, one walk along the line: node line k (P - P_k) . T_k = 0 is crossed at
  s_k = (P_k . T_k - L0 . T_k) / (h . T_k), while these crossings form one monotone run; in
  each cell v(s) = v0 + s g is linear, and every long section crossed there is closed-form;
  u and v of each point by the C API's formulas for its cell, its height by the C API's
  uv -> z right away (into ``z_out``), the points kept in s order as they come;
* height jumps (a ``repeat`` seam, an ``ex_zero``/``none`` border, a border offset) become
  0.2 um wide steps; points within 1 nm of their predecessor are one.

Where the crossings are not one monotone run (the xy -> uv mapping is not unique there, or a
closed track's seam), the section is the heights sampled at the road's resolution as
``CrgSurface.height`` gives them (one contact point, its history carried along). The result
is a function of the line and the road alone. Nothing here allocates, and it runs without
numba's reference counting (see crg_eval).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

from .crg_eval import (
    EX_ZERO,
    F1,
    F2,
    F_CF,
    F_CL,
    F_CLOSE2,
    F_DU,
    F_DV_MIN,
    F_FAR2,
    F_OFF_U,
    F_OFF_V,
    F_RES,
    F_SF,
    F_SL,
    F_U_FIRST,
    F_U_LAST,
    F_V_FIRST,
    F_V_LAST,
    F_VI_FIRST,
    F_VI_INC,
    F_VI_LAST,
    I1,
    I_CLOSED,
    I_HAS_BANK,
    I_MODE_U,
    I_MODE_V,
    I_N,
    I_NV,
    I_SMOOTH_B,
    I_SMOOTH_E,
    I_VPOS,
    I_WRAP,
    NONE,
    VA_REF_Z,
    REFLECT,
    REPEAT,
    capi_start,
    capi_walk,
    crg_height,
    nrt_free,
    crg_uv2z,
    crg_xy2uv,
    uv2z_core,
    va_cells,
    va_vnodes,
)

__all__ = [
    'TWIN',
    'NODUP',
    'crg_height',
    'crg_heights',
    'crg_section',
    'crg_section_size',
    'crg_on_road',
    'crg_uv_heights',
]

TWIN = 1e-7  # [m] half width of the step put at a height jump
NODUP = 1e-9  # [m] breakpoints closer than this to their predecessor are one


# ================================================================================ geometry
@nrt_free(error_model="numpy")
def _locate(fp: F1, ip: I1, va: F1, vb: F1, x: float, y: float) -> tuple[bool, int]:
    """(found, extended cell index) of (x, y): a fresh C API contact point's interval (its start
    node, then the walk over the node lines, ``crgEvalxy2uvPtr`` without the closed track's
    wrap); not found for a non-finite point, or on a closed track next to its seam."""
    if not (math.isfinite(x) and math.isfinite(y)):
        return False, 0
    n = ip[I_N]
    t = 2 * n
    c = max(capi_start(fp, ip, va, vb, x, y), 1) - 1  # the C API's indexMin - 1
    while c < n - 2 and (x - va[c + 1]) * va[t + c + 1] + (y - va[n + c + 1]) * va[t + n + c + 1] > 0.0:
        c += 1
    while c > 0 and (x - va[c]) * va[t + c] + (y - va[n + c]) * va[t + n + c] < 0.0:
        c -= 1
    if ip[I_CLOSED] != 0 and (c == 0 or c == n - 2):
        return False, 0
    du = fp[F_DU]
    if c == 0 and (x - va[0]) * va[t] + (y - va[n]) * va[t + n] < 0.0:
        d = (x - va[0]) * fp[F_CF] + (y - va[n]) * fp[F_SF]
        return True, min(-1, int(math.floor(d / du)))
    last = n - 1
    if c == n - 2 and (x - va[last]) * va[t + last] + (y - va[n + last]) * va[t + n + last] > 0.0:
        d = (x - va[last]) * fp[F_CL] + (y - va[n + last]) * fp[F_SL]
        return True, n - 1 + max(0, int(math.floor(d / du)))
    return True, c


@nrt_free(inline="always", error_model="numpy")
def _node_geo(fp: F1, va: F1, n: int, k: int) -> tuple[float, float, float, float, float]:
    """P_k, T_k and P_k . T_k of one extended node index."""
    if 0 <= k <= n - 1:
        return va[k], va[n + k], va[2 * n + k], va[3 * n + k], va[4 * n + k]
    du = fp[F_DU]
    if k < 0:
        d = k * du
        px = va[0] + d * fp[F_CF]
        py = va[n] + d * fp[F_SF]
        return px, py, fp[F_CF], fp[F_SF], px * fp[F_CF] + py * fp[F_SF]
    d = (k - (n - 1)) * du
    px = va[n - 1] + d * fp[F_CL]
    py = va[2 * n - 1] + d * fp[F_SL]
    return px, py, fp[F_CL], fp[F_SL], px * fp[F_CL] + py * fp[F_SL]


@nrt_free(inline="always", error_model="numpy")
def _cell_geo(fp: F1, va: F1, n: int, c: int) -> tuple[float, float, float]:
    """The chord's unit vector e and e x P_c of one extended cell (v = e x P - e x P_c)."""
    if 0 <= c <= n - 2:
        b = va_cells(n)
        return va[b + c], va[b + (n - 1) + c], va[b + 2 * (n - 1) + c]
    if c < 0:
        ex = fp[F_CF]
        ey = fp[F_SF]
        return ex, ey, ex * va[n] - ey * va[0]
    ex = fp[F_CL]
    ey = fp[F_SL]
    return ex, ey, ex * va[2 * n - 1] - ey * va[n - 1]


@nrt_free(error_model="numpy")
def _uv(fp: F1, va: F1, n: int, c: int, X: float, Y: float, scalar: bool) -> tuple[float, float]:
    """(u, v) of a point in extended cell c by the C API's formulas for that interval (beyond
    the ends: the straight continuation). ``scalar``: the reference's one-point form, which
    continues from the first node for every c <= 0 (it differs on a two-node line only)."""
    cr = min(max(c, 0), n - 2)
    b = va_cells(n)
    m = n - 1
    xxx1 = X - va[cr]
    yyy1 = Y - va[n + cr]
    v = (va[b + 3 * m + cr] * yyy1 - va[b + 4 * m + cr] * xxx1) / va[b + 5 * m + cr]
    ta = (xxx1 * va[b + 6 * m + cr] + yyy1 * va[b + 7 * m + cr]) / va[b + 8 * m + cr]
    tb = (va[b + 9 * m + cr] * (va[cr + 1] - X) + va[b + 10 * m + cr] * (va[n + cr + 1] - Y)) / va[b + 11 * m + cr]
    du = fp[F_DU]
    u = cr * du + ta / (ta + tb) * du + fp[F_U_FIRST]
    before = c < 0 or (c == 0 and u < fp[F_U_FIRST])
    after = c > n - 2 or (c == n - 2 and u > fp[F_U_LAST])
    if not (before or after):
        return u, v
    if scalar:
        before = c <= 0
        after = not before
    if after:
        dx = X - va[n - 1]
        dy = Y - va[2 * n - 1]
        return fp[F_U_LAST] + dx * fp[F_CL] + dy * fp[F_SL], dy * fp[F_CL] - dx * fp[F_SL]
    dx = X - va[0]
    dy = Y - va[n]
    return fp[F_U_FIRST] + dx * fp[F_CF] + dy * fp[F_SF], dy * fp[F_CF] - dx * fp[F_SF]


# ================================================================================ jumps, long sections
@nrt_free(inline="always", error_model="numpy")
def _pyrem(a: float, b: float) -> float:
    """np.remainder for floats (the sign of the divisor)."""
    r = np.fmod(a, b)
    if r != 0.0 and ((b < 0.0) != (r < 0.0)):
        r += b
    return float(r)


@nrt_free(inline="always", error_model="numpy")
def _v_jump(fp: F1, ip: I1, vj: float) -> bool:
    """Whether the long section at v = vj carries a height jump (the seams of a repeated v,
    the C API's core v range under none / ex_zero / a border offset)."""
    mode = ip[I_MODE_V]
    if mode == REPEAT:
        W = fp[F_V_LAST] - fp[F_V_FIRST]
        return bool(abs(_pyrem(vj - fp[F_V_FIRST] + 0.5 * W, W) - 0.5 * W) < 1e-9)
    if mode == NONE or mode == EX_ZERO or fp[F_OFF_V] != 0.0:
        return bool(abs(vj - fp[F_VI_FIRST]) < 1e-9 or abs(vj - fp[F_VI_LAST]) < 1e-9)
    return False


@nrt_free(inline="always", error_model="numpy")
def _u_jump(fp: F1, ip: I1, k: int) -> bool:
    """Whether node line k (extended index) carries a height jump."""
    mode = ip[I_MODE_U]
    n = ip[I_N]
    if mode == REPEAT:
        return bool(k % (n - 1) == 0)
    if mode == NONE or mode == EX_ZERO or fp[F_OFF_U] != 0.0:
        return k == 0 or k == n - 1
    return False


@nrt_free(inline="always", error_model="numpy")
def _images(fp: F1, ip: I1) -> int:
    """Long sections per period of their images (v repeats or reflects a non-empty core
    range), 0 when they have none."""
    mode = ip[I_MODE_V]
    if (mode == REPEAT or mode == REFLECT) and fp[F_VI_LAST] > fp[F_VI_FIRST]:
        return int(ip[I_NV] if mode == REPEAT else 2 * ip[I_NV] - 1)
    return 0


@nrt_free(inline="always", error_model="numpy")
def _vline(fp: F1, ip: I1, va: F1, nb: int, j: int) -> float:
    """v of long-section line j, in increasing order: the long sections (j in 0..nv-1) and,
    where v repeats or reflects (nb > 0), their images base[b] + m period, j = m nb + b."""
    n = ip[I_N]
    nv = ip[I_NV]
    V = va_vnodes(n)
    if nb == 0:
        if j < 0:
            return -np.inf
        if j >= nv:
            return np.inf
        return float(va[V + j])
    m = j // nb
    b = j - m * nb
    W = fp[F_V_LAST] - fp[F_V_FIRST]
    if ip[I_MODE_V] == REPEAT:
        return float(va[V + b] + W * m)
    base = va[V + b] if b < nv else 2.0 * fp[F_V_LAST] - va[V + 2 * nv - 2 - b]
    return float(base + 2.0 * W * m)


@nrt_free(error_model="numpy")
def _vline_above(fp: F1, ip: I1, va: F1, nb: int, lo: float) -> int:
    """The first j whose line lies above lo."""
    if nb == 0:
        a = 0
        b = ip[I_NV]
    else:
        period = (fp[F_V_LAST] - fp[F_V_FIRST]) * (1.0 if ip[I_MODE_V] == REPEAT else 2.0)
        p = int(math.floor((lo - fp[F_V_FIRST]) / period))
        a = (p - 1) * nb
        b = (p + 2) * nb
    while a < b:
        mid = (a + b) >> 1
        if _vline(fp, ip, va, nb, mid) > lo:
            b = mid
        else:
            a = mid + 1
    return a


# ================================================================================ the walk
@nrt_free(inline="always", error_model="numpy")
def _insert(s: float, z: float, s_out: F1, z_out: F1, m: int) -> int:
    """(s, z) into s_out/z_out[:m] in s order (after any equal s) when there is room; the new
    count (counted even without room)."""
    if m < s_out.size:
        j = m
        while j > 0 and s_out[j - 1] > s:
            s_out[j] = s_out[j - 1]
            z_out[j] = z_out[j - 1]
            j -= 1
        s_out[j] = s
        z_out[j] = z
    return m + 1


@nrt_free(error_model="numpy")
def _put(
    fp: F1, ip: I1, va: F1, z2: F2, s: float, u: float, v: float, s_lo: float, s_hi: float, s_out: F1, z_out: F1, m: int
) -> int:
    """Point (s, height at (u, v)) into the section when s lies in [s_lo, s_hi]."""
    if not (s >= s_lo and s <= s_hi):
        return m
    if m >= s_out.size:
        return m + 1
    ok, z = uv2z_core(fp, ip, va, z2, u, v)
    if not ok:
        z = crg_uv2z(fp, ip, va, z2, u, v)
    return _insert(s, z, s_out, z_out, m)


@nrt_free(inline="always", error_model="numpy")
def _node_z(fp: F1, ip: I1, va: F1, z2: F2, k: int, v: float) -> float:
    """crgDataEvaluv2z on node line k (0 < k < n - 1: u = u_first + k du, frac_u = 0) at v
    inside the core of a numbered v axis: the C API's operations with frac_u = 0."""
    n = ip[I_N]
    nv = ip[I_NV]
    frac_v = (v - fp[F_VI_FIRST]) / fp[F_VI_INC]
    if not frac_v < nv - 1.0:
        index_v = nv - 2
        frac_v = 1.0
    else:
        index_v = int(frac_v)
        frac_v -= index_v
    z00 = z2[k, index_v]
    z = (z2[k, index_v + 1] - z00) * frac_v + z00
    rz = VA_REF_Z * n
    z += va[rz + k]
    if ip[I_HAS_BANK] != 0:
        z += va[rz + n + k] * v
    return float(z)


@nrt_free(error_model="numpy")
def _walk(
    fp: F1,
    ip: I1,
    va: F1,
    z2: F2,
    x0: float,
    y0: float,
    hx: float,
    hy: float,
    s_lo: float,
    s_hi: float,
    c0: int,
    emit: bool,
    scalar: bool,
    s_out: F1,
    z_out: F1,
) -> int:
    """The points of the section from cell c0 on (see the module): their number before the
    merging of near points (they are in s_out/z_out when that fits), -1 where the node-line
    crossings are not one monotone run. Without ``emit``: only the long-section crossings
    counted."""
    n = ip[I_N]
    du = fp[F_DU]
    u_first = fp[F_U_FIRST]
    closed = ip[I_CLOSED] != 0
    mode_u = ip[I_MODE_U]
    virtual_dropped = mode_u != REPEAT and mode_u != REFLECT
    # node lines 0 < k < n - 1 by the plain path (no jump there in any mode)
    plain = ip[I_VPOS] == 0 and ip[I_SMOOTH_B] == 0 and ip[I_SMOOTH_E] == 0 and ip[I_WRAP] == 0
    vi_first = fp[F_VI_FIRST]
    vi_last = fp[F_VI_LAST]
    # which way the line leaves cell c0
    px1, py1, tx1, ty1, _ = _node_geo(fp, va, n, c0 + 1)
    px0, py0, tx0, ty0, _ = _node_geo(fp, va, n, c0)
    ht0 = tx1 * hx + ty1 * hy
    e0 = ((px1 - x0) * tx1 + (py1 - y0) * ty1) / ht0 if ht0 != 0.0 else np.inf
    ht1 = tx0 * hx + ty0 * hy
    e1 = ((px0 - x0) * tx0 + (py0 - y0) * ty0) / ht1 if ht1 != 0.0 else np.inf
    fwd = ht0 > 0.0 and e0 < s_hi
    bwd = ht1 < 0.0 and e1 < s_hi
    d = 0
    if fwd or bwd:
        d = 1 if fwd and (not bwd or e0 <= e1) else -1
    step = d if d != 0 else 1
    k = c0 + 1 if d > 0 else c0  # the node line ending the current cell
    c = c0
    m = 0
    if emit:
        u, v = _uv(fp, va, n, c0, x0 + s_lo * hx, y0 + s_lo * hy, True)
        m = _put(fp, ip, va, z2, s_lo, u, v, s_lo, s_hi, s_out, z_out, m)
    nb = _images(fp, ip)
    j_lo = 0  # the first long section above the cell's v range,
    v_below = np.inf  # its v and the one below it (v_below <= lo < v_above)
    v_above = -np.inf
    s_a = s_lo
    limit = int(64 * (n + (s_hi - s_lo) / du)) + 8
    for j in range(limit + 1):
        # the node line ending cell c: crossed before s_hi?
        s_b = s_hi
        crossed = False
        if d != 0 and j < limit:
            _, _, Tx, Ty, PT = _node_geo(fp, va, n, k)
            hT = hx * Tx + hy * Ty
            s_k = (PT - (x0 * Tx + y0 * Ty)) / hT if hT != 0.0 else np.inf
            if s_k < s_hi:
                if j == 0:
                    if not s_k >= s_lo - 1e-9:
                        return -1
                elif not (s_k - s_a) > 0.0:
                    return -1
                if not ((hT > 0.0) if d > 0 else (hT < 0.0)):
                    return -1
                if closed and (k < 1 or k > n - 2):
                    return -1
                s_b = s_k
                crossed = True
        # the long sections crossed inside cell c, in s order
        ex, ey, ce = _cell_geo(fp, va, n, c)
        v0 = (ex * y0 - ey * x0) - ce
        g = ex * hy - ey * hx
        a = v0 + s_a * g
        b = v0 + s_b * g
        lo = min(a, b)
        hi = max(a, b)
        if lo < hi and not (v_below <= lo and hi <= v_above):
            if not (v_below <= lo < v_above):
                if v_below == np.inf:
                    j_lo = _vline_above(fp, ip, va, nb, lo)
                while _vline(fp, ip, va, nb, j_lo - 1) > lo:
                    j_lo -= 1
                while _vline(fp, ip, va, nb, j_lo) <= lo:
                    j_lo += 1
                v_below = _vline(fp, ip, va, nb, j_lo - 1)
                v_above = _vline(fp, ip, va, nb, j_lo)
            j_hi = j_lo
            while _vline(fp, ip, va, nb, j_hi) < hi:
                j_hi += 1
            if not emit:
                m += j_hi - j_lo
            else:
                for q in range(j_hi - j_lo):
                    jj = j_lo + q if g > 0.0 else j_hi - 1 - q
                    vj = _vline(fp, ip, va, nb, jj)
                    sv = (vj - v0) / g
                    if _v_jump(fp, ip, vj):
                        for sgn in (-1.0, 1.0):
                            st = sv + sgn * TWIN
                            u, v = _uv(fp, va, n, c, x0 + st * hx, y0 + st * hy, False)
                            m = _put(fp, ip, va, z2, st, u, v, s_lo, s_hi, s_out, z_out, m)
                    else:
                        u, _ = _uv(fp, va, n, c, x0 + sv * hx, y0 + sv * hy, scalar)
                        m = _put(fp, ip, va, z2, sv, u, vj, s_lo, s_hi, s_out, z_out, m)
        if not crossed:
            break
        if emit:
            if plain and 0 < k < n - 1 and vi_first <= b <= vi_last:
                if s_b >= s_lo:
                    m = _insert(s_b, _node_z(fp, ip, va, z2, k, b) if m < s_out.size else 0.0, s_out, z_out, m)
            elif _u_jump(fp, ip, k):
                st = s_b - TWIN
                u, v = _uv(fp, va, n, c, x0 + st * hx, y0 + st * hy, False)
                m = _put(fp, ip, va, z2, st, u, v, s_lo, s_hi, s_out, z_out, m)
                st = s_b + TWIN
                u, v = _uv(fp, va, n, c + step, x0 + st * hx, y0 + st * hy, False)
                m = _put(fp, ip, va, z2, st, u, v, s_lo, s_hi, s_out, z_out, m)
            elif plain and mode_u == REPEAT and vi_first <= b <= vi_last:
                # a node line beyond the ends of a repeated u (not a seam): the node line
                # k mod (n - 1) of the data, as crgDataEvaluv2z folds it (to ~1e-13 m: the C
                # API's fold of u_first + k du lands within rounding of that node)
                if s_b >= s_lo:
                    kk = k % (n - 1)
                    m = _insert(s_b, _node_z(fp, ip, va, z2, kk, b) if m < s_out.size else 0.0, s_out, z_out, m)
            elif not (virtual_dropped and (k < 0 or k > n - 1)):
                m = _put(fp, ip, va, z2, s_b, u_first + k * du, b, s_lo, s_hi, s_out, z_out, m)
        c += step
        k += d
        s_a = s_b
    if emit:
        u, v = _uv(fp, va, n, c, x0 + s_hi * hx, y0 + s_hi * hy, True)
        m = _put(fp, ip, va, z2, s_hi, u, v, s_lo, s_hi, s_out, z_out, m)
    return m


@nrt_free(error_model="numpy")
def _merge_near(s_out: F1, z_out: F1, m: int) -> int:
    """Points within NODUP of their predecessor dropped (of the last two, s_hi's own kept)."""
    if m < 2:
        return m
    last_drop = not (s_out[m - 1] - s_out[m - 2] > NODUP)
    w = 1
    prev = s_out[0]
    for i in range(1, m - 1):
        s = s_out[i]
        if s - prev > NODUP:
            s_out[w] = s
            z_out[w] = z_out[i]
            w += 1
        prev = s
    if last_drop and w > 1:
        w -= 1
    s_out[w] = s_out[m - 1]
    z_out[w] = z_out[m - 1]
    return w + 1


@nrt_free(error_model="numpy")
def _sampled(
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
    """np.linspace at the road's resolution, heights as one ``CrgSurface.height`` call gives
    them: one contact point along the line, its history carried. Its newest entry is always
    the previous point, the one history entry that can lie within its far radius (older ones
    lie twice as far along the line, or more), so the start of each search is the previous
    point's interval when within that radius, else a fresh contact point's."""
    num = max(2, int(math.ceil((s_hi - s_lo) / fp[F_RES])) + 1)
    if num > s_out.size:
        return num
    div = num - 1
    delta = s_hi - s_lo
    step = delta / div
    near2 = max(fp[F_CLOSE2], fp[F_FAR2])
    have = False
    hx_ = 0.0
    hy_ = 0.0
    hi_ = 0
    for i in range(num):
        if i == num - 1:
            s = s_hi
        elif step == 0.0:
            s = i / div * delta + s_lo
        else:
            s = i * step + s_lo
        s_out[i] = s
        X = x0 + s * hx
        Y = y0 + s * hy
        if not (math.isfinite(X) and math.isfinite(Y)):
            z_out[i] = np.nan
            continue
        start = 0
        if have and (X - hx_) * (X - hx_) + (Y - hy_) * (Y - hy_) < near2:
            start = hi_
        else:
            start = capi_start(fp, ip, va, vb, X, Y)
        u, v, hi_ = capi_walk(fp, ip, va, start, X, Y)
        hx_ = X
        hy_ = Y
        have = True
        z_out[i] = crg_uv2z(fp, ip, va, z2, u, v)
    return num


# ================================================================================ the sampler
@nrt_free(error_model="numpy")
def crg_section_size(fp: F1, ip: I1, s_lo: float, s_hi: float) -> int:
    """Room for the breakpoints of a section of length s_hi - s_lo [m] in the usual case (a
    crossing of every node line and long section, some steps, or the sampled fallback);
    :func:`crg_section` says how much it needs when a section does not fit."""
    length = s_hi - s_lo
    crossings = int(1.25 * length / fp[F_DU]) + int(length / fp[F_DV_MIN]) + 32
    return max(crossings, int(math.ceil(length / fp[F_RES])) + 2)


@nrt_free(error_model="numpy")
def crg_section(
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
    """The road along (x0 + s hx, y0 + s hy), s in [s_lo, s_hi] [m], (hx, hy) a unit vector:
    breakpoints (strictly increasing, ends included) into s_out and their heights [m] into
    z_out; returns their number, or (the contents then undefined) the room they need when
    that exceeds s_out.size."""
    ok = False
    c0 = 0
    if s_hi > s_lo:
        ok, c0 = _locate(fp, ip, va, vb, x0 + s_lo * hx, y0 + s_lo * hy)
    if not ok:
        return _sampled(fp, ip, va, vb, z2, x0, y0, hx, hy, s_lo, s_hi, s_out, z_out)
    scalar = True
    if ip[I_N] == 2:  # the reference's u of long crossings: one by one up to 8
        cnt = _walk(fp, ip, va, z2, x0, y0, hx, hy, s_lo, s_hi, c0, False, True, s_out, z_out)
        scalar = cnt <= 8
    m = _walk(fp, ip, va, z2, x0, y0, hx, hy, s_lo, s_hi, c0, True, scalar, s_out, z_out)
    if m < 0:
        return _sampled(fp, ip, va, vb, z2, x0, y0, hx, hy, s_lo, s_hi, s_out, z_out)
    if m > s_out.size:
        return m
    return _merge_near(s_out, z_out, m)


@njit(cache=True, error_model="numpy")
def crg_heights(fp: F1, ip: I1, va: F1, vb: F1, z2: F2, x: F1, y: F1, out: F1) -> None:
    """:func:`crg_height` of many points (each on a fresh contact point) into out."""
    for i in range(x.size):
        out[i] = crg_height(fp, ip, va, vb, z2, x[i], y[i])


@njit(cache=True, error_model="numpy")
def crg_on_road(fp: F1, ip: I1, va: F1, vb: F1, x: F1, y: F1, out: npt.NDArray[np.bool_]) -> None:
    """Whether each (x, y) maps inside the data (u, v within [u_first, u_last] x [v_first,
    v_last]; xy -> uv on a fresh contact point) into out."""
    for i in range(x.size):
        u, v = crg_xy2uv(fp, ip, va, vb, x[i], y[i])
        out[i] = fp[F_U_FIRST] <= u <= fp[F_U_LAST] and fp[F_V_FIRST] <= v <= fp[F_V_LAST]


@njit(cache=True, error_model="numpy")
def crg_uv_heights(fp: F1, ip: I1, va: F1, z2: F2, u: F1, v: F1, out: F1) -> None:
    """:func:`crg_uv2z` of many points into out."""
    for i in range(u.size):
        out[i] = crg_uv2z(fp, ip, va, z2, u[i], v[i])
