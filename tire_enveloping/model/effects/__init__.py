"""Force effects added on top of the symmetric tandem-cam force, one module each.

``REGISTRY`` maps each effect's YAML prefix to its class; the order is the order in which
enabled effects are applied to the force.
"""
from __future__ import annotations

from .base import Effect, EffectStepper, EffectTrace
from .damping import Damping, DampingParams
from .hysteresis import Hysteresis, HysteresisParams
from .softening import Softening, SofteningParams

REGISTRY: dict[str, type] = {
    Softening.NAME: Softening,
    Hysteresis.NAME: Hysteresis,
    Damping.NAME: Damping,
}

__all__ = ["Effect", "EffectStepper", "EffectTrace", "REGISTRY", "Softening", "SofteningParams",
           "Hysteresis", "HysteresisParams", "Damping", "DampingParams"]
