"""Effects do not absorb the geometry (issue 13.2): the written model's effect parameters come
from the attribution fit (the antisymmetric part first, the cam held), a joint fit of cam and
effects is written only where its held-out advantage is antisymmetric, and the effects' shrink
beyond the geometry is measured with the effects fitted as in the attribution.

On the deep-tread truth family's tuning cases 002 and 005 (measured before this change) the
joint fit's softening term took up the cam's symmetric misfit: its force was 80-90 N RMS
against a true effect of 14-20 N (effect fidelity -9 and -30), while the attribution fit's
was 14-22 N (fidelity 0.79 and 0.89)."""

from __future__ import annotations

import numpy as np
import pytest

from tire_enveloping.cli.benchmark import detrend, effect_estimate
from tire_enveloping.diagnose import DiagnoseOptions, diagnose_runs
from tire_enveloping.diagnose import attribution as att
from tire_enveloping.diagnose.engine import JOINT_ANTI_SHARE, Diagnosis
from tire_enveloping.diagnose.result import ModelFit
from tire_enveloping.diagnose.segments import Mirror
from tire_enveloping.diagnose.signatures import Noise
from tire_enveloping.identify.objective import Measurement
from tire_enveloping.model import Model, load_params, trapezoidal_cleat
from tire_enveloping.synth import RunSpec, generate_run

from helpers import CONFIG

ROAD = trapezoidal_cleat(0.010, 0.050, 45.0, 0.0, -0.8, 0.8)


def tyre(**over: object):  # type: ignore[no-untyped-def]
    p = load_params(CONFIG / "tire_a.yaml").with_values(**{"softening.form": "nested", "softening.enabled": False})
    return p.with_values(**over) if over else p


def _fake_diagnosis(n: int = 401) -> tuple[Diagnosis, np.ndarray]:
    """A Diagnosis with just what ``better`` reads: one run, its mirror and noise."""
    x = np.linspace(-0.2, 0.2, n)
    d = Diagnosis.__new__(Diagnosis)
    fz = np.full(n, 5000.0)
    d.runs = [Measurement("r", x, np.zeros(n), x / 0.01, fz, ROAD)]
    d.symmetric = True
    d.infos = {0: att.RunInfo(Mirror(x, 0.0), Noise(1.0, 1.0, 1.0, 1.0), np.full(n, "peak_1", dtype=object), 0.0)}
    return d, x


def _fit(res: np.ndarray, kind: str) -> ModelFit:
    return ModelFit((), None, np.zeros(0), 0.0, 0, scoring={0: res}, kind=kind)  # type: ignore[arg-type]


def test_a_joint_fit_whose_gain_is_symmetric_is_not_written() -> None:
    d, x = _fake_diagnosis()
    sym = 40.0 * np.exp(-(x**2) / 0.002)  # the geometry's misfit, mirror-symmetric
    anti = 10.0 * np.tanh(x / 0.02) * np.exp(-(x**2) / 0.01)  # what the effect explains
    attr = _fit(sym + 0.5 * anti, "attribution")
    # the joint fit takes up most of the symmetric misfit and gives back some of the asymmetry
    joint = _fit(0.3 * sym + 0.8 * anti, "joint")
    assert d.pooled(joint) < d.pooled(attr)  # it predicts the held-out runs better ...
    assert d.better(joint, attr) is attr  # ... but by the geometry's part: not the effect's


def test_a_joint_fit_whose_gain_is_antisymmetric_is_written() -> None:
    d, x = _fake_diagnosis()
    sym = 40.0 * np.exp(-(x**2) / 0.002)
    anti = 10.0 * np.tanh(x / 0.02) * np.exp(-(x**2) / 0.01)
    attr = _fit(sym + 0.8 * anti, "attribution")
    joint = _fit(0.98 * sym + 0.1 * anti, "joint")  # mostly the asymmetry
    tot, a, _ = att.gain_shares(d.infos, attr.scoring, joint.scoring)
    assert a >= JOINT_ANTI_SHARE * tot > 0
    assert d.better(joint, attr) is joint
    worse = _fit(sym + 0.9 * anti, "joint")
    assert d.better(worse, attr) is attr  # never a joint fit that predicts worse


@pytest.mark.slow
def test_the_written_softening_term_is_the_effect_not_the_geometrys_misfit() -> None:
    """A tyre the plain cam misses (MF-Swift attenuation) with softening: the extended model the
    diagnosis writes, minus its fitted baseline, is close to the truth's own softening force
    (the benchmark's effect fidelity), and no joint fit with a symmetric gain is written."""
    truth = tyre(**{"geometry.env_c1": 0.75, "geometry.env_c2": 0.6, "softening.enabled": True})
    runs = []
    for k, load in enumerate((3500.0, 5000.0, 6000.0)):
        spec = RunSpec(load, 0.01, -0.3, 0.3, 1e-3, 5.0, "force", 30 + k)
        runs.append(generate_run(truth, ROAD, spec, f"t_{load:.0f}N", algorithm="fast"))
    res = diagnose_runs(runs, tyre(), DiagnoseOptions(quick=True, workers=1, effects=("softening",)))
    rep = res.to_json()
    assert rep["diagnosis"]["effects"] == ["softening"], rep["diagnosis"]
    est = effect_estimate(res, runs)
    num = den = 0.0
    for m in runs:
        sim = Model(truth, m.road, x_range=(float(m.x.min()), float(m.x.max()))).simulate(m.x, m.z, m.t)
        e = detrend(sim.contributions["softening"], m.t)
        num += float(np.sum((e - np.asarray(est[m.name])) ** 2))
        den += float(np.sum(e**2))
    fidelity = 1.0 - num / den
    assert fidelity > 0.5, fidelity
    j = rep["diagnosis"]["joint_fit"]
    assert j is not None and j["written"] == (rep["diagnosis"]["fit"] == "joint")
    if j["written"]:
        assert j["gain_antisymmetric_share"] >= JOINT_ANTI_SHARE
    beyond = rep["diagnosis"]["shrink_beyond_geometry_pct"]
    assert np.isfinite(beyond) and beyond > 0.0
