"""A synthetic catalogue to test a batch on (``tire-enveloping synth --fleet N --out DIR``).

Each tyre is Tire A or Tire B (thesis Table A.2 / 5.2, config/) with its static law, cam and
softening drawn around the base's values, some tyres with hysteresis (the lead variant) or
damping, some without softening; its runs are the ``synth`` command's (App. E.2's reference
algorithm at 0.1 mm, a different code path from the fit's, fixed axle height over the thesis'
trapezoidal cleat, Gaussian force noise). Layout: ``DIR/<tyre>/start.yaml`` (the true tire.*
group, as a static test would give it, the base's nominal cam, effects off: where a fit
starts), ``DIR/<tyre>/*.mcap`` and ``runs.yaml``, and ``DIR/fleet.json``, the answer key (every
tyre's true parameters and effects). Tyre i's draws depend on (seed, i) only, so the first
tyres of a larger fleet are those of a smaller one.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import yaml

from ..model import ModelParams, dump_params, load_params, trapezoidal_cleat
from ..model.effects import REGISTRY
from ..progress import Progress
from ..synth import RunSpec, generate_run
from .errors import BatchError

ROOT = Path(__file__).resolve().parents[2]
BASES = {"tire_a": ROOT / "config" / "tire_a.yaml", "tire_b": ROOT / "config" / "tire_b.yaml"}
LOAD_FACTORS = (0.8, 1.14, 1.36)  # loads / nominal load (the thesis' 3500, 5000, 6000 N of Tire A's 4400 N)
P_SOFTENING, P_HYSTERESIS, P_DAMPING = 0.8, 0.25, 0.25
# relative spread (uniform, +-) of the drawn parameters around the base's
SPREAD = {
    "tire.vertical_stiffness": 0.10,
    "tire.nominal_load": 0.15,
    "tire.q_fz1": 0.10,
    "tire.q_fz2": 0.20,
    "tire.q_ra1": 0.10,
    "tire.q_ra2": 0.10,
    "cam.a_e": 0.10,
    "cam.b_e": 0.10,
    "cam.c_e": 0.08,
    "cam.p_ls": 0.08,
    "softening.b": 0.20,
    "softening.c": 0.15,
}


@dataclass(frozen=True)
class FleetOptions:
    """How each tyre's runs are made (the ``synth`` options)."""

    loads_per_tyre: int = 3  # loads: nominal x LOAD_FACTORS (one: the middle one)
    speeds: tuple[float, ...] = (0.01, 1.0)
    dx: float = 5e-4  # sample spacing [m]
    span: float = 0.4  # runs from -span to +span around the cleat [m]
    noise: float = 5.0  # force noise sigma [N]
    load_definition: str = "force"
    cleat: tuple[float, float, float] = (0.010, 0.050, 45.0)  # height [m], base [m], bevel [deg]
    compression: str = "zstd"

    def load_factors(self) -> tuple[float, ...]:
        k = self.loads_per_tyre
        if k < 1:
            raise BatchError("--loads-per-tyre must be at least 1")
        return (
            (LOAD_FACTORS[1],) if k == 1 else tuple(float(v) for v in np.linspace(LOAD_FACTORS[0], LOAD_FACTORS[-1], k))
        )


def draw_tyre(base: ModelParams, rng: np.random.Generator) -> tuple[ModelParams, list[str]]:
    """A tyre around ``base``: drawn static law, cam, softening; maybe hysteresis or damping."""
    flat = base.to_flat()
    values: dict[str, Any] = {k: float(flat[k]) * (1.0 + s * rng.uniform(-1.0, 1.0)) for k, s in SPREAD.items()}
    effects: list[str] = []
    soft = bool(rng.uniform() < P_SOFTENING)
    hyst = bool(rng.uniform() < P_HYSTERESIS)
    damp = bool(rng.uniform() < P_DAMPING)
    lead = float(rng.uniform(0.5e-3, 2e-3))
    alpha = float(rng.uniform(0.05, 0.2))
    values.update({f"{name}.enabled": False for name in REGISTRY})
    values.update({"softening.form": "nested", "softening.enabled": soft})
    if soft:
        effects.append("softening")
    if hyst:
        values.update({"hysteresis.enabled": True, "hysteresis.variant": "lead", "hysteresis.lead": lead})
        effects.append("hysteresis")
    if damp:
        values.update({"damping.enabled": True, "damping.alpha": alpha})
        effects.append("damping")
    return base.with_values(**values), effects


def start_params(truth: ModelParams, base: ModelParams) -> ModelParams:
    """Where a fit starts: the true tire.* (a static test gives them), the base's cam, effects off."""
    values: dict[str, Any] = {k: v for k, v in truth.to_flat().items() if k.startswith("tire.")}
    values.update({f"{name}.enabled": False for name in REGISTRY})
    values["softening.form"] = "nested"
    return base.with_values(**values)


def tyre_names(n: int) -> list[str]:
    width = max(3, len(str(n - 1)))
    return [f"tyre_{i:0{width}d}" for i in range(n)]


def write_fleet(
    out: Path,
    n: int,
    *,
    seed: int = 0,
    options: FleetOptions = FleetOptions(),
    bases: Sequence[Path] | None = None,
    progress: bool | None = None,
) -> dict[str, Any]:
    """Write a catalogue of ``n`` synthetic tyres and its answer key; returns the key."""
    from ..io import write_run

    if n < 1:
        raise BatchError("--fleet needs at least one tyre")
    if out.exists():
        raise FileExistsError(f"{out} exists")
    base_paths = list(bases) if bases else list(BASES.values())
    base_params = [(p.stem, load_params(p)) for p in base_paths]
    h, width, bevel = options.cleat
    road = trapezoidal_cleat(h, width, bevel, 0.0, -options.span - 0.5, options.span + 0.5)
    factors = options.load_factors()
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent.resolve()))
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o777 & ~umask)  # as mkdir would make it (mkdtemp makes it 0700)
    key: dict[str, Any] = {
        "seed": seed,
        "tyres_n": n,
        "generator": {
            "loads_per_nominal": list(factors),
            "speeds_mps": list(options.speeds),
            "dx_m": options.dx,
            "span_m": options.span,
            "noise_n": options.noise,
            "load_definition": options.load_definition,
            "cleat": {"height_m": h, "base_m": width, "bevel_deg": bevel},
            "algorithm": "reference",
        },
        "tyres": [],
    }
    try:
        names = tyre_names(n)
        with Progress(n * len(factors) * len(options.speeds), "synth fleet", enabled=progress) as bar:
            for i, name in enumerate(names):
                rng = np.random.default_rng([seed, i])
                base_name, base = base_params[int(rng.integers(len(base_params)))]
                truth, effects = draw_tyre(base, rng)
                folder = tmp / name
                folder.mkdir()
                (folder / "start.yaml").write_text(
                    dump_params(
                        start_params(truth, base),
                        header=(
                            f"Start of tyre {name} (synth --fleet, seed {seed}): its static law, the cam of {base_name}, "
                            "effects off"
                        ),
                    )
                )
                runs = []
                k = 0
                for speed in options.speeds:
                    for f in factors:
                        load = round(f * truth.tire.nominal_load, 0)
                        run_seed = int(rng.integers(0, 2**31 - 1))
                        run = f"run_{load:.0f}N_{speed:g}mps"
                        spec = RunSpec(
                            load,
                            speed,
                            -options.span,
                            options.span,
                            options.dx,
                            options.noise,
                            options.load_definition,
                            run_seed,
                        )
                        m = generate_run(truth, road, spec, run)
                        write_run(
                            folder / f"{run}.mcap",
                            {"x": m.x, "z": m.z, "t": m.t, "fz": m.fz, "profile": (road.x, road.z)},
                            layout="mcap",
                            compression=options.compression,
                        )
                        runs.append(
                            {
                                "bag": f"{run}.mcap",
                                "load_n": load,
                                "speed_mps": speed,
                                "axle_height_m": float(m.z[0]),
                                "load_definition": options.load_definition,
                                "noise_n": options.noise,
                                "seed": run_seed,
                                "samples": int(m.x.size),
                            }
                        )
                        k += 1
                        bar.update(1, name)
                (folder / "runs.yaml").write_text(
                    yaml.safe_dump(
                        {
                            "params": "truth in ../fleet.json",
                            "effects": effects,
                            "cleat": key["generator"]["cleat"],
                            "runs": runs,
                        },
                        sort_keys=False,
                    )
                )
                flat = {
                    k: v
                    for k, v in truth.to_flat().items()
                    if k.startswith(("tire.", "cam.")) or k.split(".")[0] in effects
                }
                key["tyres"].append({"name": name, "base": base_name, "effects": effects, "params": flat, "runs": runs})
        (tmp / "fleet.json").write_text(json.dumps(key, indent=2) + "\n")
        tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return key
