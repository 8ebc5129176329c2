"""Symmetric vertical force of the tandem-cam tyre (eq. 2.7) and its stiffness."""

from __future__ import annotations

import numpy as np

from .core_params import TireParams


def symmetric_force(rho: np.ndarray, tire: TireParams) -> tuple[np.ndarray, np.ndarray]:
    """F_z = (q_Fz1 rho/R0 + q_Fz2 (rho/R0)^2) F_z0 [N] and dF_z/drho [N/m]; 0 without contact."""
    r = np.maximum(np.asarray(rho, dtype=float), 0.0) / tire.unloaded_radius
    f = (tire.q_fz1 * r + tire.q_fz2 * r * r) * tire.nominal_load
    k = (tire.q_fz1 + 2.0 * tire.q_fz2 * r) * (tire.nominal_load / tire.unloaded_radius)
    return f, np.where(r > 0.0, k, 0.0)


def symmetric_force_scalar(rho: float, tire: TireParams) -> tuple[float, float]:
    """Scalar twin of :func:`symmetric_force` (the node's per-tick path), same operations."""
    if rho <= 0.0:
        return 0.0, 0.0
    r = rho / tire.unloaded_radius
    f = (tire.q_fz1 * r + tire.q_fz2 * r * r) * tire.nominal_load
    k = (tire.q_fz1 + 2.0 * tire.q_fz2 * r) * (tire.nominal_load / tire.unloaded_radius)
    return f, k


def initial_deflection(load: float, tire: TireParams) -> float:
    """rho_z0 = F_zi / C_z0 [m] (eq. 2.6): the thesis' fixed-axle initial deflection."""
    return load / tire.vertical_stiffness


def deflection_for_load(load: float, tire: TireParams) -> float:
    """The deflection at which the symmetric force (2.7) equals ``load`` [N] on a flat road [m]."""
    q1, q2, f0, r0 = tire.q_fz1, tire.q_fz2, tire.nominal_load, tire.unloaded_radius
    y = load / f0
    r = y / q1 if q2 == 0.0 else (-q1 + np.sqrt(q1 * q1 + 4.0 * q2 * y)) / (2.0 * q2)
    return float(r * r0)
