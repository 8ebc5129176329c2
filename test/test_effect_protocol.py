"""Every registered effect and softening variant is built and called through the one Effect
interface (effects/base.py): one class per softening.variant, what it needs declared."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tire_enveloping.model import fixed_axle_height, trapezoidal_cleat
from tire_enveloping.model.effects import REGISTRY, VariantFactory
from tire_enveloping.model.effects.hysteresis import Hysteresis
from tire_enveloping.model.effects.softening import (
    VARIANTS,
    GlobalSoftening,
    Softening,
    SofteningParams,
    SofteningVariant,
    StrainSoftening,
)
from tire_enveloping.model.params import all_infos
from tire_enveloping.model.paramspec import ParameterError

from helpers import thesis_params

CHOICES = next(i for i in all_infos() if i.key == "softening.variant").spec.choices


def _group(variant: str) -> SofteningParams:
    return SofteningParams(enabled=True, form="nested", variant=variant, a=1.0, b=0.3, c=0.5)


def test_every_yaml_variant_has_its_class():
    assert CHOICES is not None and list(VARIANTS) == list(CHOICES)
    assert Softening.classes == VARIANTS


@pytest.mark.parametrize("variant", CHOICES)
def test_softening_builds_the_class_of_its_variant(variant):
    p = thesis_params("a", 5000)
    eff = Softening(_group(variant), tire=p.tire, road=trapezoidal_cleat())
    assert type(eff) is VARIANTS[variant] and isinstance(eff, SofteningVariant)
    assert (eff.NAME, eff.Params, eff.STATE) == ("softening", SofteningParams, ("cycle_count", "stiffness_scale"))
    assert eff.uses_pose is variant.startswith("strain_")  # only the strain variants read z


def test_global_variant_needs_neither_tyre_nor_road_and_the_others_say_what_they_miss():
    assert type(Softening(_group("global"))) is GlobalSoftening
    with pytest.raises(ParameterError, match="rolling needs the tyre parameters"):
        Softening(_group("rolling"))
    with pytest.raises(ParameterError, match="strain_global needs the tyre .* and the road"):
        Softening(_group("strain_global"), tire=thesis_params("a", 5000).tire)


def test_unknown_variant_is_a_one_line_error_naming_the_key():
    with pytest.raises(ParameterError) as e:
        Softening(dataclasses.replace(_group("global"), variant="nope"))
    assert str(e.value) == (
        "'softening.variant' must be one of global, rolling, max_strain, strain_rolling, strain_global, got 'nope'"
    )


def test_a_variant_factory_refuses_a_class_of_another_effect():
    with pytest.raises(TypeError, match="Hysteresis .variant b. does not share softening's"):
        VariantFactory({"a": GlobalSoftening, "b": Hysteresis})


def _entries():
    for name, entry in REGISTRY.items():
        variants = [i.spec.choices for i in all_infos() if i.key == f"{name}.variant"]
        for v in variants[0] if variants and variants[0] else [None]:
            yield pytest.param(name, v, id=f"{name}-{v}" if v else name)


@pytest.mark.parametrize("name,variant", list(_entries()))
def test_every_effect_takes_the_pose_and_a_new_road_through_the_interface(name, variant):
    """apply and step accept the axle height z (read only when uses_pose); set_road keeps the
    memory; an effect that does not use the pose gives the same numbers with or without z."""
    over = {f"{name}.enabled": True}
    if variant:
        over[f"{name}.variant"] = variant
    if name == "softening":
        over.update({"softening.form": "nested", "softening.b": 0.3})
    if name == "hysteresis":
        over.update({"hysteresis.residual_deflection": 5e-4, "hysteresis.lead": 2e-3})
    if name == "damping":
        over["damping.alpha"] = 0.05
    p = thesis_params("a", 5000, **{"softening.enabled": False, **over})
    road = trapezoidal_cleat()
    eff = REGISTRY[name](p.effects[name], tire=p.tire, road=road)
    x = np.linspace(-0.25, 0.25, 400)
    z = np.full(x.size, fixed_axle_height(5000, p))
    t = x / 0.5
    rho = 0.02 + 0.01 * (np.exp(-(((x + 0.1) / 0.04) ** 2)) + np.exp(-(((x - 0.1) / 0.04) ** 2)))  # two loadings
    fz, kz = 3e5 * rho, np.full(x.size, 3e5)
    tr = eff.apply(rho, x, t, fz, kz, z=z)
    st, st2 = eff.stepper(), eff.stepper()
    half = x.size // 2
    got = [st.step(*a) for a in zip(rho.tolist(), x.tolist(), t.tolist(), fz.tolist(), kz.tolist(), z.tolist())]
    for i, a in enumerate(zip(rho.tolist(), x.tolist(), t.tolist(), fz.tolist(), kz.tolist(), z.tolist())):
        if i == half:
            st2.set_road(trapezoidal_cleat())  # an equal road, memory kept
        assert st2.step(*a) == got[i]
    assert np.max(np.abs(np.array([g[0] for g in got]) - tr.fz)) < 1e-9
    assert np.max(np.abs(tr.fz - fz)) > 1.0  # the effect acts on this run
    if not eff.uses_pose:
        assert np.array_equal(eff.apply(rho, x, t, fz, kz).fz, tr.fz)
        st3 = eff.stepper()
        assert [st3.step(*a) for a in zip(rho.tolist(), x.tolist(), t.tolist(), fz.tolist(), kz.tolist())] == got
    else:
        assert isinstance(eff, StrainSoftening)
        with pytest.raises(ValueError, match="needs the axle height"):
            eff.stepper().step(0.02, 0.0, 0.0, 1e3, 3e5)
