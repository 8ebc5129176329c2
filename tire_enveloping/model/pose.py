"""The wheel pose: heading and inclination from the spin axis (CONTRACT.md "3D roads").

The pose's orientation q rotates the wheel frame into the road frame (REP-103, y left); the
wheel's spin axis is y_w = R(q) e_y, so wheel spin (a rotation about y_w) changes neither::

    f     = normalize(y_w x e_z)         forward direction on the road (unchanged when reversing)
    psi   = atan2(f_y, f_x)              heading [rad]
    gamma = asin(y_w . e_z)              inclination [rad], right-handed about f: + when the top
                                         of the wheel leans to the right (the same for every wheel)

A pose is rejected when q is non-finite, when | |q| - 1 | > 1e-3 (q is normalised otherwise),
or when |y_w . e_z| > 0.99 (the wheel lies nearly flat: no heading). The identity
quaternion gives psi = gamma = 0.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

QUAT_NORM_TOL = 1e-3  # | |q| - 1 | beyond this: rejected
MAX_AXIS_TILT = 0.99  # |y_w . e_z| beyond this: rejected


class PoseError(ValueError):
    """The wheel pose cannot be used; the message says why."""


def heading_inclination(qx: float, qy: float, qz: float, qw: float) -> tuple[float, float]:
    """(psi, gamma) [rad] of a wheel orientation quaternion; raises PoseError (module doc)."""
    if not (math.isfinite(qx) and math.isfinite(qy) and math.isfinite(qz) and math.isfinite(qw)):
        raise PoseError(f"non-finite orientation quaternion ({qx!r}, {qy!r}, {qz!r}, {qw!r})")
    norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    if abs(norm - 1.0) > QUAT_NORM_TOL:
        raise PoseError(f"orientation quaternion not unit: |q| = {norm:.6g} (tolerance {QUAT_NORM_TOL:g})")
    if norm != 1.0:
        qx, qy, qz, qw = qx / norm, qy / norm, qz / norm, qw / norm
    # y_w = R(q) e_y, the second column of the rotation matrix
    yx = 2.0 * (qx * qy - qz * qw)
    yy = 1.0 - 2.0 * (qx * qx + qz * qz)
    yz = 2.0 * (qy * qz + qx * qw)
    if abs(yz) > MAX_AXIS_TILT:
        raise PoseError(
            f"spin axis nearly vertical: y_w . e_z = {yz:.4f} (beyond +-{MAX_AXIS_TILT:g}): the wheel has no heading"
        )
    # f = normalize(y_w x e_z) = normalize((yy, -yx, 0))
    return math.atan2(-yx, yy), math.asin(yz)


def heading_inclination_array(
    q: npt.ArrayLike,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.bool_], list[str]]:
    """Vectorised :func:`heading_inclination` over quaternions q (n, 4) = (x, y, z, w):
    (psi, gamma, ok, reasons) with psi = gamma = NaN where ok is False and one reason per
    rejected sample, in order (replay applies the node's rules to a whole bag)."""
    qa = np.asarray(q, dtype=float).reshape(-1, 4)
    n = qa.shape[0]
    psi = np.full(n, np.nan)
    gam = np.full(n, np.nan)
    ok = np.zeros(n, dtype=bool)
    reasons: list[str] = []
    for i in range(n):
        try:
            psi[i], gam[i] = heading_inclination(*(float(v) for v in qa[i]))
            ok[i] = True
        except PoseError as e:
            reasons.append(str(e))
    return psi, gam, ok, reasons


def quaternion_from(heading: float, inclination: float = 0.0, spin: float = 0.0) -> tuple[float, float, float, float]:
    """A wheel orientation (x, y, z, w) with the given heading psi and inclination gamma [rad]
    (and spin about the axle): R = Rz(psi) Rx(gamma) Ry(spin), the inverse of the module's rule."""
    cz, sz = math.cos(0.5 * heading), math.sin(0.5 * heading)
    cx, sx = math.cos(0.5 * inclination), math.sin(0.5 * inclination)
    cy, sy = math.cos(0.5 * spin), math.sin(0.5 * spin)
    # qz * qx
    w1, x1, y1, z1 = cz * cx, cz * sx, sz * sx, sz * cx
    # (qz qx) * qy
    w = w1 * cy - y1 * sy
    x = x1 * cy - z1 * sy
    y = w1 * sy + y1 * cy
    z = z1 * cy + x1 * sy
    return x, y, z, w
