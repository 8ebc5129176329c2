"""Noise level of a run and the crossing signatures of thesis ch. 2.2 with uncertainties.

Noise: sigma from the high-frequency part of the baseline residual (first differences,
median absolute deviation, so kinks of the misfit do not count), checked against the scatter
of the residual on the outer 60 % of the flat road before and after the obstacle (each
detrended; the part next to the obstacle is left out, a real tyre may already feel the
obstacle there while the model does not); the larger is taken, and an inflation factor
1 + 2 sum rho_k (the residual's integrated autocorrelation on that flat road, summed to its
first negative lag) says how much more a smooth model term correlates with the noise than
white noise would allow. Both feed the
significance test and the signatures' uncertainties.

Signatures: one operator applied alike to the measured force and to each model's prediction
(model force plus that model's fitted drift nuisance), so they are compared like for like:

1. drift: on the flat road before and after the obstacle (phases ``before``/``after``) the
   force is fitted as a level before, a level after and one common slope in time; the
   slope is removed from the whole run. residual force = level after - level before;
2. each peak (trough) phase: the largest (smallest) value of a local quadratic fitted around
   the phase's extremum (half-width 10 % of the phase, 3..25 samples);
3. peak asymmetry = first minus last peak, trough asymmetry = first minus second trough
   (None with one peak / one trough).

Uncertainties are the linear propagation of the noise (sigma, inflated) through these fits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .segments import Segment

MAD = 1.4826


@dataclass(frozen=True)
class Noise:
    sigma: float  # [N] white-noise level
    inflation: float  # variance factor for smooth projections (>= 1)
    sigma_hf: float  # from differences
    sigma_flat: float  # scatter on the flat road (nan when there is none)

    @property
    def sigma_eff(self) -> float:
        return self.sigma * float(np.sqrt(self.inflation))


def _detrended(seg: np.ndarray) -> np.ndarray:
    if seg.size < 3:
        return seg - seg.mean()
    k = np.arange(seg.size, dtype=float)
    c = np.polyfit(k, seg, 1)
    return seg - np.polyval(c, k)


def _acf_sum(r: np.ndarray, max_lag: int = 60) -> float:
    r = r - r.mean()
    v = float(r @ r)
    if v <= 0 or r.size < 10:
        return 0.0
    s = 0.0
    for k in range(1, min(max_lag, r.size // 4)):
        rho = float(r[:-k] @ r[k:]) / v
        if rho <= 0:
            break
        s += rho
    return s


FLAT_KEEP = 0.6  # outer share of the flat-road phases used for the noise check


def outer_flat(r: np.ndarray, segs: list[Segment], keep: float = FLAT_KEEP) -> list[np.ndarray]:
    """The outer ``keep`` share of the flat-road phases (away from the obstacle, where the
    tyre the measurement comes from may already feel it while the model does not)."""
    out = []
    for s in segs:
        n = s.i1 - s.i0
        k = int(round(keep * n))
        if s.name == "before" and k >= 20:
            out.append(r[s.i0 : s.i0 + k])
        elif s.name == "after" and k >= 20:
            out.append(r[s.i1 - k : s.i1])
    return out


def estimate_noise(residual: np.ndarray, segs: list[Segment]) -> Noise:
    r = np.asarray(residual, dtype=float)
    d = np.diff(r)
    sigma_hf = MAD * float(np.median(np.abs(d - np.median(d)))) / np.sqrt(2.0) if d.size else 0.0
    flats = [_detrended(f) for f in outer_flat(r, segs)]
    if flats:
        cat = np.concatenate(flats)
        sigma_flat = float(np.sqrt(np.mean(cat**2)))
        acf = sum(_acf_sum(f) * f.size for f in flats) / sum(f.size for f in flats)
        inflation = max(1.0, 1.0 + 2.0 * acf)
    else:
        sigma_flat = float("nan")
        inflation = 1.0
    sigma = max(sigma_hf, sigma_flat if np.isfinite(sigma_flat) else 0.0, 1e-9)
    return Noise(sigma, inflation, sigma_hf, sigma_flat)


# ----------------------------------------------------------------------------- signatures


@dataclass(frozen=True)
class Value:
    value: float | None
    std: float | None


@dataclass(frozen=True)
class RunSignatures:
    peak_asymmetry: Value
    residual_force: Value
    trough_asymmetry: Value
    peaks: tuple[float, ...]
    troughs: tuple[float, ...]


def _tau(t: np.ndarray) -> np.ndarray:
    mid, half = 0.5 * (t.max() + t.min()), 0.5 * (t.max() - t.min())
    return (t - mid) / half if half > 0 else np.zeros_like(t)


def _flat_fit(
    f: np.ndarray, tau: np.ndarray, segs: dict[str, Segment], sigma: float
) -> tuple[float, float | None, float | None]:
    """(slope per unit tau, residual force, its std) from the flat phases."""
    b, a = segs.get("before"), segs.get("after")
    nb = b.i1 - b.i0 if b else 0
    na = a.i1 - a.i0 if a else 0
    if nb >= 3 and na >= 3:
        idx = np.concatenate([np.arange(b.i0, b.i1), np.arange(a.i0, a.i1)])
        X = np.zeros((idx.size, 3))
        X[:nb, 0] = 1.0
        X[nb:, 1] = 1.0
        X[:, 2] = tau[idx]
        c, *_ = np.linalg.lstsq(X, f[idx], rcond=None)
        cov = np.linalg.pinv(X.T @ X) * sigma**2
        w = np.array([-1.0, 1.0, 0.0])
        return float(c[2]), float(c[1] - c[0]), float(np.sqrt(max(w @ cov @ w, 0.0)))
    one = b if nb >= 3 else (a if na >= 3 else None)
    if one is None:
        return 0.0, None, None
    idx = np.arange(one.i0, one.i1)
    c = np.polyfit(tau[idx], f[idx], 1) if np.ptp(tau[idx]) > 0 else (0.0, 0.0)
    return float(c[0]), None, None


def _extremum(f: np.ndarray, seg: Segment, sigma: float, peak: bool) -> tuple[float, float]:
    n = seg.i1 - seg.i0
    h = int(np.clip(round(0.1 * n), 3, 25))
    part = f[seg.i0 : seg.i1]
    k = min(h, max(1, n // 4))
    sm = np.convolve(part, np.ones(2 * k + 1) / (2 * k + 1), mode="same") if n > 2 * k + 1 else part
    i = seg.i0 + int(np.argmax(sm) if peak else np.argmin(sm))
    lo, hi = max(0, i - h), min(f.size, i + h + 1)
    y = f[lo:hi]
    s = np.arange(lo, hi, dtype=float) - i
    X = np.column_stack([np.ones_like(s), s, s * s])
    c, *_ = np.linalg.lstsq(X, y, rcond=None)
    s0 = 0.0
    if (peak and c[2] < 0) or (not peak and c[2] > 0):
        s0 = float(np.clip(-c[1] / (2.0 * c[2]), s[0], s[-1]))
    x0 = np.array([1.0, s0, s0 * s0])
    val = float(x0 @ c)
    var = float(x0 @ np.linalg.pinv(X.T @ X) @ x0) * sigma**2
    return val, float(np.sqrt(max(var, 0.0)))


def signatures(f: np.ndarray, t: np.ndarray, segs: list[Segment], sigma: float = 0.0) -> RunSignatures:
    """The three signatures [N] of one run's force (measured or predicted) and their std."""
    f = np.asarray(f, dtype=float)
    by = {s.name: s for s in segs}
    tau = _tau(np.asarray(t, dtype=float))
    slope, rf, rf_std = _flat_fit(f, tau, by, sigma)
    fd = f - slope * tau
    peaks = [s for s in segs if s.name.startswith("peak_")]
    troughs = [s for s in segs if s.name.startswith("trough_")]
    pv = [_extremum(fd, s, sigma, True) for s in peaks]
    tv = [_extremum(fd, s, sigma, False) for s in troughs]
    pa = Value(pv[0][0] - pv[-1][0], float(np.hypot(pv[0][1], pv[-1][1]))) if len(pv) >= 2 else Value(None, None)
    ta = Value(tv[0][0] - tv[1][0], float(np.hypot(tv[0][1], tv[1][1]))) if len(tv) >= 2 else Value(None, None)
    return RunSignatures(pa, Value(rf, rf_std), ta, tuple(v for v, _ in pv), tuple(v for v, _ in tv))
