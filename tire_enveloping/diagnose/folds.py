"""Held-out folds of the diagnosis (CONTRACT.md, "Diagnosis report").

A run's load is its mean measured force over the first 5 % of samples, its speed the median
dx/dt; runs whose loads (speeds) differ by less than 2 % form one group (sorted values,
neighbours closer than 2 % chained into one group).

* one ``load`` fold per load group (held out: that group's runs; trained on every other run),
  when there are at least two load groups; these are the scoring folds: eq. 5.4 is pooled
  over every sample of their held-out runs, each run held out exactly once;
* one ``speed`` fold per speed group when there are two (or more): they inform the
  attribution (a rate-dependent term must generalise across speed) and are reported;
* with a single load group the speed folds score instead, and with a single load and speed
  group but several runs (repeats) one ``run`` fold per run does;
* a single run: nothing to hold out, scoring is ``in_sample`` (flagged in the report).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..identify.objective import Measurement

GROUP_TOLERANCE = 0.02


@dataclass(frozen=True)
class Fold:
    kind: str  # 'load', 'speed' or 'run'
    label: str
    heldout: tuple[int, ...]
    train: tuple[int, ...]


@dataclass(frozen=True)
class FoldPlan:
    scoring: str  # 'heldout' or 'in_sample'
    scoring_kind: str | None  # kind of the folds whose held-out runs are pooled
    folds: tuple[Fold, ...]
    load_groups: tuple[tuple[int, ...], ...]
    speed_groups: tuple[tuple[int, ...], ...]
    note: str = ""

    def of_kind(self, kind: str | None) -> list[Fold]:
        return [f for f in self.folds if f.kind == kind]

    @property
    def scoring_folds(self) -> list[Fold]:
        return self.of_kind(self.scoring_kind)

    @property
    def speed_folds(self) -> list[Fold]:
        """Speed folds that are not already the scoring folds (they test speed generalisation)."""
        return self.of_kind("speed") if self.scoring_kind != "speed" else []


def groups(values: list[float], tolerance: float = GROUP_TOLERANCE) -> list[tuple[int, ...]]:
    """Indices grouped by value: sorted, neighbours within ``tolerance`` (relative) chained."""
    order = sorted(range(len(values)), key=lambda i: values[i])
    out: list[list[int]] = []
    for i in order:
        if out:
            prev = values[out[-1][-1]]
            scale = max(abs(prev), abs(values[i]), 1e-12)
            if abs(values[i] - prev) < tolerance * scale:
                out[-1].append(i)
                continue
        out.append([i])
    return [tuple(sorted(g)) for g in out]


def plan_folds(runs: list[Measurement]) -> FoldPlan:
    n = len(runs)
    loads = [r.load_n for r in runs]
    speeds = [abs(r.speed_mps) for r in runs]
    lg = groups(loads)
    sg = groups(speeds)
    everyone = tuple(range(n))

    def fold(kind: str, label: str, held: tuple[int, ...]) -> Fold:
        return Fold(kind, label, held, tuple(i for i in everyone if i not in held))

    folds: list[Fold] = []
    if len(lg) >= 2:
        for g in lg:
            folds.append(fold("load", f"load {np.mean([loads[i] for i in g]):.0f} N", g))
    if len(sg) >= 2:
        for g in sg:
            folds.append(fold("speed", f"speed {np.mean([speeds[i] for i in g]):.4g} m/s", g))
    if len(lg) >= 2:
        return FoldPlan("heldout", "load", tuple(folds), tuple(lg), tuple(sg))
    if len(sg) >= 2:
        return FoldPlan(
            "heldout", "speed", tuple(folds), tuple(lg), tuple(sg), "one load group only: the speed folds score"
        )
    if n >= 2:
        folds = [fold("run", f"run {runs[i].name}", (i,)) for i in everyone]
        return FoldPlan(
            "heldout",
            "run",
            tuple(folds),
            tuple(lg),
            tuple(sg),
            "one load and one speed group: each run is held out in turn (repeats)",
        )
    return FoldPlan(
        "in_sample",
        None,
        (),
        tuple(lg),
        tuple(sg),
        "a single run: nothing to hold out, scored in sample (gains are optimistic)",
    )
