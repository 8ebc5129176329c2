"""Compile every kernel once, so numba's on-disk cache holds them (``make setup`` runs this).

Without it the first tick of a fresh install compiles them: seconds to a minute, inside the
first node's start-up or the first test that touches them.

    python -m tire_enveloping.warm_kernels
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path


def warm() -> float:
    """Run the basic curve's tabulation, the 2D loop (a tick and a batch), the 3D tick on a profile, a grid and an OpenCRG road; the seconds taken."""
    import numpy as np

    from .model.cam import BasicCurve, CamShape
    from .model.params import load_params
    from .model.road import trapezoidal_cleat
    from .model.simulate import Model
    from .model.surface import GridSurface

    t0 = time.perf_counter()
    root = Path(__file__).resolve().parents[1]
    p = load_params(root / "config" / "tire_a.yaml")
    road = trapezoidal_cleat()
    BasicCurve(road, CamShape(p.cam.a_e, p.cam.b_e, p.cam.c_e))
    z = p.tire.unloaded_radius - 3500.0 / p.tire.vertical_stiffness
    Model(p, road).stepper().step(0.0, z, 0.0)
    Model(p, road).simulate(np.array([0.0, 0.01]), np.array([z, z]))  # the batch loop
    from .model.kernels.effects import play_hysteresis

    play_hysteresis(np.zeros(2), np.zeros(2), np.zeros(2), 1e-4, 1e-3, 1e-5)
    p10 = p.with_values(**{"cam.n_width": 10, "tire.width": 0.2})
    Model(p10, road).stepper().step_pose(0.0, 0.0, z, 0.3, 0.01, 0.0)
    xs = np.arange(-0.5, 0.5001, 0.01)
    grid = GridSurface(-0.5, -0.5, 0.01, 0.01, xs.size, xs.size, np.zeros(xs.size * xs.size))
    Model(p10, grid).stepper().step_pose(0.0, 0.0, z, 0.3, 0.01, 0.0)
    crg_path = root / "data" / "opencrg" / "crg-txt" / "handmade_curved.crg"
    if crg_path.exists():
        try:
            from .io.crg import load_crg
        except ImportError:  # pragma: no cover - the OpenCRG package missing
            pass
        else:
            crg = load_crg(crg_path)
            x, y, hd = crg.reference_line(np.array([5.0]))
            Model(p10, crg).stepper().step_pose(float(x[0]), float(y[0]), z, float(hd[0]), 0.0, 0.0)
            crg.section(float(x[0]), float(y[0]), math.cos(hd[0]), math.sin(hd[0]), -0.5, 0.5)
    return time.perf_counter() - t0


def main() -> int:
    dt = warm()
    print(f"kernels compiled and cached in {dt:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
