"""Paired statistics of a study: median ratio with a bootstrap CI, Wilcoxon signed-rank, ordering frequency.

Definitions (also in docs/STUDY.md):
- paired ratio per seed r_s = a_s / b_s over the seeds where both runs finished (no divergence)
  and both values are finite and > 0;
- median ratio: the median of r_s; its CI: percentile bootstrap (scipy.stats.bootstrap,
  method="percentile") of the median of r_s, ``resamples`` resamples, a fresh
  numpy.random.default_rng(seed) for every interval (so each interval is reproducible on its own);
- p-value: scipy.stats.wilcoxon on d_s = ln a_s - ln b_s (two-sided, zero_method="wilcox",
  method="auto": exact for n <= 50 without ties or zeros, else the normal approximation),
  i.e. the test of "the median log ratio is 0".
"""
from __future__ import annotations

import math
import warnings

import numpy as np

NAN = float("nan")


def bootstrap_median_ci(values, resamples: int, seed: int, confidence: float) -> tuple[float, float]:
    """Percentile-bootstrap CI of the median of ``values`` (NaN, NaN for fewer than 2 values)."""
    from scipy import stats
    v = np.asarray(values, dtype=float)
    if len(v) < 2:
        return NAN, NAN
    if np.all(v == v[0]):
        return float(v[0]), float(v[0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = stats.bootstrap((v,), np.median, n_resamples=resamples, confidence_level=confidence,
                              method="percentile", vectorized=True, rng=np.random.default_rng(seed))
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def wilcoxon_log_ratio(a, b) -> tuple[float, float]:
    """(statistic, p) of the Wilcoxon signed-rank test on ln a - ln b; NaN when no nonzero difference."""
    from scipy import stats
    d = np.log(np.asarray(a, dtype=float)) - np.log(np.asarray(b, dtype=float))
    if np.count_nonzero(d) == 0:
        return NAN, NAN
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = stats.wilcoxon(d, zero_method="wilcox", alternative="two-sided", method="auto")
    return float(res.statistic), float(res.pvalue)


def paired(a: dict[int, float], b: dict[int, float], resamples: int, seed: int, confidence: float) -> dict:
    """Paired comparison of two controllers' values by seed ({seed: value}, finished runs only)."""
    seeds = sorted(s for s in set(a) & set(b)
                   if math.isfinite(a[s]) and math.isfinite(b[s]) and a[s] > 0 and b[s] > 0)
    x = np.array([a[s] for s in seeds])
    y = np.array([b[s] for s in seeds])
    out = {"n": len(seeds), "median_ratio": NAN, "ci_low": NAN, "ci_high": NAN,
           "wilcoxon_statistic": NAN, "wilcoxon_p": NAN, "share_below_1": NAN}
    if not seeds:
        return out
    r = x / y
    out["median_ratio"] = float(np.median(r))
    out["share_below_1"] = float(np.mean(r < 1.0))
    out["ci_low"], out["ci_high"] = bootstrap_median_ci(r, resamples, seed, confidence)
    out["wilcoxon_statistic"], out["wilcoxon_p"] = wilcoxon_log_ratio(x, y)
    return out


def median_ci(values, resamples: int, seed: int, confidence: float) -> dict:
    """Median of the finite values with its percentile-bootstrap CI."""
    v = np.asarray([x for x in values if math.isfinite(x)], dtype=float)
    if len(v) == 0:
        return {"n": 0, "median": NAN, "ci_low": NAN, "ci_high": NAN}
    lo, hi = bootstrap_median_ci(v, resamples, seed, confidence)
    return {"n": int(len(v)), "median": float(np.median(v)), "ci_low": lo, "ci_high": hi}
