"""Piecewise-linear longitudinal road profiles and the obstacle generators.

Beyond its ends a profile continues flat at its end heights (the node says so when a pose
leaves the profile). Heights are above the road datum [m], x forward [m] (REP-103).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import overload

import numpy as np


class ProfileError(ValueError):
    """The road profile is unusable; the message says what is wrong and where."""


@dataclass(frozen=True)
class RoadProfile:
    """Vertices of a piecewise-linear road: x strictly increasing [m], z [m]."""

    x: np.ndarray
    z: np.ndarray

    def __post_init__(self) -> None:
        x = np.asarray(self.x, dtype=float).ravel()
        z = np.asarray(self.z, dtype=float).ravel()
        if x.size != z.size:
            raise ProfileError(f"road profile: x has {x.size} points but z has {z.size}")
        if x.size < 2:
            raise ProfileError(f"road profile: needs at least 2 points, got {x.size}")
        bad = np.flatnonzero(~(np.isfinite(x) & np.isfinite(z)))
        if bad.size:
            i = int(bad[0])
            raise ProfileError(
                f"road profile: non-finite value at index {i} "
                f"(x={float(x[i])!r}, z={float(z[i])!r}; {bad.size} such points)"
            )
        dx = np.diff(x)
        bad = np.flatnonzero(dx <= 0.0)
        if bad.size:
            i = int(bad[0])
            raise ProfileError(
                f"road profile: x must be strictly increasing, but x[{i + 1}]={float(x[i + 1])!r} "
                f"<= x[{i}]={float(x[i])!r} ({bad.size} such steps)"
            )
        x.flags.writeable = False
        z.flags.writeable = False
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "z", z)

    @property
    def x_min(self) -> float:
        return float(self.x[0])

    @property
    def x_max(self) -> float:
        return float(self.x[-1])

    @overload
    def height(self, x: float) -> float: ...

    @overload
    def height(self, x: np.ndarray) -> np.ndarray: ...

    def height(self, x: np.ndarray | float) -> np.ndarray | float:
        """Road height at x [m], flat beyond the ends."""
        h: np.ndarray | float = np.interp(x, self.x, self.z)
        return h

    def contains(self, x: float) -> bool:
        return self.x_min <= x <= self.x_max

    def mirrored(self, about: float = 0.0) -> "RoadProfile":
        """The profile reflected about x = about (for symmetry checks)."""
        return RoadProfile(2.0 * about - self.x[::-1], self.z[::-1].copy())

    def simplified(self, tol: float = 0.0) -> "RoadProfile":
        """Drop vertices that lie on the line through their neighbours (within tol [m])."""
        x, z = self.x, self.z
        keep = [0]
        for i in range(1, x.size - 1):
            x0, z0 = x[keep[-1]], z[keep[-1]]
            zi = z0 + (z[i + 1] - z0) * (x[i] - x0) / (x[i + 1] - x0)
            if abs(zi - z[i]) > tol:
                keep.append(i)
        keep.append(x.size - 1)
        return RoadProfile(x[keep], z[keep])


def flat(x_start: float = -1.0, x_end: float = 1.0, height: float = 0.0) -> RoadProfile:
    """A flat road from x_start to x_end [m] at the given height [m]."""
    return RoadProfile(np.array([x_start, x_end]), np.array([height, height]))


def step(
    height: float, x_step: float = 0.0, x_start: float = -1.0, x_end: float = 1.0, rise: float = 1e-5
) -> RoadProfile:
    """A step of ``height`` [m] at ``x_step``; the riser is ``rise`` [m] long (x strictly increasing)."""
    return RoadProfile(np.array([x_start, x_step, x_step + rise, x_end]), np.array([0.0, 0.0, height, height]))


def trapezoidal_cleat(
    height: float = 0.010,
    base_length: float = 0.050,
    bevel_deg: float = 45.0,
    x_center: float = 0.0,
    x_start: float = -1.0,
    x_end: float = 1.0,
) -> RoadProfile:
    """A trapezoidal cleat (thesis Fig. 2.5: 10 mm high, 50 mm base, 45 degree bevels).

    ``bevel_deg`` = 90 gives a rectangular cleat (risers 10 um long so x stays increasing).
    """
    run = height / math.tan(math.radians(bevel_deg)) if bevel_deg < 90.0 else 1e-5
    if 2.0 * run >= base_length:
        raise ProfileError(
            f"cleat: bevels of {bevel_deg} deg on a {height} m high cleat need a base "
            f"longer than {2 * run} m, got {base_length} m"
        )
    h = base_length / 2.0
    xs = np.array([x_start, x_center - h, x_center - h + run, x_center + h - run, x_center + h, x_end])
    if not (x_start < x_center - h and x_center + h < x_end):
        raise ProfileError("cleat: the profile must extend beyond the cleat on both sides")
    return RoadProfile(xs, np.array([0.0, 0.0, height, height, 0.0, 0.0]))


def rectangular_cleat(
    height: float, length: float, x_center: float = 0.0, x_start: float = -1.0, x_end: float = 1.0
) -> RoadProfile:
    """A rectangular cleat ("step obstacle" of Table 5.1: length l_c, height h_c) [m]."""
    return trapezoidal_cleat(height, length, 90.0, x_center, x_start, x_end)
