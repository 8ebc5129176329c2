"""Helpers of the batch tests: test-sized fleets, bad tyres, the CLI as a process, summaries.

Test size: 1 load x 2 speeds, 301 samples a run (dx 2 mm over +-0.3 m), fit stages cam and
softening with 5 generations, the quick diagnosis.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from tire_enveloping.batch.fleet import FleetOptions, write_fleet

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
SMALL = FleetOptions(loads_per_tyre=1, speeds=(0.01, 1.0), dx=2e-3, span=0.3)
QUICK = ["--stages", "cam,softening", "--maxiter", "5", "--quick"]
FIT_ONLY = ["--stages", "cam,softening", "--maxiter", "5", "--no-diagnose"]
# what a Dask worker process runs with (distributed.nanny.pre-spawn-environ): the same for runs alone
SERIAL_ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


def small_fleet(out: Path, n: int, seed: int = 3) -> dict:
    return write_fleet(out, n, seed=seed, options=SMALL, progress=False)


def env() -> dict[str, str]:
    e = dict(os.environ)
    e.update(SERIAL_ENV)
    e.pop("DASK_SCHEDULER_ADDRESS", None)
    return e


def cli(*args: str | Path, timeout: float = 1500, **kw) -> subprocess.CompletedProcess:
    """``tire-enveloping ARGS`` as its own process (the venv's console script)."""
    cmd = [str(BIN / "tire-enveloping"), *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=ROOT, env=env(), **kw)


def popen(*args: str | Path, **kw) -> subprocess.Popen:
    cmd = [str(BIN / "tire-enveloping"), *map(str, args)]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT, env=env(), **kw)


def summary(out: Path) -> dict[str, dict[str, str]]:
    with (out / "summary.csv").open() as f:
        return {row["tyre"]: row for row in csv.DictReader(f)}


def record(out: Path, tyre: str) -> dict:
    return json.loads((out / tyre / "batch.json").read_text())


def corrupt_a_bag(tyre_dir: Path) -> Path:
    """Overwrite a tyre's first bag past its magic and header with random bytes."""
    bag = sorted(tyre_dir.glob("*.mcap"))[0]
    data = bytearray(bag.read_bytes())
    n = len(data)
    data[40 : n - 40] = np.random.default_rng(0).integers(0, 256, n - 80, dtype=np.uint8).tobytes()
    bag.write_bytes(bytes(data))
    return bag


def flat_road_copy(src: Path, dst: Path) -> None:
    """The tyre at ``src`` with its runs replayed on a flat road (no obstacle in any run)."""
    from tire_enveloping.io import read_run, write_run
    from tire_enveloping.model import Model, flat, load_params

    dst.mkdir()
    shutil.copy(src / "start.yaml", dst / "start.yaml")
    p = load_params(src / "start.yaml")
    road = flat(-1.0, 1.0)
    rng = np.random.default_rng(0)
    for bag in sorted(src.glob("*.mcap")):
        r = read_run(bag)
        fz = Model(p, road).simulate(r.x, r.z, r.t).fz + rng.normal(0.0, 5.0, r.x.size)
        write_run(dst / bag.name, {"x": r.x, "z": r.z, "t": r.t, "fz": fz, "profile": (road.x, road.z)}, layout="mcap")


def hidden_leftovers(out: Path) -> list[Path]:
    """Temporary files or folders of an atomic write left anywhere under ``out``."""
    return [p for p in out.rglob(".*") if p.name.startswith((".tmp-", ".old-")) or p.name.endswith(".tmp")]
