"""Tyre data from an MF-Swift `.tir` property file (the `import-tir` command's core).

Mapping (MF-Swift 6.2 names -> YAML keys):

    [DIMENSION]      UNLOADED_RADIUS     -> tire.unloaded_radius  R0 [m]
                     WIDTH (if present)  -> tire.width (the span of the cam rows across the tread) [m]
    [VERTICAL]       FNOMIN              -> tire.nominal_load     F_z0 [N]
                     VERTICAL_STIFFNESS  -> tire.vertical_stiffness C_z0 [N/m]
                     Q_FZ2               -> tire.q_fz2
                     Q_FZ1 (if present)  -> tire.q_fz1, else q_Fz1 = sqrt((C_z0 R0 / F_z0)^2 - 4 q_Fz2)
    [CONTACT_PATCH]  Q_RA1, Q_RA2        -> tire.q_ra1, tire.q_ra2
                     ELLIPS_SHIFT        -> cam.p_ls
                     ELLIPS_LENGTH       -> cam.a_e = ELLIPS_LENGTH * R0 (dimensionless in the file)
                     ELLIPS_HEIGHT       -> cam.b_e = ELLIPS_HEIGHT * R0
                     ELLIPS_ORDER        -> cam.c_e
                     ELLIPS_NWIDTH (if present) -> cam.n_width (parallel cam rows, an integer;
                                         > 1 needs WIDTH)

Keys not in the file keep the template's values (``--template``) or the defaults.

Lengths in [UNITS] LENGTH = 'meter' or 'mm', forces FORCE = 'newton' or 'kN'.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

from .model import ModelParams
from .model.paramspec import ParameterError


class TirError(ValueError):
    """The property file is unreadable or lacks a needed key; names the file and key."""


def parse_tir(text: str) -> dict[str, dict[str, object]]:
    """Sections -> {KEY: value}; comments after '$' or '!' dropped, quoted strings unquoted."""
    out: dict[str, dict[str, object]] = {}
    section = ""
    for raw in text.splitlines():
        line = re.split(r"[$!]", raw, maxsplit=1)[0].strip()
        if not line:
            continue
        m = re.fullmatch(r"\[(\w+)\]", line)
        if m:
            section = m.group(1).upper()
            out.setdefault(section, {})
            continue
        if "=" not in line:
            continue
        key, val = (s.strip() for s in line.split("=", 1))
        v: object = val.strip("'\"")
        try:
            v = float(val)
        except ValueError:
            pass
        out.setdefault(section, {})[key.upper()] = v
    return out


def tir_to_params(path: str | Path, template: ModelParams | None = None) -> ModelParams:
    path = Path(path)
    try:
        data = parse_tir(path.read_text(errors="replace"))
    except OSError as e:
        raise TirError(f"{path}: {e.strerror}") from None

    def get(section: str, key: str, required: bool = True) -> float | None:
        v = data.get(section, {}).get(key)
        if v is None:
            if required:
                raise TirError(f"{path}: missing {key} in [{section}]")
            return None
        if not isinstance(v, float) or not math.isfinite(v):
            raise TirError(f"{path}: {key} in [{section}] is not a number ({v!r})")
        return v

    units = data.get("UNITS", {})
    length = {"meter": 1.0, "m": 1.0, "mm": 1e-3, "millimeter": 1e-3}.get(str(units.get("LENGTH", "meter")).lower())
    force = {"newton": 1.0, "n": 1.0, "kn": 1e3, "kilonewton": 1e3}.get(str(units.get("FORCE", "newton")).lower())
    if length is None or force is None:
        raise TirError(f"{path}: unsupported [UNITS] LENGTH={units.get('LENGTH')!r} FORCE={units.get('FORCE')!r}")
    r0 = get("DIMENSION", "UNLOADED_RADIUS") * length
    f0 = get("VERTICAL", "FNOMIN") * force
    cz = get("VERTICAL", "VERTICAL_STIFFNESS") * force / length
    q2 = get("VERTICAL", "Q_FZ2")
    q1 = get("VERTICAL", "Q_FZ1", required=False)
    if q1 is None:
        arg = (cz * r0 / f0) ** 2 - 4.0 * q2
        if arg <= 0.0:
            raise TirError(f"{path}: cannot derive Q_FZ1: (C_z0 R0 / F_z0)^2 - 4 Q_FZ2 = {arg:.4g} <= 0")
        q1 = math.sqrt(arg)
    flat: dict[str, object] = {} if template is None else template.to_flat()
    width = get("DIMENSION", "WIDTH", required=False)
    if width is not None:
        flat["tire.width"] = width * length
    rows = get("CONTACT_PATCH", "ELLIPS_NWIDTH", required=False)
    if rows is not None:
        if rows != int(rows):
            raise TirError(f"{path}: ELLIPS_NWIDTH in [CONTACT_PATCH] must be a whole number of cam rows ({rows!r})")
        if rows > 1 and not (width is not None and width > 0.0):
            raise TirError(
                f"{path}: ELLIPS_NWIDTH = {rows:g} in [CONTACT_PATCH] needs the tread width WIDTH in [DIMENSION]"
            )
        flat["cam.n_width"] = int(rows)
    flat.update(
        {
            "tire.unloaded_radius": r0,
            "tire.nominal_load": f0,
            "tire.vertical_stiffness": cz,
            "tire.q_fz1": q1,
            "tire.q_fz2": q2,
            "tire.q_ra1": get("CONTACT_PATCH", "Q_RA1"),
            "tire.q_ra2": get("CONTACT_PATCH", "Q_RA2"),
            "cam.p_ls": get("CONTACT_PATCH", "ELLIPS_SHIFT"),
            "cam.a_e": get("CONTACT_PATCH", "ELLIPS_LENGTH") * r0,
            "cam.b_e": get("CONTACT_PATCH", "ELLIPS_HEIGHT") * r0,
            "cam.c_e": get("CONTACT_PATCH", "ELLIPS_ORDER"),
        }
    )
    try:
        return ModelParams.from_flat(flat, source=str(path))
    except ParameterError as e:  # name the .tir key the user edits beside the YAML key
        keys = {"cam.n_width": "ELLIPS_NWIDTH", "tire.width": "WIDTH"}
        tir = [v for k, v in keys.items() if f"'{k}'" in str(e)]
        raise TirError(f"{e} (from {tir[0]} in the .tir file)" if tir else str(e)) from None
