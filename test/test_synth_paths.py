"""`synth` drives 3D paths (straight at a heading over the cleat, or along an OpenCRG road's
reference line at a lateral offset); without noise, replaying the bags with the same tyre
gives back their force, pose by pose."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tire_enveloping.io import open_bag, read_run
from tire_enveloping.io.crg import load_crg
from tire_enveloping.model import load_params, save_params
from tire_enveloping.model.pose import heading_inclination
from tire_enveloping.replay import replay_run

ROOT = Path(__file__).resolve().parents[1]
EXE = str(Path(sys.executable).with_name("tire-enveloping"))
TYRE = ROOT / "config" / "tire_a.yaml"
BELGIAN = ROOT / "data" / "opencrg" / "crg-bin" / "belgian_block.crg"


def synth(out: Path, *extra: str) -> None:
    r = subprocess.run(
        [
            EXE,
            "synth",
            "--params",
            str(TYRE),
            "--out",
            str(out),
            "--loads",
            "3500",
            "--noise",
            "0",
            "--n-width",
            "10",
            "--width",
            "0.2",
            *extra,
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr


@pytest.mark.slow
def test_a_drive_at_a_heading_over_the_cleat_replays_to_its_own_force(tmp_path):
    synth(tmp_path / "s", "--heading", "30", "--speeds", "0.5", "--span", "0.3")
    run = read_run(tmp_path / "s" / "run_3500N_0.5mps.mcap")
    assert run.orientation is not None and np.abs(np.diff(run.y)).max() > 0.0
    params = load_params(TYRE).with_values(**{"cam.n_width": 10, "tire.width": 0.2})
    rep = replay_run(params, run)
    np.testing.assert_allclose(rep.sim.fz, run.fz, rtol=0, atol=1e-9)
    assert np.ptp(run.fz) > 300.0 and np.abs(rep.sim.plane.banking).max() > 1e-3  # the oblique cleat


@pytest.mark.slow
def test_a_drive_along_the_belgian_block_replays_with_the_road_file(tmp_path):
    synth(
        tmp_path / "c", "--road", str(BELGIAN), "--lateral", "-0.8", "--u", "731,732", "--dx", "0.005", "--speeds", "8"
    )
    bag = tmp_path / "c" / "run_3500N_8mps.mcap"
    run = read_run(bag, require_road=False)
    assert run.profiles == [] and run.surfaces == []
    params = load_params(TYRE).with_values(**{"cam.n_width": 10, "tire.width": 0.2})
    crg = load_crg(BELGIAN)
    rep = replay_run(params, run, road=crg)
    np.testing.assert_allclose(rep.sim.fz, run.fz, rtol=0, atol=1e-9)
    with pytest.raises(Exception, match="road_profile"):
        read_run(bag)  # without --road a road must be in the bag
    # the path: along the reference line at v = -0.8 m from u = 731 m in --dx steps, heading
    # the reference line's own (the poses mapped back through the road's own xy -> uv)
    u, v = crg.xy_to_uv(run.x, run.y)
    np.testing.assert_allclose(v, -0.8, atol=1e-9)
    np.testing.assert_allclose(u, 731.0 + 0.005 * np.arange(u.size), atol=1e-9)
    assert u[-1] == pytest.approx(732.0, abs=0.005)
    heading, _ = zip(*(heading_inclination(*(float(c) for c in q)) for q in run.orientation))
    np.testing.assert_allclose(heading, crg.reference_line(u)[2], atol=1e-9)
    # the same through the command line: `replay --road FILE.crg` gives the bag's force back
    yaml = tmp_path / "tyre10.yaml"
    save_params(params, yaml)
    out = tmp_path / "out.mcap"
    r = subprocess.run(
        [EXE, "replay", str(bag), "--params", str(yaml), "--road", str(BELGIAN), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    fz = open_bag(out).columns("/enveloping_state", ["fz"])["fz"]
    np.testing.assert_allclose(fz, run.fz, rtol=0, atol=1e-9)


def test_heading_and_road_together_are_refused(tmp_path):
    r = subprocess.run(
        [EXE, "synth", "--params", str(TYRE), "--out", str(tmp_path / "x"), "--heading", "10", "--road", str(BELGIAN)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and "give one" in r.stderr and not (tmp_path / "x").exists()
