"""CPU per publish: ``publish(msg)`` vs ``publish(bytes)``, and per pose received: msg vs raw.

Publisher side: the node's three outputs (WrenchStamped, EnvelopingState,
EffectiveRoadPlane; reliable, depth 10) are published in the node's order once per
iteration at ``--rate`` Hz (the node's 1 kHz loop), in blocks of ``--n`` iterations that
alternate between the modes over ``--rounds`` rounds:

* ``msg``: ``publisher.publish(msg)`` of a prefilled message (stamp and fields changed per
  iteration outside the timed call, as the node refills them);
* ``bytes``: ``publisher.publish(b)`` of bytes serialised before the block;
* ``enc+bytes``: ``publisher.publish(cdr.encode_...(...))``, the hand-written encoder
  (tire_enveloping.io.codec) inside the timed call: what the node would do.

"call" columns: the calling thread's CPU (CLOCK_THREAD_CPUTIME_ID) around each publish, per
call (timer overhead subtracted). "pose" rows: the whole process's CPU (incl. Fast DDS
threads, e.g. the reliable writer's ACK handling) per iteration of 3 publishes, minus the
same pacing loop without publishing. Paced and back to back (no sleep): on this VM the
first code run after each sleep is slow (cold caches, ~10-40 us whatever runs), so paced
per-call figures put that on the first publish of each iteration, while back-to-back ones
show the warm cost. Both without any subscriber and with a subscriber in ANOTHER process
(this script as a child, ordinary deserialising subscriptions, counting what arrives), i.e.
over the real inter-process path (Fast DDS shared memory / UDP). Back to back, that
subscriber (KEEP_LAST 10) cannot keep up and misses messages; paced, it gets them all.

Subscriber side: a child process publishes PoseStamped at ``--rate`` Hz (reliable,
depth 10) to this process, which spins an executor (``--executor``, default the node's
EventsExecutor) with an ordinary subscription (callback reads the header and the pose)
or a ``raw=True`` one (callback decodes the bytes with ``cdr.decode_pose_stamped``).
Reported: process CPU per received pose (minus idle spinning) and thread CPU inside the
callback.

    .venv/bin/python benchmarks/bench_publish.py [--n 2000] [--rounds 3] [--rate 1000]
        [--executor events|single_threaded] [--quick]
"""

from __future__ import annotations

import argparse
import json
import os
import random
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import rclpy  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402

from geometry_msgs.msg import PoseStamped, WrenchStamped  # noqa: E402
from tire_enveloping_msgs.msg import EffectiveRoadPlane, EnvelopingState  # noqa: E402

from tire_enveloping.io import codec as cdr  # noqa: E402
from tire_enveloping.io.names import PLANE_SCALAR_FIELDS, STATE_FIELDS  # noqa: E402
from tire_enveloping.ros.node import OUTPUT_QOS, make_executor, wheel_center_qos  # noqa: E402
from tire_enveloping.ros.domain import random_domain_id  # noqa: E402

TOPICS = ("vertical_force", "enveloping_state", "effective_road_plane")
TYPES = (WrenchStamped, EnvelopingState, EffectiveRoadPlane)
PLANE_FIELDS = PLANE_SCALAR_FIELDS
POSE_TOPICS = {"msg": "bench_pose_msg", "raw": "bench_pose_raw"}
FRAME = "road"
MODES = ("msg", "bytes", "enc+bytes")
thread_ns = time.thread_time_ns
process_ns = time.process_time_ns


# --- children ----------------------------------------------------------------------------------
def child_sub(domain: int) -> int:
    """Ordinary subscriptions to the three outputs; prints the counts as JSON for every line on
    stdin (read between spins) and once more when stdin closes, then exits."""
    ctx = rclpy.Context()
    rclpy.init(args=["bench_sub"], context=ctx, domain_id=domain)
    node = Node("bench_publish_sub", context=ctx)
    counts = dict.fromkeys(TOPICS, 0)
    for topic, typ in zip(TOPICS, TYPES):

        def cb(msg, topic=topic):
            counts[topic] += 1

        node.create_subscription(typ, topic, cb, OUTPUT_QOS)
    ex = make_executor("events", context=ctx)
    ex.add_node(node)
    requests = []
    done = threading.Event()

    def read() -> None:
        for line in sys.stdin:
            requests.append(line)
        done.set()

    threading.Thread(target=read, daemon=True).start()
    print("ready", flush=True)
    while not done.is_set():
        ex.spin_once(timeout_sec=0.05)
        while requests:
            requests.pop()
            print(json.dumps(counts), flush=True)
    print(json.dumps(counts), flush=True)
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)
    return 0


def child_pub(domain: int) -> int:
    """Reads ``topic n rate`` lines; publishes n PoseStamped (bytes) on topic at rate, prints done."""
    ctx = rclpy.Context()
    rclpy.init(args=["bench_pub"], context=ctx, domain_id=domain)
    node = Node("bench_publish_pose", context=ctx)
    pubs = {t: node.create_publisher(PoseStamped, t, wheel_center_qos()) for t in POSE_TOPICS.values()}
    print("ready", flush=True)
    for line in sys.stdin:
        topic, n, rate = line.split()
        n, period = int(n), 1.0 / float(rate)
        pub = pubs[topic]
        deadline = time.monotonic() + 10.0
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            time.sleep(0.01)
        msg = PoseStamped()
        msg.header.frame_id = FRAME
        data = []
        for i in range(n):
            msg.header.stamp.sec, msg.header.stamp.nanosec = 100 + i // 1000, (i % 1000) * 1_000_000
            msg.pose.position.x = -0.4 + 1e-4 * i
            msg.pose.position.z = 0.3
            msg.pose.orientation.w = 1.0
            data.append(serialize_message(msg))
        nxt = time.perf_counter()
        for b in data:
            pub.publish(b)
            nxt += period
            d = nxt - time.perf_counter()
            if d > 0:
                time.sleep(d)
        print("done", flush=True)
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)
    return 0


def spawn(kind: str, domain: int) -> subprocess.Popen:
    env = dict(os.environ, PYTHONUNBUFFERED="1", ROS_DOMAIN_ID=str(domain))
    p = subprocess.Popen(
        [sys.executable, __file__, "--child", kind, "--domain", str(domain)],
        env=env,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    line = p.stdout.readline().strip()
    if line != "ready":
        p.kill()
        raise RuntimeError(f"child {kind} did not start (got {line!r}, rc={p.poll()})")
    return p


# --- publisher side ----------------------------------------------------------------------------
def timer_overhead() -> float:
    """ns between two back-to-back thread_ns() reads (what every timed call includes)."""
    best = float("inf")
    for _ in range(5):
        acc = 0
        for _ in range(20000):
            a = thread_ns()
            acc += thread_ns() - a
        best = min(best, acc / 20000)
    return best


class PublishBench:
    def __init__(self, node: Node, n: int, rate: float) -> None:
        self.n, self.period = n, 1.0 / rate
        self.pubs = [node.create_publisher(t, topic, OUTPUT_QOS) for t, topic in zip(TYPES, TOPICS)]
        rng = random.Random(1)
        self.vals = [[rng.uniform(-1e4, 1e4) for _ in range(16)] for _ in range(n)]
        self.stamps = [(100 + i // 1000, (i % 1000) * 1_000_000) for i in range(n)]
        self.msgs = [t() for t in TYPES]
        for m in self.msgs:
            m.header.frame_id = FRAME
        self.overhead = timer_overhead()

    def _fill(self, i: int) -> None:
        w, s, p = self.msgs
        sec, nsec = self.stamps[i]
        v = self.vals[i]
        for m in self.msgs:
            m.header.stamp.sec = sec
            m.header.stamp.nanosec = nsec
        w.wrench.force.z = v[0]
        for f, x in zip(STATE_FIELDS, v):
            setattr(s, f, x)
        for f, x in zip(PLANE_FIELDS, v):
            setattr(p, f, x)
        p.row_heights = [v[1]]

    def _encoded(self, i: int) -> tuple[bytes, bytes, bytes]:
        sec, nsec = self.stamps[i]
        v = self.vals[i]
        return (
            cdr.encode_vertical_force(sec, nsec, FRAME, v[0]),
            cdr.encode_enveloping_state(sec, nsec, FRAME, *v[:5]),
            cdr.encode_effective_road_plane(sec, nsec, FRAME, *v[:16], (v[1],)),
        )

    def block(self, mode: str, paced: bool = True) -> tuple[list[int], int, int]:
        """n iterations of 3 publishes, paced or back to back: (thread ns per type, process ns, n)."""
        n, period, pubs = self.n, self.period, self.pubs
        pf, ps, pp = (p.publish for p in pubs)
        acc = [0, 0, 0]
        if mode == "bytes":
            data = [self._encoded(i) for i in range(n)]
        stamps, vals, fr = self.stamps, self.vals, FRAME
        enc_f, enc_s, enc_p = cdr.encode_vertical_force, cdr.encode_enveloping_state, cdr.encode_effective_road_plane
        mf, ms, mp = self.msgs
        nxt = time.perf_counter()
        c0 = process_ns()
        for i in range(n):
            if mode == "msg":
                self._fill(i)
                t0 = thread_ns()
                pf(mf)
                t1 = thread_ns()
                ps(ms)
                t2 = thread_ns()
                pp(mp)
                t3 = thread_ns()
            elif mode == "bytes":
                bf, bs, bp = data[i]
                t0 = thread_ns()
                pf(bf)
                t1 = thread_ns()
                ps(bs)
                t2 = thread_ns()
                pp(bp)
                t3 = thread_ns()
            elif mode == "enc+bytes":
                sec, nsec = stamps[i]
                v = vals[i]
                t0 = thread_ns()
                pf(enc_f(sec, nsec, fr, v[0]))
                t1 = thread_ns()
                ps(enc_s(sec, nsec, fr, v[0], v[1], v[2], v[3], v[4]))
                t2 = thread_ns()
                pp(
                    enc_p(
                        sec,
                        nsec,
                        fr,
                        v[0],
                        v[1],
                        v[2],
                        v[3],
                        v[4],
                        v[5],
                        v[6],
                        v[7],
                        v[8],
                        v[9],
                        v[10],
                        v[11],
                        v[12],
                        v[13],
                        v[14],
                        v[15],
                        (v[1],),
                    )
                )
                t3 = thread_ns()
            else:  # "idle": the pacing loop alone (baseline for the process CPU)
                if mode != "idle":
                    raise ValueError(mode)
                t0 = t1 = t2 = t3 = thread_ns()
            acc[0] += t1 - t0
            acc[1] += t2 - t1
            acc[2] += t3 - t2
            if paced:
                nxt += period
                d = nxt - time.perf_counter()
                if d > 0:
                    time.sleep(d)
        return acc, process_ns() - c0, n

    def run(self, rounds: int, paced: bool) -> dict:
        modes = (*MODES, "idle") if paced else MODES
        tot = {m: [[0, 0, 0], 0, 0] for m in modes}
        self.block("msg", paced)  # warm-up (first-time allocations, writer history fill)
        for r in range(rounds):
            order = list(modes)
            if r % 2:
                order.reverse()
            for m in order:
                acc, cpu, n = self.block(m, paced)
                t = tot[m]
                t[0] = [a + b for a, b in zip(t[0], acc)]
                t[1] += cpu
                t[2] += n
        idle_cpu = tot["idle"][1] / tot["idle"][2] if paced else 0.0
        res = {}
        for m in MODES:
            acc, cpu, n = tot[m]
            res[m] = {
                "call_us": [max(a / n - self.overhead, 0.0) / 1e3 for a in acc],
                "pose_us": (cpu / n - idle_cpu) / 1e3,
            }
        res["idle_pose_us"] = idle_cpu / 1e3
        return res


# --- subscriber side ---------------------------------------------------------------------------
def bench_subscribe(ctx, node: Node, domain: int, n: int, rate: float, rounds: int, executor: str) -> dict:
    got = {"msg": 0, "raw": 0}
    cb_ns = {"msg": 0, "raw": 0}
    sink = []
    decode = cdr.decode_pose_stamped

    def on_msg(msg: PoseStamped) -> None:
        t0 = thread_ns()
        h = msg.header
        st = h.stamp
        pos = msg.pose.position
        q = msg.pose.orientation
        sink.append((st.sec, st.nanosec, h.frame_id, pos.x, pos.y, pos.z, q.x, q.y, q.z, q.w))
        sink.clear()
        got["msg"] += 1
        cb_ns["msg"] += thread_ns() - t0

    def on_raw(data: bytes) -> None:
        t0 = thread_ns()
        sink.append(decode(data))
        sink.clear()
        got["raw"] += 1
        cb_ns["raw"] += thread_ns() - t0

    node.create_subscription(PoseStamped, POSE_TOPICS["msg"], on_msg, wheel_center_qos())
    node.create_subscription(PoseStamped, POSE_TOPICS["raw"], on_raw, wheel_center_qos(), raw=True)
    ex = make_executor(executor, context=ctx)
    ex.add_node(node)
    child = spawn("pub", domain)
    out = {}
    try:
        # idle baseline: spinning with nothing arriving
        t_end = time.monotonic() + 1.0
        c0 = process_ns()
        w0 = time.monotonic()
        while time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.05)
        idle_rate = (process_ns() - c0) / (time.monotonic() - w0)
        tot = {k: [0, 0.0, 0] for k in got}  # cpu ns, wall s, received
        for r in range(rounds + 1):  # round 0 = warm-up (discovery, first messages)
            for kind in ("msg", "raw") if r % 2 == 0 else ("raw", "msg"):
                before = got[kind]
                cb_before = cb_ns[kind]
                child.stdin.write(f"{POSE_TOPICS[kind]} {n} {rate}\n")
                child.stdin.flush()
                c0, w0 = process_ns(), time.monotonic()
                deadline = w0 + n / rate + 15.0
                while got[kind] - before < n and time.monotonic() < deadline:
                    ex.spin_once(timeout_sec=0.05)
                cpu, wall = process_ns() - c0, time.monotonic() - w0
                line = child.stdout.readline().strip()
                if line != "done":
                    raise RuntimeError(f"pose publisher: {line!r}")
                if r > 0:
                    t = tot[kind]
                    t[0] += cpu
                    t[1] += wall
                    t[2] += got[kind] - before
                    out.setdefault(f"cb_{kind}", 0)
                    out[f"cb_{kind}"] += cb_ns[kind] - cb_before
        for kind, (cpu, wall, k) in tot.items():
            out[kind] = {
                "received": k,
                "sent": n * rounds,
                "pose_us": (cpu - idle_rate * wall) / max(k, 1) / 1e3,
                "cb_us": out.pop(f"cb_{kind}") / max(k, 1) / 1e3,
            }
        out["idle_cpu_percent"] = idle_rate / 1e7
    finally:
        child.stdin.close()
        child.wait(timeout=10)
    return out


# --- main --------------------------------------------------------------------------------------
def ratio(a: float, b: float) -> str:
    return f"{a / b:5.2f}" if b > 0 else "  n/a"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2000, help="iterations per block (default 2000)")
    ap.add_argument("--rounds", type=int, default=3, help="alternating rounds (default 3)")
    ap.add_argument("--rate", type=float, default=1000.0, help="iterations per second (default 1000)")
    ap.add_argument("--executor", default="events", choices=("events", "single_threaded"))
    ap.add_argument("--quick", action="store_true", help="--n 500 --rounds 2")
    ap.add_argument("--child", choices=("sub", "pub"), help=argparse.SUPPRESS)
    ap.add_argument("--domain", type=int, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        return child_sub(a.domain) if a.child == "sub" else child_pub(a.domain)
    if a.quick:
        a.n, a.rounds = 500, 2
    domain = random_domain_id()
    ctx = rclpy.Context()
    rclpy.init(args=["bench_publish"], context=ctx, domain_id=domain)
    node = Node("bench_publish", context=ctx)
    try:
        pb = PublishBench(node, a.n, a.rate)
        print(
            f"# rclpy publish(msg) vs publish(bytes); {a.n} iterations x {a.rounds} rounds per mode at "
            f"{a.rate:g} Hz, 3 publishes per iteration, frame_id {FRAME!r}, domain {domain}, "
            f"{os.cpu_count()} CPUs",
            flush=True,
        )
        results = {}
        for paced in (True, False):
            results[("no subscriber", paced)] = pb.run(a.rounds, paced)
        sub = spawn("sub", domain)
        try:
            deadline = time.monotonic() + 10.0
            while min(p.get_subscription_count() for p in pb.pubs) < 1:
                if time.monotonic() > deadline:
                    raise RuntimeError("the subscriber process was not discovered within 10 s")
                time.sleep(0.01)
            time.sleep(0.5)
            counts = {}
            for paced in (True, False):
                results[("subscriber in another process", paced)] = pb.run(a.rounds, paced)
                time.sleep(0.5)
                sub.stdin.write("count\n")
                sub.stdin.flush()
                counts[paced] = json.loads(sub.stdout.readline())
        finally:
            sub.stdin.close()
            sub.stdout.read()
            sub.wait(timeout=10)
        sent = a.n * (a.rounds * len(MODES) + 1)
        pacing = {True: f"paced {a.rate:g} Hz", False: "back to back"}
        print()
        print(
            "thread CPU per publish() call [us]                      publish(msg)  publish(bytes)  ratio"
            "  encode+publish(bytes)  ratio"
        )
        for (cond, paced), res in results.items():
            for k, name in enumerate(("WrenchStamped", "EnvelopingState", "EffectiveRoadPlane", "sum of 3")):
                if k < 3:
                    m, b, e = (res[x]["call_us"][k] for x in MODES)
                else:
                    m, b, e = (sum(res[x]["call_us"]) for x in MODES)
                print(
                    f"  {cond:<29s} {pacing[paced]:<12s} {name:<18s} {m:8.1f}  {b:14.1f}  {ratio(b, m)}"
                    f"  {e:21.1f}  {ratio(e, m)}"
                )
        print(
            "  (paced: the first publish after each sleep also pays this VM's cold-cache-after-wake-up cost,"
            " ~10-40 us, whatever its type)"
        )
        print()
        print("process CPU per pose = 3 publishes, all threads [us]  msg (incl. fill)   bytes  ratio  enc+bytes  ratio")
        for (cond, paced), res in results.items():
            m, b, e = (res[x]["pose_us"] for x in MODES)
            print(f"  {cond:<29s} {pacing[paced]:<22s} {m:15.1f} {b:8.1f}  {ratio(b, m)}  {e:9.1f}  {ratio(e, m)}")
        idle = [res["idle_pose_us"] for (c, paced), res in results.items() if paced]
        print(
            f"  (paced rows: minus the pacing loop alone, {min(idle):.0f}-{max(idle):.0f} us of CPU per sleep/wake-up)"
        )
        back = {k: v - counts[True][k] for k, v in counts[False].items()}
        print(
            f"  subscriber process received per topic, of {sent} sent: paced {counts[True]}; "
            f"back to back {back} (KEEP_LAST 10: it cannot keep up with back-to-back)"
        )
        print()
        sres = bench_subscribe(ctx, node, domain, a.n, a.rate, a.rounds, a.executor)
        print(
            f"subscriber side: PoseStamped at {a.rate:g} Hz from another process, {a.executor} executor "
            f"(idle spinning {sres['idle_cpu_percent']:.1f}% CPU subtracted)"
        )
        print("                                    msg callback   raw=True + cdr.decode  ratio")
        m, r = sres["msg"], sres["raw"]
        for label, key in (("process CPU per pose [us]  ", "pose_us"), ("thread CPU in callback [us]", "cb_us")):
            print(f"  {label}   {m[key]:14.1f}  {r[key]:21.1f}  {ratio(r[key], m[key])}")
        print(
            f"  received / sent               {m['received']:>7d}/{m['sent']:<6d}  {r['received']:>14d}/{r['sent']:<6d}"
        )
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    return 0


if __name__ == "__main__":
    sys.exit(main())
