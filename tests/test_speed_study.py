"""The obstacle-speed study's table and rule, on stored walker outcomes worked out by hand."""
import json

import pytest

from hiqarl.speed_study import chosen_speed, study_rows
from launchers import speed_study


def store(root, experiment, speed, file, swerver, straight, n=20):
    """The walkers' outcomes at ``speed``: ``swerver`` and ``straight`` successes of ``n``."""
    for walker, wins in (("swerve", swerver), ("straight", straight)):
        folder = root / experiment / "calibration" / walker
        folder.mkdir(parents=True, exist_ok=True)
        (folder / file).write_text(json.dumps({
            "settings": {"env": {"obstacle_speed": speed}}, "success_rate": wins / n,
            "episodes": [{"success": i < wins, "reached": i < wins, "collided": i >= wins,
                          "fell": False, "timeout": False, "length": 100} for i in range(n)]}))


def test_the_rule_takes_the_highest_speed_the_swerver_passes(tmp_path, capsys):
    """Swerver against the adversary at its speed: 0.35 -> 8/20 = 0.40, 0.4 -> 5/20 = 0.25,
    0.45 -> 3/20 = 0.15 (below the 0.2 floor), 0.6 -> 0/20; the greedy blocker's rows do not
    count (0.45: 10/20). Highest passing speed: 0.4."""
    for speed, wins in ((0.35, 8), (0.4, 5), (0.45, 3), (0.6, 0)):
        store(tmp_path, f"speed-{speed}", speed, "benchmark.json", wins, 0)
    store(tmp_path, "speed-0.45", 0.45, "benchmark_greedy.json", 10, 1)
    store(tmp_path, "paper", 0.3, "benchmark.json", 13, 0)
    names = ["paper", "speed-0.35", "speed-0.4", "speed-0.45", "speed-0.6"]
    rows = study_rows([tmp_path / n for n in names])
    assert chosen_speed(rows) == 0.4
    assert [r["speed"] for r in rows if r["walker"] == "swerve"] == [
        0.3, 0.35, 0.4, 0.45, 0.45, 0.6]
    swerver_04 = next(r for r in rows if r["speed"] == 0.4 and r["walker"] == "swerve")
    # Wilson interval of 5/20: (p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)
    assert swerver_04["rate"] == 0.25 and swerver_04["wilson95"] == pytest.approx(
        [0.1119, 0.4687], abs=1e-4)
    assert speed_study.main(["--runs-dir", str(tmp_path), "--experiments", *names]) == 0
    out = capsys.readouterr().out
    assert "| 0.4 | trained adversary | 0.00 [0.00, 0.16], 0/20 | 0.25 [0.11, 0.47], 5/20 |" in out
    assert "| 0.45 | greedy blocker | 0.05" in out and "gives 0.4 m/s" in out
    stored = json.loads((tmp_path / "speed-study" / "speed_study.json").read_text())
    assert stored["chosen_speed"] == 0.4 and len(stored["rows"]) == 12


def test_no_passing_speed_falls_back_and_bad_folders_are_one_line(tmp_path, capsys):
    """Swerver 3/20 = 0.15 at 0.35 and 0.4: none passes, the rule gives 0.35. The default
    speed itself never counts (0.3 at 20/20). Two experiments at one speed, or one with no
    outcomes, are refused in one line."""
    store(tmp_path, "a", 0.35, "benchmark.json", 3, 0)
    store(tmp_path, "b", 0.4, "benchmark.json", 3, 0)
    store(tmp_path, "c", 0.3, "benchmark.json", 20, 0)
    assert chosen_speed(study_rows([tmp_path / n for n in "abc"])) == 0.35
    store(tmp_path, "d", 0.4, "benchmark.json", 9, 0)
    (tmp_path / "e").mkdir()
    for names in (["b", "d"], ["a", "e"]):
        assert speed_study.main(["--runs-dir", str(tmp_path), "--experiments", *names]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and err.startswith("error:")


def store_runs(root, experiment, speed, rates):
    """Finished runs evaluated on the benchmark at ``speed``: method -> per-seed successes of 10."""
    for method, per_seed in rates.items():
        for seed, wins in enumerate(per_seed):
            run = root / experiment / method / f"seed-{seed}"
            run.mkdir(parents=True)
            (run / "done.json").write_text("{}")
            (run / "benchmark.json").write_text(json.dumps({
                "settings": {"env": {"obstacle_speed": speed}}, "success_rate": wins / 10,
                "episodes": [{"success": i < wins, "reached": i < wins, "collided": i >= wins,
                              "fell": False, "timeout": False, "length": 100}
                             for i in range(10)]}))


def test_the_methods_at_each_speed_and_their_ordering(tmp_path, capsys):
    """At 0.3 m/s Static 9/10 and 7/10 (mean 0.8, t-interval 0.8 +- 12.706 x 0.1 = [-0.47,
    2.07]), Hi-QARL 5/10 and 3/10 (0.4): Static > Hi-QARL; at 0.6 m/s Hi-QARL 0.2 and 0.4
    (0.3) above Static 0.0 and 0.2 (0.1)."""
    store(tmp_path, "paper", 0.3, "benchmark.json", 13, 0)
    store(tmp_path, "speed-0.6", 0.6, "benchmark.json", 2, 0)
    store_runs(tmp_path, "paper", 0.3, {"static": [9, 7], "hiqarl": [5, 3]})
    store_runs(tmp_path, "speed-0.6", 0.6, {"static": [0, 2], "hiqarl": [2, 4]})
    assert speed_study.main(["--runs-dir", str(tmp_path), "--experiments", "paper",
                             "speed-0.6"]) == 0
    out = capsys.readouterr().out
    assert ("| 0.3 | trained adversary | 0.80 [-0.47, 2.07] (2) | - | - | 0.40 [-0.87, 1.67] "
            "(2) | Static > Hi-QARL (ours) | `paper` |") in out
    assert "| 0.6 | trained adversary | 0.10 [-1.17, 1.37] (2) | - | - | 0.30" in out
    assert "Hi-QARL (ours) > Static | `speed-0.6` |" in out
    stored = json.loads((tmp_path / "speed-study" / "speed_study.json").read_text())
    assert [(r["speed"], r["method"], r["mean"]) for r in stored["methods"]] == [
        (0.3, "static", pytest.approx(0.8)), (0.3, "hiqarl", pytest.approx(0.4)),
        (0.6, "static", pytest.approx(0.1)), (0.6, "hiqarl", pytest.approx(0.3))]
