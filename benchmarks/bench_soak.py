"""Closed-loop soak and lockstep rate: the node beside the rigid-ring peer, two deployments side by side.

For each deployment (``--deployment both``, the default):

* *two processes*: the node as its own process, the peer in this one, over loopback DDS
  (what a simulator in another process or language sees; what the fault tests use);
* *composed*: the node inside the peer's process (same rclpy Context; the peer calls the
  node's ``process_pending`` right after each pose it publishes), as a Python simulator that
  hosts the node would: the answers arrive inside the publish.

1. Free running at ``--rate`` Hz (1 kHz) for ``--seconds`` s (60) of wall time: Tire A on a
   rig at 3.6 km/h with 1 mm steps (so simulated time runs at wall speed) over a road with
   a 10 mm trapezoidal cleat every 2 m. Reported: steps, late answers (not there when the
   peer needed them; held instead), lost answers (never came), the node's own
   dropped/rejected counts (/diagnostics), latency pose published -> last of the three
   answers received (percentiles), steps begun more than 1 / 5 periods after their
   wall-clock target (the peer's own loop missing the pace) with the start-lag percentiles,
   and the node's RSS (VmRSS, sampled every second: first sample after 5 s of warm-up,
   growth to the last; composed: the whole process's, during the run).
2. Lockstep over the bundled cleat at ``--lockstep-speed`` km/h (20): steps per wall second.

    .venv/bin/python benchmarks/bench_soak.py [--seconds 60] [--rate 1000]
        [--deployment two|composed|both] [--node-depth D] [--json OUT.json]

The latency includes the peer's own rclpy receive path; the machine's other load shows
directly in late/lost (2 cores here: the node, the peer and anything else share them), and in
the pace reached. The pace and the latency are measured here, not asserted in the tests
(``test_closed_loop_composed.py`` pins only that the composed 1 kHz loop loses no answer and
has none late, which holds under any load).
``bench_dds_floor.py`` measures what a do-nothing echo gets over the same path.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tire_enveloping.model import RoadProfile  # noqa: E402
from tire_enveloping.sim.closed_loop import run_closed_loop  # noqa: E402

TIRE = ROOT / "config" / "tire_a.yaml"
RING = ROOT / "config" / "rigid_ring_tire_a.yaml"


def cleat_road(length: float, spacing: float = 2.0, h: float = 0.010, base: float = 0.050) -> RoadProfile:
    """A 10 mm, 50 mm base, 45 degree trapezoid every ``spacing`` m from 1 m to ``length``."""
    xs, zs = [-1.0], [0.0]
    for c in np.arange(1.0, length, spacing):
        a = base / 2
        xs += [c - a, c - a + h, c + a - h, c + a]
        zs += [0.0, h, h, 0.0]
    xs.append(length + 2.0)
    zs.append(0.0)
    return RoadProfile(np.array(xs), np.array(zs))


DEPLOYMENTS = {"two": "two processes", "composed": "composed"}


def soak(out: Path, a: argparse.Namespace, composed: bool) -> dict[str, Any]:
    """One free-running soak and one lockstep run in one deployment; the figures as a dict."""
    speed_kmh = 3.6 * a.rate * 1e-3  # 1 mm per step at the pace: simulated time = wall time
    road = cleat_road(speed_kmh / 3.6 * a.seconds + 1.0)
    tag = "composed" if composed else "two"
    r = run_closed_loop(
        out,
        TIRE,
        RING,
        speed_kmh,
        mode="free_running",
        road=road,
        rate_hz=a.rate,
        duration=a.seconds,
        x_start=-0.5,
        quiet=True,
        rss_every=1.0,
        bag_name=f"soak_{tag}.mcap",
        node_args=(["-p", f"qos.wheel_center_depth:={a.node_depth}"] if a.node_depth else None),
        composed=composed,
    )
    lat = r.latency[np.isfinite(r.latency)] * 1e6
    lag = r.start_lag[np.isfinite(r.start_lag)] * 1e6
    rss = [v for v in r.node_rss_kb if v > 0]
    warm = rss[min(5, len(rss) - 1)] if rss else -1
    ls = run_closed_loop(
        out,
        TIRE,
        RING,
        a.lockstep_speed,
        mode="lockstep",
        quiet=True,
        bag_name=f"lockstep_{tag}.mcap",
        final_diagnostics=False,
        composed=composed,
    )
    d = r.stats.node_diagnostics
    return {
        "composed": composed,
        "steps": len(r.t),
        "pace_reached_hz": r.rate_hz,
        "late": r.late_count,
        "lost": r.lost_count,
        "behind": r.stats.behind,
        "overruns": r.stats.overruns,
        "node_dropped": d.get("dropped_poses", "?"),
        "node_rejected": d.get("rejected_poses", "?"),
        "latency_us": {p: float(np.percentile(lat, p)) if lat.size else math.nan for p in (50, 90, 99, 99.9)},
        "latency_max_us": float(lat.max()) if lat.size else math.nan,
        "start_lag_us": {p: float(np.percentile(lag, p)) if lag.size else math.nan for p in (50, 99, 99.9)},
        "start_lag_max_us": float(lag.max()) if lag.size else math.nan,
        "rss_kb": rss,
        "rss_warm_kb": warm,
        "lockstep": {
            "speed_kmh": a.lockstep_speed,
            "steps": len(ls.t),
            "rate_hz": ls.rate_hz,
            "round_trip_p50_us": float(np.median(ls.latency) * 1e6),
            "round_trip_p99_us": float(np.percentile(ls.latency, 99) * 1e6),
        },
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--lockstep-speed", type=float, default=20.0)
    ap.add_argument("--out", type=Path, default=None, help="keep the bags here (default: a temp dir)")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument(
        "--node-depth",
        type=int,
        default=None,
        help="the node's qos.wheel_center_depth (default: the closed loop's for free running, 100)",
    )
    ap.add_argument(
        "--deployment",
        choices=("two", "composed", "both"),
        default="both",
        help="node and peer in two processes, the node composed into the peer's process, "
        "or both side by side (default)",
    )
    a = ap.parse_args(argv)
    tmp = tempfile.TemporaryDirectory(prefix="bench_soak_")
    out = a.out or Path(tmp.name)
    which = ["two", "composed"] if a.deployment == "both" else [a.deployment]
    res: dict[str, dict[str, Any]] = {}
    for key in which:
        print(
            f"soak ({DEPLOYMENTS[key]}): free running at {a.rate:g} Hz for {a.seconds:g} s "
            f"({3.6 * a.rate * 1e-3:g} km/h, 1 mm steps, a cleat every 2 m), then lockstep at "
            f"{a.lockstep_speed:g} km/h; load average {os.getloadavg()[0]:.2f} ...",
            flush=True,
        )
        res[key] = soak(out, a, key == "composed")

    def pct(d: Mapping[Any, float], keys: tuple[float, ...]) -> str:
        return " / ".join(f"{d[k]:.0f}" for k in keys)

    def growth(r: Mapping[str, Any]) -> str:
        rss = r["rss_kb"]
        if not rss:
            return "n/a"
        return f"{(rss[-1] - r['rss_warm_kb']) / 1024:+.2f}" + (" (whole process)" if r["composed"] else "")

    rows: list[tuple[str, Callable[[Mapping[str, Any]], str]]] = [
        ("free running: steps", lambda r: f"{r['steps']}"),
        ("  pace reached [steps/s]", lambda r: f"{r['pace_reached_hz']:.1f}"),
        ("  late answers (held)", lambda r: f"{r['late']} ({100 * r['late'] / r['steps']:.2f} %)"),
        ("  lost answers", lambda r: f"{r['lost']}"),
        ("  node dropped / rejected poses", lambda r: f"{r['node_dropped']} / {r['node_rejected']}"),
        ("  latency p50/p90/p99/p99.9 [us]", lambda r: pct(r["latency_us"], (50, 90, 99, 99.9))),
        ("  latency max [us]", lambda r: f"{r['latency_max_us']:.0f}"),
        ("  steps begun > 1 period late", lambda r: f"{r['behind']} ({100 * r['behind'] / r['steps']:.2f} %)"),
        ("  steps begun > 5 periods late", lambda r: f"{r['overruns']}"),
        ("  start lag p50/p99/p99.9 [us]", lambda r: pct(r["start_lag_us"], (50, 99, 99.9))),
        ("  start lag max [us]", lambda r: f"{r['start_lag_max_us']:.0f}"),
        ("  node RSS after 5 s [MB]", lambda r: f"{r['rss_warm_kb'] / 1024:.1f}"),
        ("  node RSS growth after [MB]", growth),
        ("lockstep: rate reached [steps/s]", lambda r: f"{r['lockstep']['rate_hz']:.0f}"),
        (
            "  round trip p50 / p99 [us]",
            lambda r: f"{r['lockstep']['round_trip_p50_us']:.0f} / {r['lockstep']['round_trip_p99_us']:.0f}",
        ),
    ]
    w = max(len(k) for k, _ in rows)
    widths = {key: max(len(DEPLOYMENTS[key]), *(len(f(res[key])) for _, f in rows)) for key in which}
    print()
    print(f"{'':<{w}}  " + "  ".join(f"{DEPLOYMENTS[k]:>{widths[k]}}" for k in which))
    for label, f in rows:
        print(f"{label:<{w}}  " + "  ".join(f"{f(res[k]):>{widths[k]}}" for k in which))
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    if a.json:
        a.json.write_text(json.dumps({"rate_hz": a.rate, "seconds": a.seconds, **res}, indent=2))
    tmp.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
