"""Sections of several parallel lines at once (the rows of the 3D tandem cam), vectorised over
the rows: the same breakpoints and heights as :func:`._crg_section.section` row by row.

All rows share the direction h and the range [s_lo, s_hi]; row r starts at (x0_r, y0_r). Over
one window of node lines K around the rows, node k is crossed by row r at s_rk = (P_k . T_k -
x0_r T_kx - y0_r T_ky) / (h . T_k): one (rows x nodes) array. Where each row's s_rk is strictly
monotone across the window and the window's end nodes fall outside [s_lo, s_hi], the cells a
row passes are exactly those whose interval [s_rk, s_r,k+1] clipped to [s_lo, s_hi] is not
empty, so no row needs a walk of its own. A row failing these checks gets the one-row
:func:`section` (and its fallback).
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import pycrg

from ._crg_section import _NODUP, _REFLECT, _REPEAT, _TWIN, _span, _vlines, section, u_jumps, v_jumps

if TYPE_CHECKING:
    from .crg import CrgSurface

FloatArray = npt.NDArray[np.float64]


def sections(road: CrgSurface, x0: npt.ArrayLike, y0: npt.ArrayLike, hx: float, hy: float,
             s_lo: float, s_hi: float) -> list[tuple[FloatArray, FloatArray]]:
    """See :meth:`CrgSurface.sections`."""
    X0, Y0 = np.broadcast_arrays(np.asarray(x0, float).ravel(), np.asarray(y0, float).ravel())
    R = X0.size
    if R == 0:
        return []
    one = [lambda r=r: section(road, float(X0[r]), float(Y0[r]), hx, hy, s_lo, s_hi) for r in range(R)]
    if not (s_hi > s_lo) or R == 1 or not (np.isfinite(X0).all() and np.isfinite(Y0).all()):
        return [f() for f in one]
    geo, n, du = road._geo, road.n, road.du
    mid = R // 2
    c_mid = geo.locate(float(X0[mid]) + s_lo * hx, float(Y0[mid]) + s_lo * hy)
    if c_mid is None or not (0 <= c_mid <= n - 2):
        return [f() for f in one]
    ht = float(geo.tx[c_mid + 1]) * hx + float(geo.ty[c_mid + 1]) * hy
    if abs(ht) < 0.2 * float(np.hypot(geo.tx[c_mid + 1], geo.ty[c_mid + 1])):
        return [f() for f in one]                # nearly across the road: row by row
    d = 1 if ht > 0.0 else -1
    ex, ey = float(geo.ex[c_mid]), float(geo.ey[c_mid])
    along = (X0 - X0[mid]) * ex + (Y0 - Y0[mid]) * ey
    back = int(math.ceil(float(np.max(np.abs(along))) / du)) + 3
    ahead = int(1.25 * (s_hi - s_lo) / du) + back + 8
    k_first = c_mid - back if d > 0 else c_mid + 1 + back          # window, in travel order
    W = back + ahead + 1
    sl = _span(k_first, W, d, n - 1)
    if geo.closed and (sl is None or min(K_end := (k_first, k_first + d * (W - 1))) < 1 or max(K_end) > n - 2):
        return [f() for f in one]
    if sl is not None:
        Tx, Ty, PT = geo.tx[sl], geo.ty[sl], geo.pt[sl]
    else:
        Px, Py, Tx, Ty = geo.nodes(k_first + d * np.arange(W, dtype=np.intp))
        PT = Px * Tx + Py * Ty
    K = k_first + d * np.arange(W)
    hT = hx * Tx + hy * Ty
    if (d * hT).min() <= 0.0:
        return [f() for f in one]
    s = (PT[None, :] - X0[:, None] * Tx[None, :] - Y0[:, None] * Ty[None, :]) / hT[None, :]
    ok = (s[:, 1:] > s[:, :-1]).all(axis=1) & (s[:, 0] < s_lo) & (s[:, -1] > s_hi)
    if not ok.all():
        bad = np.flatnonzero(~ok)
        good = np.flatnonzero(ok)
        out: list[tuple[FloatArray, FloatArray]] = [None] * R  # type: ignore[list-item]
        for r in bad:
            out[r] = one[r]()
        if good.size:
            for r, res in zip(good, sections(road, X0[good], Y0[good], hx, hy, s_lo, s_hi)
                              if good.size > 1 else [one[good[0]]()]):
                out[r] = res
        return out
    # -- the cells of the window (between K[j] and K[j+1] in travel order) and each row's part
    cells = K[:-1] if d > 0 else K[1:]
    csl = _span(int(cells[0]), W - 1, d, n - 2)
    if csl is not None:
        cex, cey, cce = geo.ex[csl], geo.ey[csl], geo.ce[csl]
    else:
        ox, oy, cex, cey = geo.cell_frames(cells)
        cce = cex * oy - cey * ox
    enter = np.clip(s[:, :-1], s_lo, s_hi)
    leave = np.clip(s[:, 1:], s_lo, s_hi)
    g = cex * hy - cey * hx
    v0 = (cex[None, :] * Y0[:, None] - cey[None, :] * X0[:, None]) - cce[None, :]
    va, vb = v0 + enter * g, v0 + leave * g
    lo, hi = np.minimum(va, vb), np.maximum(va, vb)
    visited = leave > enter
    # -- node crossings strictly inside, u exact, v from the cell after the node
    inner = (s > s_lo) & (s < s_hi)
    mode_u = road._opts_int[pycrg.CP_OPTION_BORDER_MODE_U]
    if mode_u not in (_REPEAT, _REFLECT) and (min(K[0], K[-1]) < 0 or max(K[0], K[-1]) > n - 1):
        inner &= ((K >= 0) & (K <= n - 1))[None, :]
    rn, jn = np.nonzero(inner)                 # jn >= 1 and <= W - 2 (the ends lie outside)
    sn = s[rn, jn]
    kn = K[jn]
    # known points (row, s, u, v), and points whose (u, v) come from their cell (row, s, cell)
    k_r, k_s, k_u, k_v = [rn], [sn], [road.u_first + kn * du], [v0[rn, jn] + sn * g[jn]]
    rows = np.arange(R)
    first = np.argmax(visited, axis=1)                      # the cell holding s_lo
    last = W - 2 - np.argmax(visited[:, ::-1], axis=1)      # the cell holding s_hi
    e_r, e_s, e_c = [rows, rows], [np.full(R, s_lo), np.full(R, s_hi)], [cells[first], cells[last]]
    jump = u_jumps(road, kn) if kn.size else None
    if jump is not None and jump.any():        # a step 2 _TWIN wide replaces the crossing
        keep = ~jump
        k_r[0], k_s[0], k_u[0], k_v[0] = rn[keep], sn[keep], k_u[0][keep], k_v[0][keep]
        rj, jj, sj = rn[jump], jn[jump], sn[jump]
        e_r += [rj, rj]
        e_s += [sj - _TWIN, sj + _TWIN]
        e_c += [cells[jj - 1], cells[jj]]
    # -- long sections crossed inside the visited cells
    rv, cv = np.nonzero(visited)
    lo_f, hi_f = lo[rv, cv], hi[rv, cv]
    V = _vlines(road, float(lo_f.min()), float(hi_f.max()))
    dv = (V[-1] - V[0]) / (V.size - 1)
    if road._v_uniform and V.size > 2 and abs(V[1] - V[0] - dv) < 1e-9 * dv:
        i0 = np.floor((lo_f - V[0]) * (1.0 / dv)).astype(np.intp) + 1   # nodes > lo ...
        i1 = np.ceil((hi_f - V[0]) * (1.0 / dv)).astype(np.intp)        # ... and < hi
        np.clip(i0, 0, V.size, out=i0)
        np.clip(i1, 0, V.size, out=i1)
        cnt = np.maximum(i1 - i0, 0)
    else:
        i0 = np.searchsorted(V, lo_f, 'right')
        cnt = np.maximum(np.searchsorted(V, hi_f, 'left') - i0, 0)
    total = int(cnt.sum())
    if total:
        rep = np.repeat(np.arange(rv.size), cnt)
        vj = V[i0[rep] + np.arange(total) - (np.cumsum(cnt) - cnt)[rep]]
        r_v, c_v = rv[rep], cv[rep]
        sv = (vj - v0[r_v, c_v]) / g[c_v]
        cc = cells[c_v]
        vjump = v_jumps(road, vj)
        if vjump is not None and vjump.any():
            keep = ~vjump
            e_r += [r_v[keep], r_v[vjump], r_v[vjump]]
            e_s += [sv[keep], sv[vjump] - _TWIN, sv[vjump] + _TWIN]
            e_c += [cc[keep], cc[vjump], cc[vjump]]
            vfix = np.concatenate([vj[keep], np.full(2 * int(vjump.sum()), np.nan)])
        else:
            e_r.append(r_v), e_s.append(sv), e_c.append(cc)
            vfix = vj
    else:
        vfix = np.empty(0)
    er, es, ec = np.concatenate(e_r), np.concatenate(e_s), np.concatenate(e_c)
    eu, ev = geo.uv(ec, X0[er] + es * hx, Y0[er] + es * hy)
    if vfix.size:                               # long-section crossings: v is the node's
        tail = slice(er.size - vfix.size, er.size)
        ev[tail] = np.where(np.isnan(vfix), ev[tail], vfix)
    r_all = np.concatenate([er, *k_r])
    s_all = np.concatenate([es, *k_s])
    u_all = np.concatenate([eu, *k_u])
    v_all = np.concatenate([ev, *k_v])
    inside = (s_all >= s_lo) & (s_all <= s_hi)
    if not inside.all():
        r_all, s_all, u_all, v_all = r_all[inside], s_all[inside], u_all[inside], v_all[inside]
    order = np.argsort(r_all * (2.0 * (s_hi - s_lo) + 1.0) + (s_all - s_lo), kind='stable')
    r_all, s_all, u_all, v_all = r_all[order], s_all[order], u_all[order], v_all[order]
    keep = np.empty(s_all.size, bool)
    keep[0] = True
    keep[1:] = (r_all[1:] != r_all[:-1]) | (s_all[1:] - s_all[:-1] > _NODUP)
    if not keep.all():
        r_all, s_all, u_all, v_all = r_all[keep], s_all[keep], u_all[keep], v_all[keep]
    bounds = np.searchsorted(r_all, np.arange(R + 1))
    s_all[bounds[:-1]] = s_lo                  # each row: exactly its two ends
    s_all[bounds[1:] - 1] = s_hi
    z = np.asarray(road._cp.uv_to_z_many(u_all, v_all), float)
    return [(s_all[a:b], z[a:b]) for a, b in zip(bounds[:-1], bounds[1:])]
