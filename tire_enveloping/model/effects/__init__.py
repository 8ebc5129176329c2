"""Force effects added on top of the symmetric tandem-cam force, one module each.

``REGISTRY`` maps each effect's YAML prefix to its entry (an effect class, or for softening
the factory that builds the class of ``softening.variant``); the order is the order in which
enabled effects are applied to the force.
"""

from __future__ import annotations

from .base import Effect, EffectFactory, EffectStepper, EffectTrace, VariantFactory
from .damping import Damping, DampingParams
from .hysteresis import Hysteresis, HysteresisParams
from .softening import Softening, SofteningParams

REGISTRY: dict[str, EffectFactory] = {
    Softening.NAME: Softening,
    Hysteresis.NAME: Hysteresis,
    Damping.NAME: Damping,
}

__all__ = [
    "Effect",
    "EffectFactory",
    "EffectStepper",
    "EffectTrace",
    "REGISTRY",
    "VariantFactory",
    "Softening",
    "SofteningParams",
    "Hysteresis",
    "HysteresisParams",
    "Damping",
    "DampingParams",
]
