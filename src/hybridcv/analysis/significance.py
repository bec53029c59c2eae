"""Significance tests and confidence intervals for the study's comparisons, from scipy.

* :func:`welch_test` -- are two kinds' *well-trained* accuracies different in mean? Welch's
  two-sample t-test (``scipy.stats.ttest_ind(equal_var=False)``):
  ``t = (m_a - m_b) / sqrt(s_a^2/n_a + s_b^2/n_b)`` with the Welch-Satterthwaite degrees of
  freedom ``df = (s_a^2/n_a + s_b^2/n_b)^2 / ((s_a^2/n_a)^2/(n_a-1) + (s_b^2/n_b)^2/(n_b-1))``
  (``s`` the sample SDs, ``ddof=1``). Assumes independent runs and roughly normal means (the
  accuracies are bounded and often skewed, so with a handful of runs read p as a guide); it does
  not assume equal variances. Undefined (NaN) with fewer than two values on a side.
* :func:`fisher_test` -- are two kinds' *shares* of well-trained nets different? Fisher's exact
  test on the 2x2 table ``[[k_a, n_a - k_a], [k_b, n_b - k_b]]``
  (``scipy.stats.fisher_exact``): exact under the hypergeometric null with both margins fixed,
  valid for any counts; the odds ratio is the sample one ``(k_a (n_b-k_b)) / ((n_a-k_a) k_b)``.
* :func:`bootstrap_ci` -- a confidence interval on a mean (``scipy.stats.bootstrap``, percentile
  method, a fixed seed so a report is reproducible). Assumes the runs are an i.i.d. sample of
  the seeds' distribution; with very few runs the interval is too narrow (it cannot be wider than
  the values' range). NaN with fewer than two values.

All tests are two-sided unless ``alternative`` says otherwise; p-values are not corrected for the
many sizes of a study (a table of 40 sizes at 0.05 holds about two false alarms).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

__all__ = ["ALTERNATIVES", "CI_LEVEL", "BOOTSTRAP_RESAMPLES", "FisherResult", "WelchResult",
           "bootstrap_ci", "fisher_test", "welch_test"]

ALTERNATIVES = ("two-sided", "greater", "less")
CI_LEVEL = 0.95
BOOTSTRAP_RESAMPLES = 9999


class WelchResult(NamedTuple):
    """Welch's t-test of ``mean(a) - mean(b)``."""

    t: float
    df: float
    p: float
    n_a: int
    n_b: int
    mean_a: float
    mean_b: float

    def to_dict(self) -> dict[str, Any]:
        return self._asdict()


class FisherResult(NamedTuple):
    """Fisher's exact test of the shares ``k_a / n_a`` and ``k_b / n_b``."""

    odds_ratio: float
    p: float
    k_a: int
    n_a: int
    k_b: int
    n_b: int

    def to_dict(self) -> dict[str, Any]:
        return self._asdict()


def _check_alternative(alternative: str) -> None:
    if alternative not in ALTERNATIVES:
        raise ValueError(f"alternative {alternative!r} not in {list(ALTERNATIVES)}")


def _finite(values: Sequence[float] | np.ndarray, name: str) -> np.ndarray:
    a = np.asarray(values, dtype=float).ravel()
    if not np.isfinite(a).all():
        raise ValueError(f"{name} holds a non-finite value ({a[~np.isfinite(a)][:3]}); "
                         "drop diverged runs before testing")
    return a


def welch_test(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray,
               alternative: str = "two-sided") -> WelchResult:
    """Welch's t-test of the means of ``a`` and ``b`` (see the module docstring).

    ``t``, ``df`` and ``p`` are NaN when a side has fewer than two values, or both sides have no
    spread at all (t undefined).
    """
    from scipy import stats

    _check_alternative(alternative)
    x, y = _finite(a, "a"), _finite(b, "b")
    mx = float(x.mean()) if x.size else math.nan
    my = float(y.mean()) if y.size else math.nan
    if x.size < 2 or y.size < 2:
        return WelchResult(math.nan, math.nan, math.nan, x.size, y.size, mx, my)
    vx, vy = x.var(ddof=1) / x.size, y.var(ddof=1) / y.size
    if vx + vy == 0:
        return WelchResult(math.nan, math.nan, math.nan, x.size, y.size, mx, my)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # near-identical values: t is still exact
        res = stats.ttest_ind(x, y, equal_var=False, alternative=alternative)
    df = (vx + vy) ** 2 / (vx ** 2 / (x.size - 1) + vy ** 2 / (y.size - 1))
    return WelchResult(float(res.statistic), float(df), float(res.pvalue), x.size, y.size, mx, my)


def fisher_test(k_a: int, n_a: int, k_b: int, n_b: int,
                alternative: str = "two-sided") -> FisherResult:
    """Fisher's exact test of ``k_a`` of ``n_a`` against ``k_b`` of ``n_b`` (module docstring).

    ``p`` is NaN when a side has no runs; the odds ratio is ``inf`` or 0 where a cell is 0.
    """
    from scipy import stats

    _check_alternative(alternative)
    for name, k, n in (("a", k_a, n_a), ("b", k_b, n_b)):
        if not (0 <= int(k) <= int(n)):
            raise ValueError(f"side {name}: need 0 <= k <= n, got k={k}, n={n}")
    k_a, n_a, k_b, n_b = int(k_a), int(n_a), int(k_b), int(n_b)
    if n_a == 0 or n_b == 0:
        return FisherResult(math.nan, math.nan, k_a, n_a, k_b, n_b)
    res = stats.fisher_exact([[k_a, n_a - k_a], [k_b, n_b - k_b]], alternative=alternative)
    return FisherResult(float(res.statistic), float(res.pvalue), k_a, n_a, k_b, n_b)


def bootstrap_ci(values: Sequence[float] | np.ndarray, level: float = CI_LEVEL,
                 n_resamples: int = BOOTSTRAP_RESAMPLES, seed: int = 0) -> tuple[float, float]:
    """``(low, high)``: the percentile-bootstrap ``level`` confidence interval of the mean of
    ``values`` (``scipy.stats.bootstrap``, ``n_resamples`` resamples from ``seed``); NaNs for
    fewer than two values; ``(v, v)`` when every value is ``v``."""
    from scipy import stats

    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1), got {level}")
    if n_resamples < 1:
        raise ValueError(f"n_resamples must be >= 1, got {n_resamples}")
    x = _finite(values, "values")
    if x.size < 2:
        return math.nan, math.nan
    if np.all(x == x[0]):
        return float(x[0]), float(x[0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # degenerate resamples of tiny samples
        res = stats.bootstrap((x,), np.mean, confidence_level=level, n_resamples=n_resamples,
                              method="percentile", rng=np.random.default_rng(seed))
    return float(res.confidence_interval.low), float(res.confidence_interval.high)
