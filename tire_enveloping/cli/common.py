"""Helpers shared by the subcommands: reading runs, output paths, warnings."""

from __future__ import annotations

import sys
from pathlib import Path

from ..identify import Measurement
from ..model import RoadProfile


def warn(cmd: str, msg: str) -> None:
    print(f"tire-enveloping {cmd}: warning: {msg}", file=sys.stderr)


def read_measurements(paths: list[Path], cmd: str, strict: bool = False) -> list[Measurement]:
    """Every bag as a Measurement (x, z, t, fz, road); errors name the file and topic."""
    from ..io import BagError, read_run

    out = []
    names: set[str] = set()
    for p in paths:
        run = read_run(p, strict=strict)
        for w in run.warnings:
            warn(cmd, w)
        if run.fz is None:
            raise BagError(p, "has no measured force", topic="measured_force")
        try:
            road = RoadProfile(*run.profile)
        except ValueError as e:
            raise BagError(p, f"road profile unusable: {e}", topic="road_profile") from None
        name = run.name if run.name not in names else f"{run.name}_{len(names)}"
        names.add(name)
        out.append(Measurement(name, run.x, run.z, run.t, run.fz, road))
    return out


def refuse_existing(path: Path, overwrite: bool) -> None:
    if path.exists() and not overwrite:
        raise FileExistsError(f"{path} exists (use --overwrite)")


def deadband_arg(v: str) -> str | float:
    """``--deadband``: auto, keep or a length [m]."""
    if v in ("auto", "keep"):
        return v
    try:
        return float(v)
    except ValueError:
        raise ValueError(f"--deadband: expected auto, keep or a length in m, got '{v}'") from None
