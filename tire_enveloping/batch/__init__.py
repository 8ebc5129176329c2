"""Batch identification and diagnosis of a catalogue of tyres on Dask (`tire-enveloping batch`)."""
from .errors import BatchError

__all__ = ["BatchError"]
