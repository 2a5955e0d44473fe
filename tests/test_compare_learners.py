"""The learner comparison reads finished runs only and averages the logs' last iterations."""
import json
import math

import pytest

from foundation.errors import StoredRunsError
from hiqarl.learner_comparison import compare, differences, markdown


def stored_run(folder, success, returns, done=True):
    folder.mkdir(parents=True)
    lines = ["iteration,success_rate,protagonist_discounted_return"]
    lines += [f"{i + 1},{s},{r}" for i, (s, r) in enumerate(zip(success, returns))]
    (folder / "log.csv").write_text("\n".join(lines) + "\n")
    (folder / "config.json").write_text(json.dumps({"method": "rarl", "seed": 0}))
    if done:
        (folder / "done.json").write_text("{}")


def test_late_means_over_the_seeds_finished_in_both(tmp_path):
    stored_run(tmp_path / "a" / "rarl" / "seed-0", [0.0, 0.2, 0.4], [10, 20, 60])
    stored_run(tmp_path / "a" / "rarl" / "seed-1", [1.0, 1.0, 0.5], [0, 0, 30])
    stored_run(tmp_path / "b" / "rarl" / "seed-0", [0.1, 0.3, 0.3], [5, 5, 5])
    stored_run(tmp_path / "b" / "rarl" / "seed-1", [0.0, 0.0, 0.0], [0, 0, 0], done=False)
    result = compare(tmp_path, ["a", "b"], last=2)
    # seed 1 is unfinished in b: only seed 0; last two iterations of seed 0
    assert result["rarl"]["a"] == {0: {"success_rate": pytest.approx(0.3),
                                       "protagonist_discounted_return": pytest.approx(40.0)}}
    assert result["rarl"]["b"][0]["success_rate"] == pytest.approx(0.3)
    lines = markdown(result, 2)
    assert "| rarl | a | 1 | 0.30 (0.30 to 0.30) | 40.0 (40.0 to 40.0) | 0: 0.30 / 40.0 |" in lines
    with pytest.raises(StoredRunsError, match="no folder"):
        compare(tmp_path, ["a", "c"], last=2)


def test_differences_tested_over_seeds_by_hand(tmp_path):
    for seed, (sa, sb) in enumerate([(0.0, 0.4), (0.0, 0.8)]):
        stored_run(tmp_path / "a" / "rarl" / f"seed-{seed}", [sa], [0.0])
        stored_run(tmp_path / "b" / "rarl" / f"seed-{seed}", [sb], [2.0 * seed])
    d = differences(compare(tmp_path, ["a", "b"], last=1))["rarl"]["success_rate"]
    assert d["difference"] == pytest.approx(0.6) and d["seeds"] == 2
    # a has no spread, so Welch's df is 1 (Cauchy): t = 0.6 / sqrt(0.08 / 2) = 3,
    # p = 1 - 2 atan(3) / pi
    assert d["welch_p"] == pytest.approx(1 - 2 * math.atan(3.0) / math.pi)
    # of the 6 splits of {0, 0, 0.4, 0.8} into two pairs, 2 reach |difference| >= 0.6
    assert d["permutation_p"] == pytest.approx(1 / 3)
