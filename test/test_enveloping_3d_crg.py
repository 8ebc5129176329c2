"""The 3D tandem cam on OpenCRG roads (issue 10's CRG checks): the cleat written as a CRG along
a heading gives the 2D profile's force, and the measured Belgian block, driven repeatedly along
its reference line, gives finite outputs at every tick."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from tire_enveloping.io.crg import load_crg
from tire_enveloping.io.crg_write import write_profile_crg
from tire_enveloping.model import Model, fixed_axle_height, trapezoidal_cleat

from conftest import thesis_params

LOAD = 3500
WIDTH = 0.2
D = np.arange(-0.25, 0.25 + 1e-9, 5e-4)
BELGIAN = Path(__file__).resolve().parents[1] / 'data' / 'opencrg' / 'crg-bin' / 'belgian_block.crg'


def params(n_width: int = 1, **over: object):
    p = thesis_params('a', LOAD, **{'softening.enabled': False, **over})
    return p.with_values(**{'cam.n_width': n_width, 'tire.width': WIDTH}) if n_width > 1 else p


@pytest.fixture(scope='module')
def fz_2d() -> np.ndarray:
    p = params(**{'enveloping.grid_step': 1e-5})
    return Model(p, trapezoidal_cleat()).simulate(D, np.full_like(D, fixed_axle_height(LOAD, p))).fz


@pytest.mark.parametrize('n_width', [1, 10])
@pytest.mark.parametrize('heading_deg', [0.0, 30.0, 90.0, 180.0])
def test_the_cleat_as_a_crg_along_the_heading_gives_the_2d_force(tmp_path: Path, fz_2d: np.ndarray,
                                                                 n_width: int, heading_deg: float) -> None:
    psi = math.radians(heading_deg)
    x0, y0 = 3.0, -2.0                       # the cleat centre, away from the origin
    road = load_crg(write_profile_crg(tmp_path / 'cleat.crg', trapezoidal_cleat(), du=0.001, heading=psi,
                                      x0=x0, y0=y0))
    p = params(n_width)
    z = fixed_axle_height(LOAD, p)
    st = Model(p, road).stepper()
    ticks = [st.step_pose(x0 + d * math.cos(psi), y0 + d * math.sin(psi), z, psi, 0.0, k * 0.01)
             for k, d in enumerate(D)]
    err = np.abs(np.array([t.fz for t in ticks]) - fz_2d).max()
    assert err < 0.1, f'3D fz on the CRG departs from the 2D profile by {err:.3f} N'
    assert max(abs(t.plane.banking) for t in ticks) < 1e-9


@pytest.mark.slow
def test_driving_the_belgian_block_repeatedly_gives_finite_outputs() -> None:
    """Along the reference line at v = +-0.8 m, past the end of the 10 m data (u repeats)."""
    road = load_crg(BELGIAN, border_mode_u='repeat')
    p = params(10)
    z = fixed_axle_height(LOAD, p)
    u = np.arange(737.0, 743.0, 0.002)                # 6 m: across the repeat seam at 740 m
    for v in (0.8, -0.8):
        x, y = road.uv_to_xy(u, np.full_like(u, v))
        _, _, head = road.reference_line(u)
        st = Model(p, road).stepper()
        ticks = [st.step_pose(float(a), float(b), z, float(h), 0.0, k * 1e-3)
                 for k, (a, b, h) in enumerate(zip(x, y, head))]
        fz = np.array([t.fz for t in ticks])
        assert np.isfinite(fz).all() and np.isfinite([t.plane.banking for t in ticks]).all()
        assert np.ptp(fz) > 100.0                        # a rough road, really felt (lift-offs too)
