"""A loaded OpenCRG road packed for the compiled sampler (``model/kernels/crg_eval.py`` layout).

The arrays are the C API's own (``pycrg``'s grid: reference nodes, reference z, banking, the
z grid with its channel means, a closed track's u range) and the reference line's geometry as
the C API's xy -> uv uses it, precomputed per node and per cell, so that the kernel repeats
the C API operation for operation. Two numbers the C API keeps but does not hand out, the v
range it evaluates against (``channelV.info.first/last``, which a file may set unlike its long
sections) and whether its long sections are numbered or positioned (two different v axes in
``crgEvalz.c``), are read off the C API's answers: a border offset in v acts exactly outside
that range, and a positioned axis snaps points within 1e-8 m of its border. The packed road
is then compared with ``uv_height`` on a probe set; a difference is logged.
"""

from __future__ import annotations

import logging
import math
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import pycrg

from ..model.kernels import crg as KS
from ..model.kernels import crg_eval as K
from ..model.kernels.rows import KIND_CRG

if TYPE_CHECKING:
    from .crg import CrgSurface

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
Spec = tuple[int, FloatArray, IntArray, FloatArray, FloatArray, FloatArray]

_DEFAULT_CLOSE, _DEFAULT_FAR = 0.3, 2.2  # crgContactPointSetDefaultOptions: the history radii [m]
_PROBE_TOL = 1e-9  # [m] the packed road vs uv_height at load
_log = logging.getLogger(__name__)


def _grid(px: FloatArray, py: FloatArray, nodes: IntArray, size: float) -> tuple[IntArray, IntArray, FloatArray]:
    """A bucket grid ``size`` wide over the given nodes (key floor(p / size), members by
    increasing index): its GRID_INTS header (offsets relative to the grid's own int and float
    blocks), ints (keys or cell table, starts, members) and floats (member x, then y). Dense
    (a cell table over the bounding box of the keys) when that is small, else sorted keys."""
    ix = np.floor(px[nodes] / size).astype(np.int64)
    iy = np.floor(py[nodes] / size).astype(np.int64)
    keys, inv = np.unique(np.column_stack([ix, iy]), axis=0, return_inverse=True)
    inv = inv.ravel()
    order = np.argsort(inv, kind='stable')
    members = nodes[order].astype(np.int64)
    counts = np.bincount(inv, minlength=len(keys))
    head = np.zeros(K.GRID_INTS, dtype=np.int64)
    kx0, ky0 = int(keys[:, 0].min()), int(keys[:, 1].min())
    nx, ny = int(keys[:, 0].max()) - kx0 + 1, int(keys[:, 1].max()) - ky0 + 1
    if nx * ny <= 4 * nodes.size + 4096:
        cell = (keys[:, 0] - kx0) * ny + (keys[:, 1] - ky0)
        per = np.zeros(nx * ny, dtype=np.int64)
        per[cell] = counts
        starts = np.concatenate([[0], np.cumsum(per)]).astype(np.int64)
        head[K.G_DENSE], head[K.G_KX0], head[K.G_KY0], head[K.G_NX], head[K.G_NY] = 1, kx0, ky0, nx, ny
        ints = [starts]
    else:
        starts = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        head[K.G_NB] = len(keys)
        head[K.G_KEYS] = 0
        ints = [keys[:, 0].astype(np.int64), keys[:, 1].astype(np.int64), starts]
    head[K.G_STARTS] = sum(a.size for a in ints[:-1])
    head[K.G_MEMBERS] = head[K.G_STARTS] + starts.size
    head[K.G_COUNT] = members.size
    return head, np.concatenate([*ints, members]), np.concatenate([px[members], py[members]])


def _capi_scan_nodes(n: int) -> IntArray:
    """The nodes a fresh contact point's search visits (crgEvalxy2uvPtr, size_t arithmetic)."""
    out, i = [], 0
    while i < n:
        out.append(i)
        if n >= 10 and i < n - 10:
            i += 10
        elif n < 10:
            break
        elif i < n - 1:
            i = n - 1
        else:
            break
    return np.array(out, dtype=np.int64)


def _geometry(px: FloatArray, py: FloatArray) -> tuple[dict[str, FloatArray], dict[str, FloatArray]]:
    """The reference line's node and cell arrays (crg_eval NODE_ARRAYS / CELL_ARRAYS but the
    reference z and bank), as crgEvalxy2uvPtr combines them."""
    n = px.size
    k, i = np.arange(n), np.arange(n - 1)
    tx = px[np.minimum(k + 1, n - 1)] - px[np.maximum(k - 1, 0)]
    ty = py[np.minimum(k + 1, n - 1)] - py[np.maximum(k - 1, 0)]
    cx, cy = np.diff(px), np.diff(py)
    clen = np.hypot(cx, cy)
    ex, ey = cx / clen, cy / clen
    i0, i3 = np.maximum(i - 1, 0), np.minimum(i + 2, n - 1)
    ax, ay = px[i + 1] - px[i0], py[i + 1] - py[i0]
    bx, by = px[i3] - px[i], py[i3] - py[i]
    nodes = {'px': px, 'py': py, 'tx': tx, 'ty': ty, 'pt': px * tx + py * ty}
    cells = {
        'ex': ex,
        'ey': ey,
        'ce': ex * py[:-1] - ey * px[:-1],
        'cx': cx,
        'cy': cy,
        'clen': clen,
        'ax': ax,
        'ay': ay,
        'da': ax * cx + ay * cy,
        'bx': bx,
        'by': by,
        'db': bx * cx + by * cy,
    }
    return nodes, cells


class _Probe:
    """uv -> z of the road on a contact point with chosen options."""

    def __init__(self, road: CrgSurface, **opts: float | int) -> None:
        self.cp = road._new_cp()
        for name, val in opts.items():
            opt = getattr(pycrg, f'CP_OPTION_{name.upper()}')
            if isinstance(val, int):
                self.cp.option_set_int(opt, val)
            else:
                self.cp.option_set_double(opt, float(val))

    def z(self, u: float, v: float) -> float:
        return float(self.cp.uv_to_z_many(np.array([u]), np.array([v]))[0])


def _v_axis(road: CrgSurface, z: FloatArray) -> tuple[bool, float, float]:
    """(positioned long sections?, the C API's v range first, last), read off its answers
    (the file's own figures where there is no cross section to probe on)."""
    fallback = (float(road._ds.increments()[1]) <= 0.0, road.v_first, road.v_last)
    fin = np.isfinite(z).all(axis=1)
    cells = np.flatnonzero(fin[:-1] & fin[1:])
    if cells.size == 0:
        return fallback
    u = road.u_first + road.du * (int(cells[cells.size // 2]) + 0.5)
    keep = dict(border_mode_u=K.EX_KEEP, border_mode_v=K.EX_KEEP)
    a = _Probe(road, **keep, border_offset_v=0.0)
    b = _Probe(road, **keep, border_offset_v=1.0)

    def inside(v: float) -> bool:
        return b.z(u, v) - a.z(u, v) == 0.0

    V = road.v_nodes
    c = next((v for v in (float(V[0]), float(V[-1]), 0.0, *map(float, V)) if inside(v)), None)
    if c is None:
        return fallback

    def edge(step: float) -> float:
        far = c + step
        while inside(far):
            step *= 2.0
            if abs(step) > 1e9:
                return far
            far = c + step
        lo, hi = c, far  # lo inside, hi outside
        while True:
            mid = 0.5 * (lo + hi)
            if mid == lo or mid == hi:
                return lo
            if inside(mid):
                lo = mid
            else:
                hi = mid

    first, last = edge(-1.0), edge(1.0)
    none = _Probe(road, border_mode_u=K.EX_KEEP, border_mode_v=K.NONE)
    positioned = math.isfinite(none.z(u, first - 5e-9))
    return positioned, first, last


def _v_table(vnodes: FloatArray, first: float, last: float) -> tuple[bool, IntArray]:
    """crgDataSetBuildVTable over the C API's v range: for 200 positions the long section at
    or below each (bisection), invalid for an empty range."""
    tab = np.zeros(K.VTAB, dtype=np.int64)
    if last - first == 0.0:
        return False, tab
    pos = first + np.arange(K.VTAB) * (last - first) / (K.VTAB - 1)
    tab[:] = np.clip(np.searchsorted(vnodes, pos, 'right') - 1, 0, vnodes.size - 2)
    return True, tab


def pack(road: CrgSurface) -> Spec:
    """(KIND_CRG, fp, ip, va, vb, z2) of a loaded road."""
    g = road._ds.grid()
    n, nv = road.n, road.v_nodes.size
    px, py = np.asarray(g.x, float), np.asarray(g.y, float)
    z2 = np.ascontiguousarray(g.z, dtype=np.float64)
    positioned, vi_first, vi_last = _v_axis(road, z2)
    vi_inc = float(road._ds.increments()[1])
    oi, od = road._opts_int, road._opts_dbl
    mode = {
        k: (K.UNSET if oi[o] is None else int(oi[o]))
        for k, o in (('u', pycrg.CP_OPTION_BORDER_MODE_U), ('v', pycrg.CP_OPTION_BORDER_MODE_V))
    }
    sb, se = od[pycrg.CP_OPTION_SMOOTH_U_BEGIN], od[pycrg.CP_OPTION_SMOOTH_U_END]
    _ok, closed, uc_min, uc_max = road._ds.closed_track_data()
    fp = np.zeros(K.N_FP)
    fp[K.F_U_FIRST], fp[K.F_U_LAST], fp[K.F_DU] = road.u_first, road.u_last, road.du
    fp[K.F_VI_FIRST], fp[K.F_VI_LAST], fp[K.F_VI_INC] = vi_first, vi_last, vi_inc
    fp[K.F_OFF_U] = od[pycrg.CP_OPTION_BORDER_OFFSET_U] or 0.0
    fp[K.F_OFF_V] = od[pycrg.CP_OPTION_BORDER_OFFSET_V] or 0.0
    fp[K.F_SMOOTH_B], fp[K.F_SMOOTH_E] = sb or 0.0, se or 0.0
    fp[K.F_RES] = road.resolution
    fp[K.F_CF], fp[K.F_SF] = math.cos(g.phi[0]), math.sin(g.phi[0])
    fp[K.F_CL], fp[K.F_SL] = math.cos(g.phi[-1]), math.sin(g.phi[-1])
    fp[K.F_BUCKET10] = max(1.0, 10.0 * road.du)
    fp[K.F_V_FIRST], fp[K.F_V_LAST] = road.v_first, road.v_last
    fp[K.F_CLOSE2], fp[K.F_FAR2] = _DEFAULT_CLOSE * _DEFAULT_CLOSE, _DEFAULT_FAR * _DEFAULT_FAR
    fp[K.F_DV_MIN] = float(np.min(np.diff(road.v_nodes)))
    fp[K.F_UC_MIN], fp[K.F_UC_MAX] = (uc_min, uc_max) if closed else (math.nan, math.nan)
    tab_ok, tab = _v_table(road.v_nodes, vi_first, vi_last)
    fp[K.F_TAB_MIN], fp[K.F_TAB_RANGE] = vi_first, vi_last - vi_first
    head = np.zeros(K.N_IP, dtype=np.int64)
    head[K.I_N], head[K.I_NV] = n, nv
    head[K.I_MODE_U], head[K.I_MODE_V] = mode['u'], mode['v']
    head[K.I_SMOOTH_B], head[K.I_SMOOTH_E] = sb is not None, se is not None
    head[K.I_VPOS] = positioned
    head[K.I_HAS_BANK] = bool(np.any(np.asarray(g.bank) != 0.0))
    head[K.I_CLOSED] = bool(closed)
    head[K.I_WRAP] = bool(closed) and oi[pycrg.CP_OPTION_REF_LINE_CONTINUE] == 1
    head[K.I_VTAB] = tab_ok
    ints, floats = [head, tab], []
    at_i, at_f = K.N_IP + K.VTAB, 0
    gh, gi, gf = _grid(px, py, _capi_scan_nodes(n), fp[K.F_BUCKET10])
    for slot in (K.G_KEYS, K.G_STARTS, K.G_MEMBERS):
        gh[slot] += at_i
    gh[K.G_MXY] = at_f
    head[K.I_G1 : K.I_G1 + K.GRID_INTS] = gh
    ints.append(gi)
    floats.append(gf)
    ip = np.concatenate(ints).astype(np.int64)
    vb = np.ascontiguousarray(np.concatenate(floats), dtype=np.float64)
    node, cell = _geometry(px, py)
    node['ref_z'], node['bank'] = np.asarray(g.ref_z, float), np.asarray(g.bank, float)
    va = np.ascontiguousarray(
        np.concatenate([*(node[k] for k in K.NODE_ARRAYS), *(cell[k] for k in K.CELL_ARRAYS), road.v_nodes]),
        dtype=np.float64,
    )
    for arr in (fp, ip, va, vb, z2):
        arr.flags.writeable = False
    spec: Spec = (KIND_CRG, fp, ip, va, vb, z2)
    _check(road, spec)
    return spec


def _check(road: CrgSurface, spec: Spec) -> None:
    """The packed road's uv -> z against the C API's on a probe set over the road, a 1 m band
    and both edges of its v range; a difference is logged (the C API's answer where it
    repeats or reflects an empty v range is undefined, and not compared)."""
    _, fp, ip, va, _, z2 = spec
    rng = np.random.default_rng(12345)
    u = rng.uniform(road.u_first - 1.0, road.u_last + 1.0, 600)
    v = rng.uniform(min(road.v_first, fp[K.F_VI_FIRST]) - 1.0, max(road.v_last, fp[K.F_VI_LAST]) + 1.0, 600)
    edges = np.array([fp[K.F_VI_FIRST], fp[K.F_VI_LAST], road.v_first, road.v_last])
    ue = rng.uniform(road.u_first, road.u_last, 8 * edges.size)
    ve = np.repeat(edges, 8) + np.tile([-2e-8, -5e-9, -1e-12, 0.0, 0.0, 1e-12, 5e-9, 2e-8], edges.size)
    u, v = np.concatenate([u, ue]), np.concatenate([v, ve])
    if ip[K.I_MODE_V] in (K.REPEAT, K.REFLECT) and not fp[K.F_VI_LAST] > fp[K.F_VI_FIRST]:
        inside = (v >= fp[K.F_VI_FIRST]) & (v <= fp[K.F_VI_LAST])
        u, v = u[inside], v[inside]
    ref = road.uv_height(u, v)
    ours = np.empty(u.size)
    KS.crg_uv_heights(fp, ip, va, z2, u, v, ours)
    same_nan = np.array_equal(np.isnan(ours), np.isnan(ref))
    err = np.abs(ours - ref)[~np.isnan(ref) & ~np.isnan(ours)]
    worst = float(err.max()) if err.size else 0.0
    if not same_nan or worst > _PROBE_TOL:
        _log.warning(
            '%s: the compiled OpenCRG evaluation departs from the C API here (max |dz| %.3g m, NaN '
            'pattern %s); the 3D tick uses it',
            road.path,
            worst,
            'equal' if same_nan else 'differs',
        )
