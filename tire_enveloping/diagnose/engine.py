"""The diagnosis: baseline, phases, candidates, folds, attribution, one result object.

Steps (each documented in its module):

1. inputs (inputs.py): usable runs, an obstacle under each (others left out, reported), one tyre;
2. baseline (baseline.py): the symmetric model's cam fitted to all runs (differential
   evolution, polished by least squares), each run with its drift nuisance (offset + trend,
   solved inside the objective); then refit in every fold (least squares, warm-started);
3. phases (segments.py) from the baseline's deflection cycles, noise per run (signatures.py);
4. attribution fits (candidates.py, attribution.py): each candidate effect/variant alone on
   the baseline's geometry (cam held at the baseline's fit of the same runs), fitted to the
   residual with its mirror-symmetric part weighted SYM_WEIGHT (the asymmetric part is the
   effects' territory, the symmetric part the geometry's): a global search over the effect's
   coordinates, then least squares; refit in every fold from there; judged on the
   antisymmetric part of the held-out residual; forward selection (each remaining effect
   refit on top of the chosen ones) until none is significant; ambiguous pairs;
5. joint fits: every single candidate and the chosen set refit with the cam on the whole
   residual (least squares from the attribution fit, in every fold too); each term set is
   reported with whichever of its two fits predicts the held-out runs better (``fit``);
6. the extended model (the chosen set), signatures, phase errors.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from ..identify.objective import Measurement
from ..model import Model, ModelParams
from ..progress import Progress
from . import attribution as att
from .baseline import Nuisance, baseline_space
from .candidates import Candidate, candidate_list, model_space
from .fitting import Budget, Pool, Problem, Space, fit, problem, register, unregister
from .folds import Fold, FoldPlan, plan_folds
from .inputs import DiagnoseError, Excluded, check_one_tyre, screen, unique_names
from .segments import Mirror, Segment, obstacle_geometry, order_key, segment_labels, segment_run
from .signatures import Noise, RunSignatures, estimate_noise, signatures


@dataclass(frozen=True)
class DiagnoseOptions:
    """How hard to look. ``quick``: a first look (smaller searches, every second sample)."""

    quick: bool = False
    seed: int = 0
    workers: int = 2                      # processes (1: everything in this process)
    effects: tuple[str, ...] | None = None   # candidate base names (None: every registered effect)
    max_effects: int = 3
    progress: bool | None = None          # None: only when stderr is a terminal
    decimate: int | None = None           # keep every n-th sample (None: 2 when quick, else 1)

    def budgets(self) -> dict[str, Budget]:
        if self.quick:
            return {"baseline": Budget(de_maxiter=8, de_popsize=6, ls_nfev=15),
                    "candidate": Budget(de_maxiter=10, de_popsize=8, ls_nfev=8),
                    "fold": Budget(de_maxiter=0, ls_nfev=5)}
        return {"baseline": Budget(de_maxiter=25, de_popsize=8, ls_nfev=40),
                "candidate": Budget(de_maxiter=25, de_popsize=10, ls_nfev=25),
                "fold": Budget(de_maxiter=0, ls_nfev=12)}

    @property
    def step(self) -> int:
        return self.decimate if self.decimate is not None else (2 if self.quick else 1)


@dataclass
class ModelFit:
    """A model (baseline plus terms) fitted on all runs and in every fold."""

    terms: tuple[Candidate, ...]
    space: Space
    u: np.ndarray
    in_sample_pct: float
    nfev: int
    scoring: dict[int, np.ndarray] = field(default_factory=dict)   # held-out residual per run
    speed: dict[int, np.ndarray] = field(default_factory=dict)     # speed folds' held-out residual
    folds: list[dict[str, Any]] = field(default_factory=list)
    fold_u: dict[str, np.ndarray] = field(default_factory=dict)    # fold label -> refitted vector
    kind: str = "attribution"    # 'attribution' (effects alone, cam at the baseline's, asymmetric part
                                 # first) or 'joint' (cam and effects on the whole residual)

    @property
    def label(self) -> str:
        return "+".join(t.label for t in self.terms) or "baseline"

    @property
    def names(self) -> list[str]:
        return [t.name for t in self.terms]

    @property
    def params(self) -> ModelParams:
        return self.space.validated(self.u)


@dataclass
class RunData:
    name: str
    load_n: float
    speed_mps: float
    x: np.ndarray
    t: np.ndarray
    fz: np.ndarray
    segments: list[Segment]
    labels: np.ndarray
    noise: Noise
    mirror: Mirror
    baseline_fit: np.ndarray = field(default=None, repr=False)   # model + its nuisance (all runs)
    extended_fit: np.ndarray = field(default=None, repr=False)
    signatures: dict[str, RunSignatures] = field(default_factory=dict)
    drift: tuple[float, float] = (0.0, 0.0)      # baseline nuisance: offset [N], change over the run [N]
    centre: float | None = None                  # obstacle centre [m]


# ----------------------------------------------------------------------------- tasks

@dataclass(frozen=True)
class GlobalTask:
    token: int
    space: Space
    idx: tuple[int, ...]
    u0: np.ndarray
    budget: Budget
    seed: int
    de_free: tuple[int, ...]
    sym_weight: float | None = None


def _global_task(task: GlobalTask) -> tuple[np.ndarray, float, int]:
    return fit(task.token, task.space, task.idx, task.u0, task.budget, task.seed, de_free=task.de_free,
               sym_weight=task.sym_weight)


@dataclass(frozen=True)
class FoldTask:
    token: int
    space: Space
    train: tuple[int, ...]
    heldout: tuple[int, ...]
    u0: np.ndarray
    budget: Budget
    seed: int
    sym_weight: float | None = None


def _fold_task(task: FoldTask) -> tuple[np.ndarray, float, dict[int, np.ndarray], int]:
    u, eps, nfev = fit(task.token, task.space, task.train, task.u0, task.budget, task.seed,
                       sym_weight=task.sym_weight)
    pr = problem(task.token)
    p = task.space.params(u)
    return u, eps, {j: pr.residual(j, p) for j in task.heldout}, nfev


# ----------------------------------------------------------------------------- the result

@dataclass
class DiagnosisResult:
    runs: list[RunData]
    excluded: list[Excluded]
    plan: FoldPlan
    baseline: ModelFit
    singles: list[ModelFit]
    verdicts: dict[str, tuple[att.Test, att.Test | None, att.Verdict]]
    steps: list[dict[str, Any]]
    chosen: ModelFit
    ambiguous: list[list[str]]
    variant_notes: list[str]
    warnings: list[str]
    timing: dict[str, float]
    options: DiagnoseOptions
    start: ModelParams
    symmetric_obstacles: bool
    attribution: dict[str, ModelFit] = field(default_factory=dict)   # label -> attribution fit
    rate_dependent: dict[str, bool] = field(default_factory=dict)    # effect -> its force depends on speed

    # -- derived numbers ----------------------------------------------------------------
    @property
    def extended_params(self) -> ModelParams:
        return self.chosen.params

    @property
    def in_sample(self) -> bool:
        return self.plan.scoring == "in_sample"

    def _pooled(self, fitm: ModelFit, mask_name: str | None = None) -> tuple[float, float, float, float, float]:
        """(SSE, sum F^2, symmetric SSE, antisymmetric SSE, unpaired SSE) over the scoring
        residuals; symmetric and antisymmetric on the mirror window, unpaired outside it."""
        sse = f2 = ss = aa = uu = 0.0
        for j, r in fitm.scoring.items():
            rd = self.runs[j]
            sel = np.ones(r.size, dtype=bool) if mask_name is None else (rd.labels == mask_name)
            a = rd.mirror.anti_inside(r)
            win = rd.mirror.inside if rd.mirror.valid else np.zeros(r.size, dtype=bool)
            s = np.where(win, r - a, 0.0)
            sse += float(r[sel] @ r[sel])
            f2 += float(rd.fz[sel] @ rd.fz[sel])
            ss += float(s[sel] @ s[sel])
            aa += float(a[sel & win] @ a[sel & win]) if rd.mirror.valid else 0.0
            out = sel & ~win
            uu += float(r[out] @ r[out])
        return sse, f2, ss, aa, uu

    def error_pct(self, fitm: ModelFit, segment: str | None = None) -> float:
        sse, f2, *_ = self._pooled(fitm, segment)
        return float(np.sqrt(sse / f2) * 100.0) if f2 > 0 else float("nan")

    def segment_names(self) -> list[str]:
        names = {s.name for r in self.runs for s in r.segments}
        return sorted(names, key=order_key)

    def segment_rows(self, fitm: ModelFit) -> list[dict[str, Any]]:
        total = self._pooled(fitm)[0]
        rows = []
        for name in self.segment_names():
            sse, f2, ss, aa, _ = self._pooled(fitm, name)
            n = sum(int((self.runs[j].labels == name).sum()) for j in fitm.scoring)
            xs = [s.x_start for r in self.runs for s in r.segments if s.name == name]
            xe = [s.x_end for r in self.runs for s in r.segments if s.name == name]
            rows.append({"name": name, "x_start": float(np.median(xs)), "x_end": float(np.median(xe)),
                         "rms_residual_n": float(np.sqrt(sse / n)) if n else 0.0,
                         "share_of_error": sse / total if total > 0 else 0.0,
                         "symmetric_share": ss / (ss + aa) if self.symmetric_obstacles and ss + aa > 0 else 0.0,
                         "error_pct": float(np.sqrt(sse / f2) * 100.0) if f2 > 0 else 0.0,
                         "samples": n})
        return rows

    def shrink(self, fitm: ModelFit) -> float:
        b, a = self.error_pct(self.baseline), self.error_pct(fitm)
        return 100.0 * (b - a) / b if b > 0 else 0.0

    # -- the report -----------------------------------------------------------------------
    def _effect_params(self, fitm: ModelFit, term: Candidate) -> dict[str, float]:
        flat = fitm.params.to_flat()
        out = {}
        for k, v in flat.items():
            if k.startswith(term.name + ".") and isinstance(v, float) and not isinstance(v, bool):
                out[k] = float(v)
        return out

    def to_json(self) -> dict[str, Any]:
        sig_keys = (("peak_asymmetry_n", "peak_asymmetry"), ("residual_force_n", "residual_force"),
                    ("trough_asymmetry_n", "trough_asymmetry"))
        runs_json = []
        for r in self.runs:
            sigs = {}
            for key, attr in sig_keys:
                m = getattr(r.signatures["measured"], attr)
                sigs[key] = {"measured": m.value, "measured_std": m.std,
                             "baseline": getattr(r.signatures["baseline"], attr).value,
                             "extended": getattr(r.signatures["extended"], attr).value}
            runs_json.append({"run": r.name, "load_n": r.load_n, "speed_mps": r.speed_mps, "samples": int(r.x.size),
                              "noise_n": r.noise.sigma, "noise_inflation": r.noise.inflation,
                              "drift_offset_n": r.drift[0], "drift_change_n": r.drift[1],
                              "obstacle_centre_m": r.centre,
                              "signatures": sigs,
                              "segments": [{"name": s.name, "x_start": s.x_start, "x_end": s.x_end}
                                           for s in r.segments]})
        before = self.error_pct(self.baseline)
        after = self.error_pct(self.chosen)
        effects = []
        for fm in self.singles:
            term = fm.terms[0]
            test, speed, verdict = self.verdicts[fm.label]
            effects.append({"name": term.name, "variant": term.variant, "heldout_error_pct": self.error_pct(fm),
                            "fit": fm.kind,
                            "shrink_pct": self.shrink(fm), "params": self._effect_params(fm, term),
                            "in_sample_error_pct": fm.in_sample_pct, "n_params": term.n_params,
                            "attribution_params": (self._effect_params(self.attribution[fm.label], term)
                                                   if fm.label in self.attribution else {}),
                            "significant": verdict.significant, "reasons": verdict.reasons,
                            "score_n2": verdict.score, "test": test.to_json(),
                            "speed_test": speed.to_json() if speed is not None else None,
                            "segments": [{"name": row["name"], "heldout_error_pct": row["error_pct"],
                                          "rms_residual_n": row["rms_residual_n"]}
                                         for row in self.segment_rows(fm)]})
        _, f2, ss, aa, uu = self._pooled(self.chosen)
        noise_a = sum(att.noise_asym_energy(att.RunInfo(self.runs[j].mirror, self.runs[j].noise, self.runs[j].labels,
                                                        0.0)) for j in self.chosen.scoring)
        seg_before = {row["name"]: row for row in self.segment_rows(self.baseline)}
        seg_after = {row["name"]: row for row in self.segment_rows(self.chosen)}
        diag_segments = []
        for name in self.segment_names():
            b, a = seg_before[name]["error_pct"], seg_after[name]["error_pct"]
            diag_segments.append({"name": name, "heldout_error_before_pct": b, "heldout_error_after_pct": a,
                                  "shrink_pct": 100.0 * (b - a) / b if b > 0 else 0.0})
        return {
            "scoring": self.plan.scoring,
            "scoring_folds": self.plan.scoring_kind,
            "folds": [{"heldout": [self.runs[i].name for i in f.heldout], "train": [self.runs[i].name for i in f.train],
                       "kind": f.kind, "label": f.label} for f in self.plan.folds],
            "note": self.plan.note,
            "excluded_runs": [{"run": e.run, "reason": e.reason} for e in self.excluded],
            "warnings": list(self.warnings),
            "baseline": {"error_pct": before, "in_sample_error_pct": self.baseline.in_sample_pct,
                         "params": {k: v for k, v in self.baseline.params.to_flat().items() if k.startswith("cam.")},
                         "nuisance": "per run: offset + linear trend in time, fitted by linear least squares",
                         "segments": [{k: v for k, v in row.items()} for row in self.segment_rows(self.baseline)],
                         "runs": runs_json},
            "effects": effects,
            "diagnosis": {
                "effects": self.chosen.names,
                "variants": {t.name: t.variant for t in self.chosen.terms},
                "fit": self.chosen.kind if self.chosen.terms else None,
                "ambiguous": self.ambiguous,
                "heldout_error_before_pct": before,
                "heldout_error_after_pct": after,
                "shrink_pct": 100.0 * (before - after) / before if before > 0 else 0.0,
                "in_sample": self.in_sample,
                "variant_notes": self.variant_notes,
                "segments": diag_segments,
                "remainder": {
                    "error_pct": after,
                    "symmetric_share": ss / (ss + aa) if self.symmetric_obstacles and ss + aa > 0 else None,
                    "symmetric_error_pct": float(np.sqrt(ss / f2) * 100.0) if self.symmetric_obstacles and f2 else None,
                    "antisymmetric_error_pct": (float(np.sqrt(aa / f2) * 100.0)
                                                if self.symmetric_obstacles and f2 else None),
                    "antisymmetric_noise_error_pct": (float(np.sqrt(noise_a / f2) * 100.0)
                                                      if self.symmetric_obstacles and f2 else None),
                    "unpaired_error_pct": float(np.sqrt(uu / f2) * 100.0) if f2 else None,
                    "meaning": "on the part of the runs mirror-symmetric about the obstacle: the symmetric "
                               "remainder is the enveloping geometry's misfit (no effect of a tyre with memory "
                               "or rate is mirror-symmetric), the antisymmetric remainder beyond its noise part "
                               "is what the effects leave unexplained; unpaired: samples without a mirror "
                               "image"},
                "steps": self.steps,
                "rate_dependent": self.rate_dependent,
            },
            "timing_s": self.timing,
            "options": {"quick": self.options.quick, "seed": self.options.seed, "decimate": self.options.step,
                        "workers": self.options.workers,
                        "significance": {"z_min": att.Z_MIN_IN_SAMPLE if self.in_sample else att.Z_MIN,
                                         "z_speed": att.Z_SPEED, "explained_share_min": att.REL_MIN,
                                         "z_ambiguous": att.Z_AMB}},
        }

    def summary(self) -> str:
        before, after = self.error_pct(self.baseline), self.error_pct(self.chosen)
        kind = "held-out" if not self.in_sample else "IN-SAMPLE (single run, nothing to hold out)"
        lines = [f"diagnosis of {len(self.runs)} run(s), {kind} scoring over "
                 f"{len(self.plan.scoring_folds) or 1} fold(s) ({self.plan.scoring_kind or 'none'})"
                 + (f", {len(self.plan.speed_folds)} speed fold(s)" if self.plan.speed_folds else "")]
        for e in self.excluded:
            lines.append(f"  left out {e.run}: {e.reason}")
        for w in self.warnings:
            lines.append(f"  warning: {w}")
        lines.append(f"  baseline (symmetric, drift nuisance): eps {before:.3f} % {kind.split(' ')[0]}, "
                     f"{self.baseline.in_sample_pct:.3f} % in sample")
        lines.append("  candidates (held-out eps, shrink, z of the antisymmetric gain):")
        for fm in sorted(self.singles, key=lambda f: -self.verdicts[f.label][2].score):
            test, speed, v = self.verdicts[fm.label]
            mark = "*" if v.significant else " "
            sp = f", speed z {speed.z:6.1f}" if speed is not None else ""
            lines.append(f"   {mark} {fm.label:<20} {self.error_pct(fm):7.3f} %  {self.shrink(fm):+6.1f} %  "
                         f"z {test.z:7.1f}{sp}" + ("" if v.significant else f"  ({'; '.join(v.reasons)})"))
        if self.chosen.terms:
            lines.append(f"  diagnosis: {', '.join(t.label for t in self.chosen.terms)}  "
                         f"(eps {before:.3f} % -> {after:.3f} %, shrink {100 * (before - after) / before:.1f} %)")
        else:
            lines.append("  diagnosis: none (no effect's held-out gain is significant against the noise)")
        for a, b in self.ambiguous:
            lines.append(f"  ambiguous: {a} / {b} (the data cannot tell them apart)")
        for n in self.variant_notes:
            lines.append(f"  {n}")
        js = self.to_json()["diagnosis"]["remainder"]
        if js["symmetric_share"] is not None:
            lines.append(f"  remainder: {100 * js['symmetric_share']:.0f} % mirror-symmetric (the enveloping "
                         f"geometry's), antisymmetric {js['antisymmetric_error_pct']:.3f} % "
                         f"(noise alone {js['antisymmetric_noise_error_pct']:.3f} %)")
        lines.append("  phases (held-out eps before -> after):  " + "  ".join(
            f"{s['name']} {s['heldout_error_before_pct']:.2f}->{s['heldout_error_after_pct']:.2f}"
            for s in self.to_json()["diagnosis"]["segments"]))
        lines.append(f"  time {self.timing.get('total', 0.0):.1f} s")
        return "\n".join(lines)


# ----------------------------------------------------------------------------- the run

SYM_WEIGHT = 0.1      # attribution fits: the symmetric residual counts 0.1 (its square 1 %)


def _decimate(m: Measurement, k: int) -> Measurement:
    if k <= 1:
        return m
    return Measurement(m.name, m.x[::k].copy(), m.z[::k].copy(), m.t[::k].copy(), m.fz[::k].copy(), m.road)


def _attr_space(base_space: Space, u_cam: np.ndarray, terms: Sequence[Candidate]) -> Space:
    """The terms' coordinates only, on the baseline with its cam at ``u_cam`` (the geometry is
    the baseline's; the attribution fits move the effects alone)."""
    settings: dict[str, Any] = dict(base_space.values(u_cam))
    for t in terms:
        settings.update(dict(t.settings))
    base = base_space.base.with_values(**settings)
    if "softening.enabled" in settings and base.softening.a <= 0:
        base = base.with_values(**{"softening.a": 1.0})
    return Space(base, [c for t in terms for c in t.coords])


def diagnose_runs(runs: list[Measurement], start: ModelParams, options: DiagnoseOptions = DiagnoseOptions()
                  ) -> DiagnosisResult:
    """Diagnose which effects the runs show beyond the symmetric baseline (see module doc)."""
    t0 = time.monotonic()
    timing: dict[str, float] = {}
    warnings: list[str] = []
    runs = unique_names(list(runs))
    base_space = baseline_space(start)
    runs, excluded, rho0 = screen(runs, base_space.base)
    check_one_tyre(runs, rho0, base_space.base)
    runs = [_decimate(m, options.step) for m in runs]
    vmax = start.softening.max_speed
    fast = [m.name for m in runs if abs(m.speed_mps) > vmax]
    if fast:
        warnings.append(f"run(s) {', '.join(fast)} faster than softening.max_speed ({vmax:g} m/s): outside the "
                        "quasi-static domain of the effect models")
    geoms = [obstacle_geometry(m.road) for m in runs]
    symmetric = all(g is not None and g.symmetric for g in geoms)
    if not symmetric:
        warnings.append("an obstacle is not mirror-symmetric: the symmetric/antisymmetric split is off, "
                        "effects are judged on the whole residual")
    mirrors = [Mirror(m.x, g.centre if (g is not None and symmetric) else None) for m, g in zip(runs, geoms)]
    plan = plan_folds(runs)
    if plan.scoring == "in_sample":
        warnings.append(plan.note)
    budgets = options.budgets()
    cands = candidate_list(base_space.base, options.effects)
    if options.effects is not None:
        unknown = sorted(set(options.effects) - {c.name for c in cands})
        if unknown:
            raise DiagnoseError(f"unknown effect(s) {', '.join(unknown)} (known: "
                                f"{', '.join(sorted({c.name for c in candidate_list(base_space.base)}))})")
    usable = []
    rate_dependent: dict[str, bool] = {}
    for c in cands:      # a candidate the model cannot run (yet) is reported, not fatal
        try:
            sp, _ = model_space(base_space, base_space.read(base_space.base), [c])
            m = runs[0]
            mod = Model(sp.validated(0.5 * (sp.lo + sp.hi)), m.road, x_range=(float(m.x.min()), float(m.x.max())))
            f1 = mod.simulate(m.x, m.z, m.t).fz
            f2 = mod.simulate(m.x, m.z, 2.0 * m.t).fz      # the same path at half the speed
            rate_dependent[c.name] = bool(np.max(np.abs(f1 - f2)) > 1e-6 * np.max(np.abs(f1)))
            usable.append(c)
        except Exception as e:  # noqa: BLE001 - any failure of an effect's code
            warnings.append(f"candidate {c.label} left out: {' '.join(str(e).split())}")
    cands = usable
    one_speed = len(plan.speed_groups) < 2
    nuisance = [Nuisance(m.t, m.x, g.centre if (g is not None and symmetric) else None,
                         mir.inside if mir.valid else None) for m, g, mir in zip(runs, geoms, mirrors)]
    prob = Problem(runs, nuisance, base_space.base, mirrors)
    token = register(prob)
    everyone = tuple(range(len(runs)))
    in_sample = plan.scoring == "in_sample"
    folds: list[Fold] = plan.scoring_folds + plan.speed_folds
    w_sym = SYM_WEIGHT if symmetric else None
    n_tasks = 4 + 2 * options.max_effects
    try:
        with Pool(options.workers) as pool, Progress(n_tasks, "diagnose", enabled=options.progress) as bar:
            # 2. baseline on all runs and in every fold
            u0 = base_space.read(base_space.base)
            u_b, eps_b, nfev_b = fit(token, base_space, everyone, u0, budgets["baseline"], options.seed,
                                     de_free=tuple(range(len(base_space))), mapper=pool.mapper())
            baseline = ModelFit((), base_space, u_b, eps_b, nfev_b)
            timing["baseline"] = time.monotonic() - t0
            bar.update(1, f"baseline eps {eps_b:.3f} %")

            def run_folds(fits: list[ModelFit], space_of, weight: float | None, budget: Budget) -> None:
                tasks, owners = [], []
                for fm in fits:
                    for f in folds:
                        tasks.append(FoldTask(token, space_of(fm, f), f.train, f.heldout,
                                              fm.u, budget, options.seed, weight))
                        owners.append((fm, f))
                outs = pool.map(_fold_task, tasks) if tasks else []
                for (fm, f), (u, eps, res, n) in zip(owners, outs):
                    (fm.scoring if f.kind == plan.scoring_kind else fm.speed).update(res)
                    fm.nfev += n
                    fm.fold_u[f.label] = u
                    fm.folds.append({"fold": f.label, "train_error_pct": eps})
                if in_sample:
                    for fm in fits:
                        p = fm.space.params(fm.u)
                        fm.scoring = {j: prob.residual(j, p) for j in everyone}

            t1 = time.monotonic()
            run_folds([baseline], lambda fm, f: fm.space, None, budgets["fold"])
            timing["baseline_folds"] = time.monotonic() - t1
            bar.update(1, "baseline folds")
            # 3. phases and noise from the baseline on all runs
            p_b = base_space.params(u_b)
            data: list[RunData] = []
            for i, m in enumerate(runs):
                rm = prob.run_model(i)
                rm.model.set_params(p_b)
                sim = rm.model.simulate(m.x, m.z, m.t)
                segs = segment_run(m.x, sim.plane.deflection)
                nu = prob.nuisance[i]
                res = nu.project(m.fz - sim.fz)
                off, slope = nu.coefficients(m.fz - sim.fz)
                data.append(RunData(m.name, m.load_n, m.speed_mps, m.x, m.t, m.fz, segs,
                                    segment_labels(segs, m.x.size), estimate_noise(res, segs), mirrors[i],
                                    baseline_fit=m.fz - res,
                                    drift=(off, slope * float(nu.tau[-1] - nu.tau[0])),
                                    centre=geoms[i].centre if geoms[i] is not None else None))
            infos = {i: att.RunInfo(d.mirror, d.noise, d.labels, float(d.fz @ d.fz), prob.nuisance[i])
                     for i, d in enumerate(data)}

            # 4.-6. attribution fits: effects alone on the baseline's geometry, asymmetric part first
            def attribute(specs: list[tuple[tuple[Candidate, ...], np.ndarray, tuple[int, ...]]]) -> list[ModelFit]:
                tasks = [GlobalTask(token, _attr_space(base_space, u_b, terms), everyone, u, budgets["candidate"],
                                    options.seed, free, w_sym) for terms, u, free in specs]
                outs = pool.map(_global_task, tasks)
                fits = [ModelFit(terms, task.space, u, eps, n)
                        for (terms, _, _), task, (u, eps, n) in zip(specs, tasks, outs)]
                run_folds(fits, lambda fm, f: _attr_space(base_space, baseline.fold_u[f.label], fm.terms),
                          w_sym, budgets["fold"])
                bar.update(1, "attribution fits")
                return fits

            verdicts: dict[str, tuple[att.Test, att.Test | None, att.Verdict]] = {}

            def judge_all(ref: ModelFit, fits: list[ModelFit]) -> None:
                for fm in fits:
                    k = fm.terms[-1].n_params
                    test = att.compare(infos, ref.scoring, fm.scoring, k)
                    speed = att.compare(infos, ref.speed, fm.speed, k) if plan.speed_folds else None
                    verdicts[fm.label] = (test, speed, att.judge(test, speed, in_sample))

            def versus(a: ModelFit, b: ModelFit) -> att.Test:
                """b's advantage over a (scoring and speed folds together)."""
                ts = [att.compare(infos, a.scoring, b.scoring, 0)]
                if plan.speed_folds:
                    ts.append(att.compare(infos, a.speed, b.speed, 0))
                return att.combine(ts)

            t1 = time.monotonic()
            attr_singles = attribute([((c,), np.array(c.zero), tuple(range(c.n_params))) for c in cands])
            judge_all(baseline, attr_singles)
            chosen_attr = baseline
            tried: dict[str, ModelFit] = {f.label: f for f in attr_singles}
            steps: list[dict[str, Any]] = []
            ambiguous: list[list[str]] = []
            notes: list[str] = []
            pool_fits = attr_singles
            while pool_fits:
                best_by_name: dict[str, ModelFit] = {}
                for fm in pool_fits:
                    nm = fm.terms[-1].name
                    if nm not in best_by_name or verdicts[fm.label][2].score > verdicts[best_by_name[nm].label][2].score:
                        best_by_name[nm] = fm
                for nm, fm in best_by_name.items():
                    if not verdicts[fm.label][2].significant:
                        continue
                    for o in (o for o in pool_fits if o.terms[-1].name == nm and o is not fm):
                        t = versus(o, fm)
                        hard = att.indistinguishable(t, verdicts[fm.label][2].score)
                        notes.append(f"{nm}: variant {fm.terms[-1].variant} preferred over {o.terms[-1].variant} "
                                     f"(z {t.z:.1f})" + (", but the data hardly tell them apart" if hard else ""))
                sig = sorted((fm for fm in best_by_name.values() if verdicts[fm.label][2].significant),
                             key=lambda fm: -verdicts[fm.label][2].score)
                step: dict[str, Any] = {
                    "reference": chosen_attr.label,
                    "tried": [{"model": fm.label, "z": verdicts[fm.label][0].z,
                               "speed_z": verdicts[fm.label][1].z if verdicts[fm.label][1] is not None else None,
                               "explained_share": verdicts[fm.label][0].rel,
                               "significant": verdicts[fm.label][2].significant,
                               "reasons": verdicts[fm.label][2].reasons} for fm in pool_fits],
                    "chosen": sig[0].terms[-1].name if sig else None}
                steps.append(step)
                if not sig:
                    break
                best = sig[0]
                for other in sig[1:]:
                    # one speed only: a rate-dependent and a rate-independent term are told apart
                    # by the shape of their asymmetry alone, which the issue does not trust
                    rate_pair = one_speed and (rate_dependent.get(best.terms[-1].name)
                                               != rate_dependent.get(other.terms[-1].name))
                    if rate_pair or att.indistinguishable(versus(other, best), verdicts[best.label][2].score):
                        pair = [best.terms[-1].name, other.terms[-1].name]
                        if pair not in ambiguous:
                            ambiguous.append(pair)
                chosen_attr = best
                remaining = [c for c in cands if c.name not in chosen_attr.names]
                if not remaining or len(chosen_attr.terms) >= options.max_effects:
                    break
                specs = []
                for c in remaining:
                    terms = chosen_attr.terms + (c,)
                    u = np.concatenate([chosen_attr.u, np.array(c.zero)])
                    specs.append((terms, u, tuple(range(len(chosen_attr.u), len(u)))))
                pool_fits = attribute(specs)
                tried.update({f.label: f for f in pool_fits})
                judge_all(chosen_attr, pool_fits)
            timing["attribution"] = time.monotonic() - t1

            # 7. prediction fits: cam and effects together on the whole residual, from the attribution
            t1 = time.monotonic()
            def predict(attr: list[ModelFit]) -> list[ModelFit]:
                specs = []
                for a in attr:
                    sp, u = model_space(base_space, u_b, a.terms)
                    u[len(base_space):] = a.u
                    specs.append((a.terms, sp, u))
                tasks = [GlobalTask(token, sp, everyone, u, Budget(de_maxiter=0, ls_nfev=budgets["candidate"].ls_nfev),
                                    options.seed, ()) for _, sp, u in specs]
                outs = pool.map(_global_task, tasks)
                fits = [ModelFit(terms, sp, u, eps, n) for (terms, sp, _), (u, eps, n) in zip(specs, outs)]
                run_folds(fits, lambda fm, f: fm.space, None, budgets["fold"])
                return fits

            def pooled(fm: ModelFit) -> float:
                num = sum(float(r @ r) for r in fm.scoring.values())
                den = sum(float(runs[j].fz @ runs[j].fz) for j in fm.scoring)
                return float(np.sqrt(num / den) * 100.0) if den > 0 else float("inf")

            def better(joint: ModelFit, attr: ModelFit) -> ModelFit:
                """The fit of a term set that predicts the held-out runs better (the joint fit
                can trade the asymmetric part for the geometry's symmetric misfit)."""
                return joint if pooled(joint) <= pooled(attr) else attr

            want = list(attr_singles) + ([chosen_attr] if len(chosen_attr.terms) > 1 else [])
            predicted = predict(want)
            for fm in predicted:
                fm.kind = "joint"
            singles = [better(j, a) for j, a in zip(predicted, attr_singles)]
            if not chosen_attr.terms:
                chosen = baseline
            elif len(chosen_attr.terms) == 1:
                chosen = singles[attr_singles.index(chosen_attr)]
            else:
                chosen = better(predicted[-1], chosen_attr)
            timing["prediction"] = time.monotonic() - t1
            bar.update(1, "prediction fits")
            # signatures
            p_c = chosen.space.params(chosen.u)
            for i, (m, d) in enumerate(zip(runs, data)):
                d.extended_fit = m.fz - prob.residual(i, p_c)
                d.signatures = {"measured": signatures(m.fz, m.t, d.segments, d.noise.sigma_eff),
                                "baseline": signatures(d.baseline_fit, m.t, d.segments),
                                "extended": signatures(d.extended_fit, m.t, d.segments)}
            bar.update(1, "done")
    finally:
        unregister(token)
    timing["total"] = time.monotonic() - t0
    result = DiagnosisResult(data, excluded, plan, baseline, singles, verdicts, steps, chosen, ambiguous, notes,
                             warnings, timing, options, start, symmetric)
    result.attribution = tried
    result.rate_dependent = rate_dependent
    for st in steps:
        for tr in st["tried"]:
            f = tried.get(tr["model"])
            tr["attribution_heldout_error_pct"] = result.error_pct(f) if f is not None else None
    return result
