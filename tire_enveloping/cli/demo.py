"""The main job on bundled defaults: Tire A over the bundled cleat through the node over DDS.

    tire-enveloping demo [--out out/]

Starts the node (`tire_enveloping_node`, config/tire_a.yaml) as its own process, publishes
the trapezoidal cleat of thesis Fig. 2.5 and a fixed-axle crossing at 3500 N, collects the
node's effective_road_plane, vertical_force and enveloping_state for every pose, checks
them against the model core, and plots force and effective road into OUT/demo_crossing.png.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, default=Path("out"), help="output folder (created)")
    p.add_argument("--params", type=Path, help="tyre YAML (default: the bundled config/tire_a.yaml)")
    p.add_argument("--load", type=float, default=3500.0, help="fixed-axle load [N] (eq. 2.6)")


def run(args: argparse.Namespace) -> int:
    from ..demo import run_demo

    return run_demo(args.out, args.params, args.load)
