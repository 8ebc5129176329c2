"""Step 4 of a diagnosis (engine.py): the attribution fits, their verdicts and the forward
selection of effects (attribution.py has the rules), as a part of the ``Diagnosis`` class."""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from . import attribution as att
from .candidates import Candidate
from .result import ModelFit
from .stats import block_bootstrap_p
from .tasks import GlobalTask, attr_space, global_task

Verdicts = dict[str, tuple[att.Test, att.Test | None, att.Verdict]]
AttrSpec = tuple[tuple[Candidate, ...], np.ndarray, tuple[int, ...]]


class Selection:
    """The attribution and selection steps; the state (runs, folds, pool, baseline) is the
    ``Diagnosis``'s, which this class is a base of."""

    verdicts: Verdicts
    pvalues: dict[str, float]
    token: int
    pool: Any
    bar: Any

    # -- 4. attribution and forward selection -----------------------------------------------
    def attribute(self, specs: list[AttrSpec]) -> list[ModelFit]:
        """Effects alone on the baseline's geometry (asymmetric part first), then in every fold."""
        tasks = [
            GlobalTask(
                self.token,
                attr_space(self.base_space, self.u_b, terms),
                self.everyone,
                u,
                self.budgets["candidate"],
                self.options.seed,
                free,
                self.w_attr,
            )
            for terms, u, free in specs
        ]
        outs = self.pool.map(global_task, tasks)
        fits = [ModelFit(terms, task.space, u, eps, n) for (terms, _, _), task, (u, eps, n) in zip(specs, tasks, outs)]
        self.run_folds(
            fits,
            lambda fm, f: attr_space(self.base_space, self.baseline.fold_u[f.label], fm.terms),
            self.w_attr,
            self.budgets["fold"],
        )
        self.bar.update(1, "attribution fits")
        return fits

    def judge_all(self, ref: ModelFit, fits: list[ModelFit]) -> None:
        """Each fit against ``ref``, priced by the parameters of the terms it adds to ``ref``'s."""
        for fm in fits:
            k = sum(t.n_params for t in fm.terms[len(ref.terms) :])
            test = att.compare(self.infos, ref.scoring, fm.scoring, k)
            speed = att.compare(self.infos, ref.speed, fm.speed, k) if self.plan.speed_folds else None
            self.verdicts[fm.label] = (test, speed, att.judge(test, speed, self.in_sample))
            self.pvalues[fm.label] = block_bootstrap_p(
                att.block_gains(self.infos, ref.scoring, fm.scoring, "anti"), seed=self.options.seed
            )

    def versus(self, a: ModelFit, b: ModelFit) -> att.Test:
        """b's advantage over a (scoring and speed folds together)."""
        ts = [att.compare(self.infos, a.scoring, b.scoring, 0)]
        if self.plan.speed_folds:
            ts.append(att.compare(self.infos, a.speed, b.speed, 0))
        return att.combine(ts)

    def select(self) -> None:
        """Forward selection: the best significant effect, then every remaining one refit on
        top of it, until none is significant (or ``max_effects``); variant notes, ambiguous pairs."""
        self.attr_singles = attr_singles = self.attribute(
            [((c,), np.array(c.zero), tuple(range(c.n_params))) for c in self.cands]
        )
        self.judge_all(self.baseline, attr_singles)
        verdicts = self.verdicts
        chosen_attr = self.baseline
        self.tried: dict[str, ModelFit] = {f.label: f for f in attr_singles}
        self.steps: list[dict[str, Any]] = []
        self.ambiguous: list[list[str]] = []
        self.notes: list[str] = []
        pool_fits = attr_singles
        self.paired = False
        while pool_fits:
            n_ref = len(chosen_attr.terms)

            def added(fm: ModelFit, n_ref: int = n_ref) -> str:
                return "+".join(t.name for t in fm.terms[n_ref:])  # the effect(s) this step adds

            best_by_name: dict[str, ModelFit] = {}
            for fm in pool_fits:
                nm = added(fm)
                if nm not in best_by_name or verdicts[fm.label][2].score > verdicts[best_by_name[nm].label][2].score:
                    best_by_name[nm] = fm
            self.note_variants(pool_fits, best_by_name, added)
            sig = sorted(
                (fm for fm in best_by_name.values() if verdicts[fm.label][2].significant),
                key=lambda fm: -verdicts[fm.label][2].score,
            )
            self.steps.append(
                {
                    "reference": chosen_attr.label,
                    "tried": [
                        {
                            "model": fm.label,
                            "z": verdicts[fm.label][0].z,
                            "speed_z": verdicts[fm.label][1].z if verdicts[fm.label][1] is not None else None,
                            "explained_share": verdicts[fm.label][0].rel,
                            "significant": verdicts[fm.label][2].significant,
                            "reasons": verdicts[fm.label][2].reasons,
                        }
                        for fm in pool_fits
                    ],
                    "chosen": added(sig[0]) if sig else None,
                }
            )
            if not sig and not chosen_attr.terms and not self.paired:
                pool_fits = self.rate_mixed_pairs(pool_fits)
                if pool_fits:
                    continue
            if not sig:
                break
            best = sig[0]
            self.note_ambiguous(best, sig[1:])
            chosen_attr = best
            remaining = [c for c in self.cands if c.name not in chosen_attr.names]
            if not remaining or len(chosen_attr.terms) >= self.options.max_effects:
                break
            specs: list[AttrSpec] = []
            for c in remaining:
                terms = chosen_attr.terms + (c,)
                u = np.concatenate([chosen_attr.u, np.array(c.zero)])
                specs.append((terms, u, tuple(range(len(chosen_attr.u), len(u)))))
            pool_fits = self.attribute(specs)
            self.tried.update({f.label: f for f in pool_fits})
            self.judge_all(chosen_attr, pool_fits)
        self.chosen_attr = chosen_attr

    def rate_mixed_pairs(self, singles: list[ModelFit]) -> list[ModelFit]:
        """Where no single effect is significant but a rate-dependent and a rate-independent one
        each fail on the speed folds alone, the two together: fitted at one speed, a rate-
        independent term takes up the rate-dependent effect's share there and misses it at the
        other speed (and the other way round), so neither passes alone when both are present.
        Each such pair (the best variant of each effect) is fitted and judged against the
        baseline like a single; returns the pair fits (empty when there is no such pair)."""
        self.paired = True
        if not self.plan.speed_folds or self.options.max_effects < 2:
            return []
        speed_only: dict[str, ModelFit] = {}
        for fm in singles:
            v = self.verdicts[fm.label][2]
            if v.reasons and all(r.startswith("does not generalise across speed") for r in v.reasons):
                nm = fm.terms[-1].name
                if nm not in speed_only or v.score > self.verdicts[speed_only[nm].label][2].score:
                    speed_only[nm] = fm
        rd = [f for n, f in speed_only.items() if self.rate_dependent.get(n)]
        ri = [f for n, f in speed_only.items() if not self.rate_dependent.get(n)]
        specs: list[AttrSpec] = []
        for a in ri:
            for b in rd:
                terms = a.terms + b.terms
                specs.append((terms, np.concatenate([a.u, b.u]), tuple(range(len(a.u) + len(b.u)))))
        if not specs:
            return []
        fits = self.attribute(specs)
        self.tried.update({f.label: f for f in fits})
        self.judge_all(self.baseline, fits)
        self.notes.append(
            "no single effect generalised across speed while "
            + ", ".join(f.label for f in ri + rd)
            + " failed on that alone: tried rate-dependent and rate-independent pairs"
        )
        return fits

    def note_variants(
        self, pool_fits: list[ModelFit], best_by_name: dict[str, ModelFit], added: Callable[[ModelFit], str]
    ) -> None:
        """Which variant of a significant effect the data prefer, and how clearly."""
        for nm, fm in best_by_name.items():
            if not self.verdicts[fm.label][2].significant:
                continue
            n = len(nm.split("+"))
            for o in (o for o in pool_fits if added(o) == nm and o is not fm):
                t = self.versus(o, fm)
                hard = att.indistinguishable(t, self.verdicts[fm.label][2].score)
                va = "+".join(x.variant for x in fm.terms[-n:])
                vb = "+".join(x.variant for x in o.terms[-n:])
                self.notes.append(
                    f"{nm}: variant {va} preferred over {vb} "
                    f"(z {t.z:.1f})" + (", but the data hardly tell them apart" if hard else "")
                )

    def note_ambiguous(self, best: ModelFit, others: list[ModelFit]) -> None:
        for other in others:
            # the effects the two differ in (the last term of each; in a pair step, the member
            # that is not shared)
            a = [n for n in best.names if n not in other.names] or [best.terms[-1].name]
            b = [n for n in other.names if n not in best.names] or [other.terms[-1].name]
            # one speed only: a rate-dependent and a rate-independent term are told apart
            # by the shape of their asymmetry alone, which the issue does not trust
            rate_pair = self.one_speed and (self.rate_dependent.get(a[0]) != self.rate_dependent.get(b[0]))
            if rate_pair or att.indistinguishable(self.versus(other, best), self.verdicts[best.label][2].score):
                pair = [a[0], b[0]]
                if pair not in self.ambiguous:
                    self.ambiguous.append(pair)
