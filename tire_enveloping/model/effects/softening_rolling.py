"""Rolling stress softening (``softening.variant: rolling``): the Mullins memory travels with
the rubber (thesis App. C: the memory belongs to the element that was deflected).

Material points. The tread is a ring of N = round(2 pi R0 / 1 mm) material points at arc
s_j = j ds, ds = 2 pi R0 / N. Rolling without slip, a tread point touches the road where it
is laid down, so the point with arc s (mod 2 pi R0) is the contact centre when the wheel
centre is at x = s, and the contact patch holds the points with

    |s_j - x| <= a_c,     a_c = R0 (q_Ra2 rho/R0 + q_Ra1 sqrt(rho/R0))          (eq. 5.1)

a_c of the current deflection rho: with the default fixed-point loop it is exactly the
plane's contact_half_length; it needs R0, q_Ra1 and q_Ra2, so this variant is built with the
tyre parameters (``Softening(params, tire=...)``). The revolution uses R0, not the effective
rolling radius (about 1 % shorter), which only matters for a second hit a revolution later.

Memory per point. Every point keeps the memory of App. E.1 (N_t, D_kz, intercept d, the
largest deflection of its ended cycles and of its current one). The deflection a point
experiences is the contact deflection rho while it is in the patch; outside the patch its
history pauses (a revolution on a flat road is not a cycle). Cycle starts are the valleys of
rho, found by the same detector and deadband as ``global``. A valley starts a new cycle for
the points in the patch that saw the fall into it, i.e. whose largest rho since they entered
(within the cycle) exceeds the valley by more than the deadband (with deadband 0: points in
the patch at the three samples of E.1's rule); points that entered on the way down or in the
valley keep their cycle (a point that entered on the flat road before a cleat sees no valley
at the cleat's onset, though the tyre's deflection does after an earlier cleat). Each point
that starts a cycle applies eq. 4.10 with its own maxima: N_t += 1, or N_t = 2 and
D_kz = k_z,old / s(1) when the largest rho it saw in the patch during the cycle just ended
exceeds the maxima of all its earlier cycles. This is each point's own E.1 detector whenever
its valleys are the tyre's; it can miss a valley of its own that the tyre's detector, still
rising, does not see (only at the patch edge, where the weight is ~0).

Force. Point j carries f_j = g_j F0 + d_j, g_j = k_z,j / k_z0 (k_z0 = s(1) D_kz0, the virgin
stiffness), F0 = F_in (``form: nested``) or k_z0 rho (``form: thesis``); d_j moves at the
point's cycle start so that f_j is continuous there (App. E.1). The patch force is the mean
over the patch weighted by a parabolic contact pressure:

    F = sum_j w_j f_j / sum_j w_j = <g> F0 + <d>,     w_j = 1 - ((s_j - x) / a_c)^2

The weights vanish at the patch edges, so points entering and leaving do not make the force
jump. A virgin patch has g = 1, d = 0: F = F0 exactly (= F_in in the nested form, for any
history when B = 0). Once the cleat's rubber has rolled out of the patch, fresh rubber
carries the load and the force returns to the baseline: no lasting residual force, unlike
``global``; the softened points come back into the patch a revolution later with their
memory. Stiffness <g> k_in (nested) or <g> k_z0 (thesis), at frozen memory and patch.
Published state: cycle_count = <N_t>, stiffness_scale = <D_kz> (same weights).

Recovery (``softening.recovery_time`` tau > 0): each point's memory decays as in ``global``,
by exp(-(t - t_j) / tau) since its last cycle start t_j (applied lazily, when read); so does
the largest deflection of its unfinished cycle (unlike ``global``), so a recovered point that
comes round again sees no valley: it hits the next cleat as virgin rubber. (A finished
patch visit's maximum decays from when it is folded into the point: when the point leaves,
or at a valley it takes no part in.)

Cost. The memory changes only at cycle starts. Without recovery, prefix sums over the arc of
each memory quantity times 1, j, j^2 are rebuilt then (O(N) numpy, ~0.1 ms), and the
parabolic-weighted sum over the patch is a closed form of three of them per quantity: a
tick costs O(1),
however fragmented the memory (a rough road, many valleys). With recovery the memory decays
nonlinearly in time, so it is kept as runs of equal points with closed-form weight sums:
O(runs in the patch) per tick. The largest deflection a point saw since it entered is
answered from a monotonic stack of the deflections since the last cycle start (suffix
maxima), folded into the point when it leaves. A cycle start costs ~0.1-0.3 ms: with
deadband 0 on a noisy deflection nearly every sample is one (as it is a cycle for ``global``).
``apply`` runs the stepper sample by sample (same numbers by construction).
"""

from __future__ import annotations

import math
from bisect import bisect_left

import numpy as np

from ..core_params import TireParams
from ..paramspec import ParameterError
from ..road import RoadProfile
from .base import EffectTrace
from .softening_base import SofteningParams, SofteningVariant, ValleyDetector

GRID_STEP = 1e-3  # [m] arc spacing of the material points (about; 2 pi R0 / N exactly)
STACK_LIMIT = 4096  # fold the suffix-maximum stack into the points beyond this length
_NEG = -math.inf
_Run = tuple[int, int, float, float, float, float, float]  # equal points j0..j1: g, d, m, dkz, tref


def _wsum(p: int, q: int, c: float, alpha2: float) -> float:
    """sum_{J=p..q} (1 - alpha2 (J - c)^2): the parabolic weights of grid points p..q."""
    n = q - p + 1
    u0 = p - c
    s2 = n * u0 * u0 + u0 * n * (n - 1) + (n - 1) * n * (2 * n - 1) / 6.0
    return n - alpha2 * s2


class RollingSofteningStepper:
    """One tick of the rolling softening; ``RollingSoftening.apply`` runs exactly this."""

    def __init__(self, p: SofteningParams, tire: TireParams) -> None:
        self.p = p
        self.nested = p.form == "nested"
        self.identity = self.nested and p.b == 0.0  # s(N) constant: F = F_in exactly
        self.s1 = p.s(1.0)
        self.d0 = p.d_kz if p.d_kz > 0.0 else 1.0  # nested form: only ratios matter
        self.kv = self.s1 * self.d0  # virgin stiffness k_z0
        self.tau = p.recovery_time
        r0 = tire.unloaded_radius
        self.r0, self.q1, self.q2 = r0, tire.q_ra1, tire.q_ra2
        circ = 2.0 * math.pi * r0
        self.n = max(16, int(round(circ / GRID_STEP)))
        self.ds = circ / self.n
        self.a_max = 0.5 * (self.n - 3) * self.ds  # the patch never wraps onto itself
        self.h = self.n // 2  # origin of the moments (precision)
        self.det = ValleyDetector(p.deadband)  # the ``global`` variant's detector
        self.reset()

    # ---------------------------------------------------------------- state
    def reset(self) -> None:
        n = self.n
        self.m = np.ones(n)  # N_t per point
        self.dkz = np.full(n, self.d0)  # D_kz per point
        self.d = np.zeros(n)  # intercept per point [N]
        self.gmax = np.zeros(n)  # largest deflection of the ended cycles [m]
        self.tref = np.zeros(n)  # time of the last cycle start (recovery)
        self.cm = np.zeros(n)  # largest rho of finished patch visits this cycle (0: none)
        self.tcm = np.zeros(n)  # ... as of this time (recovery)
        self.entry = np.zeros(n, dtype=np.int64)  # tick of the latest entry into the patch
        self.touched = np.zeros(n, dtype=bool)
        self.runs: list[_Run] = []  # recovery: (j0, j1, g, d, m, dkz, tref), sorted, disjoint
        self.run_ends: list[int] = []
        self.pre: np.ndarray | None = None  # no recovery: prefix sums of (g-1, d, N-1, D-D0) x j^0..2
        self.tpre: list[int] = []  # ... and of the touched points
        self.st_t: list[int] = []  # suffix-maximum stack: ticks (ascending) ...
        self.st_v: list[float] = []  # ... and deflections (strictly decreasing)
        self.det.reset()
        self.i = 0
        self.patch: tuple[int, int] | None = None  # unwrapped grid range in the patch
        self.cycle_count, self.stiffness_scale = 1.0, self.d0

    def state(self) -> dict[str, float]:
        return {"cycle_count": self.cycle_count, "stiffness_scale": self.stiffness_scale}

    def set_road(self, road: RoadProfile) -> None:
        """Nothing to do: this variant does not read the road (a_c comes from rho)."""

    # ---------------------------------------------------------------- helpers
    def _segments(self, j_lo: int, j_hi: int) -> list[tuple[int, int, int]]:
        """Unwrapped range J = j_lo..j_hi as storage ranges (j0, j1, offset J - j)."""
        n = self.n
        off = (j_lo // n) * n
        a0 = j_lo - off
        b0 = j_hi - off
        if b0 < n:
            return [(a0, b0, off)]
        return [(a0, n - 1, off), (0, b0 - n, off + n)]

    def _query(self, e: int) -> float:
        """Largest rho over the stack's ticks >= e (-inf if none)."""
        k = bisect_left(self.st_t, e)
        return self.st_v[k] if k < len(self.st_v) else _NEG

    def _enter(self, j_lo: int, j_hi: int) -> None:
        for a, b, _ in self._segments(j_lo, j_hi):
            self.entry[a : b + 1] = self.i

    def _leave(self, j_lo: int, j_hi: int, t: float) -> None:
        """Points leaving the patch: fold their visit's largest rho into cm."""
        tau, cm = self.tau, self.cm
        for a, b, _ in self._segments(j_lo, j_hi):
            if b - a >= 8:
                self._fold_into(np.arange(a, b + 1), t)
                continue
            for j in range(a, b + 1):  # the usual case: a point or two per tick
                v = self._query(int(self.entry[j]))
                c = float(cm[j])
                if tau > 0.0:
                    c *= math.exp(-max(t - float(self.tcm[j]), 0.0) / tau)
                    self.tcm[j] = t
                cm[j] = v if v > c else c

    def _query_array(self, e: np.ndarray) -> np.ndarray:
        if not self.st_v:
            return np.full(e.size, _NEG)
        v = np.append(np.asarray(self.st_v), _NEG)
        return v[np.searchsorted(np.asarray(self.st_t), e, side="left")]

    def _present(self) -> np.ndarray:
        """Storage indices of the points in the patch."""
        assert self.patch is not None
        segs = self._segments(*self.patch)
        return np.concatenate([np.arange(a, b + 1) for a, b, _ in segs])

    def _seen(self, idx: np.ndarray, t: float) -> np.ndarray:
        """Largest rho points idx saw in the patch in their current cycle, as of time t (the
        finished visits decay with the recovery, like the maxima of the ended cycles)."""
        cm = self.cm[idx]
        if self.tau > 0.0:
            cm = cm * np.exp(-np.maximum(t - self.tcm[idx], 0.0) / self.tau)
        seen: np.ndarray = np.maximum(cm, self._query_array(self.entry[idx]))
        return seen

    def _fold_into(self, idx: np.ndarray, t: float) -> None:
        """Move the current visit of points idx into cm (exact; they re-enter at the next tick)."""
        self.cm[idx] = self._seen(idx, t)
        self.tcm[idx] = t
        self.entry[idx] = self.i + 1

    def _fold(self, t: float) -> None:
        """Fold every present point and empty the stack (bounds its length)."""
        if self.patch is not None:
            self._fold_into(self._present(), t)
        self.st_t.clear()
        self.st_v.clear()

    def _decayed(self, idx: np.ndarray, t: float) -> tuple[np.ndarray, ...]:
        """(m, dkz, d, gmax) of points idx at time t, with the recovery since their tref."""
        m, dkz, d, gmax = self.m[idx], self.dkz[idx], self.d[idx], self.gmax[idx]
        if self.tau > 0.0:
            f = np.exp(-np.maximum(t - self.tref[idx], 0.0) / self.tau)
            m = 1.0 + (m - 1.0) * f
            dkz = self.d0 + (dkz - self.d0) * f
            d = d * f
            gmax = gmax * f
        return m, dkz, d, gmax

    def _new_cycle(self, t: float, f0: float, present: np.ndarray, takes: np.ndarray) -> None:
        """A valley: eq. 4.10 for every point in the patch that saw the fall, each with its
        own maxima; the others keep their cycle (their maxima folded, the stack emptied)."""
        p = self.p
        rest = present[~takes]
        if rest.size:
            self._fold_into(rest, t)
        idx = present[takes]
        if not idx.size:
            self.st_t.clear()
            self.st_v.clear()
            return
        cmax = self._seen(idx, t)
        m, dkz, d, gmax = self._decayed(idx, t)
        k_old = (p.a - p.b * np.tanh(m * p.c)) * dkz
        f_old = k_old / self.kv * f0 + d
        reset = cmax > gmax
        m = np.where(reset, 2.0, m + 1.0)
        dkz = np.where(reset, k_old / self.s1, dkz)
        k_new = (p.a - p.b * np.tanh(m * p.c)) * dkz
        self.m[idx], self.dkz[idx] = m, dkz
        self.d[idx] = f_old - k_new / self.kv * f0
        self.gmax[idx] = np.maximum(gmax, cmax)
        self.tref[idx] = t
        self.cm[idx] = 0.0
        self.touched[idx] = True
        self.st_t.clear()
        self.st_v.clear()
        self._rebuild()

    def _rebuild(self) -> None:
        """After a cycle start: prefix sums of the memory (no recovery) or its runs."""
        if self.tau > 0.0:
            self._rebuild_runs()
            return
        p = self.p
        v = np.stack(
            ((p.a - p.b * np.tanh(self.m * p.c)) * self.dkz / self.kv - 1.0, self.d, self.m - 1.0, self.dkz - self.d0)
        )
        v[:, ~self.touched] = 0.0
        j = np.arange(self.n, dtype=float) - self.h
        mom = np.concatenate((v, v * j, v * (j * j))).T  # (N, 12): q, q j, q j^2
        self.pre = np.zeros((self.n + 1, 12))
        np.cumsum(mom, axis=0, out=self.pre[1:])
        self.tpre = np.concatenate(([0], np.cumsum(self.touched))).tolist()

    def _rebuild_runs(self) -> None:
        """Runs of consecutive touched points with equal memory."""
        tch = self.touched
        chg = np.empty(self.n, dtype=bool)
        chg[0] = True
        chg[1:] = (
            (self.m[1:] != self.m[:-1])
            | (self.dkz[1:] != self.dkz[:-1])
            | (self.d[1:] != self.d[:-1])
            | (self.tref[1:] != self.tref[:-1])
            | (tch[1:] != tch[:-1])
        )
        starts = np.flatnonzero(chg)
        ends = np.append(starts[1:] - 1, self.n - 1)
        keep = tch[starts]
        starts, ends = starts[keep].tolist(), ends[keep].tolist()
        p = self.p
        runs = []
        for a, b in zip(starts, ends):
            m, dkz = float(self.m[a]), float(self.dkz[a])
            g = (p.a - p.b * math.tanh(m * p.c)) * dkz / self.kv
            runs.append((a, b, g, float(self.d[a]), m, dkz, float(self.tref[a])))
        self.runs = runs
        self.run_ends = ends

    # ---------------------------------------------------------------- tick
    def step(self, rho: float, x: float, t: float, fz: float, kz: float, z: float = math.nan) -> tuple[float, float]:
        a = self.q2 * rho + self.q1 * math.sqrt(rho * self.r0) if rho > 0.0 else 0.0
        if a > self.a_max:
            a = self.a_max
        ds = self.ds
        new = None
        if a > 0.0:
            lo, hi = math.ceil((x - a) / ds), math.floor((x + a) / ds)
            if lo <= hi:
                new = (lo, hi)
        old = self.patch
        if new != old:
            if old is not None and new is not None and new[0] <= old[1] and old[0] <= new[1]:
                if old[0] < new[0]:
                    self._leave(old[0], new[0] - 1, t)
                if new[1] < old[1]:
                    self._leave(new[1] + 1, old[1], t)
                if new[0] < old[0]:
                    self._enter(new[0], old[0] - 1)
                if old[1] < new[1]:
                    self._enter(old[1] + 1, new[1])
            else:
                if old is not None:
                    self._leave(old[0], old[1], t)
                if new is not None:
                    self._enter(*new)
            self.patch = new
        det = self.det
        valley = det._r1 if det.deadband == 0.0 else det._ext  # the valley, if this sample ends it
        fired = det.update(rho) and new is not None
        if fired:  # who saw the fall (history up to the previous sample)
            idx = self._present()
            seen = self._seen(idx, t)
            takes = seen > valley + det.deadband
        sv = self.st_v
        if new is None:  # nobody in the patch: nobody will ask about these ticks
            sv.clear()
            self.st_t.clear()
        else:
            while sv and sv[-1] <= rho:
                sv.pop()
                self.st_t.pop()
            sv.append(rho)
            self.st_t.append(self.i)
        f0 = fz if self.nested else self.kv * rho
        if fired:
            self._new_cycle(t, f0, idx, takes)
        elif len(sv) > STACK_LIMIT:
            self._fold(t)
        self.i += 1

        g_mean, d_mean, m_mean, dk_mean = 1.0, 0.0, 1.0, self.d0
        if new is not None and self.pre is not None:
            c = x / ds
            alpha2 = (ds / a) ** 2
            sg = sd = sm = sk = 0.0
            hit = False
            tpre, pre = self.tpre, self.pre
            for j0, j1, off in self._segments(*new):
                if tpre[j1 + 1] == tpre[j0]:
                    continue  # only virgin rubber here
                q = (pre[j1 + 1] - pre[j0]).tolist()
                cc = c - off - self.h  # sum q w = S0 - alpha2 (S2 - 2 cc S1 + cc^2 S0)
                sg += q[0] - alpha2 * (q[8] - 2.0 * cc * q[4] + cc * cc * q[0])
                sd += q[1] - alpha2 * (q[9] - 2.0 * cc * q[5] + cc * cc * q[1])
                sm += q[2] - alpha2 * (q[10] - 2.0 * cc * q[6] + cc * cc * q[2])
                sk += q[3] - alpha2 * (q[11] - 2.0 * cc * q[7] + cc * cc * q[3])
                hit = True
            if hit:
                wt = _wsum(new[0], new[1], c, alpha2)
                if wt > 0.0:
                    g_mean, d_mean = 1.0 + sg / wt, sd / wt
                    m_mean, dk_mean = 1.0 + sm / wt, self.d0 + sk / wt
        elif new is not None and self.runs:
            c = x / ds
            alpha2 = (ds / a) ** 2
            sg = sd = sm = sk = 0.0
            hit = False
            p, tau = self.p, self.tau
            runs, ends = self.runs, self.run_ends
            for j0, j1, off in self._segments(*new):
                k = bisect_left(ends, j0)
                while k < len(runs) and runs[k][0] <= j1:
                    r0_, r1_, g, d, m, dkz, tref = runs[k]
                    w = _wsum(max(r0_, j0) + off, min(r1_, j1) + off, c, alpha2)
                    if tau > 0.0:
                        f = math.exp(-max(t - tref, 0.0) / tau)
                        m = 1.0 + (m - 1.0) * f
                        dkz = self.d0 + (dkz - self.d0) * f
                        d = d * f
                        g = (p.a - p.b * math.tanh(m * p.c)) * dkz / self.kv
                    sg += w * (g - 1.0)
                    sd += w * d
                    sm += w * (m - 1.0)
                    sk += w * (dkz - self.d0)
                    hit = True
                    k += 1
            if hit:
                wt = _wsum(new[0], new[1], c, alpha2)
                if wt > 0.0:
                    g_mean, d_mean = 1.0 + sg / wt, sd / wt
                    m_mean, dk_mean = 1.0 + sm / wt, self.d0 + sk / wt
        self.cycle_count, self.stiffness_scale = m_mean, dk_mean
        if self.identity:
            return fz, kz
        if self.nested:
            return g_mean * fz + d_mean, g_mean * kz
        return g_mean * f0 + d_mean, g_mean * self.kv


class RollingSoftening(SofteningVariant):
    """``rolling``: batch form of the rolling variant, the stepper sample by sample."""

    def __init__(
        self, params: SofteningParams, *, tire: TireParams | None = None, road: RoadProfile | None = None
    ) -> None:
        if tire is None:
            raise ParameterError(
                "softening.variant rolling needs the tyre parameters (R0, q_Ra1, "
                "q_Ra2 for the contact length, eq. 5.1): construct the effect with "
                "Softening(params, tire=model_params.tire)"
            )
        self.p, self.tire = params, tire

    def stepper(self) -> RollingSofteningStepper:
        return RollingSofteningStepper(self.p, self.tire)

    def apply(
        self, rho: np.ndarray, x: np.ndarray, t: np.ndarray, fz: np.ndarray, kz: np.ndarray, z: np.ndarray | None = None
    ) -> EffectTrace:
        st = self.stepper()
        step = st.step
        out_f, out_k, m, dk = [], [], [], []
        for r, xi, ti, f, k in zip(rho.tolist(), x.tolist(), t.tolist(), fz.tolist(), kz.tolist()):
            a, b = step(r, xi, ti, f, k)
            out_f.append(a)
            out_k.append(b)
            m.append(st.cycle_count)
            dk.append(st.stiffness_scale)
        return EffectTrace(
            np.array(out_f), np.array(out_k), {"cycle_count": np.array(m), "stiffness_scale": np.array(dk)}
        )
