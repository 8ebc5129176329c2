"""Synthetic flat-plank measurements at fixed axle height (the `synth` command's core).

The force is computed with App. E.2's `reference` algorithm at d_step 0.1 mm, a different
code path from the `fast` basic curve the fit uses, so a fit on these runs is no inverse
crime. Load definitions (MODEL.md: they differ by up to 3.6 %):

* ``axle``: the thesis' z = R0 - F_zi / C_z0 (eq. 2.6); the flat-road force is then not F_zi;
* ``force``: z such that the symmetric flat-road force (2.7) equals F_zi.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .identify.objective import Measurement
from .model import Model, ModelParams, RoadProfile
from .model.force import deflection_for_load

LOAD_DEFINITIONS = ("axle", "force")


@dataclass(frozen=True)
class RunSpec:
    load_n: float
    speed_mps: float = 0.01
    x_start: float = -0.4
    x_end: float = 0.4
    dx: float = 5e-4
    noise_n: float = 5.0
    load_definition: str = "force"
    seed: int = 0


def axle_height(params: ModelParams, load: float, definition: str) -> float:
    """Wheel-centre height [m] for a nominal load [N] under a load definition."""
    if definition == "axle":
        return params.tire.unloaded_radius - load / params.tire.vertical_stiffness
    if definition == "force":
        return params.tire.unloaded_radius - deflection_for_load(load, params.tire)
    raise ValueError(f"unknown load definition '{definition}' (one of {', '.join(LOAD_DEFINITIONS)})")


def generate_run(
    params: ModelParams, road: RoadProfile, spec: RunSpec, name: str, algorithm: str = "reference"
) -> Measurement:
    """One run: x from x_start to x_end every dx [m] at speed [m/s], force + N(0, noise) [N]."""
    n = int(round((spec.x_end - spec.x_start) / spec.dx)) + 1
    x = spec.x_start + spec.dx * np.arange(n)
    t = (x - x[0]) / spec.speed_mps
    z = np.full(n, axle_height(params, spec.load_n, spec.load_definition))
    p = params.with_values(**{"enveloping.algorithm": algorithm})
    f = Model(p, road).simulate(x, z, t).fz
    rng = np.random.default_rng(spec.seed)
    return Measurement(name, x, z, t, f + rng.normal(0.0, spec.noise_n, n), road)


@dataclass(frozen=True)
class PathRun:
    """A synthetic 3D drive: wheel-centre poses and the force measured along them."""

    name: str
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    heading: np.ndarray
    t: np.ndarray
    fz: np.ndarray


def straight_path(
    heading: float, length: float, ds: float, *, x0: float = 0.0, y0: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x, y, heading) of a straight drive at ``heading`` [rad] centred on (x0, y0), every ds [m]."""
    n = int(round(length / ds)) + 1
    d = -0.5 * length + ds * np.arange(n)
    return x0 + d * np.cos(heading), y0 + d * np.sin(heading), np.full(n, heading)


def reference_line_path(
    crg: object, lateral: float, u_start: float, u_end: float, ds: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x, y, heading) along an OpenCRG road's reference line at lateral offset ``lateral`` [m]
    (v, + to the left), u from u_start to u_end every ds [m] (beyond the data the reference line
    continues straight and the u border mode gives the heights). The points are the road's own
    uv -> xy (the C API's), so its xy -> uv maps them back to (u, lateral) exactly; offsetting
    along the polyline's heading instead is off by up to ~0.15 mm in u at a vertex of a curved
    reference line (the Belgian block's)."""
    u = np.arange(u_start, u_end + 0.5 * ds, ds)
    _, _, hd = crg.reference_line(u)  # type: ignore[attr-defined]
    x, y = crg.uv_to_xy(u, np.full(u.shape, float(lateral)))  # type: ignore[attr-defined]
    return np.asarray(x, dtype=float), np.asarray(y, dtype=float), np.asarray(hd, dtype=float)


def generate_path_run(
    params: ModelParams,
    road: object,
    path: tuple[np.ndarray, np.ndarray, np.ndarray],
    *,
    name: str,
    load: float,
    speed: float,
    noise: float,
    seed: int,
    load_definition: str = "force",
) -> PathRun:
    """A drive along ``path`` over a 3D road: the wheel centre held at the static height for
    ``load`` [N] above the road under it (a rig arm following the road), the force of the 3D
    model (every enabled effect) plus N(0, noise) [N]."""
    x, y, hd = path
    model = Model(params, road)  # type: ignore[arg-type]
    zr = np.asarray(model.surface.height(x, y), dtype=float)
    if not np.isfinite(zr).all():
        raise ValueError(f"{name}: the road gives no height at {int((~np.isfinite(zr)).sum())} path points")
    z = zr + axle_height(params, load, load_definition)
    ds = np.hypot(np.diff(x), np.diff(y))
    t = np.concatenate(([0.0], np.cumsum(ds))) / speed
    f = model.simulate_poses(x, y, z, hd, np.zeros_like(x), t).fz
    rng = np.random.default_rng(seed)
    return PathRun(name, x, y, z, hd, t, f + rng.normal(0.0, noise, x.size))
