"""The numpy reference of the compiled OpenCRG section (model/kernels/crg.py), for the tests.

An independent implementation of the same algorithm (vectorised, geometry in closed form,
heights by the C API through pycrg): test/test_crg_section.py holds the kernel to it.

The geometry is the ASAM C API's (``crgEvalxy2uv.c``, ``crgEvaluv2xy.c``), in an extended node
index k: real nodes 0..n-1 of the reference line, and beyond its ends virtual nodes u_first +
k du on the straight continuation at the first/last heading. Node k's line is {P : (P - P_k) .
T_k = 0}, T_k = P_{k+1} - P_{k-1} (end indices clipped); cell c lies between the node lines c
and c + 1, and in it v is the signed distance from the chord P_c P_{c+1} and u = u_c + du ta /
(ta + tb). Along a straight line L(s) = L0 + s h, node line k is crossed at s_k = (P_k - L0) .
T_k / (h . T_k) and, inside cell c, v(s) is linear: the crossings of the long sections are
closed-form too. The heights at the crossings come from the C API's uv -> z.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import pycrg

from tire_enveloping.model.kernels.crg_eval import F_VI_FIRST, F_VI_LAST

if TYPE_CHECKING:
    from tire_enveloping.io.crg import CrgSurface

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]

_TWIN = 1e-7  # [m] half width of the step put at a height jump
_NODUP = 1e-9  # [m] breakpoints closer than this are one (as the kernels)
_REPEAT, _REFLECT = pycrg.BORDER_MODE_REPEAT, pycrg.BORDER_MODE_REFLECT
_JUMPY = (pycrg.BORDER_MODE_NONE, pycrg.BORDER_MODE_EX_ZERO)


class RefGeometry:
    """The reference line as the C API maps (x, y) <-> (u, v), as flat numpy arrays."""

    def __init__(
        self,
        x: FloatArray,
        y: FloatArray,
        phi_first: float,
        phi_last: float,
        u_first: float,
        u_last: float,
        du: float,
        closed: bool,
    ) -> None:
        n = self.n = int(x.size)
        self.u_first, self.u_last, self.du, self.closed = u_first, u_last, du, closed
        self.px, self.py = np.array(x, float), np.array(y, float)
        i, k = np.arange(n - 1), np.arange(n)
        self.tx = self.px[np.minimum(k + 1, n - 1)] - self.px[np.maximum(k - 1, 0)]
        self.ty = self.py[np.minimum(k + 1, n - 1)] - self.py[np.maximum(k - 1, 0)]
        cx, cy = np.diff(self.px), np.diff(self.py)
        self.clen = np.hypot(cx, cy)
        self.cx, self.cy = cx, cy
        self.ex, self.ey = cx / self.clen, cy / self.clen
        self.pt = self.px * self.tx + self.py * self.ty  # P_k . T_k
        self.ce = self.ex * self.py[:-1] - self.ey * self.px[:-1]  # e_c x P_c
        self.heading = np.arctan2(cy, cx)
        i0, i3 = np.maximum(i - 1, 0), np.minimum(i + 2, n - 1)
        self.ax, self.ay = self.px[i + 1] - self.px[i0], self.py[i + 1] - self.py[i0]
        self.da = self.ax * cx + self.ay * cy
        self.bx, self.by = self.px[i3] - self.px[i], self.py[i3] - self.py[i]
        self.db = self.bx * cx + self.by * cy
        self.cf, self.sf = math.cos(phi_first), math.sin(phi_first)
        self.cl, self.sl = math.cos(phi_last), math.sin(phi_last)
        self.phi_first, self.phi_last = phi_first, phi_last
        scan, i = [], 0  # the nodes a fresh contact point compares (size_t steps)
        while i < n:
            scan.append(i)
            if n >= 10 and i < n - 10:
                i += 10
            elif n < 10:
                break
            elif i < n - 1:
                i = n - 1
            else:
                break
        self._scan = np.array(scan, dtype=np.intp)

    def start_node(self, x: float, y: float) -> int:
        """crgEvalxy2uvPtr's start on a fresh contact point: the nearest of the scanned nodes
        (every tenth and the last), the first of equals."""
        k = self._scan
        return int(k[int(np.argmin((self.px[k] - x) ** 2 + (self.py[k] - y) ** 2))])

    def locate(self, x: float, y: float) -> int | None:
        """Extended cell index of (x, y) as a fresh C API contact point finds it (its start
        node, then the walk of ``crgEvalxy2uvPtr``); None on a closed track near its ends (the
        C API wraps there) or for a non-finite point."""
        if not (math.isfinite(x) and math.isfinite(y)):
            return None
        n, px, py, tx, ty = self.n, self.px, self.py, self.tx, self.ty
        c = max(self.start_node(x, y), 1) - 1  # the C API's indexMin - 1
        while c < n - 2 and (x - px[c + 1]) * tx[c + 1] + (y - py[c + 1]) * ty[c + 1] > 0.0:
            c += 1
        while c > 0 and (x - px[c]) * tx[c] + (y - py[c]) * ty[c] < 0.0:
            c -= 1
        if self.closed and (c == 0 or c == n - 2):
            return None
        if c == 0 and (x - px[0]) * tx[0] + (y - py[0]) * ty[0] < 0.0:
            d = (x - px[0]) * self.cf + (y - py[0]) * self.sf
            return min(-1, math.floor(d / self.du))
        if c == n - 2 and (x - px[-1]) * tx[-1] + (y - py[-1]) * ty[-1] > 0.0:
            d = (x - px[-1]) * self.cl + (y - py[-1]) * self.sl
            return n - 1 + max(0, math.floor(d / self.du))
        return c

    def nodes(self, k: IntArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """P_k and T_k (x, y components) of extended node indices k (a monotone run)."""
        n = self.n
        if min(k[0], k[-1]) >= 0 and max(k[0], k[-1]) <= n - 1:
            return self.px[k], self.py[k], self.tx[k], self.ty[k]
        kc = np.minimum(np.maximum(k, 0), n - 1)
        Px, Py, Tx, Ty = self.px[kc], self.py[kc], self.tx[kc], self.ty[kc]
        for mask, base, cs, sn in ((k < 0, 0, self.cf, self.sf), (k > n - 1, n - 1, self.cl, self.sl)):
            if mask.any():
                d = (k[mask] - base) * self.du
                Px[mask], Py[mask] = self.px[base] + d * cs, self.py[base] + d * sn
                Tx[mask], Ty[mask] = cs, sn
        return Px, Py, Tx, Ty

    def cell_frames(self, c: IntArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Origin and unit direction of the chord of extended cells c (v = the distance from it)."""
        n = self.n
        if c.min() >= 0 and c.max() <= n - 2:
            return self.px[c], self.py[c], self.ex[c], self.ey[c]
        cc = np.minimum(np.maximum(c, 0), n - 2)
        ox, oy, ex, ey = self.px[cc], self.py[cc], self.ex[cc], self.ey[cc]
        for mask, base, cs, sn in ((c < 0, 0, self.cf, self.sf), (c > n - 2, n - 1, self.cl, self.sl)):
            ox[mask], oy[mask], ex[mask], ey[mask] = self.px[base], self.py[base], cs, sn
        return ox, oy, ex, ey

    def uv1(self, c: int, x: float, y: float) -> tuple[float, float]:
        """(u, v) [m] of one point in extended cell c (scalar :meth:`uv`)."""
        n = self.n
        if 0 <= c <= n - 2:
            p1x, p1y = float(self.px[c]), float(self.py[c])
            xxx1, yyy1 = x - p1x, y - p1y
            cx, cy = float(self.cx[c]), float(self.cy[c])
            v = (cx * yyy1 - cy * xxx1) / float(self.clen[c])
            ta = (xxx1 * float(self.ax[c]) + yyy1 * float(self.ay[c])) / float(self.da[c])
            tb = (
                float(self.bx[c]) * (float(self.px[c + 1]) - x) + float(self.by[c]) * (float(self.py[c + 1]) - y)
            ) / float(self.db[c])
            u = c * self.du + ta / (ta + tb) * self.du + self.u_first
            if not ((c == 0 and u < self.u_first) or (c == n - 2 and u > self.u_last)):
                return u, v
        base, u0, cs, sn = (0, self.u_first, self.cf, self.sf) if c <= 0 else (n - 1, self.u_last, self.cl, self.sl)
        dx, dy = x - float(self.px[base]), y - float(self.py[base])
        return u0 + dx * cs + dy * sn, dy * cs - dx * sn

    def uv(self, c: IntArray, X: FloatArray, Y: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(u, v) [m] of points (X, Y) lying in extended cells c, by the C API's formulas."""
        n, du = self.n, self.du
        cr = np.minimum(np.maximum(c, 0), n - 2)
        xxx1, yyy1 = X - self.px[cr], Y - self.py[cr]
        cx, cy = self.cx[cr], self.cy[cr]
        v = (cx * yyy1 - cy * xxx1) / self.clen[cr]
        ta = (xxx1 * self.ax[cr] + yyy1 * self.ay[cr]) / self.da[cr]
        tb = (self.bx[cr] * (self.px[cr + 1] - X) + self.by[cr] * (self.py[cr + 1] - Y)) / self.db[cr]
        u = cr * du + ta / (ta + tb) * du + self.u_first
        if c.min() > 0 and c.max() < n - 2:
            return u, v
        before = (c < 0) | ((c == 0) & (u < self.u_first))
        after = (c > n - 2) | ((c == n - 2) & (u > self.u_last))
        for mask, base, u0, cs, sn in (
            (before, 0, self.u_first, self.cf, self.sf),
            (after, n - 1, self.u_last, self.cl, self.sl),
        ):
            if mask.any():
                dx, dy = X[mask] - self.px[base], Y[mask] - self.py[base]
                u[mask] = u0 + dx * cs + dy * sn
                v[mask] = dy * cs - dx * sn
        return u, v


def _core_v(road: CrgSurface) -> tuple[float, float]:
    """The v range the C API evaluates against (read off its answers when the road is packed)."""
    fp = road.kernel_spec()[1]
    return float(fp[F_VI_FIRST]), float(fp[F_VI_LAST])


def _vlines(road: CrgSurface, lo: float, hi: float) -> FloatArray:
    """v of the long sections in [lo, hi], with their images where the v border mode repeats
    or reflects the data."""
    V = road._vnodes
    mode = road._opts_int[pycrg.CP_OPTION_BORDER_MODE_V]
    c0, c1 = _core_v(road)  # the C API's core v range: empty, no images
    if mode not in (_REPEAT, _REFLECT) or not c1 > c0 or (lo >= road.v_first and hi <= road.v_last):
        return V
    W = road.v_last - road.v_first
    base = V if mode == _REPEAT else np.concatenate([V, 2.0 * road.v_last - V[-2::-1]])
    period = W if mode == _REPEAT else 2.0 * W
    m = np.arange(math.floor((lo - road.v_first) / period) - 1, math.ceil((hi - road.v_first) / period) + 1)
    out = (base[None, :] + period * m[:, None]).ravel()
    return np.unique(out[(out >= lo - W) & (out <= hi + W)])


def u_jumps(road: CrgSurface, k: npt.NDArray[np.integer]) -> npt.NDArray[np.bool_] | None:
    """Which cross sections k (extended indices) carry a height jump: the seams of a repeated
    road, ex_zero / none borders, a border offset; None when none can."""
    mode, n = road._opts_int[pycrg.CP_OPTION_BORDER_MODE_U], road.n
    if mode == _REPEAT:
        return np.remainder(k, n - 1) == 0
    if mode in _JUMPY or (road._opts_dbl[pycrg.CP_OPTION_BORDER_OFFSET_U] or 0.0) != 0.0:
        return (k == 0) | (k == n - 1)
    return None


def v_jumps(road: CrgSurface, vj: FloatArray) -> npt.NDArray[np.bool_] | None:
    """Which long sections at v = vj carry a height jump (as :func:`u_jumps`)."""
    mode = road._opts_int[pycrg.CP_OPTION_BORDER_MODE_V]
    if mode == _REPEAT:
        W = road.v_last - road.v_first
        return np.abs(np.remainder(vj - road.v_first + 0.5 * W, W) - 0.5 * W) < 1e-9
    if mode in _JUMPY or (road._opts_dbl[pycrg.CP_OPTION_BORDER_OFFSET_V] or 0.0) != 0.0:
        v0, v1 = _core_v(road)  # the C API's core v range
        return (np.abs(vj - v0) < 1e-9) | (np.abs(vj - v1) < 1e-9)
    return None


def _sampled(
    road: CrgSurface, x0: float, y0: float, hx: float, hy: float, s_lo: float, s_hi: float
) -> tuple[FloatArray, FloatArray]:
    s = np.linspace(s_lo, s_hi, max(2, math.ceil((s_hi - s_lo) / road.resolution) + 1))
    return s, road.height(x0 + s * hx, y0 + s * hy)


def _span(k0: int, count: int, step: int, hi: int) -> slice | None:
    """The slice of indices k0, k0 + step, ..., count of them, if all lie in [0, hi]."""
    last = k0 + step * (count - 1)
    if min(k0, last) < 0 or max(k0, last) > hi:
        return None
    return slice(k0, last + 1) if step > 0 else slice(k0, (last - 1) if last > 0 else None, -1)


def _node_run(
    geo: RefGeometry, c0: int, x0: float, y0: float, hx: float, hy: float, s_lo: float, s_hi: float
) -> tuple[IntArray, FloatArray, int] | None:
    """Node lines crossed in (s_lo, s_hi) from cell c0 on: indices, s, direction (+1 forward,
    -1 backward, 0 none); None when they do not form one monotone run (a non-unique region)."""
    Px, Py, Tx, Ty = geo.nodes(np.array([c0 + 1, c0], dtype=np.intp))
    exits = []
    for j in (0, 1):
        tx, ty = float(Tx[j]), float(Ty[j])
        ht = tx * hx + ty * hy
        exits.append((ht, ((float(Px[j]) - x0) * tx + (float(Py[j]) - y0) * ty) / ht if ht else math.inf))
    fwd = exits[0][0] > 0.0 and exits[0][1] < s_hi
    bwd = exits[1][0] < 0.0 and exits[1][1] < s_hi
    if not (fwd or bwd):
        return np.empty(0, dtype=np.intp), np.empty(0), 0
    direction = 1 if fwd and (not bwd or exits[0][1] <= exits[1][1]) else -1
    k0 = c0 + 1 if direction > 0 else c0
    m = int(1.25 * (s_hi - s_lo) / geo.du) + 8
    while True:
        sl = _span(k0, m, direction, geo.n - 1)
        if sl is not None:  # real nodes only: views, no gathers
            Tx, Ty, PT = geo.tx[sl], geo.ty[sl], geo.pt[sl]
        else:
            Px, Py, Tx, Ty = geo.nodes(k0 + direction * np.arange(m, dtype=np.intp))
            PT = Px * Tx + Py * Ty
        hT = hx * Tx + hy * Ty
        num = PT - (x0 * Tx + y0 * Ty)
        s_all = np.divide(num, hT, out=np.full(m, np.inf), where=hT != 0.0)
        beyond = s_all >= s_hi
        stop = int(np.argmax(beyond))
        if beyond[stop] or m > 64 * (geo.n + (s_hi - s_lo) / geo.du):
            break
        m *= 4
    if not beyond[stop]:
        stop = m
    sk = s_all[:stop]
    ok = stop == 0 or (
        sk[0] >= s_lo - 1e-9
        and (stop == 1 or bool((sk[1:] - sk[:-1]).min() > 0.0))
        and bool((hT[:stop].min() > 0.0) if direction > 0 else (hT[:stop].max() < 0.0))
    )
    ks = k0 + direction * np.arange(stop, dtype=np.intp)
    if ok and geo.closed and stop:
        ok = min(ks[0], ks[-1]) >= 1 and max(ks[0], ks[-1]) <= geo.n - 2
    return (ks, sk, direction) if ok else None


def geometry(road: CrgSurface) -> RefGeometry:
    """The road's reference-line geometry (built once per road)."""
    geo = getattr(road, '_ref_geo', None)
    if geo is None:
        g = road._ds.grid()
        geo = RefGeometry(g.x, g.y, float(g.phi[0]), float(g.phi[-1]), road.u_first, road.u_last, road.du, road.closed)
        road._ref_geo = geo
    return geo


def section(
    road: CrgSurface, x0: float, y0: float, hx: float, hy: float, s_lo: float, s_hi: float
) -> tuple[FloatArray, FloatArray]:
    """The reference section: as :meth:`CrgSurface.section`."""
    if not s_hi >= s_lo:
        raise ValueError(f'section: s_hi ({s_hi}) must be >= s_lo ({s_lo})')
    geo = geometry(road)
    c0 = geo.locate(x0 + s_lo * hx, y0 + s_lo * hy) if s_hi > s_lo else None
    run = None if c0 is None else _node_run(geo, c0, x0, y0, hx, hy, s_lo, s_hi)
    if c0 is None or run is None:
        return _sampled(road, x0, y0, hx, hy, s_lo, s_hi)
    ks, sk, direction = run
    n, du = geo.n, geo.du
    step = direction or 1
    segs = c0 + step * np.arange(ks.size + 1, dtype=np.intp)  # the cells passed, in order
    bounds = np.concatenate([[s_lo], sk, [s_hi]])
    # -- v(s) = v0 + s g in each cell; the long sections crossed there
    sl = _span(c0, segs.size, step, n - 2)
    if sl is not None:
        ex, ey, ce = geo.ex[sl], geo.ey[sl], geo.ce[sl]
    else:
        ox, oy, ex, ey = geo.cell_frames(segs)
        ce = ex * oy - ey * ox
    v0 = (ex * y0 - ey * x0) - ce
    g = ex * hy - ey * hx
    va, vb = v0 + bounds[:-1] * g, v0 + bounds[1:] * g
    lo, hi = np.minimum(va, vb), np.maximum(va, vb)
    V = _vlines(road, float(lo.min()), float(hi.max()))
    i0 = np.searchsorted(V, lo, 'right')
    cnt = np.maximum(np.searchsorted(V, hi, 'left') - i0, 0)
    total = int(cnt.sum())
    u_lo, v_lo = geo.uv1(int(segs[0]), x0 + s_lo * hx, y0 + s_lo * hy)
    u_hi, v_hi = geo.uv1(int(segs[-1]), x0 + s_hi * hx, y0 + s_hi * hy)
    parts_s = [np.array([s_lo]), sk]
    parts_u = [np.array([u_lo]), geo.u_first + ks * du]
    parts_v = [np.array([v_lo]), vb[:-1]]  # v at a node line: the end of the cell before it
    mode_u = road._opts_int[pycrg.CP_OPTION_BORDER_MODE_U]
    if ks.size and mode_u not in (_REPEAT, _REFLECT) and (min(ks[0], ks[-1]) < 0 or max(ks[0], ks[-1]) > n - 1):
        keep = (ks >= 0) & (ks <= n - 1)  # virtual node lines matter only where u repeats
        parts_s[1], parts_u[1], parts_v[1] = sk[keep], parts_u[1][keep], parts_v[1][keep]
    vj = np.empty(0)
    if total:
        rep = np.repeat(np.arange(segs.size), cnt)
        vj = V[i0[rep] + np.arange(total) - (np.cumsum(cnt) - cnt)[rep]]
        s_v = (vj - v0[rep]) / g[rep]
        seg_v = segs[rep]
        parts_s.append(s_v)
        if total <= 8:  # the usual few: cheaper one by one
            parts_u.append(np.array([geo.uv1(int(c), x0 + q * hx, y0 + q * hy)[0] for c, q in zip(seg_v, s_v)]))
        else:
            parts_u.append(geo.uv(seg_v, x0 + s_v * hx, y0 + s_v * hy)[0])
        parts_v.append(vj)
    # -- height jumps (repeat seams, ex_zero/none borders, border offsets): a point either
    #    side, so that the step is 2 _TWIN wide
    jump = u_jumps(road, ks) if ks.size else None
    if jump is not None and jump.any():  # the twins replace the crossing itself
        kept = np.isin(parts_s[1], sk[jump], invert=True)
        parts_s[1], parts_u[1], parts_v[1] = parts_s[1][kept], parts_u[1][kept], parts_v[1][kept]
        st = np.concatenate([sk[jump] - _TWIN, sk[jump] + _TWIN])
        ct = np.concatenate([segs[:-1][jump], segs[1:][jump]])
        ut, vt = geo.uv(ct, x0 + st * hx, y0 + st * hy)
        parts_s.append(st), parts_u.append(ut), parts_v.append(vt)
    vjump = v_jumps(road, vj) if total else None
    if vjump is not None and vjump.any():
        parts_s[2], parts_u[2], parts_v[2] = s_v[~vjump], parts_u[2][~vjump], vj[~vjump]
        st = np.concatenate([s_v[vjump] - _TWIN, s_v[vjump] + _TWIN])
        ct = np.concatenate([seg_v[vjump], seg_v[vjump]])
        ut, vt = geo.uv(ct, x0 + st * hx, y0 + st * hy)
        parts_s.append(st), parts_u.append(ut), parts_v.append(vt)
    parts_s.append(np.array([s_hi])), parts_u.append(np.array([u_hi])), parts_v.append(np.array([v_hi]))
    s = np.concatenate(parts_s)
    u = np.concatenate(parts_u)
    v = np.concatenate(parts_v)
    if len(parts_s) > 3:  # crossings of long sections / twins: sort
        order = np.argsort(s, kind='stable')
        s, u, v = s[order], u[order], v[order]
        inside = (s >= s_lo) & (s <= s_hi)
        if not inside.all():
            s, u, v = s[inside], u[inside], v[inside]
    gap = s[1:] - s[:-1]
    if s.size > 1 and gap.min() <= _NODUP:
        keep_pt = np.concatenate([[True], gap > _NODUP])
        if not keep_pt[-1]:  # keep s_hi's own entry, drop the one before it
            keep_pt[-1] = True
            j = int(np.flatnonzero(keep_pt[:-1])[-1])
            if j > 0:
                keep_pt[j] = False
        s, u, v = s[keep_pt], u[keep_pt], v[keep_pt]
    return s, np.asarray(road._cp.uv_to_z_many(u, v), float)
