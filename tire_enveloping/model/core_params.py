"""The core parameter groups: the tyre (``tire.*``), its cams (``cam.*``) and the enveloping
algorithm (``enveloping.*``).

A leaf module (it imports only ``paramspec``), so the effects can take the typed
``TireParams`` without importing ``params`` (which imports the effects' registry).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from .geometry import GeometryParams
from .paramspec import ParamGroup, param


@dataclass(frozen=True)
class TireParams(ParamGroup):
    """``tire.*``: the static tyre data (MF-Swift property-file quantities)."""

    PREFIX: ClassVar[str] = "tire"

    unloaded_radius: float = param(unit="m", doc="unloaded radius R0", lo=0.05, hi=2.0)
    vertical_stiffness: float = param(unit="N/m", doc="vertical stiffness C_z0", lo=1e3, hi=1e8)
    nominal_load: float = param(unit="N", doc="nominal load F_z0", lo=1.0, hi=1e6)
    q_fz1: float = param(doc="linear load-deflection coefficient q_Fz1 (eq. 2.7)", lo=0.0, hi=1e3)
    q_fz2: float = param(doc="quadratic load-deflection coefficient q_Fz2 (eq. 2.7)", lo=0.0, hi=1e4)
    q_ra1: float = param(doc="square-root term of the contact half length q_Ra1 (eq. 5.1)", lo=0.0, hi=10.0)
    q_ra2: float = param(doc="linear term of the contact half length q_Ra2 (eq. 5.1)", lo=0.0, hi=10.0)
    width: float = param(
        0.0,
        unit="m",
        doc="tread width, the span of the cam rows across the tread (required when cam.n_width > 1; 0 = not given)",
        lo=0.0,
        hi=3.0,
    )


@dataclass(frozen=True)
class CamParams(ParamGroup):
    """``cam.*``: the hyper-elliptical cams of the tandem (ch. 2.1, 5.1)."""

    PREFIX: ClassVar[str] = "cam"

    a_e: float = param(unit="m", doc="ellipse half length a_e", lo=0.01, hi=2.0)
    b_e: float = param(unit="m", doc="ellipse half height b_e", lo=0.01, hi=2.0)
    c_e: float = param(doc="ellipse power c_e", lo=1.05, hi=20.0)
    p_ls: float = param(doc="tandem base factor p_LS, l_s = 2 a_c p_LS (eq. 5.2)", lo=0.01, hi=5.0)
    n_width: int = param(
        1,
        doc="parallel rows of front/rear cams across the tread (MF-Swift ELLIPS_NWIDTH); 1 = the 2D model",
        lo=1,
        hi=50,
    )


@dataclass(frozen=True)
class EnvelopingParams(ParamGroup):
    """``enveloping.*``: how the effective road is computed (algorithm choices, tolerances)."""

    PREFIX: ClassVar[str] = "enveloping"

    algorithm: str = param(
        "fast",
        doc="cam heights: fast (exact basic curve on a grid, "
        "Schmeitz) or reference (App. E.2 grid over the ellipse every tick)",
        choices=("fast", "reference"),
    )
    d_step: float = param(1e-4, unit="m", doc="reference: discretisation of the ellipse contour", lo=1e-6, hi=1e-2)
    grid_step: float = param(1e-4, unit="m", doc="fast: spacing of the precomputed basic curve", lo=1e-6, hi=1e-2)
    loop: str = param(
        "fixed_point",
        doc="a_c / l_s algebraic loop: fixed_point (solved every "
        "tick to loop_tolerance) or lowpass (the thesis' first-order filter)",
        choices=("fixed_point", "lowpass"),
    )
    loop_tolerance: float = param(1e-10, unit="m", doc="fixed_point: tolerance on a_c", lo=1e-14, hi=1e-3)
    max_iterations: int = param(100, doc="fixed_point: iteration cap per tick", lo=1, hi=10000)
    lowpass_cutoff: float = param(
        1000.0, unit="rad/s", doc="lowpass: cut-off w_c of the a_c filter (App. E.2)", lo=1e-3, hi=1e9
    )
    deflection: str = param(
        "axle",
        doc="axle: rho = (w + R0 - z)/cos(beta_y) (eq. 2.5, the thesis'); penetration: rho = R0 - (z - w) cos(beta_y)",
        choices=("axle", "penetration"),
    )


CORE_GROUPS: tuple[type[ParamGroup], ...] = (TireParams, CamParams, EnvelopingParams, GeometryParams)
