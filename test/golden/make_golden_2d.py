"""Write test/golden/golden_2d.npz: the 2D model's outputs at the commit before the 3D road.

Run once at commit 7714bb1 (the commit issues 10 and 12 start from) and committed; the test
``test/test_golden_2d.py`` replays the same cases with the current code and requires every
field within 1e-9 N / 1e-12 m and identical cycle counts. Regenerate only on purpose:

    .venv/bin/python test/golden/make_golden_2d.py

Cases: the thesis' Table 5.2 sets (Tire A and B, each load) over the trapezoidal cleat at fixed
axle height, with every effect variant the model has, batch (``Model.simulate``) and per tick
(``Stepper``); both enveloping algorithms on a short stretch; every sample bag in ``bags/``
replayed with ``config/tire_a.yaml``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from tire_enveloping.io import read_run  # noqa: E402
from tire_enveloping.model import Model, fixed_axle_height, load_params, trapezoidal_cleat  # noqa: E402
from tire_enveloping.replay import replay_run  # noqa: E402

OUT = Path(__file__).with_name("golden_2d.npz")
PLANE = (
    "x",
    "height",
    "slope",
    "curvature",
    "deflection",
    "contact_half_length",
    "tandem_base",
    "front_cam_z",
    "rear_cam_z",
)
STATE = ("fz", "fz_symmetric", "stiffness", "cycle_count", "stiffness_scale")

# (name, tyre YAML, load, dotted overrides, per-tick too)
VARIANTS: list[tuple[str, dict[str, object]]] = [
    ("symmetric", {"softening.enabled": False}),
    ("thesis", {"softening.deadband": 0.0}),
    ("thesis_deadband", {}),
    ("nested", {"softening.form": "nested"}),
    ("rolling", {"softening.variant": "rolling", "softening.form": "nested"}),
    ("max_strain", {"softening.variant": "max_strain", "softening.form": "nested"}),
    ("strain_rolling", {"softening.variant": "strain_rolling", "softening.form": "nested"}),
    ("strain_global", {"softening.variant": "strain_global", "softening.form": "nested"}),
    ("hysteresis", {"softening.enabled": False, "hysteresis.enabled": True, "hysteresis.residual_deflection": 2e-4}),
    (
        "lead",
        {"softening.enabled": False, "hysteresis.enabled": True, "hysteresis.variant": "lead", "hysteresis.lead": 2e-3},
    ),
    ("damping", {"softening.enabled": False, "damping.enabled": True, "damping.alpha": 0.5}),
    ("penetration", {"enveloping.deflection": "penetration"}),
    ("lowpass", {"enveloping.loop": "lowpass", "enveloping.lowpass_cutoff": 300.0}),
]
LOADS = {"a": (3500, 5000, 6000), "b": (3350, 6700, 8040)}


def cases():
    """(key, params, x, z, t, stepper too)."""
    x = -0.3 + 1e-4 * np.arange(6001)
    for tyre, loads in LOADS.items():
        for load in loads:
            base = load_params(ROOT / "config" / "thesis" / f"tire_{tyre}_{load}.yaml")
            variants = VARIANTS if (tyre, load) in (("a", 3500), ("a", 6000), ("b", 6700)) else VARIANTS[:3]
            for name, over in variants:
                p = base.with_values(**over) if over else base
                z = np.full_like(x, fixed_axle_height(load, p))
                t = (x - x[0]) / 0.05
                yield (
                    f"{tyre}{load}_{name}",
                    p,
                    x,
                    z,
                    t,
                    name in ("thesis", "strain_rolling", "hysteresis", "lead", "damping", "lowpass"),
                )
    p = load_params(ROOT / "config" / "thesis" / "tire_a_5000.yaml").with_values(
        **{"enveloping.algorithm": "reference"}
    )
    xr = -0.06 + 5e-4 * np.arange(241)
    yield "a5000_reference", p, xr, np.full_like(xr, fixed_axle_height(5000, p)), xr / 0.05, True


def main() -> None:
    road = trapezoidal_cleat()
    out: dict[str, np.ndarray] = {}
    for key, p, x, z, t, tick in cases():
        r = Model(p, road).simulate(x, z, t)
        for f in PLANE:
            out[f"{key}/plane/{f}"] = getattr(r.plane, f)
        for f in STATE:
            out[f"{key}/{f}"] = getattr(r, f)
        if tick:
            st = Model(p, road).stepper()
            ticks = [st.step(float(a), float(b), float(c)) for a, b, c in zip(x, z, t)]
            out[f"{key}/tick/fz"] = np.array([k.fz for k in ticks])
            out[f"{key}/tick/height"] = np.array([k.plane.height for k in ticks])
            out[f"{key}/tick/cycle_count"] = np.array([k.cycle_count for k in ticks])
        print(key, file=sys.stderr)
    params = load_params(ROOT / "config" / "tire_a.yaml")
    for bag in sorted((ROOT / "bags").glob("*.mcap")):
        run = read_run(bag, unpaired="nan")
        rep = replay_run(params, run)
        key = f"bag_{bag.stem}"
        for f in PLANE:
            out[f"{key}/plane/{f}"] = getattr(rep.sim.plane, f)
        for f in STATE:
            out[f"{key}/{f}"] = getattr(rep.sim, f)
        print(key, file=sys.stderr)
    np.savez_compressed(OUT, **out)
    print(f"{OUT}: {len(out)} arrays", file=sys.stderr)


if __name__ == "__main__":
    main()
