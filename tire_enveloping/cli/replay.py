"""Replay a measurement bag through the model: the node's outputs, written to a new bag.

    tire-enveloping replay BAG --params TYRE.yaml --out OUT_BAG

The same model core as the node runs over the bag's wheel_center (read whole: y and the
orientation too) and road_profile, or over an OpenCRG road (``--road FILE.crg``); the
output bag holds the inputs (and measured_force, if any) plus effective_road_plane,
vertical_force and enveloping_state, stamped like the poses, so it opens in Foxglove or
PlotJuggler beside the measurement. Like the node, a pose with non-finite values is
rejected (no output) and counted. A profile replaced during the bag is applied from its
stamp on. OUT_BAG ending in .mcap is a bare MCAP file, else a rosbag2 folder.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", type=Path)
    p.add_argument("--params", type=Path, required=True)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument(
        "--road",
        type=Path,
        default=None,
        metavar="FILE.crg",
        help="an OpenCRG road for the whole run instead of the bag's road_profile",
    )
    p.add_argument("--crg-border-mode-u", default="", help="OpenCRG border mode along u ('' = the file's)")
    p.add_argument("--crg-border-mode-v", default="", help="OpenCRG border mode along v ('' = the file's)")
    p.add_argument("--strict", action="store_true", help="a truncated bag is an error")
    p.add_argument("--overwrite", action="store_true")


def run(args: argparse.Namespace) -> int:
    import time

    from ..io import read_run
    from ..replay import replay_run, write_replay
    from ..model import load_params
    from .common import warn

    t0 = time.perf_counter()
    params = load_params(args.params)
    road = None
    if args.road is not None:
        from ..io.crg import load_crg

        road = load_crg(
            args.road, border_mode_u=args.crg_border_mode_u or None, border_mode_v=args.crg_border_mode_v or None
        )
    run = read_run(
        args.bag,
        strict=args.strict,
        require_force=False,
        allow_nonfinite=True,
        unpaired="nan",
        require_road=road is None,
    )
    for w in run.warnings:
        warn("replay", w)
    out = replay_run(params, run, road=road)
    for w in out.warnings:
        warn("replay", w)
    write_replay(args.out, run, out, overwrite=args.overwrite)
    dt = time.perf_counter() - t0
    print(
        f"replayed {out.processed} poses ({out.rejected} rejected) of {args.bag} in {dt:.2f} s "
        f"({out.processed / max(dt, 1e-9):,.0f} poses/s) -> {args.out}"
    )
    return 0
