"""Replay: a recorded run through the model core, as the node would process it.

The node's rules, applied to a whole bag at once: a pose with a non-finite x, z or stamp
is rejected; so is a stamp earlier than the last processed one; poses before the first
road profile are dropped. Processed poses go through the batch path (``Model.simulate``,
equal to the node's per-tick ``Stepper``); a bag whose profile changes mid-run is stepped
tick by tick so the softening memory carries over the change as in the node.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .model import Model, ModelParams, RoadProfile, SimResult
from .model.simulate import POSE_LIMIT
from .io.names import PLANE_SCALAR_FIELDS, STATE_FIELDS
from .model.tandem import PlaneArrays


@dataclass
class ReplayOutput:
    processed_mask: np.ndarray          # per input pose: True when it produced outputs
    sim: SimResult                      # over the processed poses only
    rejected: int = 0
    dropped: int = 0
    warnings: list[str] = field(default_factory=list)

    @property
    def processed(self) -> int:
        return int(self.processed_mask.sum())


def processed_mask(x: np.ndarray, z: np.ndarray, stamp_ns: np.ndarray) -> np.ndarray:
    """The node's input rules: finite pose within +-POSE_LIMIT, stamp not earlier than the last
    processed one."""
    finite = (np.abs(x) <= POSE_LIMIT) & (np.abs(z) <= POSE_LIMIT)
    s = np.where(finite, stamp_ns, np.iinfo(np.int64).min)
    last = np.maximum.accumulate(np.concatenate(([np.iinfo(np.int64).min], s[:-1])))
    return finite & (stamp_ns >= last)


def replay_run(params: ModelParams, run: Any) -> ReplayOutput:
    """Run the model over a bag's Run (x, z, t, stamp_ns, profiles)."""
    stamps = np.asarray(run.stamp_ns, dtype=np.int64)
    ok = processed_mask(run.x, run.z, stamps)
    profiles = sorted(run.profiles, key=lambda p: p.stamp_ns)
    first = profiles[0].stamp_ns if profiles else np.iinfo(np.int64).max
    early = stamps < first
    dropped = int((ok & early).sum())
    ok &= ~early
    rejected = int((~processed_mask(run.x, run.z, stamps)).sum())
    warnings = []
    if rejected:
        warnings.append(f"{rejected} poses rejected (non-finite or absurd values, or a stamp going backwards)")
    if dropped:
        warnings.append(f"{dropped} poses before the first road_profile dropped")
    roads, kept = [], []
    for p in profiles:
        try:
            roads.append(RoadProfile(p.x, p.z))
            kept.append(p)
        except ValueError as e:       # the node rejects such a profile and keeps the previous one
            warnings.append(f"road profile stamped {p.stamp_ns} ns rejected: {e}")
    if not roads:
        raise ValueError("no usable road_profile in the bag")
    profiles = kept
    x, z, t, st = run.x[ok], run.z[ok], run.t[ok], stamps[ok]
    model = Model(params, roads[0])
    changes = [p.stamp_ns for p in profiles[1:]]
    if not changes or not x.size or st[-1] < changes[0]:
        sim = model.simulate(x, z, t)
    else:
        sim = _stepped(model, roads, [p.stamp_ns for p in profiles], x, z, t, st)
    warnings += sim.warnings
    return ReplayOutput(ok, sim, rejected, dropped, warnings)


def _stepped(model: Model, roads: list[RoadProfile], starts: list[int], x, z, t, st) -> SimResult:
    stepper = model.stepper()
    ticks = []
    k = 0
    for xi, zi, ti, si in zip(x.tolist(), z.tolist(), t.tolist(), st.tolist()):
        while k + 1 < len(starts) and starts[k + 1] <= si:
            k += 1
            stepper.set_road(roads[k])
        ticks.append(stepper.step(xi, zi, ti))
    return SimResult(np.asarray(t), PlaneArrays.from_planes([tk.plane for tk in ticks]), *(np.array([getattr(tk, f) for tk in ticks]) for f in
                     ("fz", "fz_symmetric", "stiffness", "cycle_count", "stiffness_scale", "off_profile",
                      "out_of_domain")))


def plane_columns(plane: Any, y: np.ndarray) -> dict[str, np.ndarray]:
    """EffectiveRoadPlane columns (names.PLANE_FIELDS) of the model's plane arrays, by name.

    Fields the model does not give (a 2D model) take their 2D values, as the node publishes
    them: y = the poses' y, heading = inclination = banking = 0, the normal from slope,
    heading and banking (CONTRACT.md), ``row_heights`` = the height as one row.
    """
    n = len(plane.x)
    zero = np.zeros(n)
    cols = {f: np.asarray(getattr(plane, f)) for f in PLANE_SCALAR_FIELDS if hasattr(plane, f)}
    cols.setdefault("y", np.asarray(y, dtype=float))
    for f in ("heading", "inclination", "banking"):
        cols.setdefault(f, zero)
    if not {"normal_x", "normal_y", "normal_z"} <= cols.keys():
        tb, tp, psi = np.tan(cols["slope"]), np.tan(cols["banking"]), cols["heading"]
        norm = np.sqrt(1.0 + tb * tb + tp * tp)
        cols["normal_x"] = (-tb * np.cos(psi) + tp * np.sin(psi)) / norm
        cols["normal_y"] = (-tb * np.sin(psi) - tp * np.cos(psi)) / norm
        cols["normal_z"] = 1.0 / norm
    rows = getattr(plane, "row_heights", None)
    cols["row_heights"] = (np.asarray(cols["height"], dtype=float)[:, None] if rows is None
                           else np.asarray(rows, dtype=float).reshape(n, -1))
    return cols


def contact_force_columns(fz: np.ndarray, plane_cols: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """``contact_force`` = fz (-tan(beta) h - tan(phi) l + e_z) (CONTRACT.md), as wrench columns;
    force.z is fz exactly."""
    tb, tp, psi = np.tan(plane_cols["slope"]), np.tan(plane_cols["banking"]), plane_cols["heading"]
    c, s = np.cos(psi), np.sin(psi)
    return {"wrench.force.x": fz * (-tb * c + tp * s), "wrench.force.y": fz * (-tb * s - tp * c),
            "wrench.force.z": fz}


def write_replay(path: Path, run: Any, out: ReplayOutput, overwrite: bool = False) -> None:
    """Inputs plus effective_road_plane, vertical_force, contact_force and enveloping_state,
    stamped like the poses."""
    from . import io as B
    s = out.sim
    mask = out.processed_mask
    y = np.zeros(len(run.x)) if getattr(run, "y", None) is None else np.asarray(run.y, dtype=float)
    plane = plane_columns(s.plane, y[mask])
    outputs = {
        B.EFFECTIVE_ROAD_PLANE: (B.EFFECTIVE_ROAD_PLANE_TYPE, plane),
        B.VERTICAL_FORCE: (B.WRENCH_STAMPED, {"wrench.force.z": s.fz}),
        B.CONTACT_FORCE: (B.WRENCH_STAMPED, contact_force_columns(s.fz, plane)),
        B.ENVELOPING_STATE: (B.ENVELOPING_STATE_TYPE, {f: getattr(s, f) for f in STATE_FIELDS}),
    }
    inputs = {B.WHEEL_CENTER: (B.POSE_STAMPED, B.pose_columns(run))}
    if run.fz is not None:
        inputs[B.MEASURED_FORCE] = (B.WRENCH_STAMPED, {"wrench.force.z": run.fz})
    frames = run.frame_id if run.frame_ids is None else np.asarray(run.frame_ids, dtype=object)
    with B.BagWriter(path, "auto", overwrite=overwrite) as w:
        for p in run.profiles:
            w.write_msg(B.ROAD_PROFILE, B.profile_message(p))
        if mask.all():
            w.write_series(run.stamp_ns, {**inputs, **outputs}, frame_id=frames)
        else:
            w.write_series(run.stamp_ns, inputs, frame_id=frames)
            w.write_series(run.stamp_ns[mask], outputs,
                           frame_id=frames if isinstance(frames, str) else frames[mask])
