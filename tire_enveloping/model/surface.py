"""Road surfaces in 3D: one interface for every road source (pure numpy, no file formats).

Road frame per REP-103 (x forward, y left, z up) [m]. Every road source implements
:class:`Surface`:

* :class:`ProfileSurface`: a :class:`~tire_enveloping.model.road.RoadProfile` (the 2D rig road),
  uniform across y; exact.
* :class:`GridSurface`: a regular height grid (``RoadSurface.msg``), bilinear between nodes, flat
  at its edge heights beyond the grid.
* OpenCRG files: ``tire_enveloping.io.crg`` reads them (with a maintained OpenCRG package) into an
  object with this interface; the model never opens a file.

The tandem cam rows only ever ask a surface for *sections*: the heights along a straight line,
as the breakpoints of a piecewise-linear function (:meth:`Surface.section`). A section is exact
where the surface is piecewise linear along the line (a profile's vertices, a grid's cell
edges for a road uniform across one axis); elsewhere the breakpoints are the crossings of the
surface's own data lines, i.e. "the road at its own resolution".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from .kernels import rows as _rows
from .road import ProfileError, RoadProfile

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.int64]
# What the compiled 3D tick (kernels/rows.py) needs of a road: its kind and its arrays.
KernelSpec = tuple[int, FloatArray, IntArray, FloatArray, FloatArray, FloatArray]
_NO_F1 = np.zeros(0)
_NO_I1 = np.zeros(0, dtype=np.int64)
_NO_F2 = np.zeros((1, 1))

MAX_GRID_NODES = 50_000_000  # RoadSurface.msg: more nodes than this are refused
MAX_ABS_HEIGHT = 1000.0  # [m] a height beyond this is absurd (a unit error)


class SurfaceError(ProfileError):
    """A road surface is unusable; the message names the field at fault."""


@runtime_checkable
class Surface(Protocol):
    """Height of a road surface in the road frame, and its sections along straight lines."""

    @property
    def resolution(self) -> float:
        """[m] spacing of the road's own data (the finest of its axes)."""
        ...

    def height(self, x: FloatArray, y: FloatArray) -> FloatArray:
        """z [m] at (x, y) [m] (arrays of one shape); NaN where the road gives no height."""
        ...

    def on_road(self, x: FloatArray, y: FloatArray) -> BoolArray:
        """True where (x, y) lies on the road's own data; elsewhere its border rule applies."""
        ...

    def section(
        self, x0: float, y0: float, hx: float, hy: float, s_lo: float, s_hi: float
    ) -> tuple[FloatArray, FloatArray]:
        """The road along the line (x0 + s hx, y0 + s hy), (hx, hy) a unit vector, for s in
        [s_lo, s_hi] [m]: breakpoints s (strictly increasing, both ends included) and the
        heights z there [m]; the section is linear between breakpoints."""
        ...

    def kernel_spec(self) -> KernelSpec:
        """The road as the compiled tick reads it: (kind, floats, ints, a, b, grid)."""
        ...


@dataclass(frozen=True)
class ProfileSurface:
    """A longitudinal profile z(x) extended uniformly across y (the 2D rig road); exact."""

    profile: RoadProfile

    @property
    def resolution(self) -> float:
        return float(np.min(np.diff(self.profile.x)))

    def height(self, x: FloatArray, y: FloatArray) -> FloatArray:
        x = np.asarray(x, dtype=float)
        return np.asarray(self.profile.height(x), dtype=float) + 0.0 * np.asarray(y, dtype=float)

    def on_road(self, x: FloatArray, y: FloatArray) -> BoolArray:
        x = np.asarray(x, dtype=float)
        inside = (x >= self.profile.x_min) & (x <= self.profile.x_max)
        ok: BoolArray = inside & np.isfinite(np.asarray(y, dtype=float))
        return ok

    def section(
        self, x0: float, y0: float, hx: float, hy: float, s_lo: float, s_hi: float
    ) -> tuple[FloatArray, FloatArray]:
        vx, vz = self.profile.x, self.profile.z
        s = np.empty(vx.size + 4)
        z = np.empty(vx.size + 4)
        n = _rows.section_profile(vx, vz, float(x0), float(hx), float(s_lo), float(s_hi), s, z)
        return s[:n].copy(), z[:n].copy()

    def kernel_spec(self) -> KernelSpec:
        return (
            _rows.KIND_PROFILE,
            _NO_F1,
            _NO_I1,
            np.ascontiguousarray(self.profile.x),
            np.ascontiguousarray(self.profile.z),
            _NO_F2,
        )


class GridSurface:
    """A regular height grid (``RoadSurface.msg``): bilinear between nodes, flat beyond its edge.

    Node (i, j) is at (origin_x + i dx, origin_y + j dy) with height ``z[j * size_x + i]``
    (row-major, as the message). Beyond the grid the height of the nearest edge point is used
    (the node warns that the pose is off the road).
    """

    def __init__(
        self,
        origin_x: float,
        origin_y: float,
        resolution_x: float,
        resolution_y: float,
        size_x: int,
        size_y: int,
        z: npt.ArrayLike,
    ) -> None:
        vals = {"origin_x": origin_x, "origin_y": origin_y, "resolution_x": resolution_x, "resolution_y": resolution_y}
        for name, v in vals.items():
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise SurfaceError(f"road surface: {name} must be finite, got {v!r}")
        for name in ("resolution_x", "resolution_y"):
            if vals[name] <= 0.0:
                raise SurfaceError(f"road surface: {name} must be > 0, got {vals[name]!r}")
        for name, n in (("size_x", size_x), ("size_y", size_y)):
            if int(n) < 2:
                raise SurfaceError(f"road surface: {name} must be >= 2, got {n}")
        nodes = int(size_x) * int(size_y)
        if nodes > MAX_GRID_NODES:
            raise SurfaceError(
                f"road surface: {size_x} x {size_y} = {nodes} nodes, more than the {MAX_GRID_NODES} allowed"
            )
        arr = np.asarray(z, dtype=float).ravel()
        if arr.size != nodes:
            raise SurfaceError(f"road surface: size_x * size_y = {nodes} but z has {arr.size} values")
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            i = int(bad[0])
            raise SurfaceError(
                f"road surface: non-finite z at index {i} (node i={i % int(size_x)}, "
                f"j={i // int(size_x)}; {bad.size} such values)"
            )
        big = np.flatnonzero(np.abs(arr) > MAX_ABS_HEIGHT)
        if big.size:
            raise SurfaceError(
                f"road surface: |z| = {abs(float(arr[big[0]])):g} m at index {int(big[0])} exceeds {MAX_ABS_HEIGHT:g} m"
            )
        self.origin_x, self.origin_y = float(origin_x), float(origin_y)
        self.dx, self.dy = float(resolution_x), float(resolution_y)
        self.nx, self.ny = int(size_x), int(size_y)
        self.z = arr.reshape(self.ny, self.nx)
        self.z.flags.writeable = False
        self._zc = np.ascontiguousarray(self.z)

    @property
    def resolution(self) -> float:
        return min(self.dx, self.dy)

    @property
    def x_max(self) -> float:
        return self.origin_x + (self.nx - 1) * self.dx

    @property
    def y_max(self) -> float:
        return self.origin_y + (self.ny - 1) * self.dy

    def height(self, x: FloatArray, y: FloatArray) -> FloatArray:
        """Bilinear height [m]; beyond the grid, that of the nearest edge point."""
        u = np.clip((np.asarray(x, dtype=float) - self.origin_x) / self.dx, 0.0, self.nx - 1.0)
        v = np.clip((np.asarray(y, dtype=float) - self.origin_y) / self.dy, 0.0, self.ny - 1.0)
        i = np.minimum(np.floor(u).astype(np.intp), self.nx - 2)
        j = np.minimum(np.floor(v).astype(np.intp), self.ny - 2)
        fu, fv = u - i, v - j
        z = self.z
        z00, z10, z01, z11 = z[j, i], z[j, i + 1], z[j + 1, i], z[j + 1, i + 1]
        return np.asarray(
            (z00 + fu * (z10 - z00)) + fv * ((z01 + fu * (z11 - z01)) - (z00 + fu * (z10 - z00))), dtype=float
        )

    def on_road(self, x: FloatArray, y: FloatArray) -> BoolArray:
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        return (x >= self.origin_x) & (x <= self.x_max) & (y >= self.origin_y) & (y <= self.y_max)

    def section(
        self, x0: float, y0: float, hx: float, hy: float, s_lo: float, s_hi: float
    ) -> tuple[FloatArray, FloatArray]:
        """Breakpoints at every crossing of a grid line (and of the grid's border): exact for a
        grid that varies along one axis only; between crossings a bilinear cell is quadratic
        along an oblique line, sampled at its midpoint too."""
        m = int(_rows.grid_section_size(self.dx, self.dy, float(s_lo), float(s_hi)))
        s = np.empty(m)
        z = np.empty(m)
        n = _rows.section_grid(
            self.origin_x,
            self.origin_y,
            self.dx,
            self.dy,
            self.nx,
            self.ny,
            self.z,
            float(x0),
            float(y0),
            float(hx),
            float(hy),
            float(s_lo),
            float(s_hi),
            s,
            z,
        )
        return s[:n].copy(), z[:n].copy()

    def kernel_spec(self) -> KernelSpec:
        return (
            _rows.KIND_GRID,
            np.array([self.origin_x, self.origin_y, self.dx, self.dy]),
            np.array([self.nx, self.ny], dtype=np.int64),
            _NO_F1,
            _NO_F1,
            self._zc,
        )
