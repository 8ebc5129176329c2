"""Node latency over loopback DDS: 1 kHz of wheel_center poses, pose -> vertical_force.

The node runs as a subprocess (``tire_enveloping_node --ros-args --params-file ...``, Tire A,
softening on, a 10 mm cleat); this process feeds it poses open-loop at ``--rate`` Hz for
``--seconds`` s (the wheel rolling back and forth over the cleat at ``--speed`` m/s) and
timestamps every output on arrival. Reported per node executor: poses sent, poses with a
missing output (dropped), latency pose publish -> vertical_force received (median, p90,
p99, max) and -> the last of the three outputs (median), and the node process's CPU per
pose sent (utime + stime from /proc/<pid>/stat over the feed and settle, divided by the
poses sent; includes the node's idle /diagnostics ticks). The latency includes this
feeder's own rclpy receive path, so it is an upper bound of the node's. The machine's
load average is printed with the results (other processes distort both figures).

    .venv/bin/python benchmarks/bench_node_latency.py [--seconds S] [--rate HZ]
        [--executor events|single_threaded|both]
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tire_enveloping.model import fixed_axle_height, load_params, trapezoidal_cleat  # noqa: E402
from tire_enveloping.testing.crossing import CrossingClient, StreamResult  # noqa: E402
from tire_enveloping.ros.diagnostics import values_of  # noqa: E402


def poses(seconds: float, rate: float, speed: float, half_span: float = 0.4):
    """x back and forth over [-half_span, half_span] at ``speed``; t at ``rate`` Hz."""
    n = int(round(seconds * rate))
    t = np.arange(n) / rate
    period = 4.0 * half_span / speed
    phase = (t / period) % 1.0
    x = np.where(phase < 0.5, -half_span + 4.0 * half_span * phase, 3.0 * half_span - 4.0 * half_span * phase)
    return x, t


def cpu_seconds(pid: int) -> float:
    """utime + stime of process ``pid`` [s] (Linux /proc/<pid>/stat)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def thread_cpu_seconds(pid: int) -> dict[str, float]:
    """utime + stime [s] of each thread of process ``pid``, by thread id."""
    out = {}
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            with open(f"/proc/{pid}/task/{tid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:  # the thread ended
            continue
        out[tid] = (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    return out


def run(executor: str, seconds: float, rate: float, speed: float, params_file: Path) -> tuple[StreamResult, dict]:
    params = load_params(params_file)
    z = fixed_axle_height(3500.0, params)
    x, t = poses(seconds, rate, speed)
    with CrossingClient(params_file, mode="subprocess", executor=executor, timeout=10.0) as c:
        c.publish_profile(trapezoidal_cleat())
        c.sync(float(x[0]), z, 0.0)
        before = values_of(c.wait_diagnostics(lambda s: True, timeout=5.0, since_now=True))
        pid = c.proc.pid
        cpu0, main0 = cpu_seconds(pid), thread_cpu_seconds(pid).get(str(pid), 0.0)
        res = c.stream(x, z, t, rate_hz=rate, settle=3.0)
        cpu, main = cpu_seconds(pid) - cpu0, thread_cpu_seconds(pid).get(str(pid), 0.0) - main0

        def delta(s, k):
            return int(values_of(s)[k]) - int(before[k])

        # Once idle, the node's drop count is exact: wait for processed + dropped == sent.
        after = c.wait_diagnostics(
            lambda s: delta(s, "processed") + delta(s, "dropped_poses") >= x.size,
            timeout=5.0,
            since_now=True,
            what="the node to account for every pose",
        )
    counts = {k: delta(after, k) for k in ("processed", "dropped_poses", "rejected_poses")}
    counts["cpu_us_per_pose"] = cpu / x.size * 1e6
    counts["main_us_per_pose"] = main / x.size * 1e6
    return res, counts


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="feed duration [s] (10)")
    ap.add_argument("--rate", type=float, default=1000.0, help="pose rate [Hz] (1000)")
    ap.add_argument("--speed", type=float, default=0.2, help="wheel speed [m/s] (0.2)")
    ap.add_argument(
        "--executor",
        choices=("events", "single_threaded", "both"),
        default="both",
        help="node.executor of the node under test (both: one run each)",
    )
    ap.add_argument("--params", type=Path, default=ROOT / "config" / "tire_a.yaml")
    a = ap.parse_args(argv)
    kinds = ("events", "single_threaded") if a.executor == "both" else (a.executor,)
    rows = []
    for kind in kinds:
        res, counts = run(kind, a.seconds, a.rate, a.speed, a.params)
        lf = res.latency_force[~np.isnan(res.latency_force)] * 1e3
        last = np.fmax.reduce([v for v in res.latency.values()])
        last = last[~np.isnan(last)] * 1e3
        pct = (lambda q: float(np.percentile(lf, q))) if lf.size else (lambda q: float("nan"))
        lost_in = res.n - counts["processed"]
        rows.append(
            (
                kind,
                res.n,
                res.n / res.duration if res.duration else float("nan"),
                counts["processed"],
                lost_in,
                counts["dropped_poses"],
                res.dropped - lost_in,
                pct(50),
                pct(90),
                pct(99),
                float(lf.max()) if lf.size else float("nan"),
                float(np.median(last)) if last.size else float("nan"),
                counts["cpu_us_per_pose"],
                counts["main_us_per_pose"],
            )
        )
    load = " ".join(f"{v:.2f}" for v in os.getloadavg())
    print(
        f"node latency: {a.seconds:g} s of poses at {a.rate:g} Hz over loopback DDS (node in a subprocess); "
        f"latency pose -> vertical_force [ms]; load average {load} ({os.cpu_count()} CPUs)"
    )
    head = (
        "executor",
        "sent",
        "rate Hz",
        "processed",
        "lost in",
        "node drop",
        "lost out",
        "median",
        "p90",
        "p99",
        "max",
        "all 3 med",
        "node us/pose",
        "main us/pose",
    )
    print("  ".join(f"{h:>15}" if i == 0 else f"{h:>9}" for i, h in enumerate(head)))
    for r in rows:
        print(
            f"{r[0]:>15}  {r[1]:>9d}  {r[2]:>9.1f}  {r[3]:>9d}  {r[4]:>9d}  {r[5]:>9d}  {r[6]:>9d}  "
            + "  ".join(f"{v:>9.3f}" for v in r[7:12])
            + f"  {r[12]:>12.1f}  {r[13]:>12.1f}"
        )
    print(
        "lost in: poses the node never processed (its wheel_center queue, depth 10, overflowed); node drop: "
        "the node's own dropped_poses count (/diagnostics); lost out: processed poses with an output "
        "missing at the feeder; node us/pose: the node process's CPU (utime+stime) per pose sent; main us/pose: that of its "
        "main (executor) thread alone, the rest is Fast DDS's threads"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
