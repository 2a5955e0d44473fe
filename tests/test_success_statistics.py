"""The seed-level statistics against values worked out by hand; the tables' aggregates are
rliable's, the committed tables' included."""
import json
import math
import sys

import numpy as np
import pytest
from rliable import metrics

from foundation.paths import REPO_ROOT
from hiqarl.success_statistics import (StatsExtraMissing, interquartile_mean, permutation_test,
                                       probability_of_improvement, stratified_bootstrap_interval,
                                       t_interval, welch_test, wilson_interval)


def test_t_interval_by_hand():
    # mean 0.4, sample sd 0.2, se 0.2 / sqrt(3); t(0.975, 2 df) = 4.302653
    low, high = t_interval([0.2, 0.4, 0.6])
    half = 4.302653 * 0.2 / math.sqrt(3)
    assert (low, high) == pytest.approx((0.4 - half, 0.4 + half), abs=1e-6)
    assert t_interval([0.3]) is None
    with pytest.raises(ValueError, match="finite"):
        t_interval([0.1, float("nan")])


def test_wilson_interval_by_hand():
    # p = 0.5, n = 10, z = 1.959964: centre 0.5, half z sqrt(p(1-p)/n + z^2/4n^2) / (1 + z^2/n)
    z = 1.959964
    half = z * math.sqrt(0.025 + z * z / 400) / (1 + z * z / 10)
    assert wilson_interval(5, 10) == pytest.approx((0.5 - half, 0.5 + half), abs=1e-6)
    low, high = wilson_interval(0, 50)
    assert low == 0.0 and high == pytest.approx(z * z / 50 / (1 + z * z / 50), abs=1e-6)
    with pytest.raises(ValueError, match="successes=11"):
        wilson_interval(11, 10)


def test_welch_by_hand():
    # means 2 and 5; variances 1 and 20/3: se^2 = 1/3 + 5/3 = 2; t = -3 / sqrt(2)
    # df = 2^2 / ((1/3)^2 / 2 + (5/3)^2 / 3) = 4 / (1/18 + 25/27)
    out = welch_test([1, 2, 3], [2, 4, 6, 8])
    assert out["t"] == pytest.approx(-3 / math.sqrt(2))
    assert out["df"] == pytest.approx(4 / (1 / 18 + 25 / 27))
    assert 0.05 < out["p"] < 0.15


def test_exact_permutation_test_by_hand():
    # of the 20 ways to split {1..6} into two groups of 3, only {1,2,3}|{4,5,6} and its mirror
    # have a difference of means as large as 3: p = 2 / 20
    assert permutation_test([1, 2, 3], [4, 5, 6]) == pytest.approx(0.1)


def test_rliable_aggregates_by_hand():
    assert interquartile_mean([1, 2, 3, 4, 5, 6, 7, 8]) == pytest.approx(4.5)  # mean of 3..6
    assert interquartile_mean([10, 0, 2, 1]) == pytest.approx(1.5)  # one cut at each end
    # pairs (3,1) 1, (3,3) 1/2, (4,1) 1, (4,3) 1: 3.5 / 4
    assert probability_of_improvement([3, 4], [1, 3]) == pytest.approx(0.875)
    assert probability_of_improvement([0.2, 0.2], [0.2, 0.2]) == pytest.approx(0.5)  # all ties


def test_without_rliable_the_tables_are_refused_in_one_line_before_reading(monkeypatch, tmp_path):
    from hiqarl.benchmark_summary import summarise
    monkeypatch.setitem(sys.modules, "rliable", None)  # what an install without it imports
    with pytest.raises(StatsExtraMissing) as caught:
        summarise(tmp_path / "no-such-experiment")  # refused before the folder is looked at
    assert "stats extra" in str(caught.value) and "\n" not in str(caught.value)
    with pytest.raises(StatsExtraMissing):
        interquartile_mean([0.1, 0.2])


def test_stratified_bootstrap():
    # constant strata: every resample gives the mean of the stratum means, (0.2 + 0.6) / 2
    assert stratified_bootstrap_interval([[0.2, 0.2], [0.6, 0.6, 0.6]]) == pytest.approx((0.4, 0.4))
    # one stratum: within the values' range, around their mean, narrower than the range
    values = np.array([0.1, 0.3, 0.2, 0.5, 0.4])
    low, high = stratified_bootstrap_interval([values])
    assert 0.1 <= low < values.mean() < high <= 0.5 and high - low < 0.4
    # a constant stratum added halves the spread of the mean of means
    low2, high2 = stratified_bootstrap_interval([values, [0.3, 0.3, 0.3]])
    assert (high2 - low2) == pytest.approx((high - low) / 2, rel=0.1)
    assert stratified_bootstrap_interval([[0.1]]) is None


def test_the_tables_statistics_per_method():
    from hiqarl.benchmark_summary import seed_statistics
    rows = {"hiqarl": {"seeds": 3, "per_seed": [0.2, 0.4, 0.6], "successes_per_seed": [2, 4, 6],
                       "episodes_per_seed": [10, 10, 10]},
            "rarl": {"seeds": 3, "per_seed": [0.1, 0.1, 0.4], "successes_per_seed": [1, 1, 4],
                     "episodes_per_seed": [10, 10, 10]}}
    seed_statistics(rows)
    half = 4.302653 * 0.2 / math.sqrt(3)
    assert rows["hiqarl"]["t_ci95"] == pytest.approx([0.4 - half, 0.4 + half], abs=1e-6)
    assert rows["rarl"]["iqm"] == pytest.approx(0.2)  # 25 % of 3 seeds rounds down: none cut
    assert rows["rarl"]["iqm"] == metrics.aggregate_iqm(np.array([[0.1], [0.1], [0.4]]))
    assert rows["rarl"]["wilson_ci95_per_seed"][2] == pytest.approx(list(wilson_interval(4, 10)))
    vs = rows["rarl"]["hiqarl_vs_this"]
    # pairs (0.2 vs 0.1, 0.1, 0.4): 2; (0.4 ...): 2 and a tie, 1/2; (0.6 ...): 3; of 9
    assert vs["probability_of_improvement"] == pytest.approx(7.5 / 9)
    assert vs["probability_of_improvement"] == metrics.probability_of_improvement(
        np.array([[0.2], [0.4], [0.6]]), np.array([[0.1], [0.1], [0.4]]))
    # the 20 splits of the six values into 3 | 3: |difference of means| >= 0.2 in 6 of them
    assert vs["permutation_p"] == pytest.approx(6 / 20)
    assert "hiqarl_vs_this" not in rows["hiqarl"]


TABLES = sorted((REPO_ROOT / "results").glob("*/table*.json"))
"""Every committed table's numbers (make_table.py's table.json files)."""


@pytest.mark.parametrize("table", TABLES, ids=lambda p: str(p.relative_to(REPO_ROOT / "results")))
def test_the_committed_tables_aggregates_are_rliables(table):
    """Each method's IQM and Hi-QARL's probability of improvement over it, as the table keeps
    them, are rliable's on the seeds the table lists (runs x one task)."""
    rows = {m: r for m, r in json.loads(table.read_text()).items() if "per_seed" in r}
    assert rows
    for method, row in rows.items():
        seeds = np.array(row["per_seed"], dtype=float)[:, None]
        assert row["iqm"] == pytest.approx(metrics.aggregate_iqm(seeds), rel=1e-12)
        if "hiqarl_vs_this" in row:
            hiqarl = np.array(rows["hiqarl"]["per_seed"], dtype=float)[:, None]
            assert row["hiqarl_vs_this"]["probability_of_improvement"] == \
                metrics.probability_of_improvement(hiqarl, seeds)
