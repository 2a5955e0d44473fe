"""Statistics of success rates over training seeds: the seed is the unit of every interval and test.

Computed with scipy, and rliable for its aggregates:

* :func:`t_interval`: Student's t interval of the mean over seeds;
* :func:`stratified_bootstrap_interval`: percentile bootstrap of the mean of per-stratum means,
  each stratum (an evaluation task: a protocol or a room) resampling its own seeds
  (``scipy.stats.bootstrap`` with one sample per stratum, unpaired); one stratum is the plain
  bootstrap over seeds;
* :func:`wilson_interval`: one seed's success rate over its episodes (``binomtest``'s Wilson
  interval);
* :func:`welch_test` and :func:`permutation_test`: a method against another over seeds;
* :func:`interquartile_mean` and :func:`probability_of_improvement`: rliable's aggregates
  (Agarwal et al., 2021; ``rliable.metrics``), the seeds as its runs of one task. rliable comes
  with the ``stats`` extra (``pip install -e ".[stats]"``; the ``test`` extra includes it):
  its dependencies (pandas, statsmodels, arch, seaborn) serve nothing else in the package.
"""
from __future__ import annotations

import numpy as np
from scipy import stats

from foundation.errors import HiqarlError

LEVEL = 0.95
"""Confidence level of every interval."""


def _values(values) -> np.ndarray:
    values = np.asarray(values, dtype=float).ravel()
    if values.size == 0 or not np.all(np.isfinite(values)):
        raise ValueError(f"need finite values, got {values.tolist()}")
    return values


def t_interval(values, level: float = LEVEL) -> tuple[float, float] | None:
    """Student's t interval of the mean of ``values`` (None for fewer than two)."""
    values = _values(values)
    if values.size < 2:
        return None
    half = stats.t.ppf(0.5 + level / 2, values.size - 1) * stats.sem(values)
    return float(values.mean() - half), float(values.mean() + half)


def stratified_bootstrap_interval(strata: list, level: float = LEVEL, resamples: int = 10_000,
                                  seed: int = 0) -> tuple[float, float] | None:
    """Percentile bootstrap interval of the mean over strata of each stratum's mean, resampling
    each stratum's values (its seeds) on their own; None if a stratum has fewer than two."""
    strata = [_values(s) for s in strata]
    if not strata or min(s.size for s in strata) < 2:
        return None

    def mean_of_means(*samples, axis=-1):
        return np.mean([np.mean(s, axis=axis) for s in samples], axis=0)
    result = stats.bootstrap(tuple(strata), mean_of_means, n_resamples=resamples,
                             confidence_level=level, method="percentile", paired=False,
                             vectorized=True, rng=np.random.default_rng(seed))
    return float(result.confidence_interval.low), float(result.confidence_interval.high)


def wilson_interval(successes: int, episodes: int, level: float = LEVEL) -> tuple[float, float]:
    """Wilson score interval of a success rate of ``successes`` in ``episodes``."""
    if episodes < 1 or not 0 <= successes <= episodes:
        raise ValueError(f"successes={successes} must lie in [0, episodes={episodes}], "
                         "episodes >= 1")
    ci = stats.binomtest(int(successes), int(episodes)).proportion_ci(level, method="wilson")
    return float(ci.low), float(ci.high)


def welch_test(a, b) -> dict[str, float]:
    """Welch's t test of mean(a) against mean(b) (two-sided): t, its degrees of freedom, p."""
    a, b = _values(a), _values(b)
    if min(a.size, b.size) < 2:
        raise ValueError("Welch's test needs at least two seeds per method")
    result = stats.ttest_ind(a, b, equal_var=False)
    return {"t": float(result.statistic), "df": float(result.df), "p": float(result.pvalue)}


def permutation_test(a, b, resamples: int = 100_000, seed: int = 0) -> float:
    """Two-sided p-value of the difference of means under permutations of the seeds between
    the two methods (exact when there are fewer than ``resamples`` arrangements)."""
    a, b = _values(a), _values(b)
    result = stats.permutation_test(
        (a, b), lambda x, y, axis=-1: np.mean(x, axis=axis) - np.mean(y, axis=axis),
        permutation_type="independent", alternative="two-sided", n_resamples=resamples,
        vectorized=True, rng=np.random.default_rng(seed))
    return float(result.pvalue)


class StatsExtraMissing(HiqarlError, ImportError):
    """rliable, which the tables' aggregates come from, is not installed."""


def rliable_metrics():
    """The module ``rliable.metrics``; :class:`StatsExtraMissing` where rliable is absent."""
    try:
        from rliable import metrics
    except ImportError as err:
        raise StatsExtraMissing(
            "the interquartile mean and the probability of improvement come from rliable, "
            f"which is not installed ({err}): install the stats extra "
            "(pip install -e \".[stats]\" in the clone)") from None
    return metrics


def interquartile_mean(values) -> float:
    """The mean of the middle 50 % of ``values`` (``rliable.metrics.aggregate_iqm``: a 25 %
    trimmed mean, which trims nothing below four values)."""
    return float(rliable_metrics().aggregate_iqm(_values(values)[:, None]))


def probability_of_improvement(a, b) -> float:
    """P(X > Y) + P(X = Y) / 2 for a seed X of ``a`` and a seed Y of ``b``
    (``rliable.metrics.probability_of_improvement``: the Mann-Whitney U statistic over the
    n x m seed pairs)."""
    a, b = _values(a), _values(b)
    return float(rliable_metrics().probability_of_improvement(a[:, None], b[:, None]))
