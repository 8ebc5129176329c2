"""Offline speed, side by side in one run: replay end to end and the identification.

* replay: a long bag (default 200k poses) through `tire-enveloping replay`'s library path,
  bag in and bag out (four output messages per pose: plane, vertical and contact force, state), against the batch core alone;
* fit: the thesis' two stages (cam, then softening) of three runs (Tire A 5000 N set, nested
  softening, 5 N noise, cam started from Tire B), then the joint stage; wall time per stage.

    .venv/bin/python benchmarks/bench_replay_fit.py [--poses N] [--skip-fit]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from tire_enveloping.identify import FitOptions, fit_tyre
from tire_enveloping.io import read_run, write_run
from tire_enveloping.model import Model, load_params, trapezoidal_cleat
from tire_enveloping.replay import replay_run, write_replay
from tire_enveloping.synth import RunSpec, generate_run

ROOT = Path(__file__).resolve().parents[1]


def bench_replay(n: int) -> None:
    p = load_params(ROOT / "config" / "tire_a.yaml")
    road = trapezoidal_cleat(x_start=-60.0, x_end=60.0)
    x = np.linspace(-50.0, 50.0, n)
    z = np.full(n, 0.3 - 3500 / p.tire.vertical_stiffness)
    t = (x - x[0]) / 1.0
    with tempfile.TemporaryDirectory() as d:
        src, out = Path(d) / "in.mcap", Path(d) / "out.mcap"
        write_run(src, {"x": x, "z": z, "t": t, "fz": np.full(n, 3500.0), "profile": (road.x, road.z)})
        t0 = time.perf_counter()
        run = read_run(src)
        t1 = time.perf_counter()
        res = replay_run(p, run)
        t2 = time.perf_counter()
        write_replay(out, run, res)
        t3 = time.perf_counter()
        core = min(_timed(lambda: Model(p, road).simulate(x, z, t)) for _ in range(2))
    total = t3 - t0
    print(f"replay of {n} poses (bag in -> 4 outputs per pose -> bag out)")
    print(f"{'stage':<24}{'s':>8}{'poses/s':>14}")
    for name, dt in (
        ("read bag", t1 - t0),
        ("model (replay_run)", t2 - t1),
        ("write bag", t3 - t2),
        ("end to end", total),
        ("batch core alone", core),
    ):
        print(f"{name:<24}{dt:>8.3f}{n / dt:>14,.0f}")
    print(f"end to end / core: {total / core:.1f}x the core's time")


def bench_fit() -> None:
    truth = load_params(ROOT / "config" / "thesis" / "tire_a_5000.yaml").with_values(**{"softening.form": "nested"})
    road = trapezoidal_cleat()
    runs = [generate_run(truth, road, RunSpec(load, seed=i), f"a_{load}") for i, load in enumerate((3500, 5000, 6000))]
    b = load_params(ROOT / "config" / "tire_b.yaml")
    start = truth.with_values(
        **{k: v for k, v in b.to_flat().items() if k.startswith("cam.")}, **{"softening.enabled": False}
    )
    t0 = time.perf_counter()
    res = fit_tyre(runs, start, FitOptions(progress=False))
    total = time.perf_counter() - t0
    print("fit of three runs (Tire A 5000 N set, 0.8 m at 0.5 mm each), default options")
    print(f"{'stage':<12}{'s':>8}{'simulations':>13}{'eps after %':>13}")
    for s in res.stages:
        print(f"{s.name:<12}{s.seconds:>8.1f}{s.nfev:>13}{s.pooled_after:>13.4f}")
    two = sum(s.seconds for s in res.stages[:2])
    print(f"two-stage (cam + softening): {two:.1f} s; with the joint stage: {total:.1f} s")


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--poses", type=int, default=200_000)
    ap.add_argument("--skip-fit", action="store_true")
    a = ap.parse_args()
    bench_replay(a.poses)
    if not a.skip_fit:
        bench_fit()


if __name__ == "__main__":
    main()
