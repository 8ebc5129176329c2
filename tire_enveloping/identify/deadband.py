"""The valley detector's deadband chosen by the data (``fit`` and ``diagnose``, ``--deadband auto``).

The deadband keeps sensor noise on the pose from counting as deflection cycles (softening's
reset rule, App. E.1), but a fixed one also removes shallow real valleys, changing the cycle
count against the thesis' rule (the 20 um default on noiseless fixed-axle runs: eps 0.34 %
instead of the noise level). So the data decide, in two steps:

1. **The floor, from the poses.** The deflection's sample-to-sample noise per run::

       sigma_rho = 1.4826 MAD(d2 rho) / sqrt(6)      rho the start model's deflection from the poses
       floor     = DEADBAND_SIGMAS * max_j sigma_rho  (0 below NOISE_FLOOR: noiseless poses)

   rounded up to 0.1 um (a noise excursion over a flat stretch spans about 7 sigma;
   DEADBAND_SIGMAS = 8 stays above it): no smaller deadband is tried, noise would count.
2. **The candidates, from the forces.** The floor and the start YAML's value (when above the
   floor). When they give the same cycle starts on every run, the YAML's is kept (nothing to
   decide). Otherwise the fit that the deadband matters to is run with each (``fit``: the stages
   from the first softening stage on, judged by the last; ``diagnose``: the softening/global
   attribution fit) and the one with the
   lower error is taken; the errors are reported.

A valley of the smoothed deflection (moving average over SMOOTH samples, counted with the
floor scaled to the averaged noise) that the chosen deadband no longer counts is reported: it
is present in the data and removed by the choice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from ..model import Model, ModelParams
from ..model.effects.softening import cycle_starts
from .objective import Measurement

DEADBAND_SIGMAS = 8.0
NOISE_FLOOR = 1e-7  # [m] below this the poses count as noiseless
QUANTUM = 1e-7  # [m] the floor is rounded up to this
SMOOTH = 9  # samples of the moving average that finds the valleys present in the data


@dataclass
class DeadbandChoice:
    value: float  # [m] the chosen deadband
    floor: float  # [m] from the pose noise
    sigma: dict[str, float]  # per run: deflection noise [m]
    candidates: list[float] = field(default_factory=list)
    errors: dict[float, float] = field(default_factory=dict)  # candidate -> fit error [%] (when decided)
    how: str = ""
    removed: dict[str, int] = field(default_factory=dict)  # per run: valleys the value removes
    warnings: list[str] = field(default_factory=list)
    _rhos: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    @property
    def decided(self) -> bool:
        """True when the candidates remain to be told apart by a fit."""
        return len(self.candidates) == 1

    def describe(self) -> str:
        s = max(self.sigma.values(), default=0.0)
        tried = (
            ""
            if not self.errors
            else " (" + ", ".join(f"{v * 1e6:.1f} um: eps {e:.3f} %" for v, e in sorted(self.errors.items())) + ")"
        )
        return (
            f"softening.deadband chosen from the data: {self.value * 1e6:.1f} um, {self.how}{tried}; "
            f"pose noise floor {self.floor * 1e6:.1f} um (deflection noise up to {s * 1e6:.2f} um)"
        )

    def to_json(self) -> dict[str, object]:
        return {
            "value_m": self.value,
            "floor_m": self.floor,
            "how": self.how,
            "candidates_m": list(self.candidates),
            "errors_pct": {f"{v:.3g}": e for v, e in sorted(self.errors.items())},
            "rule": f"floor {DEADBAND_SIGMAS:g} x the deflection noise of the poses (1.4826 MAD of second "
            "differences / sqrt 6, 0 below 0.1 um); candidates the floor and the start YAML's value; "
            "the one with the lower fit error where they count different cycles",
            "sigma_m": self.sigma,
            "valleys_removed": self.removed,
            "warnings": list(self.warnings),
        }

    def choose(self, value: float, errors: dict[float, float] | None = None) -> None:
        """Settle on ``value`` (with the candidates' fit errors), and warn on valleys it removes."""
        self.value = value
        if errors:
            self.errors = dict(errors)
            self.how = "the lower fit error of the candidates"
        self.candidates = [value]
        self.removed, self.warnings = {}, []
        if value <= 0.0:
            return
        s = max(self.sigma.values(), default=0.0)
        k = np.ones(SMOOTH) / SMOOTH
        for name, rho in self._rhos.items():
            smooth = np.convolve(rho, k, mode="valid")
            present = cycle_starts(smooth, DEADBAND_SIGMAS * s / math.sqrt(SMOOTH)).size  # noise averaged down
            kept = cycle_starts(rho, value).size
            if present > kept:
                self.removed[name] = present - kept
                self.warnings.append(
                    f"softening.deadband {value * 1e6:.1f} um removes {present - kept} valley(s) "
                    f"present in the data of run {name} (set --deadband to override)"
                )


def deflection_noise(rho: np.ndarray) -> float:
    """Sample-to-sample noise of a deflection signal [m] (robust to its smooth part)."""
    if rho.size < 5:
        return 0.0
    d2 = np.diff(rho, 2)
    return float(1.4826 * np.median(np.abs(d2 - np.median(d2))) / math.sqrt(6.0))


def choose_deadband(runs: Sequence[Measurement], start: ModelParams) -> DeadbandChoice:
    """The floor and the candidates (module docstring); ``decided`` when one is left."""
    p = start.with_values(**{"softening.enabled": False})
    sig: dict[str, float] = {}
    rhos: dict[str, np.ndarray] = {}
    for m in runs:
        rho = Model(p, m.road, x_range=(float(m.x.min()), float(m.x.max()))).simulate(m.x, m.z, m.t).plane.deflection
        rhos[m.name] = rho
        sig[m.name] = deflection_noise(rho)
    s = max(sig.values(), default=0.0)
    floor = 0.0 if s < NOISE_FLOOR else math.ceil(DEADBAND_SIGMAS * s / QUANTUM) * QUANTUM
    given = max(floor, float(start.softening.deadband))
    out = DeadbandChoice(given, floor, sig, _rhos=rhos)
    cands = sorted({floor, given})
    if len(cands) > 1 and all(
        np.array_equal(cycle_starts(r, cands[0]), cycle_starts(r, cands[1])) for r in rhos.values()
    ):
        out.how = "the start YAML's (the candidates count the same cycles)"
        out.choose(given)
    elif len(cands) == 1:
        out.how = "the start YAML's" if given == start.softening.deadband else "the pose noise floor"
        out.choose(given)
    else:
        out.candidates = cands
        out.how = "to be decided by the fit"
    return out
