"""The floor under the two-process loop: a do-nothing echo over loopback DDS at 1 kHz.

A child process echoes every ``ping`` (PoseStamped, pre-encoded CDR, reliable depth 10)
straight back as ``--replies`` messages on ``pong`` (1, or 3 like the node's three outputs),
without any model; this process paces pings at ``--rate`` Hz exactly as the rigid-ring peer
does (sleep, then busy-wait to the target) and takes the pongs from its reader at the next
tick. Two echo flavours, one run each:

* ``executor``: the echo's subscription callback under rclpy's EventsExecutor (as the node);
* ``poll``: the echo busy-polls its reader with direct takes (a full core; no executor
  hand-over), the cheapest a Python process can answer.

Reported: round trip ping published -> last pong received (the reader's reception stamp),
percentiles, and the share that would be *late* for the peer (not back within one period
minus its own ~0.12 ms step before the publish). If even the echo misses, the node cannot
meet that deadline across processes on this machine; composing the node into the
simulator's process (``bench_soak.py --composed``) takes the round trip out.

    .venv/bin/python benchmarks/bench_dds_floor.py [--seconds 20] [--rate 1000] [--replies 3]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

STEP_BEFORE_PUBLISH_NS = 120_000  # the peer's poll + ring step before its publish (measured)


def echo(mode: str, replies: int) -> int:
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from rclpy.qos import QoSProfile

    from tire_enveloping.ros.node import make_executor

    rclpy.init()
    node = rclpy.create_node("echo")
    pubs = [node.create_publisher(PoseStamped, f"pong{i}", QoSProfile(depth=10)) for i in range(replies)]

    def on_ping(raw: bytes) -> None:
        for p in pubs:
            p.publish(raw)

    sub = node.create_subscription(PoseStamped, "ping", on_ping, QoSProfile(depth=10), raw=True)
    try:
        if mode == "poll":
            take, typ = sub.handle.take_message, sub.msg_type
            while rclpy.ok():
                with sub.handle:
                    r = take(typ, True)
                if r is not None:
                    on_ping(r[0])
        else:
            ex = make_executor("events")
            ex.add_node(node)
            while rclpy.ok():
                ex.spin_once(timeout_sec=1.0)
    except KeyboardInterrupt:
        pass
    finally:
        rclpy.try_shutdown()
    return 0


def run(mode: str, seconds: float, rate: float, replies: int) -> dict[str, float]:
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from rclpy.qos import QoSProfile

    from tire_enveloping.io.codec import encode_pose_stamped
    from tire_enveloping.ros.domain import random_domain_id

    domain = random_domain_id()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    child = subprocess.Popen([sys.executable, __file__, "--echo", mode, "--replies", str(replies)], env=env)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("pinger", context=ctx)
    pub = node.create_publisher(PoseStamped, "ping", QoSProfile(depth=10))
    subs = [
        node.create_subscription(PoseStamped, f"pong{i}", lambda m: None, QoSProfile(depth=1000), raw=True)
        for i in range(replies)
    ]
    try:
        deadline = time.monotonic() + 20.0
        while pub.get_subscription_count() == 0 or any(s.get_publisher_count() == 0 for s in subs):
            if time.monotonic() > deadline:
                raise RuntimeError("the echo process did not come up")
            time.sleep(0.05)
        time.sleep(0.5)
        period = int(round(1e9 / rate))
        n = int(seconds * rate)
        sent = np.zeros(n, dtype=np.int64)
        done = np.zeros((n, replies), dtype=np.int64)
        off = time.perf_counter_ns() - time.time_ns()
        clock = time.perf_counter_ns
        start = clock() + 10_000_000

        def poll() -> None:
            for j, s in enumerate(subs):
                with s.handle:
                    while (r := s.handle.take_message(s.msg_type, True)) is not None:
                        k = int.from_bytes(r[0][4:8], "little")  # stamp.sec = the ping index
                        if 0 <= k < n:
                            done[k, j] = r[1]["received_timestamp"] + off

        for k in range(n):
            target = start + k * period
            left = target - clock()
            if left > 250_000:
                time.sleep((left - 250_000) * 1e-9)
            while clock() < target:
                pass
            poll()
            sent[k] = clock()
            pub.publish(encode_pose_stamped(k, 0, "road", 0.0, 0.0, 0.0))
        t_end = time.monotonic() + 1.0
        while time.monotonic() < t_end:
            poll()
            time.sleep(0.001)
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        child.send_signal(2)
        child.wait(10)
    got = (done > 0).all(axis=1)
    rtt = (done.max(axis=1) - sent)[got] * 1e-3
    budget = (period - STEP_BEFORE_PUBLISH_NS) * 1e-3
    return {
        "pings": n,
        "lost": int((~got).sum()),
        **{f"p{p:g}": float(np.percentile(rtt, p)) for p in (50, 90, 99, 99.9)},
        "max": float(rtt.max()),
        "late_pct": 100.0 * float(np.sum(rtt > budget) + (~got).sum()) / n,
        "budget_us": budget,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--replies", type=int, default=3)
    ap.add_argument("--echo", choices=("executor", "poll"), help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.echo:
        return echo(a.echo, a.replies)
    print(
        f"echo over loopback DDS at {a.rate:g} Hz for {a.seconds:g} s, {a.replies} replies per ping; "
        f"load average {os.getloadavg()[0]:.2f}",
        flush=True,
    )
    rows = {m: run(m, a.seconds, a.rate, a.replies) for m in ("executor", "poll")}
    print(
        f"{'echo':<10} {'pings':>6} {'lost':>5} {'p50':>6} {'p90':>6} {'p99':>6} {'p99.9':>6} {'max':>7}  late (> {rows['poll']['budget_us']:.0f} us)"
    )
    for m, r in rows.items():
        print(
            f"{m:<10} {r['pings']:>6} {r['lost']:>5} {r['p50']:>6.0f} {r['p90']:>6.0f} {r['p99']:>6.0f} "
            f"{r['p99.9']:>6.0f} {r['max']:>7.0f}  {r['late_pct']:.2f} %"
        )
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
