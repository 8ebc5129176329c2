"""The fitted coordinates of each stage (thesis ch. 5.2) and their map to the YAML names.

Stage ``cam``: a_e, b_e, c_e, p_LS with the symmetric model (softening off).
Stage ``softening``: the softening law in identifiable coordinates. (A, B, D_kz) ->
(l A, l B, D_kz / l) leaves every force unchanged, so A is held at its start value (the
gauge) and the fit moves
    r  = B / A                     depth of the softening, s(inf)/s(0) = 1 - r
    C                              its rate over cycles
    k1 = (A - B tanh C) D_kz       stiffness at N_t = 1 [N/m]  (thesis form only: the nested
                                   form scales the symmetric force, so D_kz cancels)
Stage ``joint``: all of them at once.
Stages ``attenuation``, ``load_cam``, ``tread_smoothing``: the cam with one geometric extension
(model/geometry.py), the one a diagnosis names under ``diagnosis.geometry``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..model import ModelParams
from ..model.geometry import GeometryParams


@dataclass(frozen=True)
class Coordinate:
    name: str  # 'cam.a_e', or a derived name ('softening.ratio', 'softening.k1')
    lo: float
    hi: float
    unit: str = "-"


def cam_coordinates(start: ModelParams) -> list[Coordinate]:
    """Bounds relative to R0, wide around the range seen in MF-Swift property files."""
    r0 = start.tire.unloaded_radius
    return [
        Coordinate("cam.a_e", 0.8 * r0, 2.2 * r0, "m"),
        Coordinate("cam.b_e", 0.4 * r0, 1.4 * r0, "m"),
        Coordinate("cam.c_e", 1.1, 4.0),
        Coordinate("cam.p_ls", 0.3, 1.2),
    ]


def softening_coordinates(start: ModelParams) -> list[Coordinate]:
    coords = [Coordinate("softening.ratio", 0.0, 0.95), Coordinate("softening.c", 0.05, 8.0)]
    if start.softening.form == "thesis":
        cz = start.tire.vertical_stiffness
        coords.append(Coordinate("softening.k1", 0.5 * cz, 1.5 * cz, "N/m"))
    return coords


def geometry_coordinates(name: str) -> Callable[[ModelParams], list[Coordinate]]:
    """A geometric extension (model/geometry.py, ``GeometryParams.CANDIDATES``) with the cam:
    the stage a diagnosis' ``diagnosis.geometry`` names."""

    def coords(start: ModelParams) -> list[Coordinate]:
        fields = GeometryParams.CANDIDATES[name]
        return cam_coordinates(start) + [Coordinate(f"geometry.{f}", lo, hi) for f, (lo, hi) in fields.items()]

    return coords


STAGES: dict[str, Callable[[ModelParams], list[Coordinate]]] = {
    "cam": cam_coordinates,
    "softening": softening_coordinates,
    "joint": lambda p: cam_coordinates(p) + softening_coordinates(p),
    **{name: geometry_coordinates(name) for name in GeometryParams.CANDIDATES},
}


def read(params: ModelParams, coords: list[Coordinate]) -> np.ndarray:
    """The coordinate vector of a parameter set (clipped into the bounds)."""
    sp = params.softening
    derived = {"softening.ratio": sp.b / sp.a if sp.a > 0 else 0.0, "softening.k1": sp.s(1.0) * sp.d_kz}
    flat = params.to_flat()
    v = np.array([derived[c.name] if c.name in derived else flat[c.name] for c in coords], dtype=float)
    return np.clip(v, [c.lo for c in coords], [c.hi for c in coords])


class writer:
    """vector -> ModelParams: plain YAML coordinates copied, derived ones mapped back
    (a class, not a closure, so parallel optimiser workers can pickle it)."""

    def __init__(self, base: ModelParams, coords: list[Coordinate]) -> None:
        self.base = base
        self.names = [c.name for c in coords]
        self.a = base.softening.a if base.softening.a > 0 else 1.0
        self.enable = any(n.startswith("softening.") for n in self.names)

    def __call__(self, vec: np.ndarray) -> ModelParams:
        base, a = self.base, self.a
        vals = dict(zip(self.names, (float(v) for v in vec)))
        out: dict[str, object] = {k: v for k, v in vals.items() if not k.startswith("softening.")}
        if self.enable:
            r = vals.get("softening.ratio", base.softening.b / a)
            c = vals.get("softening.c", base.softening.c)
            out.update({"softening.enabled": True, "softening.a": a, "softening.b": r * a, "softening.c": c})
            if "softening.k1" in vals:
                out["softening.d_kz"] = vals["softening.k1"] / (a * (1.0 - r * math.tanh(c)))
        return base.with_values(**out)
