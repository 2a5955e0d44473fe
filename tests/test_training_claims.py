"""The paper's training claims as numbers over seeds (hiqarl/training_claims.py), on logs written
by hand: every expected value below is worked out in the comments."""
import csv
import json
from pathlib import Path

import pytest

from hiqarl.training_claims import (HELD, curriculum, halfway_iteration, markdown,
                                    window_means)

COLUMNS = ("iteration", "success_rate", "adversary_entropy", "temperature_mean", "spdl_mean",
           "spdl_status", "spdl_kl_to_target", "spdl_performance_active", "spdl_trust_active")


def rows(n, **columns):
    """n iterations; each column a function of the iteration (1..n)."""
    return [{"iteration": i, **{k: f(i) for k, f in columns.items()}} for i in range(1, n + 1)]


def test_window_means_and_the_half_way_iteration_by_hand():
    log = rows(200, success_rate=lambda i: 1.0 if i <= 50 else (0.5 if i <= 100 else 0.0))
    assert window_means(log, "success_rate") == [1.0, 0.5, 0.0, 0.0]
    # entropy 1 for 5 iterations, then -0.2 per iteration to 0, then 0: start 1, end 0, half
    # way 0.5; trailing 5-iteration means from iteration 5: 1, .96, .88, .76, .6, .4 -> it. 10
    values = [1, 1, 1, 1, 1, .8, .6, .4, .2, 0, 0, 0, 0, 0, 0]
    log = rows(15, adversary_entropy=lambda i: values[i - 1])
    assert halfway_iteration(log) == 10
    assert halfway_iteration(rows(15, adversary_entropy=lambda i: i)) is None  # it rises
    assert halfway_iteration(rows(6, adversary_entropy=lambda i: -i)) is None  # too short


def test_curriculum_milestones_by_hand():
    status = {3: HELD, 6: "solved", 9: "solved"}
    log = rows(10, success_rate=lambda i: [0.2, 0.4, 0.6][i - 1] if i <= 3 else 1.0,
               spdl_mean=lambda i: 1.0 if i <= 3 else 0.5,
               spdl_status=lambda i: status.get(i, ""),
               spdl_kl_to_target=lambda i: 0.5 if i >= 9 else 900.0,
               spdl_performance_active=lambda i: 1.0 if i in (3, 6) else 0.0,
               spdl_trust_active=lambda i: 1.0 if i == 9 else 0.0,
               temperature_mean=lambda i: 1.0 / i)
    assert curriculum(log) == {
        "first_step": 4,  # the mean first changes at iteration 4
        "success_before_first_step": pytest.approx(0.4),  # (0.2 + 0.4 + 0.6) / 3
        "updates": 3, "held_below_xi": 1,
        "steps_bound_by_performance": 1,  # iteration 6 (3 was held, not a step)
        "steps_bound_by_trust_region": 1,  # iteration 9
        "at_target": 9, "final_mean_temperature": pytest.approx(0.1)}
    # a log of earlier code, without the curriculum's columns, has no milestones
    assert curriculum(rows(10, success_rate=lambda i: 0.5, temperature_mean=lambda i: 1.0)) is None


def write_run(group: Path, method: str, seed: int, success: float, entropy_drop_at: int):
    run = group / method / f"seed-{seed}"
    run.mkdir(parents=True)
    with open(run / "log.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=COLUMNS)
        writer.writeheader()
        for i in range(1, 201):
            writer.writerow({
                "iteration": i, "success_rate": success,
                "adversary_entropy": 1.0 if i < entropy_drop_at else 0.0,
                "temperature_mean": 1.0, "spdl_mean": 1.0 if method == "hiqarl" else "",
                "spdl_status": "", "spdl_kl_to_target": 900.0 if method == "hiqarl" else "",
                "spdl_performance_active": "", "spdl_trust_active": ""})
    (run / "done.json").write_text(json.dumps({"train_wall_s": 1.0, "env_steps": 200}))


def test_hiqarl_against_rarl_over_seeds_by_hand(tmp_path):
    from launchers import make_plots
    group = tmp_path / "exp"
    for seed, (h, r) in enumerate([(0.8, 0.2), (0.6, 0.4)]):
        write_run(group, "hiqarl", seed, h, entropy_drop_at=100 + 10 * seed)
        write_run(group, "rarl", seed, r, entropy_drop_at=20 + 10 * seed)
    out = tmp_path / "figures"
    assert make_plots.main(["--experiment", "exp", "--runs-dir", str(tmp_path),
                            "--output-dir", str(out)]) == 0
    c = json.loads((out / "training_claims.json").read_text())
    vs = c["online_success"]["hiqarl_vs_rarl"]["all"]
    # [0.8, 0.6] against [0.2, 0.4]: difference 0.4, variances 0.02, t = 0.4 / sqrt(0.02) =
    # 2.828 with 2 degrees of freedom, p = 1 - t / sqrt(2 + t^2) = 0.1056; the exact
    # permutation test: 2 of the 6 splits of 4 seeds reach |0.4|, p = 1/3
    assert vs["difference"] == pytest.approx(0.4)
    assert vs["welch"]["df"] == pytest.approx(2.0) and vs["welch"]["p"] == pytest.approx(0.1056,
                                                                                          abs=1e-4)
    assert vs["permutation_p"] == pytest.approx(1 / 3)
    # a step from 1 to 0 at iteration d: the trailing mean is 0.4 at d + 2 (3 of 5 at 0)
    entropy = c["adversary_entropy"]
    assert entropy["hiqarl"]["halfway_per_seed"] == {"0": 102, "1": 112}
    assert entropy["rarl"]["halfway_per_seed"] == {"0": 22, "1": 32}
    # half-way iterations [102, 112] against [22, 32]: 80 iterations later
    assert entropy["halfway_hiqarl_vs_rarl"]["difference"] == pytest.approx(80.0)
    assert c["curriculum"]["0"]["first_step"] is None
    assert c["curriculum"]["0"]["at_target"] is None
    text = (out / "training_claims.md").read_text()
    assert "| Hi-QARL - RARL | | +0.40 (Welch p 0.11, permutation p 0.33)" in text
    assert "At target in 0 of 2 runs; first step" not in text and "At target in 0 of 2 runs." in text


def test_training_claims_need_a_learning_adversary(tmp_path):
    from foundation.errors import StoredRunsError
    from hiqarl.training_claims import claims
    group = tmp_path / "exp"
    write_run(group, "hiqarl", 0, 0.5, 50)
    (group / "hiqarl" / "seed-0").rename(group / "hiqarl" / "tmp")
    (group / "static" / "seed-0").mkdir(parents=True)
    (group / "static" / "seed-0" / "done.json").write_text("{}")
    with pytest.raises(StoredRunsError, match="no finished run of \\['rarl', 'hiqarl'\\]"):
        claims(group)
