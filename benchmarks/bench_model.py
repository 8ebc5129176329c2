"""Model-core speed, side by side in one run.

* per tick (the node's path, Stepper.step): enveloping + a_c loop + force + softening, with
  `reference` (App. E.2, d_step 0.1 mm) and `fast` (exact basic curve), same loop tolerance,
  over a Tire A 5000 N cleat crossing: median and 99th percentile [us], and their ratio;
* batch (Model.simulate, replay/fitting): poses per second over the same crossing;
* one fit evaluation: a cleat crossing at 0.5 mm over 0.8 m, symmetric + softening,
  including the rebuild of the cams' basic curve for new cam parameters [ms];
* effects side by side: each effect / variant (nested strengths of the size a diagnosis
  fits) per tick (Stepper.step) and as a fit's effect-only evaluation (Model.forces on a
  solved plane, new effect parameters each time, 1600 samples), with the ratio to the
  symmetric model.

    .venv/bin/python benchmarks/bench_model.py [--quick]
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np

from tire_enveloping.model import Model, fixed_axle_height, load_params, trapezoidal_cleat

ROOT = Path(__file__).resolve().parents[1]


def per_tick(params, x, z, repeat: int = 1) -> np.ndarray:
    cost = []
    for _ in range(repeat):
        st = Model(params, trapezoidal_cleat()).stepper()
        for i, xi in enumerate(x.tolist()):
            t0 = time.perf_counter_ns()
            st.step(xi, z, i * 1e-3)
            cost.append(time.perf_counter_ns() - t0)
    return np.array(cost) / 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer samples (a smoke run)")
    a = ap.parse_args()
    p = load_params(ROOT / "config" / "thesis" / "tire_a_5000.yaml")
    z = fixed_axle_height(5000, p)
    step = 2e-3 if a.quick else 5e-4
    x = np.arange(-0.3, 0.3, step)
    fast = per_tick(p, x, z, repeat=3)
    ref = per_tick(p.with_values(**{"enveloping.algorithm": "reference"}), x[:: (4 if a.quick else 1)], z)
    print(f"# model core  ({platform.processor() or platform.machine()}, python {platform.python_version()})")
    print(f"per tick over a cleat crossing ({x.size} poses), loop tolerance {p.enveloping.loop_tolerance:g} m")
    print(f"{'algorithm':<12}{'median us':>12}{'p99 us':>12}")
    for name, c in (("reference", ref), ("fast", fast)):
        print(f"{name:<12}{np.median(c):>12.1f}{np.percentile(c, 99):>12.1f}")
    print(
        f"{'ratio':<12}{np.median(ref) / np.median(fast):>11.0f}x{np.percentile(ref, 99) / np.percentile(fast, 99):>11.0f}x"
    )

    m = Model(p, trapezoidal_cleat())
    xb = np.linspace(-0.5, 0.5, 200_001)
    zb = np.full_like(xb, z)
    m.simulate(xb[:1000], zb[:1000])
    best = min(_timed(lambda: m.simulate(xb, zb)) for _ in range(3))
    print(f"batch Model.simulate: {xb.size / best / 1e6:.2f} M poses/s ({xb.size} poses in {best * 1e3:.1f} ms)")

    xs = np.arange(-0.4, 0.4, 5e-4)
    zs = np.full_like(xs, z)
    road = trapezoidal_cleat()
    times = []
    for k in range(20):
        q = p.with_values(**{"cam.a_e": 0.40 + 0.002 * k, "cam.c_e": 1.45 + 0.01 * k})
        times.append(_timed(lambda: Model(q, road).simulate(xs, zs)))
    print(
        f"one fit evaluation (new cam shape + {xs.size} poses): median {np.median(times) * 1e3:.2f} ms, "
        f"max {np.max(times) * 1e3:.2f} ms"
    )
    effects_side_by_side(p, z, a.quick)


EFFECTS = [  # (label, overrides on top of every effect off)
    ("symmetric", {}),
    (
        "softening/global",
        {"softening.enabled": True, "softening.form": "nested", "softening.b": 0.05, "softening.c": 2.0},
    ),
    (
        "softening/rolling",
        {
            "softening.enabled": True,
            "softening.form": "nested",
            "softening.variant": "rolling",
            "softening.b": 0.05,
            "softening.c": 2.0,
        },
    ),
    (
        "softening/strain_rolling",
        {"softening.enabled": True, "softening.variant": "strain_rolling", "softening.b": 0.05, "softening.c": 2.0},
    ),
    (
        "softening/strain_global",
        {"softening.enabled": True, "softening.variant": "strain_global", "softening.b": 0.05, "softening.c": 2.0},
    ),
    ("hysteresis/residual", {"hysteresis.enabled": True, "hysteresis.residual_deflection": 2e-4}),
    ("hysteresis/lead", {"hysteresis.enabled": True, "hysteresis.variant": "lead", "hysteresis.lead": 1e-3}),
    ("damping", {"damping.enabled": True, "damping.alpha": 0.02}),
]


def effects_side_by_side(p, z: float, quick: bool) -> None:
    base = p.with_values(**{"softening.enabled": False})
    road = trapezoidal_cleat()
    xs = np.arange(-0.4, 0.4, 5e-4)
    zs = np.full_like(xs, z)
    ts = xs / 0.02
    xt = np.arange(-0.3, 0.3, 2e-3 if quick else 1e-3)
    plane = Model(base, road).simulate(xs, zs, ts).plane
    rows = []
    for label, ovr in EFFECTS:
        q = base.with_values(**ovr)
        tick = float(np.median(per_tick(q, xt, z)))
        m = Model(q, road)
        m.forces(plane, xs, ts, zs)  # warm (caches the strain tables)
        evals = []
        for k in range(3 if quick else 10):
            key = next(
                (
                    k2
                    for k2 in ("softening.b", "hysteresis.residual_deflection", "hysteresis.lead", "damping.alpha")
                    if k2 in ovr
                ),
                None,
            )
            qk = q.with_values(**{key: ovr[key] * (1.0 + 0.01 * k)}) if key else q
            m.set_params(qk)
            evals.append(_timed(lambda: m.forces(plane, xs, ts, zs)))
        rows.append((label, tick, float(np.median(evals)) * 1e3))
    print(f"effects side by side: per tick over {xt.size} poses; effect-only fit evaluation over {xs.size} samples")
    print(f"{'effect':<26}{'tick us':>10}{'x sym':>8}{'eval ms':>10}{'x sym':>8}")
    t0, e0 = rows[0][1], rows[0][2]
    for label, tick, ev in rows:
        print(f"{label:<26}{tick:>10.1f}{tick / t0:>8.1f}{ev:>10.3f}{ev / e0:>8.1f}")


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


if __name__ == "__main__":
    main()
