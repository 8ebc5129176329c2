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
from .model.pose import heading_inclination_array
from .model.surface import GridSurface, Surface
from .model.tandem import PlaneArrays


@dataclass
class ReplayOutput:
    processed_mask: np.ndarray  # per input pose: True when it produced outputs
    sim: SimResult  # over the processed poses only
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


def pose_angles(run: Any, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """(heading, inclination, ok, reasons) of a run's poses, by the node's rules (model.pose):
    the identity for a run without orientations; ok is False where a quaternion is rejected."""
    q = getattr(run, "orientation", None)
    if q is None:
        return np.zeros(n), np.zeros(n), np.ones(n, dtype=bool), []
    q = np.asarray(q, dtype=float).reshape(-1, 4)
    ident = (q[:, 0] == 0.0) & (q[:, 1] == 0.0) & (q[:, 2] == 0.0) & (q[:, 3] == 1.0)
    psi, gam = np.zeros(n), np.zeros(n)
    ok = np.ones(n, dtype=bool)
    reasons: list[str] = []
    idx = np.flatnonzero(~ident)
    if idx.size:
        p, g, good, why = heading_inclination_array(q[idx])
        psi[idx], gam[idx], ok[idx] = np.where(good, p, 0.0), np.where(good, g, 0.0), good
        reasons = why
    return psi, gam, ok, reasons


def replay_run(params: ModelParams, run: Any, *, road: RoadProfile | Surface | None = None) -> ReplayOutput:
    """Run the model over a bag's Run (poses, stamps, roads) as the node would.

    ``road``: a road for the whole run (``replay --road FILE.crg``), instead of the bag's
    road_profile messages. A run whose poses are all the rig's (y = 0, the identity) on a
    profile runs the 2D batch path; any other runs every pose as the node's ``step_pose``.
    """
    stamps = np.asarray(run.stamp_ns, dtype=np.int64)
    n = stamps.size
    y = np.zeros(n) if getattr(run, "y", None) is None else np.asarray(run.y, dtype=float)
    psi, gam, q_ok, q_why = pose_angles(run, n)
    finite = processed_mask(run.x, run.z, stamps) & (np.abs(y) <= POSE_LIMIT) & q_ok
    s = np.where(finite, stamps, np.iinfo(np.int64).min)
    last = np.maximum.accumulate(np.concatenate(([np.iinfo(np.int64).min], s[:-1])))
    valid = finite & (stamps >= last)
    ok = valid.copy()
    warnings = []
    if road is not None:
        roads: list[RoadProfile | Surface] = [road]
        starts = [np.iinfo(np.int64).min]
    else:
        # road_profile and road_surface messages in stamp order: the last one received wins
        sources = sorted(
            [(p.stamp_ns, 0, p) for p in run.profiles] + [(sf.stamp_ns, 1, sf) for sf in getattr(run, "surfaces", [])],
            key=lambda e: (e[0], e[1]),
        )
        roads, starts = [], []
        for stamp, kind, msg in sources:
            try:
                roads.append(
                    RoadProfile(msg.x, msg.z)
                    if kind == 0
                    else GridSurface(
                        msg.origin_x, msg.origin_y, msg.resolution_x, msg.resolution_y, msg.size_x, msg.size_y, msg.z
                    )
                )
                starts.append(stamp)
            except ValueError as e:  # the node rejects such a road and keeps the previous one
                what = "road profile" if kind == 0 else "road surface"
                warnings.append(f"{what} stamped {stamp} ns rejected: {e}")
        if not roads:
            raise ValueError("no usable road_profile or road_surface in the bag (give one with --road FILE.crg)")
    early = stamps < starts[0]
    dropped = int((ok & early).sum())
    ok &= ~early
    rejected = int((~valid).sum())
    if rejected:
        warnings.append(
            f"{rejected} poses rejected (non-finite or absurd values, a bad quaternion, or a stamp "
            "going backwards)" + (f"; first quaternion rejection: {q_why[0]}" if q_why else "")
        )
    if dropped:
        warnings.append(f"{dropped} poses before the first road_profile dropped")
    x, yy, z, t, st = run.x[ok], y[ok], run.z[ok], run.t[ok], stamps[ok]
    hp, gp = psi[ok], gam[ok]
    model = Model(params, roads[0])
    rig = model.planar and not (yy.any() or hp.any() or gp.any())
    if len(roads) == 1 or not x.size or st[-1] < starts[1]:
        sim = model.simulate(x, z, t) if rig else model.simulate_poses(x, yy, z, hp, gp, t)
    else:
        sim = _stepped(model, roads, starts, x, yy, z, hp, gp, t, st, rig)
    warnings += sim.warnings
    return ReplayOutput(ok, sim, rejected, dropped, warnings)


def _stepped(model: Model, roads: list, starts: list[int], x, y, z, psi, gam, t, st, rig: bool) -> SimResult:
    """Tick by tick where the road changes during the run (the effects keep their memory)."""
    stepper = model.stepper()
    ticks = []
    k = 0
    for xi, yi, zi, hi, gi, ti, si in zip(
        x.tolist(), y.tolist(), z.tolist(), psi.tolist(), gam.tolist(), t.tolist(), st.tolist()
    ):
        while k + 1 < len(starts) and starts[k + 1] <= si:
            k += 1
            stepper.set_road(roads[k])
        ticks.append(stepper.step(xi, zi, ti) if rig else stepper.step_pose(xi, yi, zi, hi, gi, ti))
    return SimResult(
        np.asarray(t),
        PlaneArrays.from_planes([tk.plane for tk in ticks]),
        *(
            np.array([getattr(tk, f) for tk in ticks])
            for f in (
                "fz",
                "fz_symmetric",
                "stiffness",
                "cycle_count",
                "stiffness_scale",
                "off_profile",
                "out_of_domain",
            )
        ),
    )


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
    cols["row_heights"] = (
        np.asarray(cols["height"], dtype=float)[:, None]
        if rows is None
        else np.asarray(rows, dtype=float).reshape(n, -1)
    )
    return cols


def contact_force_columns(fz: np.ndarray, plane_cols: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """``contact_force`` = fz (-tan(beta) h - tan(phi) l + e_z) (CONTRACT.md), as wrench columns;
    force.z is fz exactly."""
    tb, tp, psi = np.tan(plane_cols["slope"]), np.tan(plane_cols["banking"]), plane_cols["heading"]
    c, s = np.cos(psi), np.sin(psi)
    return {"wrench.force.x": fz * (-tb * c + tp * s), "wrench.force.y": fz * (-tb * s - tp * c), "wrench.force.z": fz}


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
        for sf in getattr(run, "surfaces", []):
            w.write_msg(B.ROAD_SURFACE, B.surface_message(sf))
        if mask.all():
            w.write_series(run.stamp_ns, {**inputs, **outputs}, frame_id=frames)
        else:
            w.write_series(run.stamp_ns, inputs, frame_id=frames)
            w.write_series(run.stamp_ns[mask], outputs, frame_id=frames if isinstance(frames, str) else frames[mask])
