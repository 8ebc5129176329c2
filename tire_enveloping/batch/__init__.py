"""Batch identification and diagnosis of a catalogue of tyres on Dask (`tire-enveloping batch`).

``read_catalogue(path, TyreOptions(...))`` reads a catalogue folder or manifest;
``run_batch(catalogue, out, EngineOptions(...))`` runs every tyre whose stored result is not
current (one Dask task per tyre) and writes ``out/<tyre>/``, ``summary.csv`` and
``index.html``; ``write_fleet`` makes a synthetic catalogue with an answer key. Dask is
imported only when a batch runs.
"""

from .catalogue import Catalogue, TyreJob, TyreOptions, read_catalogue
from .engine import BatchReport, EngineOptions, run_batch
from .errors import BatchError
from .fleet import FleetOptions, write_fleet

__all__ = [
    "BatchError",
    "BatchReport",
    "Catalogue",
    "EngineOptions",
    "FleetOptions",
    "TyreJob",
    "TyreOptions",
    "read_catalogue",
    "run_batch",
    "write_fleet",
]
