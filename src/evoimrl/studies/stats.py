"""Statistics of a study: summaries with bootstrap confidence intervals and pairwise tests.

- a condition's summary: n, mean, standard deviation (ddof 1), and the 95 % percentile
  bootstrap confidence interval of the mean (``scipy.stats.bootstrap``, 10,000 resamples, a
  fixed seed, so the same numbers every time);
- a comparison of two conditions: the two-sided Mann-Whitney U test
  (``scipy.stats.mannwhitneyu``), Cliff's delta (P(a > b) - P(a < b), in [-1, 1]) as the effect
  size, and the p-values of all comparisons of a study Holm-corrected together.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

BOOTSTRAP_RESAMPLES = 10_000
BOOTSTRAP_SEED = 0


def summary(values: Sequence[float], confidence: float = 0.95) -> dict[str, float]:
    """n, mean, sd and the bootstrap CI of the mean (``nan`` where undefined)."""
    from scipy import stats

    x = np.asarray([v for v in values if v is not None and not math.isnan(v)], dtype=float)
    n = len(x)
    out = {"n": n, "mean": float(x.mean()) if n else math.nan,
           "sd": float(x.std(ddof=1)) if n > 1 else math.nan,
           "ci_low": math.nan, "ci_high": math.nan}
    if n > 1 and np.ptp(x) > 0:
        res = stats.bootstrap((x,), np.mean, confidence_level=confidence,
                              n_resamples=BOOTSTRAP_RESAMPLES, method="percentile",
                              random_state=np.random.default_rng(BOOTSTRAP_SEED))
        out["ci_low"] = float(res.confidence_interval.low)
        out["ci_high"] = float(res.confidence_interval.high)
    elif n >= 1:
        out["ci_low"] = out["ci_high"] = float(x.mean())
    return out


def cliffs_delta(a: Sequence[float], b: Sequence[float]) -> float:
    """P(a > b) - P(a < b) over all pairs."""
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if len(x) == 0 or len(y) == 0:
        return math.nan
    diff = x[:, None] - y[None, :]
    return float((np.sign(diff)).mean())


def holm(pvalues: Sequence[float]) -> list[float]:
    """Holm-Bonferroni adjusted p-values (same order as given)."""
    p = np.asarray(pvalues, dtype=float)
    m = len(p)
    order = np.argsort(p, kind="stable")
    adjusted = np.empty(m)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[i]))
        adjusted[i] = running
    return adjusted.tolist()


def compare(a: Sequence[float], b: Sequence[float]) -> dict[str, float]:
    """Mann-Whitney U (two-sided), its p-value and Cliff's delta of a against b."""
    from scipy import stats

    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if len(x) == 0 or len(y) == 0:
        return {"u": math.nan, "p": math.nan, "cliffs_delta": math.nan}
    res = stats.mannwhitneyu(x, y, alternative="two-sided")
    return {"u": float(res.statistic), "p": float(res.pvalue), "cliffs_delta": cliffs_delta(x, y)}
