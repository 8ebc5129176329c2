"""The valley detector's deadband chosen by the data (``fit`` and ``diagnose``, ``--deadband auto``).

The deadband keeps sensor noise on the pose from counting as deflection cycles (softening's
reset rule, App. E.1), but a fixed one also removes shallow real valleys, changing the cycle
count against the thesis' rule (the 20 um default on noiseless fixed-axle runs: eps 0.34 %
instead of the noise level). So the data decide:

    sigma_rho = 1.4826 MAD(d2 rho) / sqrt(6)      the deflection's sample-to-sample noise per run,
                                                  rho the start model's deflection from the poses
    deadband  = DEADBAND_SIGMAS * max_j sigma_rho  (0 below NOISE_FLOOR: noiseless poses)

(a noise excursion over a flat stretch of a run spans about 7 sigma; DEADBAND_SIGMAS = 8 stays
above it), rounded up to 0.1 um. A valley of the smoothed deflection (moving average over
SMOOTH samples) that the chosen deadband no longer counts is
reported: it is present in the data and removed by the choice. "Valleys of the smoothed
deflection" are counted with the deadband scaled to the averaged noise (DEADBAND_SIGMAS sigma / sqrt(SMOOTH)).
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
NOISE_FLOOR = 1e-7        # [m] below this the poses count as noiseless
QUANTUM = 1e-7            # [m] the chosen deadband is rounded up to this
SMOOTH = 9                # samples of the moving average that finds the valleys present in the data


@dataclass
class DeadbandChoice:
    value: float                         # [m]
    sigma: dict[str, float]              # per run: deflection noise [m]
    removed: dict[str, int] = field(default_factory=dict)    # per run: valleys the value removes
    warnings: list[str] = field(default_factory=list)

    def describe(self) -> str:
        s = max(self.sigma.values(), default=0.0)
        return (f"softening.deadband chosen from the data: {self.value * 1e6:.1f} um "
                f"(deflection noise of the poses up to {s * 1e6:.2f} um; {DEADBAND_SIGMAS:g} sigma, 0 when noiseless)")

    def to_json(self) -> dict[str, object]:
        return {"value_m": self.value, "rule": f"{DEADBAND_SIGMAS:g} x the deflection noise of the poses "
                "(1.4826 MAD of second differences / sqrt 6), 0 below 0.1 um", "sigma_m": self.sigma,
                "valleys_removed": self.removed, "warnings": list(self.warnings)}


def deflection_noise(rho: np.ndarray) -> float:
    """Sample-to-sample noise of a deflection signal [m] (robust to its smooth part)."""
    if rho.size < 5:
        return 0.0
    d2 = np.diff(rho, 2)
    return float(1.4826 * np.median(np.abs(d2 - np.median(d2))) / math.sqrt(6.0))


def choose_deadband(runs: Sequence[Measurement], start: ModelParams) -> DeadbandChoice:
    """The deadband for these runs (module docstring), from the start parameters' deflection."""
    p = start.with_values(**{"softening.enabled": False})
    sig: dict[str, float] = {}
    rhos: dict[str, np.ndarray] = {}
    for m in runs:
        rho = Model(p, m.road, x_range=(float(m.x.min()), float(m.x.max()))).simulate(m.x, m.z, m.t).plane.deflection
        rhos[m.name] = rho
        sig[m.name] = deflection_noise(rho)
    s = max(sig.values(), default=0.0)
    value = 0.0 if s < NOISE_FLOOR else math.ceil(DEADBAND_SIGMAS * s / QUANTUM) * QUANTUM
    out = DeadbandChoice(value, sig)
    if value > 0.0:
        k = np.ones(SMOOTH) / SMOOTH
        for name, rho in rhos.items():
            smooth = np.convolve(rho, k, mode="valid")
            present = cycle_starts(smooth, DEADBAND_SIGMAS * s / math.sqrt(SMOOTH)).size   # the noise averaged down
            kept = cycle_starts(rho, value).size
            if present > kept:
                out.removed[name] = present - kept
                out.warnings.append(f"softening.deadband {value * 1e6:.1f} um removes {present - kept} valley(s) "
                                    f"present in the data of run {name} (the pose noise needs it; set "
                                    "--deadband to override)")
    return out
