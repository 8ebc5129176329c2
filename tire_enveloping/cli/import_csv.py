"""Measured data from CSV into a measurement bag.

    tire-enveloping import-csv FILE.csv --profile PROFILE.csv --out BAG [--speed V]

FILE.csv: a header row and columns x [m], z [m] (wheel-centre height), fz [N] (measured
vertical force), optional t [s]; without t, t = (x - x0) / --speed. PROFILE.csv: columns
x [m], z [m], x strictly increasing. Other columns are ignored. Rows must be finite and in
increasing t; the message names the file, the column and the row.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("csv", type=Path, help="measurement CSV (x, z, fz[, t])")
    p.add_argument("--profile", type=Path, required=True, help="road profile CSV (x, z)")
    p.add_argument("--out", type=Path, required=True, help="bag to write (.mcap: bare file, else rosbag2 folder)")
    p.add_argument("--speed", type=float, help="forward speed [m/s] when the CSV has no t column")
    p.add_argument("--frame-id", default="road")
    p.add_argument("--overwrite", action="store_true")


def read_columns(path: Path, required: tuple[str, ...], optional: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
    """Numeric columns by header name; errors name the file, column and row (1 = header)."""
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except OSError as e:
        raise ValueError(f"{path}: {e.strerror}") from None
    if not rows:
        raise ValueError(f"{path}: empty file (expected a header row with {', '.join(required)})")
    header = [h.strip().lower() for h in rows[0]]
    missing = [c for c in required if c not in header]
    if missing:
        raise ValueError(f"{path}: missing column {', '.join(repr(c) for c in missing)} (header: {', '.join(header)})")
    if len(rows) < 2:
        raise ValueError(f"{path}: no data rows")
    out: dict[str, np.ndarray] = {}
    for name in required + tuple(c for c in optional if c in header):
        j = header.index(name)
        vals = np.empty(len(rows) - 1)
        for i, row in enumerate(rows[1:], start=2):
            try:
                vals[i - 2] = float(row[j])
            except (IndexError, ValueError):
                raise ValueError(
                    f"{path}: column '{name}' row {i}: not a number ({row[j] if j < len(row) else 'missing'!r})"
                ) from None
            if not np.isfinite(vals[i - 2]):
                raise ValueError(f"{path}: column '{name}' row {i}: non-finite value {row[j]!r}")
        out[name] = vals
    return out


def run(args: argparse.Namespace) -> int:
    from ..io import write_run
    from ..model import RoadProfile
    from .common import refuse_existing

    refuse_existing(args.out, args.overwrite)
    m = read_columns(args.csv, ("x", "z", "fz"), ("t",))
    prof = read_columns(args.profile, ("x", "z"))
    try:
        road = RoadProfile(prof["x"], prof["z"])
    except ValueError as e:
        raise ValueError(f"{args.profile}: {e}") from None
    if "t" in m:
        t = m["t"]
    elif args.speed is None or args.speed <= 0:
        raise ValueError(f"{args.csv}: no 't' column; give the forward speed with --speed")
    else:
        t = (m["x"] - m["x"][0]) / args.speed
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        col = "t" if "t" in m else "x (t from --speed)"
        raise ValueError(
            f"{args.csv}: column {col} must increase, but row {bad[0] + 3} does not ({bad.size} such rows)"
        )
    write_run(
        args.out,
        {"x": m["x"], "z": m["z"], "t": t - t[0] if t[0] < 0 else t, "fz": m["fz"], "profile": (road.x, road.z)},
        overwrite=args.overwrite,
    )
    print(f"wrote {args.out}: {m['x'].size} samples, profile of {road.x.size} points")
    return 0
