"""Rate-independent loading/unloading hysteresis with residual strain (``hysteresis.*``).

The thesis attributes the trough asymmetry to hysteresis and residual strain (ch. 3.3, Fig.
3.9b: the points A, C, E, G at one deflection carry decreasing forces, each cycle leaving
some residual strain) but does not model it. This term does, in deflection space:

    p_i   = min(max(p_{i-1}, rho_i - r), rho_i + r),    p_0 = rho_0 - r         (play operator)
    L_i   = max(p_{i-1} - p_i, 0)                       (unloading travel of the play output)
    e_i   = e_max - (e_max - e_{i-1}) exp(-L_i / lambda),   e_0 = 0             (residual deflection)
    F     = F_in - k_in e                               (the force-deflection curve shifted by e)

* The play operator (half-width r) filters reversals smaller than 2 r (sensor noise) and
  starts the tyre on its loading branch (the pre-load was a loading). Every unloading beyond
  the play adds residual deflection, saturating at e_max with unloading travel lambda; reloading
  keeps it. So the unloading branch lies below the loading branch (a loop, energy lost), and
  the next loading starts lower at the same deflection (A > C > E > G of Fig. 3.9b).
* F_in - k_in e is F_in(rho - e) to first order (exact for a linear law; for eq. 2.7 the error is
  q_Fz2 F_z0 (e / R0)^2, milli-newtons): the residual strain as a shift of the curve.
* Rate independent: e and F depend only on the sequence of deflections, not on t. The
  exponential form makes e additive in travel, so any sampling of a monotone deflection path
  gives the same e at common points.
* Nested: e_max = 0 gives e = 0 and F = F_in exactly.
* Signatures on a cleat crossing: the trough after phase 2 follows one more unloading (the
  phase 2 peak down to the trough) than the trough after phase 1, so F_t2 < F_t1: a positive
  trough asymmetry, proportional to that middle excursion, which shrinks with load (as the
  measured trough asymmetry does). A pure play (Prandtl-Ishlinskii, Preisach) hysteresis cannot
  do this: with return-point memory, the mirror-symmetric deflection T1 -> P2 -> T2 = T1 brings
  the output back to its value at T1, so such a loop leaves the troughs equal. The last peak
  also follows more unloading than the first, so the term gives a peak asymmetry of the same
  sign as softening's; and residual strain at fixed axle height gives a negative residual
  force, -k_in e after the cleat (softening's is positive): the residual's sign and the trough
  asymmetry tell the two apart.
* Stiffness: k_in passes through (the elastic stiffness with the residual deflection frozen).

Variant ``lead`` (``hysteresis.variant: lead``): the rolling tyre's rate-independent hysteresis
as a lead of the contact pressure. Tread rubber that is being loaded (the front of the patch)
carries more than rubber being unloaded (the rear) by an amount that does not depend on the
speed (friction-like, Jenkins/Iwan elements): the pressure centre moves forward and the axle
force answers the deflection a distance delta ahead of the wheel centre::

    F = F_in + k_in delta drho/ds,     drho/ds = (rho_i - rho_{i-1}) / |x_i - x_{i-1}|

(first order in delta of F_in(rho(x + delta))), s the distance rolled (so the lead points in
the direction of travel, either way). It depends on the path, not on time: the same at every
speed, which is what separates it from ``damping`` (F_in alpha drho/dt), whose contribution
grows with the speed. The slope is taken over at least LEAD_BASE (0.25 mm) of travel (held in
between, 0 before the first such step), so a standing or creeping wheel with noisy x and rho
cannot blow it up; with samples 0.25 mm or more apart it is the backward difference. Half a
sample of lag, which delta absorbs.
delta = 0 gives F = F_in exactly. Parameter ``hysteresis.lead`` delta [m]; the ``residual``
keys are not used by this variant (nor ``lead`` by ``residual``).

Parameters (variant ``residual``): ``hysteresis.residual_deflection`` e_max (the strength; 0 = off),
``hysteresis.travel`` lambda, ``hysteresis.play`` r. For lambda much larger than the unloading
travels only e_max / lambda is identifiable (e ~ e_max L / lambda): fix lambda then.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..core_params import TireParams
from ..paramspec import ParamGroup, param
from ..road import RoadProfile
from ..kernels import effects as _ke
from .base import EffectTrace


@dataclass(frozen=True)
class HysteresisParams(ParamGroup):
    """``hysteresis.*`` keys: residual deflection from unloading, through a play operator."""

    PREFIX: ClassVar[str] = "hysteresis"
    # what a diagnosis fits (ranges narrower than the YAML bounds, searched by decades)
    FIT: ClassVar[dict[str, tuple[float, float]]] = {"residual_deflection": (0.0, 2e-3), "travel": (5e-4, 0.05)}
    FIT_LOG: ClassVar[frozenset[str]] = frozenset({"residual_deflection", "travel"})
    # per variant (the diagnosis' candidates): lead fits the lead only
    FIT_BY_VARIANT: ClassVar[dict[str, dict[str, tuple[float, float]]]] = {
        "residual": {"residual_deflection": (0.0, 2e-3), "travel": (5e-4, 0.05)},
        "lead": {"lead": (0.0, 0.01)},
    }
    FIT_LOG_BY_VARIANT: ClassVar[dict[str, frozenset[str]]] = {
        "residual": frozenset({"residual_deflection", "travel"}),
        "lead": frozenset({"lead"}),
    }

    enabled: bool = param(False, doc="run the loading/unloading hysteresis with residual strain")
    variant: str = param(
        "residual",
        doc="residual (residual deflection left by unloading, through "
        "a play operator) or lead (rate-independent lead of the contact pressure: "
        "F = F_in + k_in lead drho/ds)",
        choices=("residual", "lead"),
    )
    lead: float = param(
        0.0,
        unit="m",
        doc="lead variant: distance delta ahead of the wheel centre "
        "at which the force answers the deflection (0: none)",
        lo=0.0,
        hi=0.05,
    )
    residual_deflection: float = param(
        0.0,
        unit="m",
        doc="saturation value e_max of the residual deflection left by unloading (0: no hysteresis)",
        lo=0.0,
        hi=0.01,
    )
    travel: float = param(
        0.005,
        unit="m",
        doc="unloading travel lambda over which the residual deflection approaches e_max (to 63 %)",
        lo=1e-5,
        hi=1.0,
    )
    play: float = param(
        2e-5,
        unit="m",
        doc="half-width r of the play operator: deflection reversals smaller than 2 r leave no residual deflection",
        lo=0.0,
        hi=1e-3,
    )


class HysteresisStepper:
    """One tick of the hysteresis term; ``Hysteresis.apply`` runs exactly this."""

    def __init__(self, p: HysteresisParams) -> None:
        self.emax, self.lam, self.r = p.residual_deflection, p.travel, p.play
        self.reset()

    def reset(self) -> None:
        self.pl: float | None = None  # play output p [m]
        self.e = 0.0  # residual deflection [m]

    def step(self, rho: float, x: float, t: float, fz: float, kz: float, z: float = math.nan) -> tuple[float, float]:
        pl = self.pl
        if pl is None:
            self.pl = rho - self.r
        else:
            lo, hi = rho - self.r, rho + self.r
            q = lo if pl < lo else (hi if pl > hi else pl)
            if q < pl:
                self.e = self.emax - (self.emax - self.e) * math.exp((q - pl) / self.lam)
            self.pl = q
        return fz - kz * self.e, kz

    def state(self) -> dict[str, float]:
        return {"residual_deflection": self.e}

    def set_road(self, road: RoadProfile) -> None:
        """Nothing to do: this effect does not read the road."""


class LeadStepper:
    """One tick of the ``lead`` variant; ``Hysteresis.apply`` gives the same numbers."""

    def __init__(self, p: HysteresisParams) -> None:
        self.delta = p.lead
        self.reset()

    def reset(self) -> None:
        self.anchor: tuple[float, float] | None = None
        self.slope = 0.0

    def step(self, rho: float, x: float, t: float, fz: float, kz: float, z: float = math.nan) -> tuple[float, float]:
        if self.anchor is None:
            self.anchor = (rho, x)
        else:
            dx = abs(x - self.anchor[1])
            if dx >= LEAD_BASE:
                self.slope = (rho - self.anchor[0]) / dx
                self.anchor = (rho, x)
        return fz + kz * self.delta * self.slope, kz

    def state(self) -> dict[str, float]:
        return {"residual_deflection": 0.0}

    def set_road(self, road: RoadProfile) -> None:
        """Nothing to do: this effect does not read the road."""


LEAD_BASE = 2.5e-4  # [m] travel over which the lead variant's slope drho/ds is taken (noise-proof)


def lead_slope(rho: np.ndarray, x: np.ndarray) -> np.ndarray:
    """drho/ds of the lead variant per sample: the difference to the anchor sample, taken once the
    wheel has rolled LEAD_BASE from it (then the anchor moves to this sample), held in between;
    0 until the first such step. With samples at least LEAD_BASE apart it is the plain backward
    difference (vectorised); otherwise the anchor rule sample by sample."""
    n = rho.size
    slope = np.zeros(n)
    if n < 2:
        return slope
    dx = np.abs(np.diff(x))
    if np.all(dx >= LEAD_BASE):
        slope[1:] = np.diff(rho) / dx
        return slope
    r_l, x_l = rho.tolist(), x.tolist()
    ar, ax, s = r_l[0], x_l[0], 0.0
    out = [0.0]
    for r, xi in zip(r_l[1:], x_l[1:]):
        d = abs(xi - ax)
        if d >= LEAD_BASE:
            s = (r - ar) / d
            ar, ax = r, xi
        out.append(s)
    return np.array(out)


class Hysteresis:
    """Residual-strain hysteresis (module docstring), batch and stepwise."""

    NAME: ClassVar[str] = "hysteresis"
    Params: ClassVar[type[ParamGroup]] = HysteresisParams
    STATE: ClassVar[tuple[str, ...]] = ("residual_deflection",)
    uses_pose: ClassVar[bool] = False

    def __init__(
        self, params: HysteresisParams, *, tire: TireParams | None = None, road: RoadProfile | None = None
    ) -> None:
        self.p = params

    def stepper(self) -> HysteresisStepper | LeadStepper:
        return LeadStepper(self.p) if self.p.variant == "lead" else HysteresisStepper(self.p)

    def apply(
        self, rho: np.ndarray, x: np.ndarray, t: np.ndarray, fz: np.ndarray, kz: np.ndarray, z: np.ndarray | None = None
    ) -> EffectTrace:
        if self.p.variant == "lead":
            f = fz + kz * (self.p.lead * lead_slope(rho, x))
            return EffectTrace(f, np.array(kz, dtype=float, copy=True), {"residual_deflection": np.zeros(rho.size)})
        p = self.p  # HysteresisStepper.step over the run, compiled (kernels/effects.py)
        f, e = _ke.play_hysteresis(
            np.ascontiguousarray(rho, dtype=float),
            np.ascontiguousarray(fz, dtype=float),
            np.ascontiguousarray(kz, dtype=float),
            p.residual_deflection,
            p.travel,
            p.play,
        )
        return EffectTrace(f, np.array(kz, dtype=float, copy=True), {"residual_deflection": e})
