"""Stress softening as a pseudo-elastic law of the largest past deflection (the `max_strain`
variant of `softening`): Ogden & Roxburgh's (1999) classic reading of the Mullins effect.

Rubber reloaded below the largest strain it has seen is softer; on its primary loading path
(at the maximum) it is not. With one memory for the whole tyre (rho_max, the largest
deflection since the memory started at rho_ref, the first sample's deflection)::

    delta = r tanh(C (rho_max - rho_ref) / rho_ref)         damage, r = B/A of the softening group
    F     = F_in (1 - delta (1 - rho / rho_max))            (rho > 0; F_in without contact)

so the force is continuous, equals F_in at zero strength (B = 0) and on the primary path, and
after an obstacle (rho back to rho_ref < rho_max) it stays below the virgin force: a negative
residual force, which the thesis' E.1 rule (force line rotating about the valley) cannot give.
Recovery (softening.recovery_time tau > 0): rho_max relaxes towards rho_ref by exp(-dt / tau).
Published state: cycle_count 1 (no cycle counting here), stiffness_scale D_kz (1 - delta (1 - rho/rho_max)).
"""

from __future__ import annotations

import math
import numpy as np

from ..road import RoadProfile
from .base import EffectTrace
from .softening_base import SofteningParams, SofteningVariant

RHO_FLOOR = 1e-6  # [m] reference deflection floor (a run starting without contact)


class MaxStrainStepper:
    """One tick of ``max_strain``; ``MaxStrainSoftening.apply`` gives the same numbers."""

    def __init__(self, p: SofteningParams) -> None:
        self.r = p.b / p.a if p.a > 0 else 0.0
        self.c = p.c
        self.tau = p.recovery_time
        self.dkz = p.d_kz
        self.reset()

    def reset(self) -> None:
        self.ref: float | None = None
        self.rmax = 0.0
        self.t: float | None = None
        self.g = 1.0

    def step(self, rho: float, x: float, t: float, fz: float, kz: float, z: float = math.nan) -> tuple[float, float]:
        if self.ref is None:
            self.ref = max(rho, RHO_FLOOR)
            self.rmax = self.ref
        elif self.tau > 0.0 and self.t is not None and t > self.t:
            self.rmax = self.ref + (self.rmax - self.ref) * math.exp(-(t - self.t) / self.tau)
        self.t = t
        if rho > self.rmax:
            self.rmax = rho
        if rho <= 0.0:
            self.g = 1.0
            return fz, kz
        delta = self.r * math.tanh(self.c * (self.rmax - self.ref) / self.ref)
        self.g = 1.0 - delta * (1.0 - rho / self.rmax)
        return fz * self.g, kz * self.g + fz * delta / self.rmax

    def state(self) -> dict[str, float]:
        return {"cycle_count": 1.0, "stiffness_scale": self.dkz * self.g}

    def set_road(self, road: RoadProfile) -> None:
        """Nothing to do: this variant does not read the road."""


class MaxStrainSoftening(SofteningVariant):
    """``max_strain``: the pseudo-elastic law of the largest past deflection, batch and stepwise."""

    def stepper(self) -> MaxStrainStepper:
        return MaxStrainStepper(self.p)

    def apply(
        self, rho: np.ndarray, x: np.ndarray, t: np.ndarray, fz: np.ndarray, kz: np.ndarray, z: np.ndarray | None = None
    ) -> EffectTrace:
        n = rho.size
        if self.p.recovery_time > 0.0 or n == 0:
            st = self.stepper()
            f, k, sc = np.empty(n), np.empty(n), np.empty(n)
            for i, (a, b, c, d, e) in enumerate(zip(rho.tolist(), x.tolist(), t.tolist(), fz.tolist(), kz.tolist())):
                f[i], k[i] = st.step(a, b, c, d, e)
                sc[i] = st.state()["stiffness_scale"]
            return EffectTrace(f, k, {"cycle_count": np.ones(n), "stiffness_scale": sc})
        p = self.p
        r = p.b / p.a if p.a > 0 else 0.0
        ref = max(float(rho[0]), RHO_FLOOR)
        rmax = np.maximum(np.maximum.accumulate(rho), ref)
        delta = r * np.tanh(p.c * (rmax - ref) / ref)
        contact = rho > 0.0
        g = np.where(contact, 1.0 - delta * (1.0 - rho / rmax), 1.0)
        f = fz * g
        k = np.where(contact, kz * g + fz * delta / rmax, kz)
        return EffectTrace(f, k, {"cycle_count": np.ones(n), "stiffness_scale": p.d_kz * g})
