"""OpenCRG road evaluation speed (tire_enveloping.io.crg), side by side with the C API per point.

    .venv/bin/python benchmarks/bench_crg.py [--points N] [--repeat R] [--sections S]

On the measured Belgian block (data/opencrg/crg-bin, 1 cm grid, curved reference line), its u
border mode set to repeat as the 3D-cam benchmark drives it:

* ``height()`` of N points scattered over the road, and of N points along the reference line
  at v = 0.8 m (the C API's contact-point history helps there), vs one ``crgEvalxy2z`` per
  point through pycrg's scalar call (``ContactPoint.xy_to_z``);
* ``uv_height()`` of N points vs ``crgEvaluv2z`` per point;
* ``section()`` (the compiled kernel the 3D tick runs, called from Python: allocation and
  copies included) of 2 m and 3 m lines along the reference line at v = +-0.8 m (also across
  a repeat seam), vs sampling ``height()`` (the C API) on the same line at 1 cm;
* the kernel alone (``model.kernels.crg.section`` into preallocated arrays, as the tick
  calls it) on the 2 m line, and a 0.6 m line (about a cam row's reach).

Best of R repeats, times per call; CPU time of this process (``time.process_time``), so that a
busy machine inflates the figures less than wall time would. The ratio column is the baseline
over ours. A 200-element numpy multiply is timed too, as the machine's yardstick.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path
from typing import Callable

import numpy as np

from tire_enveloping.io.crg import load_crg

ROAD = Path(__file__).resolve().parents[1] / 'data' / 'opencrg' / 'crg-bin' / 'belgian_block.crg'


def cpu(f: Callable[[], object], number: int, repeat: int) -> float:
    """Best CPU seconds per call."""
    f()
    best = math.inf
    for _ in range(repeat):
        t = time.process_time()
        for _ in range(number):
            f()
        best = min(best, (time.process_time() - t) / number)
    return best


def row(what: str, ours: float, base: float | None = None, base_what: str = '') -> None:
    ratio = f'{base / ours:8.1f}x  vs {base_what} {base * 1e6:10.1f} us' if base else ''
    print(f'{what:52s} {ours * 1e6:10.1f} us  {ratio}')


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--points', type=int, default=10_000)
    ap.add_argument('--repeat', type=int, default=5)
    ap.add_argument('--sections', type=int, default=200, help='calls per timing of section()')
    a = ap.parse_args()
    t = time.process_time()
    road = load_crg(ROAD, border_mode_u='repeat')
    print(f'{road}\nload (pycrg + geometry tables): {(time.process_time() - t) * 1e3:.1f} ms CPU')
    b = np.random.default_rng(0).random(200)
    row('yardstick: numpy multiply of 200 floats', cpu(lambda: b * b, 20_000, a.repeat))
    rng = np.random.default_rng(1)
    n = a.points
    u = rng.uniform(road.u_first - 1.0, road.u_last + 1.0, n)
    v = rng.uniform(road.v_first - 1.0, road.v_last + 1.0, n)
    x, y = road.uv_to_xy(u, v)
    ul = np.linspace(road.u_first, road.u_last, n)
    xl, yl = road.uv_to_xy(ul, np.full(n, 0.8))
    cp = road._new_cp()
    k = min(n, 2000)
    per_point_xy = cpu(lambda: [cp.xy_to_z(float(p), float(q)) for p, q in zip(x[:k], y[:k])], 1, a.repeat) / k
    per_point_uv = cpu(lambda: [cp.uv_to_z(float(p), float(q)) for p, q in zip(u[:k], v[:k])], 1, a.repeat) / k
    reps = max(1, 20_000 // n)
    row(
        f'height() of {n} scattered points',
        cpu(lambda: road.height(x, y), reps, a.repeat),
        per_point_xy * n,
        'per-point crgEvalxy2z',
    )
    row(
        f'height() of {n} points along the reference line',
        cpu(lambda: road.height(xl, yl), reps, a.repeat),
        per_point_xy * n,
        'per-point crgEvalxy2z',
    )
    row(
        f'uv_height() of {n} points',
        cpu(lambda: road.uv_height(u, v), reps, a.repeat),
        per_point_uv * n,
        'per-point crgEvaluv2z',
    )
    for u0, v0, length in ((733.0, 0.8, 2.0), (733.0, -0.8, 2.0), (733.0, 0.8, 3.0), (739.0, 0.8, 2.0)):
        xr, yr, head = road.reference_line(np.array([u0]))
        px, py = road.uv_to_xy(u0, v0)
        hx, hy = math.cos(head[0]), math.sin(head[0])
        args = (float(px), float(py), hx, hy, 0.0, length)
        s, _ = road.section(*args)
        q = np.linspace(0.0, length, int(round(length / road.resolution)) + 1)
        base = cpu(lambda: road.height(px + q * hx, py + q * hy), a.sections, a.repeat)
        seam = ', across the repeat seam' if u0 + length > road.u_last else ''
        row(
            f'section() {length:g} m at u0 {u0:g}, v {v0:+g}{seam}: {s.size} pts',
            cpu(lambda: road.section(*args), a.sections, a.repeat),
            base,
            'height() at 1 cm',
        )
    from tire_enveloping.model.kernels import crg as kc

    _, fp, ip, va, vb, z2 = road.kernel_spec()
    for length in (2.0, 0.6):
        xr, yr, head = road.reference_line(np.array([733.0]))
        px, py = road.uv_to_xy(733.0, 0.8)
        hx, hy = math.cos(head[0]), math.sin(head[0])
        m = int(kc.crg_section_size(fp, ip, 0.0, length))
        so, zo = np.empty(m), np.empty(m)
        args = (fp, ip, va, vb, z2, float(px), float(py), hx, hy, 0.0, length, so, zo)
        npts = kc.crg_section(*args)
        row(
            f'kernel section {length:g} m at v +0.8 (preallocated): {npts} pts',
            cpu(lambda: kc.crg_section(*args), 10 * a.sections, a.repeat),
        )
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
