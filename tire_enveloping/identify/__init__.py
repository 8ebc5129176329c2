"""Parameter identification from measured runs (thesis ch. 5.2)."""

from .fit import FitOptions, FitResult, StageResult, fit_per_run, fit_stage, fit_tyre
from .objective import Measurement, Objective, error_pct

__all__ = [
    "FitOptions",
    "FitResult",
    "StageResult",
    "fit_per_run",
    "fit_stage",
    "fit_tyre",
    "Measurement",
    "Objective",
    "error_pct",
]
