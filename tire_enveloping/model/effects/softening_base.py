"""What every softening variant shares: the ``softening.*`` group (eq. 4.9, 4.10), the
valley detector of App. E.1 and the base class of the variant classes. The model and the
variants are described in ``softening.py``; each variant is one class in its own module.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..core_params import TireParams
from ..paramspec import ParamGroup, ParameterError, param
from ..road import RoadProfile
from .base import EffectStepper, EffectTrace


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
    form: str = param(
        "thesis",
        doc="force law: thesis (F = k_z rho + d, eq. 4.9) or nested "
        "(F = k_z/k_z0 F_sym + d, equal to the baseline at zero strength)",
        choices=("thesis", "nested"),
    )
    variant: str = param(
        "global",
        doc="global (one memory for the whole tyre, the thesis) or "
        "rolling (the memory travels with the tread: one per material point, the "
        "contact patch averages them; needs the tyre parameters) or max_strain "
        "(pseudo-elastic: softer below the largest past deflection, Ogden-Roxburgh) "
        "or strain_rolling / strain_global (pseudo-elastic law of each tread point's "
        "own compression on the real road; memory per point or shared)",
        choices=("global", "rolling", "max_strain", "strain_rolling", "strain_global"),
    )
    a: float = param(1.0, doc="A of eq. 4.9", lo=0.0, hi=1000.0)
    b: float = param(0.0, doc="B of eq. 4.9 (0: no softening)", lo=0.0, hi=1000.0)
    c: float = param(1.0, doc="C of eq. 4.9", lo=1e-3, hi=100.0)
    d_kz: float = param(
        0.0, unit="N/m", doc="initial stiffness scale D_kz of eq. 4.9 (required by the thesis form)", lo=0.0, hi=1e9
    )
    deadband: float = param(
        2e-5, unit="m", doc="deflection deadband of the valley detector (0: App. E.1's rule verbatim)", lo=0.0, hi=1e-2
    )
    recovery_time: float = param(
        0.0, unit="s", doc="time constant of stiffness recovery (0: never recovers, as in the thesis)", lo=0.0, hi=1e9
    )
    max_speed: float = param(
        1.5,
        unit="m/s",
        doc="above this wheel speed the quasi-static softening model is out of its domain and a warning is given",
        lo=0.0,
        hi=1000.0,
    )

    def check(self, source: str) -> None:
        if self.b >= self.a:
            raise ParameterError(
                f"{source}: 'softening.b' ({self.b}) must be below 'softening.a' "
                f"({self.a}), else the stiffness A - B tanh(N C) reaches zero"
            )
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
        self._r1 = 0.0  # rho_{i-1}
        self._r2 = 0.0  # rho_{i-2}
        self._falling = False
        self._ext = 0.0  # running peak (rising) or valley (falling)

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
            seg = rho[j0 : j0 + w]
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


class SofteningVariant(abc.ABC):
    """Base of the softening variant classes (one per ``softening.variant``): the registry's
    NAME, Params and STATE, and the constructor every variant is built with."""

    NAME: ClassVar[str] = "softening"
    Params: ClassVar[type[ParamGroup]] = SofteningParams
    STATE: ClassVar[tuple[str, ...]] = ("cycle_count", "stiffness_scale")
    uses_pose: ClassVar[bool] = False

    def __init__(
        self, params: SofteningParams, *, tire: TireParams | None = None, road: RoadProfile | None = None
    ) -> None:
        """``tire``: needed by the rolling and strain variants; ``road``: by the strain
        variants (they read the axle height z in apply/step)."""
        self.p = params

    @abc.abstractmethod
    def apply(
        self, rho: np.ndarray, x: np.ndarray, t: np.ndarray, fz: np.ndarray, kz: np.ndarray, z: np.ndarray | None = None
    ) -> EffectTrace:
        """All samples at once; the stepper's numbers."""

    @abc.abstractmethod
    def stepper(self) -> EffectStepper:
        """A fresh one-tick form with virgin memory."""
