"""The node's ``/diagnostics``: counters, the level and its reason, the DiagnosticArray.

There is no ``diagnostic_updater`` wheel, so this is a small stand-in: the node bumps
counters in :class:`Health` on its hot path (plain integer adds) and a ~1 Hz timer turns
them into one ``DiagnosticStatus`` with :func:`diagnostic_array`.

Level of a report, from what happened since the previous report (a "window") and the
node's standing state:

* ERROR: inputs were rejected in the window (non-finite pose, a bad quaternion, stamp went
  backwards, no road height under the tyre, a road (profile, grid, OpenCRG file) that failed
  validation), or no usable road exists and the last one received was rejected.
* WARN: no road yet (poses are dropped); poses off the road's area (a profile taken flat at
  its end heights, a grid flat at its edge, an OpenCRG file's border mode); the a_c loop did
  not converge; poses faster than
  ``softening.max_speed`` (outside the quasi-static domain).
* OK: otherwise.

The message joins every reason that applies, most severe first; cumulative counts go in
the key/values (``processed``, ``rejected_poses``, ``dropped_poses``, ``rejected_profiles``
and more), so a monitor can also compute rates itself.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR

# Counters that are reported cumulatively and whose change drives the level.
COUNTERS = (
    "processed",
    "rejected_poses",
    "dropped_poses",
    "rejected_profiles",
    "accepted_profiles",
    "off_profile",
    "not_converged",
    "out_of_domain",
    "rejected_parameter_changes",
    "resets",
)


@dataclass
class Health:
    """Everything /diagnostics reports; the node mutates it, the timer reads it."""

    processed: int = 0
    rejected_poses: int = 0  # non-finite pose or stamp, stamp went backwards
    dropped_poses: int = 0  # no profile yet (and QoS message-lost events)
    rejected_profiles: int = 0
    accepted_profiles: int = 0
    off_profile: int = 0  # processed poses beyond the profile's ends
    not_converged: int = 0  # processed poses whose a_c loop hit max_iterations
    out_of_domain: int = 0  # processed poses faster than softening.max_speed
    rejected_parameter_changes: int = 0
    resets: int = 0
    last_pose_rejection: str = ""
    last_profile_rejection: str = ""
    profile_ok: bool = False  # a validated road is in use (profile, grid or OpenCRG)
    road_source: str = ""  # 'profile', 'grid' or 'crg'; '' before the first road
    model_time_s: float = 0.0  # CPU time (this thread) in the model's step; the rest of a pose is ROS
    profile_points: int = 0
    profile_x_min: float = 0.0
    profile_x_max: float = 0.0
    last_stamp: str = ""
    effects: str = ""
    _mark: dict = field(default_factory=dict, repr=False)

    def window(self) -> dict[str, int]:
        """Counter increments since the previous call (the report window); starts a new one."""
        now = {k: getattr(self, k) for k in COUNTERS}
        delta = {k: now[k] - self._mark.get(k, 0) for k in COUNTERS}
        self._mark = now
        return delta


def assess(h: Health, d: dict[str, int]) -> tuple[bytes, str]:
    """(level, message) of a report from the standing state and the window's increments."""
    errors, warns = [], []
    if d["rejected_poses"]:
        errors.append(f"{d['rejected_poses']} poses rejected (last: {h.last_pose_rejection})")
    if d["rejected_profiles"]:
        kept = "previous road kept" if h.profile_ok else "no usable road"
        errors.append(f"road rejected: {h.last_profile_rejection} ({kept})")
    elif not h.profile_ok and h.rejected_profiles:
        errors.append(f"no usable road (last rejected: {h.last_profile_rejection})")
    if not h.profile_ok:
        warns.append(f"no road yet: {d['dropped_poses']} poses dropped since the last report")
    elif d["dropped_poses"]:
        warns.append(f"{d['dropped_poses']} poses dropped")
    if d["off_profile"] and h.road_source == "profile":
        warns.append(
            f"{d['off_profile']} poses beyond the road profile [{h.profile_x_min:g}, "
            f"{h.profile_x_max:g}] m: road taken flat at its end heights"
        )
    elif d["off_profile"]:
        rule = "flat at its edge heights" if h.road_source == "grid" else "its border mode applied"
        warns.append(f"{d['off_profile']} poses off the road's area ({h.road_source}): {rule}")
    if d["not_converged"]:
        warns.append(f"a_c loop not converged at {d['not_converged']} poses")
    if d["out_of_domain"]:
        warns.append(
            f"{d['out_of_domain']} poses faster than softening.max_speed: outside the "
            "quasi-static domain of the softening model"
        )
    if errors:
        return ERROR, "; ".join(errors + warns)
    if warns:
        return WARN, "; ".join(warns)
    return OK, f"ok: {d['processed']} poses processed since the last report"


def diagnostic_array(h: Health, stamp: Time, name: str, hardware_id: str = "") -> DiagnosticArray:
    """One report (a DiagnosticArray with one status); starts a new window."""
    d = h.window()
    level, message = assess(h, d)
    values = [KeyValue(key=k, value=str(getattr(h, k))) for k in COUNTERS]
    values += [
        KeyValue(key=f"{k}_in_window", value=str(d[k])) for k in ("processed", "rejected_poses", "dropped_poses")
    ]
    for f in fields(h):
        if f.name not in COUNTERS and not f.name.startswith("_"):
            v = getattr(h, f.name)
            values.append(KeyValue(key=f.name, value=str(v).lower() if isinstance(v, bool) else str(v)))
    status = DiagnosticStatus(level=level, name=name, message=message, hardware_id=hardware_id, values=values)
    arr = DiagnosticArray(status=[status])
    arr.header.stamp = stamp
    return arr


def values_of(status: DiagnosticStatus) -> dict[str, str]:
    """A status' key/values as a dict (for clients and tests)."""
    return {kv.key: kv.value for kv in status.values}
