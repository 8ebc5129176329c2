"""The exact basic curve's tabulation (cam.BasicCurve._tabulate), compiled.

Z(X) = max over the cam window of z_road(X + s) + z_e(s) on a piecewise-linear road: each
segment k's tangent line over the X range where its tangent point lies on it, then each crest
vertex's term z_v + z_e(x_v - X) over the X range where the vertex is the local maximum (the
docstring of ``BasicCurve._tabulate`` has the argument). The same IEEE operations in the same
order as the numpy formulation it replaced, so the tables are bit for bit the same.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

Arr = npt.NDArray[np.float64]
IntArr = npt.NDArray[np.intp]


@njit(cache=True, inline="always")
def _span(lo: float, hi: float, x0: float, h: float, n: int) -> tuple[int, int]:
    """Grid nodes [start, stop) with X in [lo, hi] (BasicCurve's ``span``)."""
    start = max(0, int(math.ceil((lo - x0) / h - 1e-9)))
    stop = min(n, int(math.floor((hi - x0) / h + 1e-9)) + 1)
    return start, stop


@njit(cache=True)
def tabulate(
    grid: Arr,
    x0: float,
    h: float,
    vx: Arr,
    vz: Arr,
    m: Arr,
    s_star: Arr,
    lift: Arr,
    crest: IntArr,
    a: float,
    b: float,
    c: float,
) -> tuple[Arr, Arr]:
    """(Z, dZ/dX) [m, -] at the grid nodes; ``m`` the segments' slopes, ``s_star`` and ``lift``
    their tangent offsets and contour depths there, ``crest`` the crest vertices."""
    n = grid.size
    best = np.full(n, -np.inf)
    best_dz = np.zeros(n)
    for k in range(m.size):  # tangent on segment k: X + s* in [x_k, x_k+1]
        j0, j1 = _span(vx[k] - s_star[k], vx[k + 1] - s_star[k], x0, h, n)
        for j in range(j0, j1):
            val = vz[k] + m[k] * (grid[j] + s_star[k] - vx[k]) + lift[k]
            if val > best[j]:
                best[j] = val
                best_dz[j] = m[k]
    inv_c = 1.0 / c
    for v in crest:  # resting on crest vertex v where it is phi's local max (margin 2 h)
        j0, j1 = _span(
            max(vx[v] - a, vx[v] - s_star[v - 1] - 2.0 * h), min(vx[v] + a, vx[v] - s_star[v] + 2.0 * h), x0, h, n
        )
        for j in range(j0, j1):
            sv = vx[v] - grid[j]
            u = min(abs(sv) / a, 1.0)
            val = vz[v] + b * (1.0 - u**c) ** inv_c
            if val > best[j]:
                best[j] = val
                us = min(abs(sv) / a, 1.0 - 1e-12)
                sg = 1.0 if sv > 0.0 else (-1.0 if sv < 0.0 else 0.0)
                best_dz[j] = -(-(b / a) * sg * us ** (c - 1.0) * (1.0 - us**c) ** (inv_c - 1.0))
    return best, best_dz
