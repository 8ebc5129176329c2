"""Diagnosis of measured cleat crossings: where the symmetric model misses, which effect
explains it, and how much of the gap it closes on held-out runs (`tire-enveloping diagnose`).

``diagnose_runs(runs, start, options)`` returns a :class:`DiagnosisResult` with
``to_json()`` (CONTRACT.md "Diagnosis report"), ``summary()`` and ``extended_params`` (the
tyre with the found effects switched on and fitted). See engine.py for the steps.
Never imports ``tire_enveloping.truth``.
"""

from .engine import Diagnosis, diagnose_runs
from .result import DiagnoseOptions, DiagnosisResult
from .inputs import DiagnoseError

__all__ = ["Diagnosis", "DiagnoseOptions", "DiagnosisResult", "DiagnoseError", "diagnose_runs"]
