"""The one optimiser stack of the project: a seeded differential evolution (global), then a
bounded trust-region least squares (local), both from scipy.

``identify`` (``fit`` stages) and ``diagnose`` (baseline, candidates, folds) call
:func:`global_then_local` with their own :class:`Budget` (generations, population, evaluation
caps and tolerances). The driver owns only the mechanics: the bounds, the DE population seeded
with the start vector, the least-squares scaling by the bound span, and the rule that the
returned vector is never worse than the best one seen (the start, DE's best, least squares').
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np
from scipy.optimize import differential_evolution, least_squares

Mapper = Callable[[Callable[[np.ndarray], float], Any], Any]


@dataclass(frozen=True)
class Budget:
    """Effort and tolerances of one fit.

    ``de_maxiter`` generations of population factor ``de_popsize`` (0: no global search), DE's
    relative convergence ``de_tol``; least squares capped at ``ls_nfev`` evaluations (0: none)
    with scipy's ``ls_xtol``/``ls_ftol``/``ls_gtol`` and forward-difference step ``ls_diff_step``
    (relative to the bound span, in the optimiser's units)."""

    de_maxiter: int = 30
    de_popsize: int = 10
    ls_nfev: int = 30
    tol: float = 1e-4
    ls_xtol: float = 1e-10
    ls_ftol: float = 1e-10
    ls_gtol: float = 1e-10
    ls_diff_step: float = 1e-6


@dataclass
class Outcome:
    """What :func:`global_then_local` found (like scipy's OptimizeResult, reduced)."""

    x: np.ndarray
    fun: float  # cost of x (the caller's cost, e.g. eq. 5.4 [%])
    de_nfev: int = 0  # DE's cost evaluations
    ls_nfev: int = 0  # least squares' residual evaluations
    ls_njev: int = 0  # least squares' Jacobian evaluations (finite differences)
    de_ran: bool = False
    ls_ran: bool = False


def global_then_local(
    cost: Callable[[np.ndarray], float],
    residuals: Callable[[np.ndarray], np.ndarray],
    x0: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    budget: Budget,
    *,
    seed: int,
    fun0: float | None = None,
    workers: int | Mapper = 1,
    callback: Callable[[Any], None] | None = None,
    cost_of_ls: Callable[[Any], float] | None = None,
) -> Outcome:
    """DE over [lo, hi] from ``x0`` (a member of the first population), then least squares of
    ``residuals`` from the best so far; ``cost`` is ``sqrt(sum residuals^2) * 100`` or any
    other monotone measure the caller compares with. ``fun0``: the cost of ``x0`` when known
    (else DE runs even with no generations: its first population, x0 among it, is evaluated).
    ``cost_of_ls(ls_result)``: the cost of least squares' answer (default sqrt(2 cost) * 100,
    the eq. 5.4 measure of a residual vector scaled by 1/||F||). ``workers``: processes for a
    DE generation (an int) or a map-like callable."""
    x = np.clip(np.asarray(x0, dtype=float), lo, hi)
    best = float("inf") if fun0 is None else float(fun0)
    out = Outcome(x, best)
    if (budget.de_maxiter > 0 or fun0 is None) and x.size:  # nothing known of x0: DE's first population
        de = differential_evolution(
            cost,
            list(zip(lo, hi)),
            x0=x,
            seed=seed,
            popsize=budget.de_popsize,
            maxiter=budget.de_maxiter,
            tol=budget.tol,
            polish=False,
            init="sobol",
            updating="deferred",
            callback=callback,
            workers=workers,
        )
        out.de_ran, out.de_nfev = True, int(de.nfev)
        if de.fun < best:
            x, best = np.asarray(de.x, dtype=float), float(de.fun)
    if budget.ls_nfev > 0 and x.size:
        span = np.where(hi > lo, hi - lo, 1.0)
        ls = least_squares(
            residuals,
            x,
            bounds=(lo, hi),
            x_scale=span,
            method="trf",
            diff_step=budget.ls_diff_step,
            xtol=budget.ls_xtol,
            ftol=budget.ls_ftol,
            gtol=budget.ls_gtol,
            max_nfev=budget.ls_nfev,
        )
        out.ls_ran, out.ls_nfev, out.ls_njev = True, int(ls.nfev), int(ls.njev or 0)
        c = cost_of_ls(ls) if cost_of_ls is not None else float(np.sqrt(2.0 * ls.cost) * 100.0)
        if c < best:
            x, best = np.asarray(ls.x, dtype=float), c
    out.x, out.fun = x, best
    return out


def free_bounds(lo: np.ndarray, hi: np.ndarray, free: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
    """The bounds of the free coordinates."""
    f = np.asarray(free, dtype=int)
    return np.asarray(lo, dtype=float)[f], np.asarray(hi, dtype=float)[f]
