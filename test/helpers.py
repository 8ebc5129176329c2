"""Helpers the tests import (``from helpers import ...``): the repository's paths, the
thesis' per-load parameter sets and the wheel-centre positions of a cleat crossing.
Fixtures live in conftest.py; the DDS helpers in dds_helpers.py."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tire_enveloping.model import ModelParams, load_params

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config"


def thesis_params(tyre: str, load: int, **overrides: object) -> ModelParams:
    """Table 5.2's per-load set (config/thesis/tire_<tyre>_<load>.yaml) with dotted overrides."""
    p = load_params(CONFIG / "thesis" / f"tire_{tyre}_{load}.yaml")
    return p.with_values(**overrides) if overrides else p


def crossing(x0: float = -0.3, x1: float = 0.3, dx: float = 1e-4) -> np.ndarray:
    """Wheel-centre positions of a crossing, symmetric about the cleat centre [m]."""
    n = int(round((x1 - x0) / dx)) + 1
    return x0 + dx * np.arange(n)
