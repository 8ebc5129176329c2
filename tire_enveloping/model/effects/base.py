"""The one interface every force effect implements.

An effect takes the force and stiffness of the terms before it (the symmetric force of
eq. 2.7 first) and returns new ones, plus any state it wants published. It exists in two
forms that give the same numbers: ``apply`` over whole arrays (replay, fitting) and
``stepper()`` one tick at a time (the node). A new effect is one file in this package
with a params group (``ParamGroup`` with its YAML prefix and an ``enabled`` switch), one
registration line in ``effects/__init__.py`` and one test file.

What an effect needs is declared here. The model builds an enabled effect from the registry
as ``REGISTRY[name](group, tire=TireParams, road=RoadProfile)`` (:class:`EffectFactory`):
the tyre data for effects that need R0 or eq. 5.1, the road for effects of the local strain.
An effect whose ``uses_pose`` is True reads the axle heights too: ``apply(..., z=z)`` and
its stepper's ``step(rho, x, t, fz, kz, z)``, and its stepper's ``set_road(road)`` takes a
new road with the memory kept; the others ignore ``z`` and ``set_road``. An effect with
several variants (``softening.variant``) is one class per variant behind one registry entry,
a :class:`VariantFactory`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol

import numpy as np

from ..core_params import TireParams
from ..paramspec import ParamGroup, ParameterError
from ..road import RoadProfile


@dataclass
class EffectTrace:
    """Batch output of an effect: force [N], stiffness dF/drho [N/m], extra state arrays."""

    fz: np.ndarray
    kz: np.ndarray
    state: dict[str, np.ndarray] = field(default_factory=dict)


class EffectStepper(Protocol):
    """One tick at a time; must reproduce ``Effect.apply`` sample for sample."""

    def step(self, rho: float, x: float, t: float, fz: float, kz: float, z: float = ...) -> tuple[float, float]:
        """Advance one tick: deflection rho [m], position x [m], time t [s], incoming force
        fz [N] and stiffness kz [N/m], axle height z [m] (read when the effect ``uses_pose``);
        return the new (fz, kz)."""
        ...

    def reset(self) -> None:
        """Forget all memory (as a fresh tyre)."""
        ...

    def state(self) -> dict[str, float]:
        """Published state after the last step (names as in ``Effect.STATE``)."""
        ...

    def set_road(self, road: RoadProfile) -> None:
        """A new road under the same tyre, the memory kept (a no-op unless ``uses_pose``)."""
        ...


class Effect(Protocol):
    """A composable force term with prefixed, bounded parameters."""

    NAME: ClassVar[str]
    Params: ClassVar[type[ParamGroup]]
    STATE: ClassVar[tuple[str, ...]]
    uses_pose: ClassVar[bool]  # apply and step read the axle height z (and the road)

    def apply(
        self, rho: np.ndarray, x: np.ndarray, t: np.ndarray, fz: np.ndarray, kz: np.ndarray, z: np.ndarray | None = None
    ) -> EffectTrace:
        """All samples at once (arrays as in ``EffectStepper.step``); the same numbers."""
        ...

    def stepper(self) -> EffectStepper:
        """A fresh one-tick form with virgin memory."""
        ...


class EffectFactory(Protocol):
    """A registry entry: the effect's name, parameter group and state, and how to build it
    (an effect class, or a :class:`VariantFactory`)."""

    @property
    def NAME(self) -> str: ...

    @property
    def Params(self) -> type[ParamGroup]: ...

    @property
    def STATE(self) -> tuple[str, ...]: ...

    def __call__(self, params: Any, *, tire: TireParams | None = None, road: RoadProfile | None = None) -> Effect: ...


class VariantFactory:
    """The registry entry of an effect with one class per ``params.variant``: calling it builds
    the class of the group's variant. Every class shares the entry's NAME, Params and STATE."""

    def __init__(self, classes: Mapping[str, EffectFactory]) -> None:
        first = next(iter(classes.values()))
        self.NAME, self.Params, self.STATE = first.NAME, first.Params, first.STATE
        for variant, cls in classes.items():
            if (cls.NAME, cls.Params, cls.STATE) != (self.NAME, self.Params, self.STATE):
                raise TypeError(f"{_name(cls)} (variant {variant}) does not share {self.NAME}'s NAME, Params and STATE")
        self.classes: dict[str, EffectFactory] = dict(classes)

    def __call__(self, params: Any, *, tire: TireParams | None = None, road: RoadProfile | None = None) -> Effect:
        try:
            cls = self.classes[params.variant]
        except KeyError:
            raise ParameterError(
                f"'{self.NAME}.variant' must be one of {', '.join(self.classes)}, got {params.variant!r}"
            ) from None
        return cls(params, tire=tire, road=road)

    def __repr__(self) -> str:
        return f"VariantFactory({self.NAME}: {', '.join(f'{k}={_name(v)}' for k, v in self.classes.items())})"


def _name(obj: object) -> str:
    return str(getattr(obj, "__name__", repr(obj)))
