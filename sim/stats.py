"""Statistics of ensembles: mean, sd, Student-t 95 % confidence intervals, paired differences, CVaR.

Numbers about a chaotic deployment are samples; every figure about a schedule is reported as the mean over
replicas with its spread and the 95 % CI of the mean. Comparisons are paired over the same imperfection draws
(common random numbers), so the CI of a difference is computed on the per-replica differences.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

DETECTABLE_SE = 2.8  # a bias this many SE is found by a 5 % two-sided test with 80 % power (1.96 + 0.84)


def _t_two_sided(t: float, dof: int) -> float:
    """P(|T| < t) for Student's t with an integer number of degrees of freedom (Abramowitz & Stegun 26.7.3-4:
    a finite series in theta = atan(t / sqrt(dof)), exact)."""
    theta = math.atan(t / math.sqrt(dof))
    c2 = math.cos(theta) ** 2
    s = math.sin(theta)
    if dof % 2 == 1:
        if dof == 1:
            return 2.0 * theta / math.pi
        term, total = math.cos(theta), math.cos(theta)
        for k in range(1, (dof - 3) // 2 + 1):
            term *= c2 * (2 * k) / (2 * k + 1)
            total += term
        return 2.0 / math.pi * (theta + s * total)
    term, total = 1.0, 1.0
    for k in range(1, (dof - 2) // 2 + 1):
        term *= c2 * (2 * k - 1) / (2 * k)
        total += term
    return s * total


def t_quantile(confidence: float, dof: int) -> float:
    """t such that P(|T| < t) = confidence, by bisection on the exact distribution (dof >= 1)."""
    if not 0.0 < confidence < 1.0 or dof < 1:
        raise ValueError(f"t_quantile needs 0 < confidence < 1 and dof >= 1, got {confidence}, {dof}")
    lo, hi = 0.0, 1.0
    while _t_two_sided(hi, dof) < confidence:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if _t_two_sided(mid, dof) < confidence:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-12 * hi:
            break
    return 0.5 * (lo + hi)


@dataclass(frozen=True)
class Estimate:
    """Mean of n samples with their sd, the standard error and the 95 % CI of the mean (Student t)."""

    mean: float
    sd: float
    n: int
    lo: float
    hi: float

    @property
    def se(self) -> float:
        return self.sd / math.sqrt(self.n) if self.n > 0 else math.nan

    def text(self, fmt: str = ".3g") -> str:
        """'mean +- sd [lo, hi]' for tables."""
        return f"{self.mean:{fmt}} +- {self.sd:{fmt}} [{self.lo:{fmt}}, {self.hi:{fmt}}]"

    @property
    def significant(self) -> bool:
        """For a difference: its CI excludes zero."""
        return self.hi < 0 or self.lo > 0

    def difference_text(self, reference: float) -> str:
        """A difference for tables: 'mean [lo, hi] (mean %, CI lo..hi %), significant or not', percentages of
        the reference mean."""
        pct = [100 * v / reference for v in (self.mean, self.lo, self.hi)]
        sig = "significant" if self.significant else "not significant"
        return (f"{self.mean:+.2f} [{self.lo:+.2f}, {self.hi:+.2f}] ({pct[0]:+.1f} %, "
                f"CI {pct[1]:+.1f}..{pct[2]:+.1f} %), {sig}")


def estimate(samples, confidence: float = 0.95) -> Estimate:
    """Mean, sd (ddof 1) and the CI of the mean of finite samples; one sample has an infinite CI."""
    x = np.asarray(samples, dtype=float)
    x = x[np.isfinite(x)]
    n = len(x)
    if n == 0:
        return Estimate(math.nan, math.nan, 0, math.nan, math.nan)
    mean = float(x.mean())
    if n == 1:
        return Estimate(mean, math.nan, 1, -math.inf, math.inf)
    sd = float(x.std(ddof=1))
    half = t_quantile(confidence, n - 1) * sd / math.sqrt(n)
    return Estimate(mean, sd, n, mean - half, mean + half)


def paired_difference(a, b, confidence: float = 0.95) -> Estimate:
    """Estimate of mean(a - b) over paired samples (the same draws); raises if the lengths differ."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"paired samples need equal shapes, got {a.shape} and {b.shape}")
    return estimate(a - b, confidence)


def cvar(samples, worst_fraction: float = 0.2) -> float:
    """Mean of the worst (largest) fraction of the samples, at least one of them."""
    x = np.sort(np.asarray(samples, dtype=float)[np.isfinite(samples)])
    if not len(x):
        return math.nan
    k = max(1, int(math.ceil(worst_fraction * len(x))))
    return float(x[-k:].mean())


def paired_cvar_difference(a, b, worst_fraction: float = 0.2, confidence: float = 0.95, resamples: int = 20000,
                           seed: int = 0) -> Estimate:
    """CVaR(a) - CVaR(b) over paired samples, with a paired bootstrap percentile CI (draws resampled together,
    so common random numbers keep their benefit); sd is the bootstrap sd. CVaR has no t interval: it is a tail
    mean of an order statistic, hence the bootstrap."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"paired samples need equal 1-d shapes, got {a.shape} and {b.shape}")
    keep = np.isfinite(a) & np.isfinite(b)
    a, b = a[keep], b[keep]
    n = len(a)
    if n < 2:
        return Estimate(math.nan if n == 0 else cvar(a, worst_fraction) - cvar(b, worst_fraction), math.nan, n,
                        -math.inf, math.inf)
    k = max(1, int(math.ceil(worst_fraction * n)))
    idx = np.random.default_rng(seed).integers(0, n, size=(resamples, n))
    tail = lambda x: np.sort(x[idx], axis=1)[:, -k:].mean(axis=1)  # noqa: E731
    boot = tail(a) - tail(b)
    alpha = 0.5 * (1.0 - confidence)
    lo, hi = np.quantile(boot, [alpha, 1.0 - alpha])
    return Estimate(cvar(a, worst_fraction) - cvar(b, worst_fraction), float(boot.std(ddof=1)), n, float(lo),
                    float(hi))


def welch_difference(a, b, confidence: float = 0.95) -> Estimate:
    """Estimate of mean(a) - mean(b) for independent samples (Welch; dof rounded down, so the CI is never
    too narrow). ``sd`` holds the standard error times sqrt(n) with n = 1, so ``se`` is the difference's SE."""
    a = np.asarray(a, dtype=float)[np.isfinite(a)]
    b = np.asarray(b, dtype=float)[np.isfinite(b)]
    va, vb = a.var(ddof=1) / len(a), b.var(ddof=1) / len(b)
    se = math.sqrt(va + vb)
    diff = float(a.mean() - b.mean())
    if se == 0.0:
        return Estimate(diff, 0.0, 1, diff, diff)
    dof = (va + vb) ** 2 / (va**2 / (len(a) - 1) + vb**2 / (len(b) - 1))
    half = t_quantile(confidence, max(1, int(dof))) * se
    return Estimate(diff, se, 1, diff - half, diff + half)
