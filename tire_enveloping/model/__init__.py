"""Pure-numpy model core: tandem cam enveloping, symmetric force, effects. No ROS import."""

from .cam import BasicCurve, CamShape, ReferenceCam
from .params import CamParams, EnvelopingParams, ModelParams, TireParams, dump_params, load_params, save_params
from .paramspec import ParameterError
from .road import ProfileError, RoadProfile, flat, rectangular_cleat, step, trapezoidal_cleat
from .simulate import Model, SimResult, Stepper, Tick, fixed_axle_height, simulate
from .tandem import Plane, PlaneArrays, TandemSolver

__all__ = [
    "BasicCurve",
    "CamShape",
    "ReferenceCam",
    "CamParams",
    "EnvelopingParams",
    "ModelParams",
    "TireParams",
    "dump_params",
    "load_params",
    "save_params",
    "ParameterError",
    "ProfileError",
    "RoadProfile",
    "flat",
    "rectangular_cleat",
    "step",
    "trapezoidal_cleat",
    "Model",
    "SimResult",
    "Stepper",
    "Tick",
    "fixed_axle_height",
    "simulate",
    "Plane",
    "PlaneArrays",
    "TandemSolver",
]
