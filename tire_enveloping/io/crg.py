"""OpenCRG road files as a road :class:`~tire_enveloping.model.surface.Surface`.

``load_crg(path)`` reads a ``.crg`` file (ASCII LRFI/LDFI or binary KRBI/KDBI, file references,
options, modifiers, curved reference lines) with ``pycrg``, which wraps the ASAM OpenCRG C API,
and applies the file's modifiers as ``crgDataSetModifiersApply`` does. The resulting
:class:`CrgSurface` answers in the file's inertial (x, y) coordinates [m] exactly as the C API
evaluates them (``test/test_crg_reference.py`` holds it to the ASAM C API 1.2.0 sources):

* ``height`` / ``xy_to_uv`` / ``uv_to_xy`` / ``uv_height``: the C API itself, vectorised, a
  fresh contact point per call; ``on_road``: the C API's xy -> uv compiled (``kernel_spec``),
  a fresh contact point per point;
* ``section``: the heights along a straight line at every crossing of the road's own data
  lines (u cross sections and v long sections), found in closed form from the reference
  line's geometry as the C API's xy -> uv mapping defines it, heights by the C API's uv -> z.

Geometry of the C API (``crgEvaluv2xy.c``/``crgEvalxy2uv.c``): node k of the reference line
(P_k, at u_k = u_first + k du) carries the node line {P : (P - P_k) . T_k = 0}, T_k = P_{k+1} -
P_{k-1} (end indices clipped); the cell between node lines k and k+1 maps v to the distance
from the chord P_k P_{k+1} and u by the ratio ta / (ta + tb). Beyond the ends the reference
line continues straight at its first/last heading. Hence, along a straight line, v is linear
inside a cell and u changes only across node lines: a section's breakpoints are these
crossings, exact for straight reference lines and roads uniform across v; inside a cell the
bilinear grid is quadratic along an oblique line and is sampled at the crossings only.
"""

from __future__ import annotations

import logging
import math
import os
import weakref
from pathlib import Path
import numpy as np
import numpy.typing as npt
import pycrg

from ..model.kernels import crg as _ks
from . import _crg_kernel
from .errors import CrgError

__all__ = ['BORDER_MODES', 'MAX_ABS_HEIGHT', 'CrgSurface', 'load_crg']

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

#: Border modes by name (the C API's dCrgBorderMode* values).
BORDER_MODES = {
    'none': pycrg.BORDER_MODE_NONE,
    'ex_zero': pycrg.BORDER_MODE_EX_ZERO,
    'ex_keep': pycrg.BORDER_MODE_EX_KEEP,
    'repeat': pycrg.BORDER_MODE_REPEAT,
    'reflect': pycrg.BORDER_MODE_REFLECT,
}
_MODE_NAMES = {v: k for k, v in BORDER_MODES.items()}
MAX_ABS_HEIGHT = 1000.0  # [m] a height beyond this after the modifiers is absurd


def _mode(value: str | int | None, what: str, path: Path) -> int | None:
    if value is None:
        return None
    if isinstance(value, str) and value.lower() in BORDER_MODES:
        return BORDER_MODES[value.lower()]
    if isinstance(value, int) and value in _MODE_NAMES:
        return value
    raise CrgError(path, f'{what} must be one of {", ".join(BORDER_MODES)}, got {value!r}')


def _reason(exc: pycrg.OpenCRGError) -> str:
    fatal = [
        t.strip().rstrip('.')
        for lvl, t in getattr(exc, 'messages', ())
        if lvl <= pycrg.MSG_LEVEL_FATAL and 'error loading <' not in t
    ]
    return '; '.join(fatal) or str(exc)


def _referenced(path: Path, ref: str) -> Path | None:
    """Where the C API (working directory) or pycrg (referencing file's folder) finds ``ref``."""
    if ref.startswith('$'):  # $VAR/rest: an environment variable, as the C API expands it
        var, _, rest = ref[1:].partition('/')
        ref = os.environ.get(var, '') + ('/' + rest if rest else '')
    cand = Path(ref)
    for p in [cand] if cand.is_absolute() else [Path.cwd() / cand, path.parent / cand]:
        if p.is_file():
            return p
    return None


def load_crg(
    path: str | os.PathLike[str],
    *,
    border_mode_u: str | int | None = None,
    border_mode_v: str | int | None = None,
    border_offset_u: float | None = None,
    border_offset_v: float | None = None,
) -> CrgSurface:
    """Read an OpenCRG file and apply its modifiers.

    The keyword options override the file's ``$ROAD_CRG_OPTS`` (border modes by name:
    ``none`` (no height: NaN), ``ex_zero``, ``ex_keep`` (the default), ``repeat``, ``reflect``;
    border offsets [m] added beyond the border). Raises :class:`CrgError` (one line naming the
    file) when the file is missing, does not parse, references a missing file, or has a height
    beyond 1 km after the modifiers.
    """
    p = Path(path)
    if not p.exists():
        raise CrgError(p, 'no such file')
    if p.is_dir():
        raise CrgError(p, 'is a directory, not an OpenCRG file')
    modes = (_mode(border_mode_u, 'border_mode_u', p), _mode(border_mode_v, 'border_mode_v', p))
    offsets = (border_offset_u, border_offset_v)
    for name, off in zip(('border_offset_u', 'border_offset_v'), offsets):
        if off is not None and not (isinstance(off, (int, float)) and math.isfinite(off)):
            raise CrgError(p, f'{name} must be a finite number [m], got {off!r}')
    try:
        header = pycrg.read_header(p)
    except (pycrg.OpenCRGError, OSError, ValueError, UnicodeError) as exc:
        raise CrgError(p, f'not a readable OpenCRG file ({exc})') from None
    if header.file_reference and _referenced(p, header.file_reference) is None:
        raise CrgError(
            p,
            f'references {header.file_reference}, which does not exist (looked '
            f'in {p.parent} and in the working directory)',
        )
    quiet = logging.getLogger('pycrg')
    level = quiet.level
    quiet.setLevel(logging.ERROR)  # the loader's notices are not the user's business
    try:
        ds = pycrg.DataSet.open(p, apply_modifiers=True)
    except pycrg.OpenCRGError as exc:
        raise CrgError(p, f'not a readable OpenCRG file ({_reason(exc)})') from None
    finally:
        quiet.setLevel(level)
    try:
        return CrgSurface(ds, p, modes=modes, offsets=offsets)
    except BaseException:
        ds.close()
        raise


class CrgSurface:
    """An OpenCRG road in its file's inertial frame: the ``Surface`` protocol and the road's
    own coordinates (u along the reference line, v to its left [m]). Create with
    :func:`load_crg`; ``close()`` (or ``with``) releases the C API data set."""

    def __init__(
        self,
        ds: pycrg.DataSet,
        path: Path,
        *,
        modes: tuple[int | None, int | None],
        offsets: tuple[float | None, float | None],
    ) -> None:
        self.path = path
        self._ds = ds
        self._finalizer = weakref.finalize(self, ds.close)
        cp = ds.create_contact_point()
        for opt, val in zip((pycrg.CP_OPTION_BORDER_MODE_U, pycrg.CP_OPTION_BORDER_MODE_V), modes):
            if val is not None:
                cp.option_set_int(opt, val)
        for opt, off in zip((pycrg.CP_OPTION_BORDER_OFFSET_U, pycrg.CP_OPTION_BORDER_OFFSET_V), offsets):
            if off is not None:
                cp.option_set_double(opt, float(off))
        self._opts_int = {
            o: cp.option_get_int(o)
            for o in (
                pycrg.CP_OPTION_BORDER_MODE_U,
                pycrg.CP_OPTION_BORDER_MODE_V,
                pycrg.CP_OPTION_REF_LINE_CONTINUE,
                pycrg.CP_OPTION_CURV_MODE,
            )
        }
        self._opts_dbl = {
            o: cp.option_get_double(o)
            for o in (
                pycrg.CP_OPTION_BORDER_OFFSET_U,
                pycrg.CP_OPTION_BORDER_OFFSET_V,
                pycrg.CP_OPTION_SMOOTH_U_BEGIN,
                pycrg.CP_OPTION_SMOOTH_U_END,
            )
        }
        self._cp = cp  # uv -> z has no history: one contact point serves
        g = ds.grid()
        self.u_first, self.u_last = ds.u_range()
        self.v_first, self.v_last = ds.v_range()
        self.du = float(ds.increments()[0])
        self._vnodes = np.ascontiguousarray(g.v, dtype=float)
        self._vnodes.flags.writeable = False
        dvs = np.diff(self._vnodes)
        self._v_uniform = bool(np.ptp(dvs) <= 1e-9 * float(np.mean(dvs)))
        self.closed = bool(ds.closed_track_data()[1])
        self.n = int(g.x.size)
        self._heading = np.arctan2(np.diff(g.y), np.diff(g.x))  # of each reference segment
        self._phi_first, self._phi_last = float(g.phi[0]), float(g.phi[-1])
        self._check_heights(g)
        self._spec = _crg_kernel.pack(self)

    # ------------------------------------------------------------------ housekeeping
    def close(self) -> None:
        """Release the C API data set (idempotent)."""
        self._finalizer()

    def __enter__(self) -> CrgSurface:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return (
            f'CrgSurface({str(self.path)!r}, u {self.u_first:g}..{self.u_last:g} m, '
            f'v {self.v_first:g}..{self.v_last:g} m, {self.n} x {self._vnodes.size} nodes, '
            f'border {self.border_mode_u}/{self.border_mode_v})'
        )

    def _check_heights(self, g: pycrg.CrgGrid) -> None:
        elev = g.elevation
        off = abs(self._opts_dbl[pycrg.CP_OPTION_BORDER_OFFSET_U] or 0.0) + abs(
            self._opts_dbl[pycrg.CP_OPTION_BORDER_OFFSET_V] or 0.0
        )
        finite = np.isfinite(elev)
        if not finite.any():
            raise CrgError(self.path, 'has no finite height at all')
        a = np.where(finite, np.abs(elev), -1.0)
        i, j = np.unravel_index(int(np.argmax(a)), a.shape)
        worst = float(a[i, j]) + off
        if worst > MAX_ABS_HEIGHT:
            raise CrgError(
                self.path,
                f'|z| = {worst:.6g} m at u = {g.u[i]:g} m, v = {g.v[j]:g} m '
                f'(after the modifiers{" and border offsets" if off else ""}) '
                f'exceeds {MAX_ABS_HEIGHT:g} m',
            )

    # ------------------------------------------------------------------ the road's own data
    @property
    def border_mode_u(self) -> str:
        return _MODE_NAMES[self._opts_int[pycrg.CP_OPTION_BORDER_MODE_U] or 0]

    @property
    def border_mode_v(self) -> str:
        return _MODE_NAMES[self._opts_int[pycrg.CP_OPTION_BORDER_MODE_V] or 0]

    @property
    def u_range(self) -> tuple[float, float]:
        """[m] u of the first and last cross section."""
        return self.u_first, self.u_last

    @property
    def v_range(self) -> tuple[float, float]:
        """[m] v of the rightmost and leftmost long section."""
        return self.v_first, self.v_last

    @property
    def v_nodes(self) -> FloatArray:
        """[m] v of every long section (increasing)."""
        return self._vnodes

    @property
    def resolution(self) -> float:
        """[m] the finer of the u increment and the smallest long-section spacing."""
        return float(min(self.du, np.min(np.diff(self._vnodes))))

    def _new_cp(self) -> pycrg.ContactPoint:
        cp = self._ds.create_contact_point()
        for o, v in self._opts_int.items():
            if v is not None:
                cp.option_set_int(o, v)
        for o, d in self._opts_dbl.items():
            if d is not None:
                cp.option_set_double(o, d)
        return cp

    # ------------------------------------------------------------------ C API evaluations
    def uv_height(self, u: npt.ArrayLike, v: npt.ArrayLike) -> FloatArray:
        """z [m] at road coordinates (u, v) [m] (``crgEvaluv2z``); NaN where the border mode
        gives none."""
        u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
        return np.asarray(self._cp.uv_to_z_many(u.ravel(), v.ravel()), float).reshape(u.shape)

    def uv_to_xy(self, u: npt.ArrayLike, v: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Inertial (x, y) [m] of road coordinates (u, v) [m] (``crgEvaluv2xy``)."""
        u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
        x, y = self._cp.uv_to_xy_many(u.ravel(), v.ravel())
        return np.asarray(x, float).reshape(u.shape), np.asarray(y, float).reshape(u.shape)

    def xy_to_uv(self, x: npt.ArrayLike, y: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Road coordinates (u, v) [m] of inertial (x, y) [m] (``crgEvalxy2uv``, a fresh
        contact point per call, so the answer does not depend on earlier calls)."""
        x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
        with self._new_cp() as cp:
            u, v = cp.xy_to_uv_many(x.ravel(), y.ravel())
        return np.asarray(u, float).reshape(x.shape), np.asarray(v, float).reshape(x.shape)

    def height(self, x: FloatArray, y: FloatArray) -> FloatArray:
        """z [m] at inertial (x, y) [m] (``crgEvalxy2z``); NaN where the border mode gives none."""
        x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
        with self._new_cp() as cp:
            z = cp.xy_to_z_many(x.ravel(), y.ravel())
        return np.asarray(z, float).reshape(x.shape)

    def on_road(self, x: FloatArray, y: FloatArray) -> BoolArray:
        """True where (x, y) maps inside the data (u and v within their ranges): the C API's
        xy -> uv on a fresh contact point per point, compiled (the 3D tick asks every tick)."""
        x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
        out = np.empty(x.shape, dtype=np.bool_)
        _, fp, ip, va, vb, _ = self._spec
        _ks.crg_on_road(
            fp, ip, va, vb, np.ascontiguousarray(x).ravel(), np.ascontiguousarray(y).ravel(), out.reshape(-1)
        )
        return out

    def reference_line(self, u: npt.ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Points (x, y) [m] of the reference line at u [m] and its heading [rad] there (the
        direction of the reference polyline; beyond the ends the first/last heading, along
        which the C API continues the line)."""
        u = np.asarray(u, float)
        x, y = self.uv_to_xy(u, np.zeros_like(u))
        k = np.floor((u - self.u_first) / self.du)
        head = self._heading[np.clip(k, 0, self.n - 2).astype(np.intp)]
        head = np.where(u < self.u_first, self._phi_first, np.where(u > self.u_last, self._phi_last, head))
        return x, y, np.asarray(head, float)

    # ------------------------------------------------------------------ sections (compiled)
    def section(
        self, x0: float, y0: float, hx: float, hy: float, s_lo: float, s_hi: float
    ) -> tuple[FloatArray, FloatArray]:
        """The road along the line (x0 + s hx, y0 + s hy), (hx, hy) a unit vector, s in
        [s_lo, s_hi] [m]: breakpoints s (strictly increasing, ends included) at every crossing
        of the road's cross sections (continued beyond the ends where u repeats) and long
        sections, and the heights z [m] there (linear in between): the compiled kernel the 3D
        tick runs (``model/kernels/crg.py``).

        A height jump (a ``repeat`` seam, an ``ex_zero``/``none`` border, a border offset) is
        a 0.2 um wide step. Where the line leaves the part of the road on which the C API's
        xy -> uv mapping is unique (or crosses a closed track's seam), the section is the
        heights sampled at the road's resolution instead."""
        if not s_hi >= s_lo:
            raise ValueError(f'section: s_hi ({s_hi}) must be >= s_lo ({s_lo})')
        _, fp, ip, va, vb, z2 = self._spec
        line = (float(x0), float(y0), float(hx), float(hy), float(s_lo), float(s_hi))
        m = int(_ks.crg_section_size(fp, ip, line[4], line[5]))
        while True:
            s, z = np.empty(m), np.empty(m)
            k = int(_ks.crg_section(fp, ip, va, vb, z2, *line, s, z))
            if k <= m:
                return s[:k].copy(), z[:k].copy()
            m = k  # it said how much room it needs

    def kernel_spec(self) -> _crg_kernel.Spec:
        """The road as the compiled 3D tick reads it (``model/kernels/crg_eval.py``'s layout,
        ``rows.KIND_CRG``; built at load)."""
        return self._spec
