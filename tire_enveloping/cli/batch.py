"""Fit and diagnose every tyre of a catalogue on Dask: a laptop's cores or a lab's cluster.

    tire-enveloping batch CATALOGUE --out DIR [--workers N | --scheduler ADDRESS] [--memory-limit 4GB]
                          [--force] [--dashboard] [fit and diagnose options]

CATALOGUE is a folder with one sub-folder per tyre (<tyre>/start.yaml, its bags, an optional
<tyre>/options.yaml) or a manifest YAML (per tyre: name, start, bags as paths or globs,
options). Per tyre: `fit` (the stages below) then `diagnose` of the fitted tyre, one Dask task,
run serially inside it. Outputs: DIR/<tyre>/ (fitted.yaml, fit.json, diagnosis.json,
diagnosis.html, extended.yaml, log.txt, batch.json with the inputs' content hash),
DIR/summary.csv (one row per tyre) and DIR/index.html. A rerun skips the tyres whose inputs
and options are unchanged (--force redoes them). Default engine: a local Dask cluster with one
single-threaded worker process per core; --scheduler submits to an existing scheduler
(address or scheduler file). Exit status: 0 when every tyre is ok, 1 when some failed (the
last line counts them), 130 when interrupted (finished tyres are kept), 2 on a bad catalogue
or engine.
"""

from __future__ import annotations

import argparse
import signal
from pathlib import Path


def _int_at_least(lo: int):
    def parse(s: str) -> int:
        v = int(s)
        if v < lo:
            raise argparse.ArgumentTypeError(f"must be at least {lo}")
        return v

    return parse


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("catalogue", type=Path, help="folder of tyre folders, or a manifest YAML")
    p.add_argument("--out", type=Path, required=True, help="output folder (created; reused by a rerun)")
    g = p.add_argument_group("engine (Dask)")
    g.add_argument("--workers", type=_int_at_least(1), help="local cluster: worker processes (default: one per core)")
    g.add_argument("--scheduler", help="submit to this Dask scheduler (tcp://host:8786, or a scheduler file)")
    g.add_argument(
        "--memory-limit",
        help="local cluster: memory per worker, e.g. 4GB (default: Dask's share "
        "of the machine); a tyre that exceeds it fails with the reason",
    )
    g.add_argument(
        "--retries",
        type=_int_at_least(0),
        default=2,
        help="local cluster: reruns of a tyre whose worker died (default 2)",
    )
    g.add_argument("--timeout", type=float, default=60.0, help="seconds to reach the scheduler and a first worker")
    g.add_argument("--dashboard", action="store_true", help="print the Dask dashboard's address")
    g.add_argument("--force", action="store_true", help="redo tyres whose stored result is up to date")
    f = p.add_argument_group("per tyre (defaults; a manifest or options.yaml may override them per tyre)")
    f.add_argument("--stages", default="cam,softening,joint", help="fit stages, comma-separated")
    f.add_argument("--form", choices=("nested", "thesis"), default="nested", help="softening force law fitted")
    f.add_argument("--offset", action="store_true", help="fit: a per-run force offset nuisance")
    f.add_argument("--seed", type=int, default=0)
    f.add_argument(
        "--maxiter", type=_int_at_least(0), default=60, help="fit: generations of differential evolution per stage"
    )
    f.add_argument("--quick", action="store_true", help="diagnose: a first look")
    f.add_argument("--effects", help="diagnose: comma-separated candidate effects (default: all)")
    f.add_argument("--no-diagnose", action="store_true", help="fit only")
    f.add_argument("--strict", action="store_true", help="a truncated bag is an error")


def run(args: argparse.Namespace) -> int:
    from ..batch.catalogue import TyreOptions, read_catalogue
    from ..batch.engine import EngineOptions, run_batch

    defaults = TyreOptions().updated(
        {
            "stages": args.stages,
            "form": args.form,
            "offset": args.offset,
            "seed": args.seed,
            "maxiter": args.maxiter,
            "quick": args.quick,
            "effects": args.effects,
            "strict": args.strict,
            "diagnose": not args.no_diagnose,
        },
        "command line",
    )
    cat = read_catalogue(args.catalogue, defaults)
    out = args.out.resolve()
    if cat.kind == "folder" and (out == cat.path or cat.path in out.parents):
        raise ValueError(f"--out {args.out} must be outside the catalogue folder {cat.path}")
    opts = EngineOptions(
        workers=args.workers,
        scheduler=args.scheduler,
        memory_limit=args.memory_limit,
        retries=args.retries,
        dashboard=args.dashboard,
        force=args.force,
        timeout=args.timeout,
    )

    def on_term(signum, frame):  # a job scheduler's stop: like Ctrl-C
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, on_term)
    try:
        return run_batch(cat, out, opts).exit_code
    finally:
        signal.signal(signal.SIGTERM, previous)
