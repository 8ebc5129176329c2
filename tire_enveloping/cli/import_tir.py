"""Tyre data from an MF-Swift .tir property file into the tyre YAML.

    tire-enveloping import-tir FILE.tir --out TYRE.yaml

The mapping is documented in tire_enveloping/tir.py (ELLIPS_LENGTH and ELLIPS_HEIGHT are
relative to R0; Q_FZ1 is derived from C_z0 when the file has none; WIDTH and ELLIPS_NWIDTH,
when present, give tire.width and cam.n_width, the rows of cams across the tread). Softening stays off
(a .tir file has no such parameters); fit it with `tire-enveloping fit`.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("tir", type=Path, help="MF-Swift property file")
    p.add_argument("--out", type=Path, required=True, help="tyre parameter YAML to write")


def run(args: argparse.Namespace) -> int:
    from ..model import save_params
    from ..tir import tir_to_params

    params = tir_to_params(args.tir)
    save_params(params, args.out, header=f"Imported from {args.tir.name} by tire-enveloping import-tir.")
    print(f"wrote {args.out}")
    return 0
