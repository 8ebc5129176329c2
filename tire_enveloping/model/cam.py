"""Height of one hyper-elliptical cam sliding over the road: the "basic curve".

One cam of half length a_e, half height b_e and power c_e (ch. 2.1)::

    z_e(s) = b_e (1 - (|s|/a_e)^c_e)^(1/c_e),   |s| <= a_e
    Z(X)   = max_s [ z_road(X + s) + z_e(s) ]          height of the cam centre [m]

Two algorithms with one interface (:class:`CamCurve`):

* :class:`ReferenceCam`: the thesis' App. E.2, the max over a grid of the ellipse contour of
  step ``d_step``, evaluated anew at every call (about 80 us per call at 0.1 mm).
* :class:`BasicCurve`: Schmeitz' precomputed basic curve. On a piecewise-linear road the max
  has a closed form: on each segment of slope m the cam either touches the segment where
  its contour has slope m (tangent point s* below) or rests on a vertex. That is evaluated
  exactly on a uniform grid of X once per road and cam shape; a call is then one linear
  look-up. The grid is then no longer the error: the closed form is exact at the nodes.

Both also give dZ/dX and d2Z/dX2 for the effective road's curvature.
"""

from __future__ import annotations

import hashlib
import math
import threading
from collections import OrderedDict
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .kernels import basic_curve as _kbc
from .road import RoadProfile

MAX_GRID_POINTS = 4_000_000


@dataclass(frozen=True)
class CamShape:
    """Ellipse half length a [m], half height b [m], power c [-]."""

    a: float
    b: float
    c: float

    def height(self, s: np.ndarray) -> np.ndarray:
        """Contour depth z_e(s) [m]: how far below the centre the contour lies at offset s [m]."""
        u = np.minimum(np.abs(s) / self.a, 1.0)
        z: np.ndarray = self.b * (1.0 - u**self.c) ** (1.0 / self.c)
        return z

    def slope(self, s: np.ndarray) -> np.ndarray:
        """dz_e/ds [-] (finite: |s| is kept a hair inside a)."""
        u = np.minimum(np.abs(s) / self.a, 1.0 - 1e-12)
        dz: np.ndarray = (
            -(self.b / self.a) * np.sign(s) * u ** (self.c - 1.0) * (1.0 - u**self.c) ** (1.0 / self.c - 1.0)
        )
        return dz

    def tangent_offset(self, m: np.ndarray) -> np.ndarray:
        """Offset s* [m] where the contour has slope -m, i.e. where a road segment of slope m
        touches the cam: u/v = (|m| a/b)^(1/(c-1)), u^c + v^c = 1, s* = sign(m) a u."""
        r = (np.abs(m) * self.a / self.b) ** (1.0 / (self.c - 1.0))
        v = (1.0 + r**self.c) ** (-1.0 / self.c)
        s: np.ndarray = np.sign(m) * self.a * np.minimum(r * v, 1.0)
        return s


class CamCurve(Protocol):
    """Cam-centre height Z(X) [m] and its derivatives along the road."""

    def z(self, x: float) -> float: ...

    def z_array(self, x: np.ndarray) -> np.ndarray: ...

    def derivatives(self, x: float) -> tuple[float, float]:
        """(dZ/dX [-], d2Z/dX2 [1/m]) at x."""
        ...

    def derivatives_array(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...

    def prepare_ticks(self) -> None:
        """Build whatever the per-tick calls need now, not on the first tick."""
        ...


def _extended_vertices(road: RoadProfile, reach: float) -> tuple[np.ndarray, np.ndarray]:
    """The profile with flat run-outs of length ``reach`` [m] at both ends."""
    x = np.concatenate(([road.x[0] - reach], road.x, [road.x[-1] + reach]))
    z = np.concatenate(([road.z[0]], road.z, [road.z[-1]]))
    return x, z


class BasicCurve:
    """Exact basic curve of one cam on a piecewise-linear road, tabulated on a uniform grid."""

    def __init__(
        self, road: RoadProfile, shape: CamShape, grid_step: float = 1e-4, x_range: tuple[float, float] | None = None
    ) -> None:
        """Tabulate over the whole road (beyond which Z is flat), or only over ``x_range`` [m]
        of cam-centre positions when the caller knows where the cams will go (fitting)."""
        self.road, self.shape = road, shape
        a = shape.a
        full = (road.x_min - a, road.x_max + a)
        x0, x1 = full
        if x_range is not None:
            x0, x1 = max(x0, x_range[0]), min(x1, x_range[1])
            if not x1 > x0:
                x0, x1 = full
        self._full = (x0 <= full[0], x1 >= full[1])
        self.x_lo, self.x_hi = x0, x1
        n = max(2, int(math.ceil((x1 - x0) / grid_step)) + 1)
        n = min(n, MAX_GRID_POINTS)
        self.grid_step = (x1 - x0) / (n - 1)
        self.x0 = x0
        self.inv_h = 1.0 / self.grid_step
        grid = x0 + self.grid_step * np.arange(n)
        self.grid = grid
        z, dz = self._tabulate(grid)
        d2z = np.gradient(dz, self.grid_step)
        self.z_tab, self.dz_tab, self.d2z_tab = z, dz, d2z
        self._lists: tuple[list[float], list[float], list[float]] | None = None
        self._nm1 = float(n - 1)

    def _scalar_tables(self) -> tuple[list[float], list[float], list[float]]:
        """Python lists for the per-tick path (scalar indexing is ~3x cheaper than into an
        ndarray); built on first use, so batch-only users (fits) never pay for them."""
        if self._lists is None:
            self._lists = (self.z_tab.tolist(), self.dz_tab.tolist(), self.d2z_tab.tolist())
        return self._lists

    def prepare_ticks(self) -> None:
        """Build the per-tick lists now (a Stepper does: ~10 ms for a 60 m road, which on the
        first tick of a 1 kHz loop is a 10-period stall)."""
        self._scalar_tables()

    def _tabulate(self, grid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Z and dZ/dX at the grid nodes, exactly.

        phi(s) = z_road(X + s) + z_e(s) is concave on each segment, so its max over the
        window is at a tangent point (segment k touched where z_e'(s) = -m_k; Z is then
        linear in X with slope m_k) or at a vertex. Only crest vertices (slope falling
        across the vertex) can be the max: at a valley phi keeps rising into the steeper
        side. So Z = max(tangent lines over their X ranges, crest terms z_v + z_e(x_v - X)),
        each crest term only where the vertex is phi's local maximum (a smoothed road has
        thousands of crests, each the winner over a short range: ~4x faster there).
        """
        sh = self.shape
        vx, vz = _extended_vertices(self.road, 2.0 * sh.a + 2.0 * self.grid_step)
        m = np.diff(vz) / np.diff(vx)
        s_star = sh.tangent_offset(m)
        crest = np.flatnonzero(m[1:] < m[:-1]) + 1
        # the loops over segments and crests are compiled (kernels/basic_curve.py)
        return _kbc.tabulate(
            grid, self.x0, self.grid_step, vx, vz, m, s_star, sh.height(s_star), crest, sh.a, sh.b, sh.c
        )

    @property
    def nbytes(self) -> int:
        """Bytes of the grid and its three tables."""
        return int(self.grid.nbytes + self.z_tab.nbytes + self.dz_tab.nbytes + self.d2z_tab.nbytes)

    def covers(self, lo: float, hi: float) -> bool:
        """True when every cam-centre position in [lo, hi] [m] is tabulated (or flat road)."""
        return (self._full[0] or lo >= self.x_lo) and (self._full[1] or hi <= self.x_hi)

    # -- per tick: pure Python arithmetic, the same operations as the array versions --
    def _lookup(self, tab: list[float], x: float) -> float:
        u = (x - self.x0) * self.inv_h
        if u <= 0.0:
            return tab[0]
        if u >= self._nm1:
            return tab[-1]
        i = int(u)
        f = u - i
        ti = tab[i]
        return ti + f * (tab[i + 1] - ti)

    def z(self, x: float) -> float:
        tabs = self._lists or self._scalar_tables()
        return self._lookup(tabs[0], x)

    def derivatives(self, x: float) -> tuple[float, float]:
        tabs = self._lists or self._scalar_tables()
        return self._lookup(tabs[1], x), self._lookup(tabs[2], x)

    # -- batch --
    def _lookup_array(self, tab: np.ndarray, x: np.ndarray) -> np.ndarray:
        u = (x - self.x0) * self.inv_h
        low, high = u <= 0.0, u >= self._nm1
        i = np.clip(np.floor(u), 0, tab.size - 2).astype(np.intp)
        f = u - i
        ti = tab[i]
        out: np.ndarray = ti + f * (tab[i + 1] - ti)
        out[low] = tab[0]
        out[high] = tab[-1]
        return out

    def z_array(self, x: np.ndarray) -> np.ndarray:
        return self._lookup_array(self.z_tab, np.asarray(x, dtype=float))

    def derivatives_array(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = np.asarray(x, dtype=float)
        return self._lookup_array(self.dz_tab, x), self._lookup_array(self.d2z_tab, x)


class ReferenceCam:
    """App. E.2: the max over the ellipse contour on a grid of step d_step, at every call."""

    FD_STEP = 1e-3  # [m] central differences for dZ/dX and d2Z/dX2

    def __init__(self, road: RoadProfile, shape: CamShape, d_step: float = 1e-4) -> None:
        self.road, self.shape = road, shape
        n = int(math.floor(2.0 * shape.a / d_step + 1e-9)) + 1
        self.s = -shape.a + d_step * np.arange(n)
        self.ze = shape.height(self.s)
        self._rx, self._rz = road.x, road.z

    def z(self, x: float) -> float:
        return float(np.max(np.interp(x + self.s, self._rx, self._rz) + self.ze))

    def z_array(self, x: np.ndarray) -> np.ndarray:
        return np.array([self.z(float(v)) for v in np.asarray(x, dtype=float).ravel()])

    def derivatives(self, x: float) -> tuple[float, float]:
        h = self.FD_STEP
        zp, z0, zm = self.z(x + h), self.z(x), self.z(x - h)
        return (zp - zm) / (2.0 * h), (zp - 2.0 * z0 + zm) / (h * h)

    def derivatives_array(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        d = [self.derivatives(float(v)) for v in np.asarray(x, dtype=float).ravel()]
        arr = np.array(d).reshape(-1, 2)
        return arr[:, 0], arr[:, 1]

    def prepare_ticks(self) -> None:
        """Nothing to build: every call works on the road itself."""


CURVE_CACHE = 16  # basic curves kept (most recently used) ...
CURVE_CACHE_BYTES = 64 * 2**20  # ... and their tables' bytes (32 a grid node: a 60 m road is 19 MB)
_CURVES: OrderedDict[tuple[object, ...], BasicCurve] = OrderedDict()
_CACHE_LOCK = threading.Lock()


def _road_digest(road: RoadProfile) -> bytes:
    """A digest of the road's vertices (equal roads read from different bags share curves)."""
    h = hashlib.blake2b(digest_size=16)
    h.update(np.ascontiguousarray(road.x, dtype=float).tobytes())
    h.update(np.ascontiguousarray(road.z, dtype=float).tobytes())
    return h.digest()


def make_cam(
    road: RoadProfile,
    shape: CamShape,
    algorithm: str,
    d_step: float,
    grid_step: float,
    x_range: tuple[float, float] | None = None,
) -> CamCurve:
    """The cam curve for ``enveloping.algorithm`` ('fast' or 'reference'). Basic curves are
    shared through a small cache (``CURVE_CACHE``): a fit's runs over one obstacle ask for the
    same road, cam shape and range at every evaluation, and a curve is immutable once built."""
    if algorithm == "fast":
        key = (_road_digest(road), shape, grid_step, x_range)
        with _CACHE_LOCK:
            hit = _CURVES.get(key)
            if hit is not None:
                _CURVES.move_to_end(key)
                return hit
        curve = BasicCurve(road, shape, grid_step, x_range)
        with _CACHE_LOCK:
            _CURVES[key] = curve
            total = sum(c.nbytes for c in _CURVES.values())
            while len(_CURVES) > 1 and (len(_CURVES) > CURVE_CACHE or total > CURVE_CACHE_BYTES):
                total -= _CURVES.popitem(last=False)[1].nbytes
        return curve
    if algorithm == "reference":
        return ReferenceCam(road, shape, d_step)
    raise ValueError(f"unknown enveloping.algorithm '{algorithm}'")
