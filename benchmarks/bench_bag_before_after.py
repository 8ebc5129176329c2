"""Bag I/O and replay, this tree against another checkout of the project, side by side in one run.

    git worktree add /tmp/io_base d3a7cd7          # e.g. the commit before the bag-layer redesign
    .venv/bin/python benchmarks/bench_bag_before_after.py --base /tmp/io_base [--poses N] [--repeat R]

Each repeat runs one child process per tree, alternating (so both see the same machine
load), with ``PYTHONPATH`` set to that tree and this venv's interpreter. A child measures,
on the same synthetic run of N poses (1 kHz, a cleat):

* ``write_run``: a measurement bag (/road_profile, /wheel_center, /measured_force);
* ``read_run``: that bag back into arrays;
* ``write_series``: the replay outputs of the old layout, three messages per pose (9-field
  plane columns, vertical_force, enveloping_state), to compare the writers alone;
* ``replay``: ``read_run`` + ``replay_run`` + ``write_replay`` end to end, each tree's own
  outputs (after the 3D extension: four messages per pose, the extended plane).

Reported: the best of R repeats per tree, in poses per second (wall, or per CPU second of
the child with ``--cpu``, steadier on a busy machine), and the ratio this / base.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r'''
import json, sys, tempfile, time
clock = time.perf_counter if sys.argv[3] == "wall" else time.process_time
from pathlib import Path
import numpy as np
from tire_enveloping.io import BagWriter, read_run, seconds_to_ns, write_run
from tire_enveloping.model import load_params, trapezoidal_cleat
from tire_enveloping.replay import replay_run, write_replay

n, root = int(sys.argv[1]), Path(sys.argv[2])
p = load_params(root / "config" / "tire_a.yaml")
road = trapezoidal_cleat(x_start=-60.0, x_end=60.0)
x = np.linspace(-50.0, 50.0, n)
z = np.full(n, 0.3 - 3500 / p.tire.vertical_stiffness)
t = 1.0 + np.arange(n) * 1e-3
fz = 3500.0 + 50.0 * np.sin(x)
out = {}
with tempfile.TemporaryDirectory() as d:
    d = Path(d)
    t0 = clock()
    write_run(d / "in.mcap", {"x": x, "z": z, "t": t, "fz": fz, "profile": (road.x, road.z)})
    out["write_run"] = clock() - t0
    t0 = clock()
    run = read_run(d / "in.mcap")
    out["read_run"] = clock() - t0
    v = np.linspace(0.0, 1.0, n)
    plane = {f: v for f in ("x", "height", "slope", "curvature", "deflection", "contact_half_length",
                            "tandem_base", "front_cam_z", "rear_cam_z")}
    state = {f: v for f in ("fz", "fz_symmetric", "stiffness", "cycle_count", "stiffness_scale")}
    t0 = clock()
    with BagWriter(d / "series.mcap") as w:
        w.write_series(seconds_to_ns(t), {
            "/effective_road_plane": ("tire_enveloping_msgs/msg/EffectiveRoadPlane", plane),
            "/vertical_force": ("geometry_msgs/msg/WrenchStamped", {"wrench.force.z": v}),
            "/enveloping_state": ("tire_enveloping_msgs/msg/EnvelopingState", state)})
    out["write_series"] = clock() - t0
    t0 = clock()
    run = read_run(d / "in.mcap")
    res = replay_run(p, run)
    write_replay(d / "out.mcap", run, res)
    out["replay"] = clock() - t0
    out["replay_bytes"] = (d / "out.mcap").stat().st_size
import tire_enveloping
out["tree"] = tire_enveloping.__file__
print(json.dumps(out))
'''

STAGES = ("write_run", "read_run", "write_series", "replay")


def measure(tree: Path, n: int, clock: str = "wall") -> dict[str, float]:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    # cwd = the tree: ``python -c`` puts the working directory first on sys.path.
    r = subprocess.run(
        [sys.executable, "-c", CHILD, str(n), str(tree), clock],
        env=env,
        cwd=tree,
        capture_output=True,
        text=True,
        timeout=600,
    )
    if r.returncode:
        raise SystemExit(f"bench_bag_before_after: {tree}: {r.stderr.strip().splitlines()[-1]}")
    got = json.loads(r.stdout.strip().splitlines()[-1])
    if Path(got.pop("tree")).resolve().parents[1] != tree:
        raise SystemExit(f"bench_bag_before_after: the child for {tree} imported another tree")
    return got


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", type=Path, required=True, help="the other checkout (a git worktree)")
    ap.add_argument("--poses", type=int, default=200_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument(
        "--cpu",
        action="store_true",
        help="CPU time of the child (process_time) instead of wall time: steadier on a busy machine",
    )
    args = ap.parse_args()
    trees = {"base": args.base.resolve(), "this": ROOT}
    best: dict[str, dict[str, float]] = {k: {} for k in trees}
    size: dict[str, float] = {}
    for _ in range(args.repeat):
        for name, tree in trees.items():
            got = measure(tree, args.poses, "cpu" if args.cpu else "wall")
            size[name] = got.pop("replay_bytes")
            for k, v in got.items():
                best[name][k] = min(best[name].get(k, float("inf")), v)
    n = args.poses
    unit = "poses per CPU s" if args.cpu else "poses/s"
    print(f"{n} poses, best of {args.repeat}; base = {trees['base']}, this = {trees['this']}")
    print(f"{'stage (' + unit + ')':<24}{'base':>12}{'this':>12}{'this/base':>11}")
    for k in STAGES:
        b, t = n / best["base"][k], n / best["this"][k]
        print(f"{k:<24}{b:>12,.0f}{t:>12,.0f}{t / b:>11.2f}")
    print(f"replay output bag: base {size['base'] / 1e6:.1f} MB, this {size['this'] / 1e6:.1f} MB")


if __name__ == "__main__":
    main()
