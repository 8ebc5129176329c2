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


def generate_run(params: ModelParams, road: RoadProfile, spec: RunSpec, name: str,
                 algorithm: str = "reference") -> Measurement:
    """One run: x from x_start to x_end every dx [m] at speed [m/s], force + N(0, noise) [N]."""
    n = int(round((spec.x_end - spec.x_start) / spec.dx)) + 1
    x = spec.x_start + spec.dx * np.arange(n)
    t = (x - x[0]) / spec.speed_mps
    z = np.full(n, axle_height(params, spec.load_n, spec.load_definition))
    p = params.with_values(**{"enveloping.algorithm": algorithm})
    f = Model(p, road).simulate(x, z, t).fz
    rng = np.random.default_rng(spec.seed)
    return Measurement(name, x, z, t, f + rng.normal(0.0, spec.noise_n, n), road)
