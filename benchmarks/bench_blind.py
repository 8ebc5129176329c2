"""The full blind benchmark: every case of both frozen sets through the diagnosis, scored.

    .venv/bin/python benchmarks/bench_blind.py [--out out/bench_blind] [--sets tuning,holdout]
                                               [--cases 20] [--quick] [--jobs 2] [--workers 2]
                                               [--family ring|tread]

Runs `tire-enveloping benchmark` once per set (OUT/<set>/, OUT/tread_<set>/ for the deep-tread
family: bags, start.yaml, answer key,
reports, score) and prints each set's score table and a two-line comparison. The holdout
set is for the frozen diagnosis only: run it with --sets tuning while tuning (see
docs/truth_model.md, "Frozen sets"). Exit 1 when a target is not met on a set that was run.
Takes long (cases: about half a minute each on two processes; the diagnosis: its own time).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tire_enveloping.cli import benchmark  # noqa: E402
from tire_enveloping.truth.cases import SET_SIZE  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "bench_blind")
    ap.add_argument(
        "--sets",
        default="tuning",
        help="tuning (default: the holdout set stays unseen while the diagnosis is tuned), holdout, or both",
    )
    ap.add_argument("--cases", type=int, default=SET_SIZE, help="cases per set (all: %(default)s)")
    ap.add_argument("--family", choices=("ring", "tread"), default="ring", help="truth family (default: ring)")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    sets = [s.strip() for s in args.sets.split(",") if s.strip()]
    summaries = {}
    for name in sets:
        out = args.out / (name if args.family == "ring" else f"{args.family}_{name}")
        p = argparse.ArgumentParser()
        benchmark.add_arguments(p)
        argv = (
            [
                "--out",
                str(out),
                "--cases",
                str(args.cases),
                "--set",
                name,
                "--jobs",
                str(args.jobs),
                "--workers",
                str(args.workers),
            ]
            + (["--quick"] if args.quick else [])
            + (["--family", args.family] if args.family != "ring" else [])
        )
        t0 = time.monotonic()
        print(f"== {name}: {args.cases} cases -> {out}", flush=True)
        benchmark.run(p.parse_args(argv))
        summaries[name] = json.loads((out / "score.json").read_text())["summary"]
        print(f"== {name} done in {time.monotonic() - t0:.0f} s\n", flush=True)
    keys = ["main_effect_right_share", "none_right_share", "median_variance_share", "median_shrink_pct"]
    print(f"{'set':10} " + " ".join(f"{k:>26}" for k in keys))
    for name, s in summaries.items():
        print(f"{name:10} " + " ".join(f"{'-' if s[k] is None else format(s[k], '.3f'):>26}" for k in keys))
    return 0 if all(s["all_targets_met"] for s in summaries.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
