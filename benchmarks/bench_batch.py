"""The batch on Dask, side by side in one run: `--workers 1` against `--workers 2` on the same
catalogue, and the scheduler's own cost per task.

* a fleet of N full-size tyres (`synth --fleet`: 3 loads x 2 speeds, 1,601 samples a run),
  written once;
* `tire-enveloping batch FLEET --out A --workers 1` and `... --out B --workers 2` (the console
  script, end to end: cluster start, probe, every tyre's fit and diagnosis, the summary),
  wall time of each, speed-up (target >= 1.7x on 2 cores), the mean task time per tyre;
* an empty task's round trip on a 2-worker LocalCluster (submit -> result, one at a time), and
  the amortised cost of 1,000 empty tasks submitted together: the scheduler's share per tyre;
* the projection of a 1,000-tyre catalogue on 100 workers from the measured per-tyre cost.

    .venv/bin/python benchmarks/bench_batch.py                     # 12 tyres, full options (~2 h here)
    .venv/bin/python benchmarks/bench_batch.py --tyres 2 --small --quick   # a sanity run (minutes)
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
SERIAL = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


def noop(x: int = 0) -> int:
    return x


def scheduler_overhead(n_round_trips: int = 200, n_burst: int = 1000) -> tuple[float, float, float]:
    """(median and p90 round trip of one empty task [ms], amortised cost per task of a burst [ms])."""
    import logging

    from distributed import Client, LocalCluster

    with (
        LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            host="127.0.0.1",
            silence_logs=logging.CRITICAL,
        ) as cluster,
        Client(cluster) as client,
    ):
        client.submit(noop, -1, pure=False).result()  # warm up: function shipped, workers ready
        rt = []
        for i in range(n_round_trips):
            t0 = time.perf_counter()
            client.submit(noop, i, pure=False).result()
            rt.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        futs = client.map(noop, range(n_burst), pure=False)
        client.gather(futs)
        burst = (time.perf_counter() - t0) / n_burst
    rt.sort()
    return 1e3 * statistics.median(rt), 1e3 * rt[int(0.9 * len(rt))], 1e3 * burst


def run_batch(fleet: Path, out: Path, workers: int, extra: list[str]) -> tuple[float, list[dict[str, str]], str]:
    env = dict(os.environ, **SERIAL)
    cmd = [str(BIN / "tire-enveloping"), "batch", str(fleet), "--out", str(out), "--workers", str(workers), *extra]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT)
    wall = time.perf_counter() - t0
    if r.returncode not in (0, 1):
        sys.exit(f"bench_batch: {' '.join(cmd)} failed ({r.returncode}): {r.stderr.strip()[-500:]}")
    with (out / "summary.csv").open() as f:
        rows = list(csv.DictReader(f))
    return wall, rows, r.stdout


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tyres", type=int, default=12)
    ap.add_argument("--small", action="store_true", help="test-sized tyres (1 load x 2 speeds, 301 samples a run)")
    ap.add_argument(
        "--quick", action="store_true", help="quick per-tyre options (2 fit stages, 5 generations, the quick diagnosis)"
    )
    ap.add_argument("--fleet", type=Path, help="reuse this fleet (else one is written to a temporary folder)")
    ap.add_argument("--keep", type=Path, help="keep the batch outputs under this folder")
    args = ap.parse_args(argv)
    from tire_enveloping.batch.fleet import FleetOptions, write_fleet

    extra = ["--stages", "cam,softening", "--maxiter", "5", "--quick"] if args.quick else []
    with tempfile.TemporaryDirectory(prefix="bench_batch.") as d:
        base = args.keep or Path(d)
        fleet = args.fleet
        if fleet is None:
            fleet = Path(d) / "fleet"
            opts = FleetOptions(loads_per_tyre=1, dx=2e-3, span=0.3) if args.small else FleetOptions()
            t0 = time.perf_counter()
            write_fleet(fleet, args.tyres, seed=2026, options=opts)
            print(
                f"fleet: {args.tyres} tyres ({'test-sized' if args.small else 'full-size'}) written in "
                f"{time.perf_counter() - t0:.0f} s"
            )
        load0 = os.getloadavg()[0]
        res = {}
        for w in (1, 2):
            out = base / f"out_w{w}"
            if out.exists():
                sys.exit(f"bench_batch: {out} exists")
            res[w] = run_batch(fleet, out, w, extra)
            print(f"--workers {w}: {res[w][0]:8.1f} s wall for {len(res[w][1])} tyres", flush=True)
        load1 = os.getloadavg()[0]
        rt_med, rt_p90, burst = scheduler_overhead()
    n = len(res[1][1])
    ok = {w: [r for r in rows if r["status"] == "ok"] for w, (_, rows, _) in res.items()}
    per = {w: [float(r["wall_s"]) for r in ok[w] if r["wall_s"]] for w in res}
    mean1 = statistics.mean(per[1]) if per[1] else float("nan")
    speedup = res[1][0] / res[2][0]
    print()
    print(f"{'':<34}{'--workers 1':>14}{'--workers 2':>14}")
    print(f"{'wall time, end to end [s]':<34}{res[1][0]:>14.1f}{res[2][0]:>14.1f}")
    print(f"{'tyres ok':<34}{len(ok[1]):>14d}{len(ok[2]):>14d}")
    print(f"{'mean task time per tyre [s]':<34}{statistics.mean(per[1]):>14.1f}{statistics.mean(per[2]):>14.1f}")
    print(f"{'max task time per tyre [s]':<34}{max(per[1]):>14.1f}{max(per[2]):>14.1f}")
    print(
        f"speed-up --workers 2 over --workers 1: {speedup:.2f}x (target >= 1.7x: "
        f"{'met' if speedup >= 1.7 else 'NOT met'}); load average {load0:.1f} before, {load1:.1f} after"
    )
    same = sum(
        a["status"] == b["status"] and a.get("diagnosis") == b.get("diagnosis") for a, b in zip(res[1][1], res[2][1])
    )
    print(f"same status and diagnosis with 1 and 2 workers: {same} of {n} tyres")
    print(
        f"scheduler: empty task round trip {rt_med:.2f} ms median ({rt_p90:.2f} ms p90); 1,000 empty tasks "
        f"together {burst:.2f} ms each; {100 * rt_med / 1e3 / mean1:.4f} % of a tyre's {mean1:.1f} s"
    )
    key = fleet / "fleet.json"
    if key.is_file():  # the diagnoses against the fleet's answer key
        import json

        truth = {t["name"]: set(t["effects"]) for t in json.loads(key.read_text())["tyres"]}
        found = {
            r["tyre"]: {e.split("/")[0] for e in r["diagnosis"].split("+")} - {"none", ""}
            for r in ok[2]
            if r.get("diagnosis") is not None
        }
        exact = sum(found[t] == truth[t] for t in found)
        main = sum(bool(found[t] & truth[t]) or (not found[t] and not truth[t]) for t in found)
        print(
            f"diagnosis against fleet.json (--workers 2): exact set of effects {exact} of {len(found)}, "
            f"at least one true effect (or none for none) {main} of {len(found)}"
        )
    per_worker = math.ceil(1000 / 100)
    start = res[1][0] - sum(per[1])  # cluster start, probe, summary: what is not a tyre's task
    proj = per_worker * mean1 + max(0.0, start) + 1000 * burst / 1e3
    print(
        f"projection, 1,000 tyres on 100 workers: {per_worker} tyres per worker x {mean1:.1f} s + "
        f"{max(0.0, start):.0f} s start and summary + {1000 * burst / 1e3:.1f} s scheduler = "
        f"{proj / 60:.1f} min (tyres as measured here; a worker as fast as one of these cores)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
