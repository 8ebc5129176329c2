"""Rate-dependent (viscous) damping of the vertical force (``damping.*``).

Hunt-Crossley form: the damping force scales with the elastic force, so it vanishes without
contact and grows with the contact patch::

    F = F_in (1 + alpha drho/dt),     c_eq = alpha F_in   [N s/m]

alpha [s/m] is the damping per newton of load: at F_in = F_z0 the equivalent Kelvin-Voigt
coefficient is alpha F_z0 (so a property file's VERTICAL_DAMPING c_z maps to alpha = c_z / F_z0).
Unlike F_in + c drho/dt it does not jump where contact starts, and gives no force beyond lift-off.

The deflection rate is the backward difference, the same in both paths:

    drho/dt_i = (rho_i - rho_{i-1}) / (t_i - t_{i-1}),   0 at the first sample,

and the previous rate is kept where t_i <= t_{i-1} (a repeated stamp). Sensor noise passes
into the rate unfiltered (e.g. 2 um axle noise at 1 kHz: ~3e-3 m/s, alpha = 0.01: 0.003 % of F).

Nested: alpha = 0 gives F = F_in exactly. Rate dependent by design: on a cleat crossing
drho/dt = v drho/dx, so the term scales with the speed v and vanishes quasi-statically; it
advances the loading peaks' force and lowers the unloading side (a peak asymmetry growing with
speed, and no residual force). Stiffness: k_in (1 + alpha drho/dt).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..core_params import TireParams
from ..paramspec import ParamGroup, param
from ..road import RoadProfile
from .base import EffectTrace


@dataclass(frozen=True)
class DampingParams(ParamGroup):
    """``damping.*`` keys: the Hunt-Crossley damping factor."""

    PREFIX: ClassVar[str] = "damping"
    # what a diagnosis fits (c_eq up to 1 N s/m per N of load, searched by decades)
    FIT: ClassVar[dict[str, tuple[float, float]]] = {"alpha": (0.0, 1.0)}
    FIT_LOG: ClassVar[frozenset[str]] = frozenset({"alpha"})

    enabled: bool = param(False, doc="run the viscous (rate-dependent) damping term")
    alpha: float = param(
        0.0,
        unit="s/m",
        doc="Hunt-Crossley damping factor alpha: F = F_in (1 + "
        "alpha drho/dt); equivalent viscous coefficient alpha F_in [N s/m] (0: none)",
        lo=0.0,
        hi=10.0,
    )


class DampingStepper:
    """One tick of the damping term; ``Damping.apply`` gives the same numbers."""

    def __init__(self, p: DampingParams) -> None:
        self.alpha = p.alpha
        self.reset()

    def reset(self) -> None:
        self._prev: tuple[float, float] | None = None  # (rho, t) of the previous sample
        self.rate = 0.0

    def step(self, rho: float, x: float, t: float, fz: float, kz: float, z: float = math.nan) -> tuple[float, float]:
        prev = self._prev
        if prev is not None and t > prev[1]:
            self.rate = (rho - prev[0]) / (t - prev[1])
        self._prev = (rho, t)
        g = 1.0 + self.alpha * self.rate
        return fz * g, kz * g

    def state(self) -> dict[str, float]:
        return {"deflection_rate": self.rate}

    def set_road(self, road: RoadProfile) -> None:
        """Nothing to do: this effect does not read the road."""


def deflection_rate(rho: np.ndarray, t: np.ndarray) -> np.ndarray:
    """drho/dt [m/s] by the backward difference of the module docstring (the stepper's)."""
    n = rho.size
    rate = np.zeros(n)
    if n < 2:
        return rate
    dt = t[1:] - t[:-1]
    ok = dt > 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        raw = (rho[1:] - rho[:-1]) / dt
    rate[1:] = np.where(ok, raw, 0.0)
    valid = np.concatenate(([True], ok))
    last = np.maximum.accumulate(np.where(valid, np.arange(n), 0))
    return rate[last]


class Damping:
    """Viscous damping (module docstring), batch and stepwise."""

    NAME: ClassVar[str] = "damping"
    Params: ClassVar[type[ParamGroup]] = DampingParams
    STATE: ClassVar[tuple[str, ...]] = ("deflection_rate",)
    uses_pose: ClassVar[bool] = False

    def __init__(
        self, params: DampingParams, *, tire: TireParams | None = None, road: RoadProfile | None = None
    ) -> None:
        self.p = params

    def stepper(self) -> DampingStepper:
        return DampingStepper(self.p)

    def apply(
        self, rho: np.ndarray, x: np.ndarray, t: np.ndarray, fz: np.ndarray, kz: np.ndarray, z: np.ndarray | None = None
    ) -> EffectTrace:
        rate = deflection_rate(np.asarray(rho, dtype=float), np.asarray(t, dtype=float))
        g = 1.0 + self.p.alpha * rate
        return EffectTrace(fz * g, kz * g, {"deflection_rate": rate})
