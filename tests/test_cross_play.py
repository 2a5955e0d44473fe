"""Cross-play pairs each protagonist with other seeds' adversaries, and the table shows them."""
import json
from pathlib import Path

from hiqarl.cross_play import pairs


def test_pairs_meet_the_next_other_seed_of_each_learning_adversary():
    runs = {m: [Path(f"exp/{m}/seed-{s}") for s in seeds]
            for m, seeds in (("static", [0, 1]), ("rarl", [0, 2]), ("hiqarl", [1]))}
    got = {(pm, p.name, am, a.name) for pm, p, am, a in pairs(runs)}
    assert got == {
        ("static", "seed-0", "rarl", "seed-2"), ("static", "seed-1", "rarl", "seed-2"),
        ("static", "seed-0", "hiqarl", "seed-1"),  # hiqarl has only seed 1: none for seed 1
        ("rarl", "seed-0", "rarl", "seed-2"), ("rarl", "seed-2", "rarl", "seed-0"),  # cyclic
        ("rarl", "seed-0", "hiqarl", "seed-1"), ("rarl", "seed-2", "hiqarl", "seed-1"),
        ("hiqarl", "seed-1", "rarl", "seed-2")}  # no static adversary column: it never learns


def test_cross_play_command_and_table(train_tiny, tmp_path, capsys):
    from launchers import cross_play, make_table
    for method in ("rarl", "hiqarl"):
        for seed in (0, 1):
            train_tiny(method, seed)
    args = ["--experiment", "exp", "--runs-dir", str(tmp_path), "--episodes", "2"]
    assert cross_play.main(args) == 0
    stored = json.loads((tmp_path / "exp" / "cross_play.json").read_text())
    assert len(stored["pairs"]) == 8  # 2 methods x 2 seeds x 2 adversary methods
    assert ["hiqarl/seed-0", "rarl/seed-1"] in [r["pair"] for r in stored["pairs"]]
    cell = [r["success_rate"] for r in stored["pairs"]
            if r["protagonist"] == "rarl" and r["adversary"] == "hiqarl"]
    assert stored["table"]["rarl"]["hiqarl"] == {"mean": sum(cell) / 2, "seeds": 2}
    assert stored["settings"]["env"]["episode_s"] == 0.4  # the runs' own training room
    capsys.readouterr()
    assert cross_play.main(args) == 0
    assert "already played" in capsys.readouterr().out
    for run in (tmp_path / "exp").glob("*/seed-*"):  # the table needs evaluated runs
        (run / "benchmark.json").write_text(json.dumps({"success_rate": 0.5, "episodes": [
            {"success": True, "collided": False, "fell": False, "reached": True,
             "timeout": False}, {"success": False, "collided": False, "fell": False,
                                 "reached": False, "timeout": True}]}))
    assert make_table.main(["--experiment", "exp", "--runs-dir", str(tmp_path),
                 "--output-dir", str(tmp_path / "out")]) == 0
    table = (tmp_path / "out" / "table.md").read_text()
    assert "| Protagonist | RARL adversary | Hi-QARL (ours) adversary |" in table
    assert f"| RARL | {stored['table']['rarl']['rarl']['mean']:.2f} (2 seeds) |" in table
