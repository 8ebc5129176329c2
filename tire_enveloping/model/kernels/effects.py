"""Effect laws that run sample by sample over a whole run, compiled (``Effect.apply``'s loops).

Each kernel is the operations of its effect's stepper (model/effects/), tick after tick, so
the batch and the per-tick paths give the same numbers.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

Arr = npt.NDArray[np.float64]


@njit(cache=True)
def play_hysteresis(rho: Arr, fz: Arr, kz: Arr, emax: float, lam: float, r: float) -> tuple[Arr, Arr]:
    """``HysteresisStepper.step`` over a run: the play operator of half-width r [m] on the
    deflection rho [m]; while its output falls, the residual deflection e [m] approaches e_max
    over the unloading travel lam [m]; force fz - kz e [N]. Returns (force, e)."""
    n = rho.size
    f = np.empty(n)
    e_out = np.empty(n)
    e = 0.0
    pl = 0.0
    for i in range(n):
        if i == 0:
            pl = rho[i] - r
        else:
            lo = rho[i] - r
            hi = rho[i] + r
            q = lo if pl < lo else (hi if pl > hi else pl)
            if q < pl:
                e = emax - (emax - e) * math.exp((q - pl) / lam)
            pl = q
        f[i] = fz[i] - kz[i] * e
        e_out[i] = e
    return f, e_out
