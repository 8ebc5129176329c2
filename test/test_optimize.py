"""identify/optimize.py: the one DE + least-squares driver of fit and diagnose."""

from __future__ import annotations

import numpy as np

from tire_enveloping.identify import fit as fit_module
from tire_enveloping.diagnose import fitting
from tire_enveloping.identify.optimize import Budget, global_then_local

LO, HI = np.array([-2.0, -2.0]), np.array([2.0, 2.0])
TARGET = np.array([0.7, -0.4])


def residuals(v: np.ndarray) -> np.ndarray:
    return np.array([v[0] - TARGET[0], 3.0 * (v[1] - TARGET[1]), (v[0] - TARGET[0]) * (v[1] - TARGET[1])]) / 100.0


def cost(v: np.ndarray) -> float:
    r = residuals(v)
    return float(np.sqrt(r @ r) * 100.0)


def test_global_then_local_finds_the_minimum_within_the_bounds() -> None:
    out = global_then_local(
        cost, residuals, np.array([-1.5, 1.5]), LO, HI, Budget(de_maxiter=20, de_popsize=8, ls_nfev=50), seed=1
    )
    np.testing.assert_allclose(out.x, TARGET, atol=1e-6)
    assert out.de_ran and out.ls_ran and out.de_nfev > 0 and out.ls_nfev > 0


def test_never_worse_than_the_start_and_budgets_switch_stages_off() -> None:
    x0 = TARGET + 1e-9
    f0 = cost(x0)
    out = global_then_local(cost, residuals, x0, LO, HI, Budget(de_maxiter=0, ls_nfev=0), seed=0, fun0=f0)
    assert not out.de_ran and not out.ls_ran and np.array_equal(out.x, x0) and out.fun == f0
    out = global_then_local(cost, residuals, x0, LO, HI, Budget(de_maxiter=3, de_popsize=5, ls_nfev=0), seed=0, fun0=f0)
    assert out.fun <= f0


def test_fit_and_diagnose_share_the_driver() -> None:
    assert fit_module.global_then_local is global_then_local
    assert fitting.global_then_local is global_then_local
    assert fitting.Budget is Budget
