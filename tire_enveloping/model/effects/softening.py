"""Stress softening (Mullins effect), thesis ch. 4 and App. E.1.

Instantaneous stiffness (eq. 4.9)::

    k_z = (A - B tanh(N_t C)) D_kz = s(N_t) D_kz

N_t counts deflection cycles. A new cycle starts at a deflection valley. At a new cycle
N_t += 1, unless the maximum deflection of the cycle just ended exceeds every earlier
cycle's maximum: then N_t = 2 and D_kz = k_z,old / s(1) (eq. 4.10), so the stiffness
decays again from the cycle that set the new maximum. The force stays continuous: it is
computed with the old law at the first rising sample, then the intercept d is moved so the
new law passes through that point (App. E.1).

Two force laws (``softening.form``):

* ``thesis``: F = k_z rho + d (eq. 4.9 with the App. E.1 intercept), which reproduces the
  thesis. It does not nest the symmetric model (linear vs. quadratic in rho).
* ``nested``: F = [k_z / k_z0] F_in + d with k_z0 = s(1) D_kz0 the virgin stiffness and F_in
  the force of the terms before it (the symmetric force, eq. 2.7). Equal to the baseline
  at zero strength (B = 0); only B/A and C matter. Used by fitting and diagnosis.

Valley detection (``softening.deadband`` [m]): with 0, App. E.1's rule verbatim (a new
cycle at sample i when rho_i > rho_{i-1} and rho_{i-1} < rho_{i-2}). With a deadband > 0 a
valley counts only once the deflection has fallen by more than the deadband from its last
peak and then risen by more than the deadband from the valley, so sensor noise does not
count as cycles.

Variant (``softening.variant``): ``global`` (the thesis: one memory for the whole tyre, this
module), ``rolling`` (the memory travels with the tread, one per material point, the patch
averaging them; ``softening_rolling.py``, built with the tyre parameters for a_c) or
``max_strain`` (a pseudo-elastic law of the largest past deflection, Ogden-Roxburgh; force
below the virgin force after an obstacle; ``softening_max_strain.py``), or ``strain_rolling`` /
``strain_global`` (the same kind of law on each tread point's own compression against the real
road, memory per point or shared; ``softening_strain.py``, built with the tyre and the road).

Recovery (``softening.recovery_time`` tau [s], 0 = never, as in the thesis): between
samples N_t - 1, D_kz - D_kz0, d and the remembered maximum all decay by exp(-dt / tau),
so a tyre that rests regains its virgin stiffness.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..core_params import TireParams
from ..paramspec import ParamGroup, ParameterError, param
from ..road import RoadProfile
from .base import EffectTrace


@dataclass(frozen=True)
class SofteningParams(ParamGroup):
    """``softening.*`` keys: eq. 4.9/4.10 parameters and the detector's settings."""

    PREFIX: ClassVar[str] = "softening"
    # variants the diagnosis tries as candidates: the thesis' rule, and the pseudo-elastic law of
    # each point's strain with its memory rolling or shared. ``max_strain`` (superseded by
    # strain_global) and ``rolling`` (the E.1 rule per point: it lifts the force behind a cleat
    # like ``global`` does, at ~40x its cost) stay model options for the node and replay.
    DIAGNOSE_VARIANTS: ClassVar[tuple[str, ...]] = ("global", "strain_rolling", "strain_global")

    enabled: bool = param(False, doc="run the stress-softening model")
    form: str = param("thesis", doc="force law: thesis (F = k_z rho + d, eq. 4.9) or nested "
                      "(F = k_z/k_z0 F_sym + d, equal to the baseline at zero strength)",
                      choices=("thesis", "nested"))
    variant: str = param("global", doc="global (one memory for the whole tyre, the thesis) or "
                         "rolling (the memory travels with the tread: one per material point, the "
                         "contact patch averages them; needs the tyre parameters) or max_strain "
                         "(pseudo-elastic: softer below the largest past deflection, Ogden-Roxburgh) "
                         "or strain_rolling / strain_global (pseudo-elastic law of each tread point's "
                         "own compression on the real road; memory per point or shared)",
                         choices=("global", "rolling", "max_strain", "strain_rolling", "strain_global"))
    a: float = param(1.0, doc="A of eq. 4.9", lo=0.0, hi=1000.0)
    b: float = param(0.0, doc="B of eq. 4.9 (0: no softening)", lo=0.0, hi=1000.0)
    c: float = param(1.0, doc="C of eq. 4.9", lo=1e-3, hi=100.0)
    d_kz: float = param(0.0, unit="N/m", doc="initial stiffness scale D_kz of eq. 4.9 "
                        "(required by the thesis form)", lo=0.0, hi=1e9)
    deadband: float = param(2e-5, unit="m", doc="deflection deadband of the valley detector "
                            "(0: App. E.1's rule verbatim)", lo=0.0, hi=1e-2)
    recovery_time: float = param(0.0, unit="s", doc="time constant of stiffness recovery "
                                 "(0: never recovers, as in the thesis)", lo=0.0, hi=1e9)
    max_speed: float = param(1.5, unit="m/s", doc="above this wheel speed the quasi-static "
                             "softening model is out of its domain and a warning is given",
                             lo=0.0, hi=1000.0)

    def check(self, source: str) -> None:
        if self.b >= self.a:
            raise ParameterError(f"{source}: 'softening.b' ({self.b}) must be below 'softening.a' "
                                 f"({self.a}), else the stiffness A - B tanh(N C) reaches zero")
        if self.enabled and self.form == "thesis" and self.d_kz <= 0.0:
            raise ParameterError(f"{source}: 'softening.d_kz' must be > 0 for softening.form thesis")

    def s(self, n: float) -> float:
        """Stiffness factor s(N) = A - B tanh(N C) of eq. 4.9 [-]."""
        return self.a - self.b * math.tanh(n * self.c)


class ValleyDetector:
    """Detects the start of a new deflection cycle, one sample at a time."""

    def __init__(self, deadband: float) -> None:
        self.deadband = deadband
        self.reset()

    def reset(self) -> None:
        self._n = 0
        self._r1 = 0.0      # rho_{i-1}
        self._r2 = 0.0      # rho_{i-2}
        self._falling = False
        self._ext = 0.0     # running peak (rising) or valley (falling)

    def update(self, rho: float) -> bool:
        """Feed rho_i [m]; True when sample i starts a new cycle."""
        n = self._n
        self._n = n + 1
        if self.deadband == 0.0:
            start = n >= 2 and rho - self._r1 > 0.0 and self._r1 - self._r2 < 0.0
            self._r2, self._r1 = self._r1, rho
            return start
        if n == 0:
            self._ext = rho
            return False
        if self._falling:
            if rho < self._ext:
                self._ext = rho
            elif rho > self._ext + self.deadband:
                self._falling = False
                self._ext = rho
                return True
        elif rho > self._ext:
            self._ext = rho
        elif rho < self._ext - self.deadband:
            self._falling = True
            self._ext = rho
        return False


def cycle_starts(rho: np.ndarray, deadband: float) -> np.ndarray:
    """Indices of the samples that start a new deflection cycle: ValleyDetector's answer,
    vectorised (between two events the detector only tracks a running max or min)."""
    rho = np.asarray(rho, dtype=float)
    if deadband == 0.0:
        d = np.diff(rho)
        return np.flatnonzero((d[1:] > 0.0) & (d[:-1] < 0.0)) + 2
    n = rho.size
    starts: list[int] = []
    if n < 2:
        return np.zeros(0, dtype=np.int64)
    falling, ext, i = False, float(rho[0]), 0
    while i < n - 1:
        j0, w, hit_at = i + 1, 256, -1
        while j0 < n:
            seg = rho[j0:j0 + w]
            if falling:
                run = np.minimum.accumulate(np.concatenate(([ext], seg)))[1:]
                hit = np.flatnonzero(seg > run + deadband)
            else:
                run = np.maximum.accumulate(np.concatenate(([ext], seg)))[1:]
                hit = np.flatnonzero(seg < run - deadband)
            if hit.size:
                hit_at = j0 + int(hit[0])
                break
            ext = float(run[-1])
            j0, w = j0 + w, 2 * w
        if hit_at < 0:
            break
        if falling:
            starts.append(hit_at)
        falling, ext, i = not falling, float(rho[hit_at]), hit_at
    return np.array(starts, dtype=np.int64)


class _Memory:
    """Cycle counter, stiffness scale and intercept of App. E.1 (shared by both paths)."""

    def __init__(self, p: SofteningParams) -> None:
        self.p = p
        self.s1 = p.s(1.0)
        self.d0 = p.d_kz if p.d_kz > 0.0 else 1.0     # nested form: only ratios matter
        self.kv = self.s1 * self.d0                   # virgin stiffness k_z0
        self.reset()

    def reset(self) -> None:
        self.m = 1.0             # N_t
        self.dkz = self.d0       # D_kz
        self.k = self.kv         # k_z
        self.d = 0.0             # intercept [N]
        self.global_max = 0.0    # largest deflection of the ended cycles [m]
        self.cycle_max = -math.inf

    def new_cycle(self, f_old: float, rho: float, f_in: float, nested: bool) -> None:
        """Start a cycle at a sample whose force under the old law is f_old (eq. 4.10)."""
        self.m += 1.0
        if self.cycle_max > self.global_max:
            self.m = 2.0
            self.dkz = self.k / self.s1
        self.global_max = max(self.global_max, self.cycle_max)
        self.cycle_max = -math.inf
        self.k = self.p.s(self.m) * self.dkz
        self.d = f_old - (self.k / self.kv * f_in if nested else self.k * rho)

    def recover(self, factor: float) -> None:
        """Decay the memory by factor = exp(-dt / tau)."""
        self.m = 1.0 + (self.m - 1.0) * factor
        self.dkz = self.d0 + (self.dkz - self.d0) * factor
        self.d *= factor
        self.global_max *= factor
        self.k = self.p.s(self.m) * self.dkz


class SofteningStepper:
    """One tick of the softening model; equals ``Softening.apply`` sample for sample."""

    def __init__(self, p: SofteningParams) -> None:
        self.p = p
        self.nested = p.form == "nested"
        self.mem = _Memory(p)
        self.det = ValleyDetector(p.deadband)
        self._t: float | None = None

    def reset(self) -> None:
        self.mem.reset()
        self.det.reset()
        self._t = None

    def step(self, rho: float, x: float, t: float, fz: float, kz: float) -> tuple[float, float]:
        mem = self.mem
        if self.p.recovery_time > 0.0 and self._t is not None and t > self._t:
            mem.recover(math.exp(-(t - self._t) / self.p.recovery_time))
        self._t = t
        if rho > mem.cycle_max:
            mem.cycle_max = rho
        if self.det.update(rho):
            f_old = mem.k / mem.kv * fz + mem.d if self.nested else mem.k * rho + mem.d
            mem.new_cycle(f_old, rho, fz, self.nested)
        if self.nested:
            g = mem.k / mem.kv
            return g * fz + mem.d, g * kz
        return mem.k * rho + mem.d, mem.k

    def state(self) -> dict[str, float]:
        return {"cycle_count": self.mem.m, "stiffness_scale": self.mem.dkz}


class Softening:
    """The stress-softening effect (eq. 4.9, 4.10, App. E.1), batch and stepwise."""

    NAME: ClassVar[str] = "softening"
    Params: ClassVar[type[ParamGroup]] = SofteningParams
    STATE: ClassVar[tuple[str, ...]] = ("cycle_count", "stiffness_scale")

    def __init__(self, params: SofteningParams, *, tire: TireParams | None = None,
                 road: RoadProfile | None = None) -> None:
        """``tire``: needed by the rolling and strain variants; ``road``: by the strain
        variants (they take the axle height z in apply/step)."""
        self.p = params
        self._rolling: Any = None
        self.uses_pose = False
        if params.variant in ("strain_rolling", "strain_global"):
            from .softening_strain import StrainSoftening
            self._rolling = StrainSoftening(params, tire, road)
            self.uses_pose = True
        elif params.variant == "rolling":
            from .softening_rolling import RollingSoftening
            self._rolling = RollingSoftening(params, tire)
        elif params.variant == "max_strain":
            from .softening_max_strain import MaxStrainSoftening
            self._rolling = MaxStrainSoftening(params)

    def stepper(self) -> Any:
        if self._rolling is not None:
            return self._rolling.stepper()
        return SofteningStepper(self.p)

    def apply(self, rho: np.ndarray, x: np.ndarray, t: np.ndarray,
              fz: np.ndarray, kz: np.ndarray, z: np.ndarray | None = None) -> EffectTrace:
        if self.uses_pose:
            return self._rolling.apply(rho, x, t, fz, kz, z=z)
        if self._rolling is not None:
            return self._rolling.apply(rho, x, t, fz, kz)
        if self.p.recovery_time > 0.0:
            return self._apply_stepwise(rho, x, t, fz, kz)
        n = rho.size
        nested = self.p.form == "nested"
        starts = cycle_starts(rho, self.p.deadband)
        bounds = np.concatenate(([0], starts + 1))
        bounds = bounds[bounds < n]
        seg_max = np.maximum.reduceat(rho, bounds) if n else np.empty(0)
        mem = _Memory(self.p)
        ks = np.empty(starts.size + 1)
        ds = np.empty(starts.size + 1)
        ms = np.empty(starts.size + 1)
        dk = np.empty(starts.size + 1)
        ks[0], ds[0], ms[0], dk[0] = mem.k, mem.d, mem.m, mem.dkz
        for j, i in enumerate(starts.tolist()):
            mem.cycle_max = float(seg_max[j])
            r, f = float(rho[i]), float(fz[i])
            f_old = mem.k / mem.kv * f + mem.d if nested else mem.k * r + mem.d
            mem.new_cycle(f_old, r, f, nested)
            ks[j + 1], ds[j + 1], ms[j + 1], dk[j + 1] = mem.k, mem.d, mem.m, mem.dkz
        seg = np.searchsorted(starts, np.arange(n), side="right")
        k, d = ks[seg], ds[seg]
        if nested:
            g = k / mem.kv
            out_f, out_k = g * fz + d, g * kz
        else:
            out_f, out_k = k * rho + d, k
        return EffectTrace(out_f, out_k, {"cycle_count": ms[seg], "stiffness_scale": dk[seg]})

    def _apply_stepwise(self, rho: np.ndarray, x: np.ndarray, t: np.ndarray,
                        fz: np.ndarray, kz: np.ndarray) -> EffectTrace:
        st = self.stepper()
        n = rho.size
        out_f, out_k, m, dk = (np.empty(n) for _ in range(4))
        for i, (r, xi, ti, f, k) in enumerate(zip(rho.tolist(), x.tolist(), t.tolist(),
                                                  fz.tolist(), kz.tolist())):
            out_f[i], out_k[i] = st.step(r, xi, ti, f, k)
            m[i], dk[i] = st.mem.m, st.mem.dkz
        return EffectTrace(out_f, out_k, {"cycle_count": m, "stiffness_scale": dk})
