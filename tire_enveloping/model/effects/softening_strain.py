"""Stress softening of each tread point's own strain (``softening.variant``: ``strain_rolling``
and ``strain_global``): the Mullins effect as Ogden & Roxburgh's (1999) pseudo-elastic law,
with the strain taken where the rubber is, not from the tyre's overall deflection.

Tread points. As in ``rolling``, the tread is a ring of N = round(2 pi R0 / 1 mm) material
points at arc s_j = j ds (ds = 2 pi R0 / N); rolling without slip, point j lies on the road at
x = s_j (unwrapped) while it is in contact. Its radial compression is the interference of the
undeformed tyre circle (wheel centre (x, z), radius R0) with the real road under it::

    u_j = z_road(s_j) - (z - sqrt(R0^2 - (s_j - x)^2)),     counted where u_j > 0      [m]

so a point on a cleat is compressed by about the cleat height more than its neighbours: the
strain is local, unlike rho (the effective plane's deflection, eq. 2.5), which the tandem cam
has already smoothed over the contact length.

Law (pseudo-elastic: rubber reloaded below the largest strain it has seen is softer, on its
primary path it is not). A point with memory m_j (the largest u_j so far) and damage
delta_j carries the fraction 1 - delta_j (1 - u_j / m_j) of its elastic share; the patch
force is the elastic force F_in (the terms before, the symmetric force of eq. 2.7 first)
scaled by the share-weighted mean, the shares proportional to u_j (a Winkler foundation)::

    delta_j = r tanh(C (m_j - m_0) / STRAIN_SCALE),          r = B / A,  C = softening.c
    R       = sum_j u_j delta_j (1 - u_j / m_j) / sum_j u_j
    F       = F_in (1 - R),   k = k_in (1 - R)       (k: R's own slope neglected)

m_0 is the conditioning level: the largest compression at the first sample in contact (at a
grid point or at the contact centre itself; the tyre is
taken to have rolled at that load before; start a run on the flat at its load). Every
memory starts at m_0, so steady rolling on the flat leaves no damage, and B = 0 (r = 0)
gives F = F_in exactly.

* ``strain_rolling``: one memory per tread point, rolling with the rubber (thesis App. C:
  the memory belongs to the element that touched the cleat). The cleat's points are damaged
  as they unload behind the contact centre; the force drops while they are in the rear of
  the patch and returns to the baseline once they have left it (no lasting residual).
* ``strain_global``: one memory for the whole tyre, m = the largest u_j of any point so far
  (delta the same for every point): after an obstacle the whole tread is below its maximum,
  so the force after the cleat stays below the force before (a negative residual). Every point
  but the one at m is then "below the maximum", so once m exceeds m_0 the patch is softened on
  loading too (the price of one shared memory); noise on the axle height raises m by its peaks.

The thesis' E.1 rule (``global``, ``rolling``) can only raise the force after a cleat (the
force line rotates about a valley above the static deflection); these variants lower it.
Both exist so the data can decide (``tire-enveloping diagnose``).

Recovery (``softening.recovery_time`` tau > 0): every memory relaxes towards m_0,
m - m_0 decaying by exp(-dt / tau) (rolling: per point, applied lazily when the point is read;
global: at every tick, in contact or not).
Published state: cycle_count 1 (no cycle counting), stiffness_scale D_kz (1 - R) (D_kz 1
when the file has none). ``form`` is not used: the law always scales F_in (nested).

Cost. A tick computes the points under the circle (~2 sqrt(2 R0 rho) / 1 mm, ~250): ~20 us.
The batch form (no recovery, runs shorter than a revolution) computes the same numbers as
arrays; the parameter-free part (u, m per sample and point) is cached per run (at most
CACHE_BYTES), so a fit's evaluation costs one tanh over the damaged points: ~0.5 ms for 1600
samples at a fixed axle height, ~5 ms when the axle moves (every point gets damaged, the arrays
are samples x points, 20-30 MB a run; a contact-band layout would cut that, not done).
Conditioning: the memory starts at the first sample in contact. A run or node that starts in
the air lands with a tiny m_0 and softens steady rolling for good: start on the flat at load,
or call ``~/reset`` once there (the rigid-ring peer does).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..core_params import TireParams
from ..paramspec import ParameterError
from ..road import RoadProfile
from .base import EffectTrace
from .softening_base import SofteningParams, SofteningVariant

GRID_STEP = 1e-3  # [m] arc spacing of the tread points (about; 2 pi R0 / N exactly)
STRAIN_SCALE = 1e-3  # [m] strain unit of the damage law (C per mm of excess strain)
STRAIN_FLOOR = 1e-6  # [m] smallest conditioning level
CACHE_SIZE = 64  # runs whose parameter-free arrays are kept (a fit's runs and folds) ...
CACHE_BYTES = 512 << 20  # ... and at most this many bytes of them (the oldest go first)


class _Geometry:
    """The tread grid and each point's compression at a pose."""

    def __init__(self, tire: TireParams, road: RoadProfile) -> None:
        self.r0 = float(tire.unloaded_radius)
        circ = 2.0 * math.pi * self.r0
        self.n = max(16, int(round(circ / GRID_STEP)))
        self.ds = circ / self.n
        self.road = road
        self.z_top = float(np.max(road.z))

    def half_window(self, z: float) -> float:
        """Half length [m] of the wheel-centre window in which a point can touch the road."""
        dz = z - self.z_top
        if dz <= -self.r0:
            return self.r0
        if dz >= self.r0:
            return 0.0
        return math.sqrt(self.r0 * self.r0 - dz * dz)

    def conditioning(self, x: float, z: float, u_max: float) -> float:
        """m_0 [m] at the first pose in contact: the largest compression there, on the grid or
        at the contact centre itself (so steady rolling on the flat never exceeds it)."""
        centre = float(self.road.height(x)) - z + self.r0
        return max(centre, u_max, STRAIN_FLOOR)

    def points(self, x: float, z: float) -> tuple[np.ndarray, np.ndarray]:
        """(unwrapped indices J, compressions u > 0 [m]) of the points touching the road."""
        h = self.half_window(z)
        ds = self.ds
        lo, hi = math.ceil((x - h) / ds), math.floor((x + h) / ds)
        if hi < lo:
            return np.empty(0, dtype=np.int64), np.empty(0)
        j = np.arange(lo, hi + 1, dtype=np.int64)
        s = j * ds
        u = self.road.height(s) - z + np.sqrt(np.maximum(self.r0 * self.r0 - (s - x) ** 2, 0.0))
        keep = u > 0.0
        return j[keep], u[keep]

    def table(self, x: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """Compressions of every sample (rows) and grid point (columns) of a run, 0 where a
        point does not touch; None when the run's points wrap (more than a revolution)."""
        h = np.array([self.half_window(float(v)) for v in z])
        ds = self.ds
        lo = int(np.min(np.ceil((x - h) / ds)))
        hi = int(np.max(np.floor((x + h) / ds)))
        if hi < lo:
            return np.empty(0, dtype=np.int64), np.zeros((x.size, 0))
        if hi - lo + 1 > self.n:
            return None
        j = np.arange(lo, hi + 1, dtype=np.int64)
        s = j * ds
        zr = self.road.height(s)
        d = s[None, :] - x[:, None]
        u = zr[None, :] - z[:, None] + np.sqrt(np.maximum(self.r0 * self.r0 - d * d, 0.0))
        inside = (np.ceil((x - h) / ds)[:, None] <= j[None, :]) & (j[None, :] <= np.floor((x + h) / ds)[:, None])
        u = np.where(inside & (u > 0.0), u, 0.0)
        return j, u


class StrainStepper:
    """One tick of the strain variants; the batch form gives the same numbers."""

    def __init__(self, p: SofteningParams, tire: TireParams, road: RoadProfile) -> None:
        self.p = p
        self.shared = p.variant == "strain_global"
        self.r = p.b / p.a if p.a > 0 else 0.0
        self.c = p.c
        self.tau = p.recovery_time
        self.dkz = p.d_kz if p.d_kz > 0.0 else 1.0
        self.geo = _Geometry(tire, road)
        self.reset()

    def reset(self) -> None:
        self.ref: float | None = None
        self.mem = np.zeros(self.geo.n)  # per point (rolling)
        self.tmem = np.zeros(self.geo.n)  # time of each point's last read (recovery)
        self.mmax = 0.0  # shared memory (global)
        self.t: float | None = None
        self.g = 1.0

    def set_road(self, road: RoadProfile) -> None:
        """A new road under the same tyre: the memory stays."""
        self.geo.road = road
        self.geo.z_top = float(np.max(road.z))

    def state(self) -> dict[str, float]:
        return {"cycle_count": 1.0, "stiffness_scale": self.dkz * self.g}

    def step(self, rho: float, x: float, t: float, fz: float, kz: float, z: float = math.nan) -> tuple[float, float]:
        if z != z:
            raise ValueError(f"softening.variant {self.p.variant}: step needs the axle height z")
        j, u = self.geo.points(x, z)
        if self.shared and self.ref is not None and self.tau > 0.0 and self.t is not None and t > self.t:
            # the shared memory relaxes at every tick, in contact or not (a lifted wheel recovers too)
            self.mmax = self.ref + (self.mmax - self.ref) * math.exp(-(t - self.t) / self.tau)
        if u.size == 0:
            self.g = 1.0
            self.t = t
            return fz, kz
        if self.ref is None:
            self.ref = self.geo.conditioning(x, z, float(u.max()))
            self.mem[:] = self.ref
            self.mmax = self.ref
            self.tmem[:] = t
        ref, tau = self.ref, self.tau
        if self.shared:
            top = float(u.max())
            if top > self.mmax:
                self.mmax = top
            m = self.mmax
            delta = self.r * math.tanh(self.c * (m - ref) / STRAIN_SCALE)
            red = delta * (1.0 - float(np.sum(u * u)) / (m * float(np.sum(u))))
        else:
            idx = j % self.geo.n
            m = self.mem[idx]
            if tau > 0.0:
                m = ref + (m - ref) * np.exp(-np.maximum(t - self.tmem[idx], 0.0) / tau)
                self.tmem[idx] = t
            m = np.maximum(m, u)
            self.mem[idx] = m
            delta = self.r * np.tanh(self.c * (m - ref) / STRAIN_SCALE)
            red = float(np.sum(u * delta * (1.0 - u / m))) / float(np.sum(u))
        self.t = t
        self.g = 1.0 - red
        return fz * self.g, kz * self.g


@dataclass(frozen=True)
class _RunTable:
    """The parameter-free arrays of a run (``_pre``): the conditioning level ``ref`` [m] (None:
    no sample touches the road), the contact mask per sample, and three arrays: shared memory
    (m, sum u, sum u^2 per sample), memory per point (the distinct levels of m - ref and each
    entry's level, u (1 - u/m) of the damaged points where they touch the road, sum u per
    sample, the sample of each entry)."""

    ref: float | None
    contact: np.ndarray
    arrays: tuple[np.ndarray, ...] = ()

    @property
    def nbytes(self) -> int:
        return self.contact.nbytes + sum(a.nbytes for a in self.arrays)


_RunKey = tuple[int, int, float, bool, int, int, int]  # road id, grid, R0, shared, samples, hashes of x, z
_RunEntry = tuple[RoadProfile, _RunTable | None]  # the road kept alive (its id stays unique), the table


class _RunCache:
    """Parameter-free arrays of runs (keyed by road identity, tyre grid, poses, variant)."""

    def __init__(self) -> None:
        self._d: OrderedDict[_RunKey, _RunEntry] = OrderedDict()

    def get(self, key: _RunKey) -> _RunEntry | None:
        hit = self._d.get(key)
        if hit is not None:
            self._d.move_to_end(key)
        return hit

    @staticmethod
    def _size(value: _RunEntry) -> int:
        return value[1].nbytes if value[1] is not None else 0

    def put(self, key: _RunKey, value: _RunEntry) -> None:
        self._d[key] = value
        self._d.move_to_end(key)
        total = sum(self._size(v) for v in self._d.values())
        while len(self._d) > 1 and (len(self._d) > CACHE_SIZE or total > CACHE_BYTES):
            _, old = self._d.popitem(last=False)
            total -= self._size(old)


_CACHE = _RunCache()


def _pre(geo: _Geometry, x: np.ndarray, z: np.ndarray, shared: bool) -> _RunTable | None:
    """The parameter-free arrays of a run, or None (it wraps a revolution: stepper needed)."""
    tab = geo.table(x, z)
    if tab is None:
        return None
    _, u = tab
    s1 = u.sum(axis=1)
    contact = s1 > 0.0
    if not contact.any():
        return _RunTable(None, contact)
    first = int(np.argmax(contact))
    ref = geo.conditioning(float(x[first]), float(z[first]), float(u[first].max()))
    if shared:
        top = np.where(contact, u.max(axis=1), 0.0)
        m = np.maximum(np.maximum.accumulate(top), ref)
        s2 = (u * u).sum(axis=1)
        return _RunTable(ref, contact, (m, s1, s2))
    m = np.maximum(np.maximum.accumulate(u, axis=0), ref)
    dam = np.flatnonzero((m[-1] > ref))  # points ever above the conditioning
    ud, md = u[:, dam], m[:, dam]
    w = np.where(ud > 0.0, ud * (1.0 - ud / md), 0.0)  # u (1 - u/m) of the damaged points
    rows, cols = np.nonzero(w)  # a third of them touch the road at a sample: kept sparse
    # the memories take few distinct levels (tens over a run): tanh is taken once a level
    levels, level_of = np.unique((md - ref)[rows, cols], return_inverse=True)
    return _RunTable(ref, contact, (levels, level_of, w[rows, cols], s1, rows))


class StrainSoftening(SofteningVariant):
    """``strain_rolling`` and ``strain_global`` (one memory per point or one shared): batch form
    (the stepper when it cannot be vectorised)."""

    uses_pose: ClassVar[bool] = True

    def __init__(
        self, params: SofteningParams, *, tire: TireParams | None = None, road: RoadProfile | None = None
    ) -> None:
        if tire is None or road is None:
            raise ParameterError(
                f"softening.variant {params.variant} needs the tyre (R0) and the road "
                "profile: construct the effect with Softening(params, tire=..., road=...)"
            )
        self.p, self.tire, self.road = params, tire, road
        self.shared = params.variant == "strain_global"
        self.geo = _Geometry(tire, road)

    def stepper(self) -> StrainStepper:
        return StrainStepper(self.p, self.tire, self.road)

    def apply(
        self, rho: np.ndarray, x: np.ndarray, t: np.ndarray, fz: np.ndarray, kz: np.ndarray, z: np.ndarray | None = None
    ) -> EffectTrace:
        if z is None:
            raise ValueError(f"softening.variant {self.p.variant}: apply needs the axle heights z")
        n = rho.size
        p = self.p
        if p.recovery_time == 0.0 and n:
            geo = self.geo
            key = (id(self.road), geo.n, geo.r0, self.shared, n, hash(x.tobytes()), hash(z.tobytes()))
            hit = _CACHE.get(key)
            if hit is None or hit[0] is not self.road:
                pre = _pre(geo, np.asarray(x, dtype=float), np.asarray(z, dtype=float), self.shared)
                _CACHE.put(key, (self.road, pre))  # the road kept alive: its id stays unique
            else:
                pre = hit[1]
            if pre is not None:  # None: the run wraps a revolution
                return self._from_pre(pre, fz, kz)
        return self._stepwise(rho, x, t, fz, kz, z)

    def _from_pre(self, pre: _RunTable, fz: np.ndarray, kz: np.ndarray) -> EffectTrace:
        p = self.p
        r = p.b / p.a if p.a > 0 else 0.0
        dkz = p.d_kz if p.d_kz > 0.0 else 1.0
        n = fz.size
        ref, contact = pre.ref, pre.contact
        if ref is None or r == 0.0:
            g = np.ones(n)
        elif self.shared:
            m, s1, s2 = pre.arrays
            delta = r * np.tanh(p.c * (m - ref) / STRAIN_SCALE)
            with np.errstate(invalid="ignore", divide="ignore"):
                red = delta * (1.0 - s2 / (m * s1))
            g = np.where(contact, 1.0 - red, 1.0)
        else:
            levels, level_of, w, s1, rows = pre.arrays  # the damaged points in contact
            num = np.bincount(rows, weights=np.tanh(p.c / STRAIN_SCALE * levels)[level_of] * w, minlength=n) * r
            with np.errstate(invalid="ignore", divide="ignore"):
                g = np.where(contact, 1.0 - num / s1, 1.0)
        return EffectTrace(fz * g, kz * g, {"cycle_count": np.ones(n), "stiffness_scale": dkz * g})

    def _stepwise(
        self, rho: np.ndarray, x: np.ndarray, t: np.ndarray, fz: np.ndarray, kz: np.ndarray, z: np.ndarray
    ) -> EffectTrace:
        st = self.stepper()
        n = rho.size
        f, k, sc = np.empty(n), np.empty(n), np.empty(n)
        for i, (a, b, c, d, e, h) in enumerate(
            zip(rho.tolist(), x.tolist(), t.tolist(), fz.tolist(), kz.tolist(), np.asarray(z, dtype=float).tolist())
        ):
            f[i], k[i] = st.step(a, b, c, d, e, h)
            sc[i] = st.dkz * st.g
        return EffectTrace(f, k, {"cycle_count": np.ones(n), "stiffness_scale": sc})
