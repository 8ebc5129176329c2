"""The thesis' stress softening (``softening.variant: global``, App. E.1): one memory for
the whole tyre, a new cycle at each deflection valley, eq. 4.10 at a new maximum (see
``softening.py``)."""

from __future__ import annotations

import math

import numpy as np

from ..road import RoadProfile
from .base import EffectTrace
from .softening_base import SofteningParams, SofteningVariant, ValleyDetector, cycle_starts


class _Memory:
    """Cycle counter, stiffness scale and intercept of App. E.1 (shared by both paths)."""

    def __init__(self, p: SofteningParams) -> None:
        self.p = p
        self.s1 = p.s(1.0)
        self.d0 = p.d_kz if p.d_kz > 0.0 else 1.0  # nested form: only ratios matter
        self.kv = self.s1 * self.d0  # virgin stiffness k_z0
        self.reset()

    def reset(self) -> None:
        self.m = 1.0  # N_t
        self.dkz = self.d0  # D_kz
        self.k = self.kv  # k_z
        self.d = 0.0  # intercept [N]
        self.global_max = 0.0  # largest deflection of the ended cycles [m]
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

    def step(self, rho: float, x: float, t: float, fz: float, kz: float, z: float = math.nan) -> tuple[float, float]:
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

    def set_road(self, road: RoadProfile) -> None:
        """Nothing to do: this variant does not read the road."""


class GlobalSoftening(SofteningVariant):
    """``global``: the stress-softening effect of eq. 4.9, 4.10 and App. E.1, batch and stepwise."""

    def stepper(self) -> SofteningStepper:
        return SofteningStepper(self.p)

    def apply(
        self, rho: np.ndarray, x: np.ndarray, t: np.ndarray, fz: np.ndarray, kz: np.ndarray, z: np.ndarray | None = None
    ) -> EffectTrace:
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

    def _apply_stepwise(
        self, rho: np.ndarray, x: np.ndarray, t: np.ndarray, fz: np.ndarray, kz: np.ndarray
    ) -> EffectTrace:
        st = self.stepper()
        n = rho.size
        out_f, out_k, m, dk = (np.empty(n) for _ in range(4))
        for i, (r, xi, ti, f, k) in enumerate(zip(rho.tolist(), x.tolist(), t.tolist(), fz.tolist(), kz.tolist())):
            out_f[i], out_k[i] = st.step(r, xi, ti, f, k)
            m[i], dk[i] = st.mem.m, st.mem.dkz
        return EffectTrace(out_f, out_k, {"cycle_count": m, "stiffness_scale": dk})
