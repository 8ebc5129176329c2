"""Stress softening (Mullins effect), thesis ch. 4 and App. E.1.

Instantaneous stiffness (eq. 4.9)::

    k_z = (A - B tanh(N_t C)) D_kz = s(N_t) D_kz

N_t counts deflection cycles. A new cycle starts at a deflection valley. At a new cycle
N_t += 1, unless the maximum deflection of the cycle just ended exceeds every earlier
cycle's maximum: then N_t = 2 and D_kz = k_z,old / s(1) (eq. 4.10), so the stiffness
decays again from the cycle that set the new maximum. The force stays continuous: it is
computed with the old law at the first rising sample, then the intercept d is moved so the
new law passes through that point (App. E.1).

Two force laws (``softening.form``):

* ``thesis``: F = k_z rho + d (eq. 4.9 with the App. E.1 intercept), which reproduces the
  thesis. It does not nest the symmetric model (linear vs. quadratic in rho).
* ``nested``: F = [k_z / k_z0] F_in + d with k_z0 = s(1) D_kz0 the virgin stiffness and F_in
  the force of the terms before it (the symmetric force, eq. 2.7). Equal to the baseline
  at zero strength (B = 0); only B/A and C matter. Used by fitting and diagnosis.

Valley detection (``softening.deadband`` [m]): with 0, App. E.1's rule verbatim (a new
cycle at sample i when rho_i > rho_{i-1} and rho_{i-1} < rho_{i-2}). With a deadband > 0 a
valley counts only once the deflection has fallen by more than the deadband from its last
peak and then risen by more than the deadband from the valley, so sensor noise does not
count as cycles.

Variant (``softening.variant``), one class each (``VARIANTS``), all built by the registry
entry ``Softening(params, tire=..., road=...)`` and sharing ``softening_base.py`` (the group,
the valley detector, the base class): ``global`` (the thesis: one memory for the whole tyre;
``GlobalSoftening``, ``softening_global.py``), ``rolling`` (the memory travels with the tread,
one per material point, the patch averaging them; ``RollingSoftening``, ``softening_rolling.py``,
built with the tyre parameters for a_c) or ``max_strain`` (a pseudo-elastic law of the largest
past deflection, Ogden-Roxburgh; force below the virgin force after an obstacle;
``MaxStrainSoftening``, ``softening_max_strain.py``), or ``strain_rolling`` / ``strain_global``
(the same kind of law on each tread point's own compression against the real road, memory per
point or shared; ``StrainSoftening``, ``softening_strain.py``, built with the tyre and the road;
``uses_pose``: it reads the axle height z).

Recovery (``softening.recovery_time`` tau [s], 0 = never, as in the thesis): between
samples N_t - 1, D_kz - D_kz0, d and the remembered maximum all decay by exp(-dt / tau),
so a tyre that rests regains its virgin stiffness.
"""

from __future__ import annotations

from .base import VariantFactory
from .softening_base import SofteningParams, SofteningVariant, ValleyDetector, cycle_starts
from .softening_global import GlobalSoftening, SofteningStepper
from .softening_max_strain import MaxStrainSoftening
from .softening_rolling import RollingSoftening
from .softening_strain import StrainSoftening

VARIANTS: dict[str, type[SofteningVariant]] = {
    "global": GlobalSoftening,
    "rolling": RollingSoftening,
    "max_strain": MaxStrainSoftening,
    "strain_rolling": StrainSoftening,
    "strain_global": StrainSoftening,
}

# The registry entry: ``Softening(params, tire=..., road=...)`` builds the class of params.variant.
Softening = VariantFactory(VARIANTS)

__all__ = [
    "VARIANTS",
    "GlobalSoftening",
    "MaxStrainSoftening",
    "RollingSoftening",
    "Softening",
    "SofteningParams",
    "SofteningStepper",
    "SofteningVariant",
    "StrainSoftening",
    "ValleyDetector",
    "cycle_starts",
]
