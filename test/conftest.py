"""Shared fixtures: the thesis' Tire A parameter sets and the trapezoidal cleat of Fig. 2.5."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tire_enveloping.model import ModelParams, RoadProfile, load_params, trapezoidal_cleat

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config"


def thesis_params(tyre: str, load: int, **overrides: object) -> ModelParams:
    """Table 5.2's per-load set (config/thesis/tire_<tyre>_<load>.yaml) with dotted overrides."""
    p = load_params(CONFIG / "thesis" / f"tire_{tyre}_{load}.yaml")
    return p.with_values(**overrides) if overrides else p


@pytest.fixture(scope="session")
def cleat() -> RoadProfile:
    """Thesis Fig. 2.5: trapezoid 10 mm high, 50 mm base, 45 degree bevels, centred at x = 0."""
    return trapezoidal_cleat(0.010, 0.050, 45.0, x_center=0.0, x_start=-1.0, x_end=1.0)


def crossing(x0: float = -0.3, x1: float = 0.3, dx: float = 1e-4) -> np.ndarray:
    """Wheel-centre positions of a crossing, symmetric about the cleat centre [m]."""
    n = int(round((x1 - x0) / dx)) + 1
    return x0 + dx * np.arange(n)
