"""The reproduction scripts: train.py and sweep.py bad input and dry run, the benchmark's
success computation, and the table and plot scripts on a small results folder built here."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from foundation.paths import REPO_ROOT
from hiqarl.benchmark import success_rate
from hiqarl import adversary_curves, training_plots
from launchers import make_plots, make_table, plot_adversary_curves, sweep, train


def test_train_refuses_unknown_method_key_and_seed(tmp_path, capsys):
    assert train.main(["--method", "qarl", "--runs-dir", str(tmp_path)]) == 2
    assert "unknown method 'qarl'" in capsys.readouterr().err
    assert train.main(["--method", "rarl", "--runs-dir", str(tmp_path), "spdl.temperature=1"]) == 2
    assert "spdl.temperature" in capsys.readouterr().err
    assert train.main(["--method", "rarl", "--seed", "1.5", "--runs-dir", str(tmp_path)]) == 2
    assert "not a non-negative integer" in capsys.readouterr().err
    assert train.main(["--method", "rarl", "--config", "huge", "--runs-dir", str(tmp_path)]) == 2
    assert not any(tmp_path.iterdir())  # nothing written


def run_array_task(script_text: str, index: int) -> subprocess.CompletedProcess:
    """Array task ``index`` of a sweep script, run by bash with each task's command echoed
    instead of executed, after the variables the task sees (``env``)."""
    echoed = script_text.replace("    exec ", "    env; echo ")
    return subprocess.run(["bash", "-c", echoed], capture_output=True, text=True,
                          env={**os.environ, "SLURM_ARRAY_TASK_ID": str(index)})


def test_sweep_dry_run_writes_a_valid_sbatch_array(tmp_path, capsys):
    code = sweep.main(["--backend", "slurm", "--dry-run", "--methods", "hiqarl", "rarl", "static",
                       "--seeds", "0", "1", "--runs-dir", str(tmp_path), "--partition", "cpu",
                       "--time", "90", "--cpus", "2", "--mem", "6G", "--slurm", "account=proj7",
                       "setup=export HIQARL_SETUP=ran"])
    assert code == 0
    folder = tmp_path / "quick" / "slurm"
    text = (folder / "sweep.sbatch").read_text()
    assert text.startswith("#!/bin/bash\n")
    lines = text.splitlines()
    # sbatch reads #SBATCH lines only before the first command: every option sits above it
    first_command = next(i for i, line in enumerate(lines) if line and not line.startswith("#"))
    options = {line for line in lines[:first_command] if line.startswith("#SBATCH")}
    # the warning: a quick hiqarl (or rarl) iteration, 2 learners x 600 navigation steps of 5
    # control steps at 0.008 s and 200 fits at 24 x 98304 weights x 256 / 4e9 s, is 108.4 s;
    # its last checkpoint 2 s + 2 x 18000 transitions x 1024 B / 20 MB/s = 3.84 s; + 5 s
    assert options == {"#SBATCH --array=0-5%6", "#SBATCH --partition=cpu", "#SBATCH --time=90",
                       "#SBATCH --cpus-per-task=2", "#SBATCH --mem=6G", "#SBATCH --account=proj7",
                       "#SBATCH --job-name=hiqarl-sweep", "#SBATCH --open-mode=append",
                       f"#SBATCH --output={folder}/%A_%a.out", "#SBATCH --requeue",
                       "#SBATCH --signal=B:USR2@118", f"#SBATCH --error={folder}/%A_%a.err"}
    assert not any(line.startswith("#SBATCH") for line in lines[first_command:])
    assert subprocess.run(["bash", "-n", str(folder / "sweep.sbatch")]).returncode == 0
    tasks = json.loads((folder / "tasks.json").read_text())
    assert [t["array_index"] for t in tasks] == list(range(6))
    assert tasks[3]["command"][1:7] == ["launchers/train.py", "--method", "rarl", "--seed", "1",
                                        "--config"]
    for index in (0, 3, 5):  # each index runs its own task's command, from the repository root,
        ran = run_array_task(text, index)  # under the node-side runner, with its variables
        assert ran.returncode == 0, ran.stderr
        *env, command = ran.stdout.splitlines()
        assert command.split() == [sys.executable, "launchers/sweep.py", "--run-task",
                                   tasks[index]["run_dir"], "--", *tasks[index]["command"]]
        assert {"OMP_NUM_THREADS=2", "MKL_NUM_THREADS=2", f"HIQARL_ROOT={REPO_ROOT}",
                f"MENAGERIE_ROOT={Path(os.environ['MENAGERIE_ROOT']).absolute()}"} <= set(env)
    assert "\nexport HIQARL_SETUP=ran\n\ncase" in text  # setup last before the task
    ran = run_array_task(text, 6)
    assert ran.returncode == 1 and "no task for array index 6" in ran.stderr
    assert "submitted nothing" in capsys.readouterr().out


def test_sweep_skips_finished_runs_and_refuses_bad_slurm_options(tmp_path, capsys):
    done = tmp_path / "quick" / "rarl" / "seed-0"
    done.mkdir(parents=True)
    (done / "done.json").write_text("{}")
    base = ["--backend", "slurm", "--dry-run", "--methods", "rarl", "--seeds", "0", "1",
            "--runs-dir", str(tmp_path)]
    assert sweep.main(base) == 0
    out = capsys.readouterr().out
    assert "2 tasks, 1 finished, 0 running, 1 to run" in out and "#SBATCH --array=0-0%1" in out
    assert "  0)  # rarl seed 1\n" in out and "  1)" not in out
    (tmp_path / "quick" / "slurm" / "sweep.sbatch").unlink()
    for option, message in [("gpus_per_nod=1", "'gpus_per_nod' is not a submitit SLURM parameter"),
                            ("timeout_min=5", "'timeout_min': give it by its SLURM name 'time'"),
                            ("use_srun=0", "'use_srun' belongs to submitit's job runner")]:
        assert sweep.main(base + ["--slurm", option]) == 2
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1, err  # one line
    assert not (tmp_path / "quick" / "slurm" / "sweep.sbatch").exists()  # refused before writing


def test_slurm_submission_names_an_option_submitit_refuses(tmp_path, monkeypatch):
    """At submission the options go through submitit.SlurmExecutor.update_parameters; an option it
    refuses is a one-line ConfigError naming it (srun faked: SlurmExecutor wants a cluster)."""
    import submitit

    from foundation.config import ConfigError
    from hiqarl.sweep import NodeTask, submit
    monkeypatch.setattr(submitit.SlurmExecutor, "affinity", classmethod(lambda cls: 2))
    monkeypatch.setattr(submitit.SlurmExecutor, "_internal_process_submissions",
                        lambda *a, **k: pytest.fail("a refused option reached submission"))
    with pytest.raises(ConfigError, match=r"^SLURM option bogus=1 refused by submitit: "
                                          r"Unavailable parameter\(s\): \['bogus'\]$"):
        submit(tmp_path, {"time": 5, "bogus": 1}, [NodeTask(["true"], tmp_path, {})], 30, 3)


def test_success_needs_reach_without_collision_or_fall():
    episodes = [{"success": True, "collided": False, "fell": False},
                {"success": False, "collided": True, "fell": False},
                {"success": True, "collided": True, "fell": False},   # inconsistent: not counted
                {"success": False, "collided": False, "fell": False}]
    assert success_rate(episodes) == 0.25
    with pytest.raises(ValueError):
        success_rate([])


def episodes(rate: float, n: int = 10) -> list[dict]:
    """n benchmark episodes: the first rate*n reach the target; of the others, alternately one
    collides and one times out; the collisions hit alternately a wall and the moving obstacle."""
    wins = round(rate * n)
    hit = lambda j: "" if j < 0 or j % 2 else ("wall" if j % 4 == 0 else "moving_obstacle")  # noqa
    return [{"success": i < wins, "reached": i < wins, "collided": i >= wins and (i - wins) % 2 == 0,
             "collided_with": hit(i - wins), "fell": False,
             "timeout": i >= wins and (i - wins) % 2 == 1} for i in range(n)]


def make_results(root: Path, rates: dict[str, list[float]], iterations: int = 4) -> Path:
    group = root / "exp"
    for method, per_seed in rates.items():
        for seed, rate in enumerate(per_seed):
            run = group / method / f"seed-{seed}"
            run.mkdir(parents=True)
            (run / "config.json").write_text(json.dumps({"method": method, "seed": seed, "x": 1}))
            (run / "benchmark.json").write_text(json.dumps({"success_rate": rate,
                                                            "episodes": episodes(rate)}))
            rows = ["iteration,success_rate,adversary_entropy,temperature_mean"]
            rows += [f"{i},{0.1 * i + 0.01 * seed},{-0.5 * i},{0.05 / (i + 1)}"
                     for i in range(1, iterations + 1)]
            (run / "log.csv").write_text("\n".join(rows) + "\n")
            # seed n trained (n + 1) x 1,800 s over 1,000 environment steps per iteration
            (run / "done.json").write_text(json.dumps({
                "train_wall_s": 1800.0 * (seed + 1), "env_steps": 1000 * iterations,
                "iterations": iterations}))
    return group


def test_table_numbers_by_hand(tmp_path):
    make_results(tmp_path, {"hiqarl": [0.2, 0.4, 0.6], "rarl": [0.1, 0.1, 0.1], "static": [0.0],
                            "random": [0.0, 0.0, 0.0, 1.0]})
    main = make_table.main
    assert main(["--experiment", "exp", "--runs-dir", str(tmp_path),
                 "--output-dir", str(tmp_path / "out")]) == 0
    table = json.loads((tmp_path / "out" / "table.json").read_text())
    assert table["hiqarl"]["mean"] == pytest.approx(0.4)
    assert table["hiqarl"]["std"] == pytest.approx(0.2)  # sample std of 0.2, 0.4, 0.6
    # percentile bootstrap of the mean, its exact resampling distribution: 3 seeds resampled
    # give the mean 0.2 (all three draws the 0.2 seed) with probability 1/27 = 3.7 % > 2.5 %, and
    # 0.6 likewise, so the 2.5 and 97.5 % quantiles are 0.2 and 0.6 (10,000 resamples hold
    # ~370 +- 19 of each, far from the 250 at which a quantile would move)
    assert table["hiqarl"]["ci95"] == pytest.approx([0.2, 0.6])
    # seeds 0, 0, 0, 1: the resampled mean is k/4 with k ~ Binomial(4, 1/4); P(k = 0) = 0.32,
    # P(k <= 2) = 0.949 < 0.975 <= P(k <= 3) = 0.996: the interval is [0, 0.75] (a basic
    # bootstrap interval would be [2 * 0.25 - 0.75, 2 * 0.25 - 0] = [-0.25, 0.5])
    assert table["random"]["ci95"] == pytest.approx([0.0, 0.75], abs=1e-12)
    assert table["rarl"]["ci95"] == pytest.approx([0.1, 0.1])
    assert table["static"]["seeds"] == 1 and table["static"]["ci95"] is None  # nothing to resample
    assert table["hiqarl"]["paper"] == [0.39, 0.09]
    assert table["hiqarl"]["ci_method"] == "95 % CI (percentile bootstrap)"
    md = (tmp_path / "out" / "table.md").read_text()
    assert "| ours: 95 % CI (percentile bootstrap) |" in md
    assert "| Hi-QARL (ours) | 3 | 0.40 +- 0.20 | [0.20, 0.60] |" in md
    assert "| Random | 4 | 0.25 +- 0.50 | [0.00, 0.75] |" in md
    assert "| Static | 1 | 0.00 +- 0.00 | - |" in md
    # outcomes pooled over 30 episodes: 12 reached; failures 8, 6, 4 split evenly -> 9 and 9
    assert table["hiqarl"]["outcomes"] == pytest.approx(
        {"reached": 0.4, "collided": 0.3, "fell": 0.0, "timeout": 0.3})
    assert "| Hi-QARL (ours) | 0.40 | 0.30 | 0.00 | 0.30 |" in md
    # collisions: failures 8, 6, 4 give walls at j = 0, 4 / 0, 4 / 0 and the moving obstacle at
    # j = 2, 6 / 2 / 2: 5 and 4 of 30 episodes
    assert table["hiqarl"]["collided_with"] == pytest.approx(
        {"moving_obstacle": 4 / 30, "static_obstacle": 0.0, "wall": 5 / 30})
    assert "| Hi-QARL (ours) | 0.13 | 0.00 | 0.17 |" in md
    tex = (tmp_path / "out" / "table.tex").read_text()
    assert r"$0.40\pm0.20$ & $[0.20, 0.60]$" in tex and "percentile bootstrap" in tex
    # the cost: Hi-QARL's three seeds 0.5 + 1 + 1.5 h, Random's four 0.5 + 1 + 1.5 + 2 h,
    # Static's one 0.5 h; 11 runs, 3 + 3 + 0.5 + 5 = 11.5 core-hours in all
    cost = json.loads((tmp_path / "out" / "cost.json").read_text())
    assert cost["hiqarl"]["core_hours"] == pytest.approx(3.0)
    assert cost["hiqarl"]["hours_per_run"] == pytest.approx(1.0)
    assert (cost["random"]["least_h"], cost["random"]["most_h"]) == pytest.approx((0.5, 2.0))
    assert cost["all"] == pytest.approx({"runs": 11, "core_hours": 11.5})
    assert cost["static"]["env_steps"] == 4000
    assert "| Random | 4 | 5.0 | 1.25 (0.50-2.00) | 16,000 |" in (
        tmp_path / "out" / "cost.md").read_text()


def test_the_cost_table_gives_the_slurm_array_that_reruns_its_runs(tmp_path):
    group = make_results(tmp_path, {"hiqarl": [0.2, 0.4], "static": [0.1, 0.3, 0.5]})
    for run in group.glob("*/seed-*"):
        method, seed = run.parent.name, run.name.removeprefix("seed-")
        (run / "run_info.json").write_text(json.dumps({"command": [
            "python", "launchers/train.py", "--method", method, "--seed", seed, "--config",
            "paper", "--experiment", "exp", "--quiet", "spdl.xi=150"]}))
    args = ["--experiment", "exp", "--runs-dir", str(tmp_path), "--output-dir", str(tmp_path / "o")]
    assert make_table.main(args) == 0
    # the longest run: seed 2, 3 x 1,800 s = 1.5 h; x 1.5 = 135 min, rounded up to 140
    expected = ("hiqarl sweep --backend slurm --config paper --experiment exp --methods static "
                "hiqarl --seeds 0 1 2 --partition PARTITION --time 140 --cpus 1 --mem 8G "
                "spdl.xi=150")
    assert json.loads((tmp_path / "o" / "cost.json").read_text())["slurm_command"] == expected
    assert f"    {expected}" in (tmp_path / "o" / "cost.md").read_text()
    info = group / "static" / "seed-1" / "run_info.json"  # one run trained with other overrides
    info.write_text(info.read_text().replace("spdl.xi=150", "spdl.xi=100"))
    assert make_table.main(args) == 0
    assert json.loads((tmp_path / "o" / "cost.json").read_text())["slurm_command"] is None


def test_unfinished_runs_are_left_out_of_table_and_figures(tmp_path, capsys):
    group = make_results(tmp_path, {"hiqarl": [0.2, 0.4], "rarl": [0.1]})
    (group / "hiqarl" / "seed-1" / "done.json").unlink()  # still training
    main = make_table.main
    assert main(["--experiment", "exp", "--runs-dir", str(tmp_path),
                 "--output-dir", str(tmp_path / "out")]) == 0
    table = json.loads((tmp_path / "out" / "table.json").read_text())
    assert table["hiqarl"]["seeds"] == 1 and table["hiqarl"]["mean"] == pytest.approx(0.2)
    assert "leaving out" in capsys.readouterr().err
    from hiqarl.stored_runs import run_folders
    assert [r.name for r in run_folders(group)["hiqarl"]] == ["seed-0"]


def test_runs_sort_by_seed_number_and_an_evaluation_is_kept_only_for_its_settings(tmp_path):
    from foundation.config import to_dict
    from hiqarl.benchmark import BenchmarkConfig
    from hiqarl.stored_runs import evaluated_with, run_folders, seed_of
    group = make_results(tmp_path, {"static": [0.5] * 11})
    assert seed_of(group / "static" / "seed-10") == 10
    assert [r.name for r in run_folders(group)["static"]][-3:] == ["seed-8", "seed-9", "seed-10"]
    folder, settings = tmp_path / "played", to_dict(BenchmarkConfig())
    assert not evaluated_with(folder, "benchmark.json", settings, BenchmarkConfig)  # none stored
    folder.mkdir()
    (folder / "benchmark.json").write_text(json.dumps({"settings": settings}))
    assert evaluated_with(folder, "benchmark.json", settings, BenchmarkConfig)
    other = {**settings, "episodes": settings["episodes"] + 1}
    assert not evaluated_with(folder, "benchmark.json", other, BenchmarkConfig)
    assert not evaluated_with(folder, "validation.json", settings, BenchmarkConfig)


def test_table_refuses_runs_of_different_configs(tmp_path, capsys):
    group = make_results(tmp_path, {"hiqarl": [0.2, 0.4]})
    (group / "hiqarl" / "seed-1" / "config.json").write_text(
        json.dumps({"method": "hiqarl", "seed": 1, "x": 2}))
    main = make_table.main
    assert main(["--experiment", "exp", "--runs-dir", str(tmp_path),
                 "--output-dir", str(tmp_path / "out")]) == 2
    assert "different configs" in capsys.readouterr().err


def test_table_refuses_runs_evaluated_under_different_settings(tmp_path, capsys):
    group = make_results(tmp_path, {"hiqarl": [0.2, 0.4], "rarl": [0.1]})
    for method, seed, episodes_trained in (("hiqarl", 0, 600), ("hiqarl", 1, 600),
                                           ("rarl", 0, 150)):
        (group / method / f"seed-{seed}" / "best_response.json").write_text(json.dumps(
            {"success_rate": 0.1, "episodes": episodes(0.1),
             "settings": {"episodes": 10, "best_response": {"episodes": episodes_trained}}}))
    main = make_table.main
    args = ["--experiment", "exp", "--runs-dir", str(tmp_path), "--output-dir", str(tmp_path / "o")]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "best_response.json" in err and "different best_response" in err
    assert "'episodes': 150," in err and "'episodes': 600," in err
    (group / "rarl" / "seed-0" / "best_response.json").unlink()  # the runs now agree
    stated = group / "hiqarl" / "seed-1" / "best_response.json"  # the objective named, as now
    stated.write_text(json.dumps({"success_rate": 0.1, "episodes": episodes(0.1), "settings": {
        "episodes": 10, "best_response": {"episodes": 600, "objective": "table5"}}}))
    assert main(args) == 0
    assert json.loads((tmp_path / "o" / "table-best-response.json").read_text())["hiqarl"][
        "seeds"] == 2


def test_config_sections_a_method_never_reads_may_differ(tmp_path):
    from foundation.errors import StoredRunsError
    from hiqarl.stored_runs import check_one_config
    group = tmp_path / "exp"
    runs = {}
    for method, seed, spdl in [("hiqarl", 0, 50), ("hiqarl", 1, 50), ("rarl", 0, 1000),
                               ("static", 0, 7)]:
        run = runs[method, seed] = group / method / f"seed-{seed}"
        run.mkdir(parents=True)
        (run / "config.json").write_text(json.dumps(
            {"method": method, "seed": seed, "x": 1, "spdl": {"init_rate": spdl},
             "adversary": {"lr": 3 if method == "static" else 1}}))
    check_one_config(group, list(runs.values()))  # RARL reads no spdl, Static no adversary
    (runs["hiqarl", 1] / "config.json").write_text(json.dumps(
        {"method": "hiqarl", "seed": 1, "x": 1, "spdl": {"init_rate": 1000}, "adversary": {"lr": 1}}))
    with pytest.raises(StoredRunsError, match="hiqarl/seed-1 differs from .*hiqarl/seed-0 in 'spdl'"):
        check_one_config(group, list(runs.values()))


def test_plots_from_stored_logs(tmp_path):
    make_results(tmp_path, {"hiqarl": [0.2, 0.4], "rarl": [0.1, 0.1]})
    assert make_plots.main(["--experiment", "exp", "--runs-dir", str(tmp_path),
                       "--output-dir", str(tmp_path / "fig")]) == 0
    for name in ("online_success_rate", "adversary_entropy", "hiqarl_temperature"):
        for ext in ("png", "pdf"):
            assert (tmp_path / "fig" / f"{name}.{ext}").stat().st_size > 1000
    x, values = training_plots.curves(sorted((tmp_path / "exp" / "hiqarl").glob("seed-*")), "success_rate")
    assert list(x) == [1, 2, 3, 4]
    assert values.mean(axis=0) == pytest.approx([0.105, 0.205, 0.305, 0.405])


def test_the_training_curves_band_is_the_t_interval_over_seeds():
    """Two seeds [0, 1] and [1, 3]: means 0.5 and 2, sample std 0.7071 and 1.4142, standard
    errors 0.5 and 1; t(0.975, 1 dof) = 12.706, so half-widths 6.353 and 12.706."""
    mean, low, high = training_plots.seed_band(np.array([[0.0, 1.0], [1.0, 3.0]]))
    assert mean == pytest.approx([0.5, 2.0])
    assert high - mean == pytest.approx([6.3531, 12.7062], abs=1e-3)
    assert mean - low == pytest.approx(high - mean)
    assert training_plots.seed_band(np.array([[0.2, 0.4]]))[1:] == (None, None)


def test_the_shipped_protagonist_is_the_median_seeds(tmp_path):
    """The rule by hand: rates 0.5, 0.2, 0.8, 0.2 for seeds 0-3 sort as (0.2, seed 1),
    (0.2, seed 3), (0.5, seed 0), (0.8, seed 2); the lower middle of four is seed 3. An
    unfinished run does not count; a finished one without outcomes is refused."""
    from foundation.errors import StoredRunsError
    from hiqarl.benchmark import PROTOCOLS, BENCHMARK_ADVERSARY, benchmark_settings
    from hiqarl.shipped_protagonist import median_run
    settings = benchmark_settings(PROTOCOLS["benchmark"].cfg, BENCHMARK_ADVERSARY)
    for seed, rate in enumerate([0.5, 0.2, 0.8, 0.2, 0.0]):
        run = tmp_path / "exp" / "hiqarl" / f"seed-{seed}"
        run.mkdir(parents=True)
        (run / "benchmark.json").write_text(json.dumps(
            {"settings": settings, "success_rate": rate, "episodes": []}))
        if seed < 4:  # seed 4 unfinished
            (run / "done.json").write_text("{}")
    run, rates = median_run(tmp_path / "exp", "hiqarl")
    assert run.name == "seed-3" and rates == {0: 0.5, 1: 0.2, 2: 0.8, 3: 0.2}
    (tmp_path / "exp" / "hiqarl" / "seed-2" / "benchmark.json").unlink()
    with pytest.raises(StoredRunsError, match="seed-2 has no benchmark.json"):
        median_run(tmp_path / "exp", "hiqarl")
    from launchers import ship_protagonist
    out = tmp_path / "shipped"
    for argv in (["--method", "ppo"], ["--protocol", "nope"], []):  # the last: seed-2 unplayed
        assert ship_protagonist.main(["--runs-dir", str(tmp_path), "--experiment", "exp",
                                      "--output", str(out), *argv]) == 2
    assert not out.exists()


def test_quickstart_trains_evaluates_and_draws_then_skips_on_rerun(tmp_path, capsys):
    """The README's main job end to end on a tiny budget: a Hi-QARL run, its benchmark
    evaluation against the shipped benchmark adversary, and the picture; then a shipped
    protagonist (here one shipped from a tiny run of its own) on the same episodes, with its
    picture and GIF; a rerun redoes nothing."""
    from launchers import evaluate, quickstart, ship_protagonist
    small = {"batch_size": 8, "initial_replay_size": 8, "warmup_transitions": 8, "hidden": "(16,)",
             "compile": "false"}
    overrides = ["iterations=1", "env.episode_s=0.4", "schedule.temperatures_per_iteration=1"] + [
        f"{agent}.{k}={v}" for agent in ("protagonist", "adversary") for k, v in small.items()]
    shipped = tmp_path / "shipped"
    args = ["--episodes", "1", "--output", str(tmp_path), "--shipped", str(shipped), *overrides]
    assert quickstart.main(args) == 2  # no protagonist shipped there: refused before any work
    assert "holds no SHIPPED.json" in capsys.readouterr().err
    assert not (tmp_path / "runs").exists()
    bench = ["--experiment", "exp", "--runs-dir", str(tmp_path / "ship")]
    assert train.main(["--method", "hiqarl", "--config", "quick", "--seed", "1", "--quiet",
                       *bench, *overrides]) == 0
    assert evaluate.main([*bench, "--episodes", "1", "--no-calibration"]) == 0
    assert ship_protagonist.main([*bench, "--output", str(shipped)]) == 0
    record = json.loads((shipped / "SHIPPED.json").read_text())
    source = tmp_path / "ship" / "exp" / "hiqarl" / "seed-1"
    assert record["made_from"] == str(source) and list(record["success_rates"]) == ["1"]
    assert (shipped / "protagonist.msh").read_bytes() == (source / "protagonist.msh").read_bytes()
    assert "ship_protagonist.py --experiment exp" in (shipped / "COMMAND").read_text()
    capsys.readouterr()
    assert quickstart.main(args) == 0
    run = tmp_path / "runs" / "quick" / "hiqarl" / "seed-0"
    result = json.loads((run / "benchmark.json").read_text())
    assert len(result["episodes"]) == 1 and result["method"] == "hiqarl"
    assert result["settings"]["temperature"] == 1e-3
    assert (tmp_path / "benchmark_episode.png").stat().st_size > 10_000
    first = result["episodes"][0]  # the picture is the benchmark's first episode
    out = capsys.readouterr().out
    assert f"{first['length']} steps, success={first['success']}" in out
    played = json.loads((tmp_path / "shipped_protagonist" / "benchmark.json").read_text())
    assert played["settings"] == result["settings"] and len(played["episodes"]) == 1
    assert (f"success rate {played['success_rate']:.2f} over 1 benchmark episodes" in out)
    first = played["episodes"][0]
    assert f"shipped_episode.png: {first['length']} steps, success={first['success']}" in out
    assert (tmp_path / "shipped_episode.png").stat().st_size > 10_000
    assert ((tmp_path / "shipped_episode.gif").stat().st_size > 10_000
            if "MUJOCO_GL=" in out else "no GIF" in out)
    log = (run / "log.csv").read_text().splitlines()
    assert quickstart.main(args) == 0
    out = capsys.readouterr().out
    assert "already evaluated" in out and out.count("nothing to do") == 3
    assert (run / "log.csv").read_text().splitlines() == log


def test_parallel_evaluation_equals_serial_and_a_new_adversary_re_evaluates(tmp_path, capsys):
    from launchers import evaluate
    small = {"batch_size": 8, "initial_replay_size": 8, "warmup_transitions": 8, "hidden": "(16,)",
             "compile": "false"}
    overrides = ["iterations=1", "env.episode_s=0.4", "schedule.temperatures_per_iteration=1"] + [
        f"{agent}.{k}={v}" for agent in ("protagonist", "adversary") for k, v in small.items()]
    for method in ("rarl", "static"):
        assert train.main(["--method", method, "--config", "quick", "--runs-dir", str(tmp_path),
                           "--experiment", "exp", "--quiet", *overrides]) == 0
    base = ["--experiment", "exp", "--runs-dir", str(tmp_path), "--episodes", "2",
            "--no-calibration"]
    assert evaluate.main(base + ["--jobs", "2"]) == 0
    parallel = {m: json.loads((tmp_path / "exp" / m / "seed-0" / "benchmark.json").read_text())
                for m in ("rarl", "static")}
    assert evaluate.main(base + ["--jobs", "1", "--force"]) == 0
    for m, result in parallel.items():
        serial = json.loads((tmp_path / "exp" / m / "seed-0" / "benchmark.json").read_text())
        assert serial == result and len(serial["episodes"]) == 2
    # another benchmark adversary is not "already evaluated" (settings hold its path and sha256)
    other = tmp_path / "adv"
    other.mkdir()
    for name in ("agent.msh", "config.json"):
        blob = (REPO_ROOT / "results" / "pretrained" / "benchmark_adversary" / name).read_bytes()
        (other / name).write_bytes(blob)
    capsys.readouterr()
    assert evaluate.main(base + ["--adversary", str(other), "--methods", "static"]) == 0
    assert "success rate" in capsys.readouterr().out
    assert evaluate.main(base + ["--adversary", str(other), "--methods", "static"]) == 0
    assert "already evaluated" in capsys.readouterr().out
    assert evaluate.main(base + ["--jobs", "0"]) == 2
    assert not (tmp_path / "exp" / "calibration").exists()
    # the calibration protagonists: the same episodes, kept beside the runs, not redone
    calibrated = base[:-1] + ["--methods", "static", "--episodes", "1"]
    assert evaluate.main(calibrated) == 0
    for name in ("straight", "swerve"):
        stored = json.loads((tmp_path / "exp" / "calibration" / name / "benchmark.json")
                            .read_text())
        assert stored["method"] == f"calibration-{name}" and len(stored["episodes"]) == 1
        assert stored["settings"]["locomotion_policy"] == "results/pretrained/locomotion"
    capsys.readouterr()
    assert evaluate.main(calibrated) == 0
    assert capsys.readouterr().out.count("already evaluated") == 3


def test_every_protocol_with_stored_outcomes_gets_its_table(tmp_path, capsys):
    group = make_results(tmp_path, {"hiqarl": [0.2, 0.4], "rarl": [0.1, 0.3]})
    for method, rates in (("hiqarl", (0.6, 0.8)), ("rarl", (0.5, 0.5))):
        for seed, rate in enumerate(rates):
            (group / method / f"seed-{seed}" / "validation_pool.json").write_text(
                json.dumps({"success_rate": rate, "episodes": episodes(rate)}))
    (group / "rarl" / "seed-0" / "best_response.json").write_text(
        json.dumps({"success_rate": 0.0, "episodes": episodes(0.0)}))
    (group / "hiqarl" / "seed-1" / "best_response_zero_sum.json").write_text(
        json.dumps({"success_rate": 0.1, "episodes": episodes(0.1)}))
    main = make_table.main
    out = tmp_path / "out"
    assert main(["--experiment", "exp", "--runs-dir", str(tmp_path), "--output-dir", str(out)]) == 0
    assert ("also wrote table-validation-pool.md, table-best-response.md, "
            "table-best-response-zero-sum.md, cost.md") in capsys.readouterr().out
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [f"{stem}.{ext}" for stem in ("table", "table-validation-pool", "table-best-response",
                                      "table-best-response-zero-sum")
         for ext in ("md", "tex", "json")] + ["cost.md", "cost.json"])
    assert "| Hi-QARL (ours) | 1 | 0.10 +- 0.00 |" in (
        out / "table-best-response-zero-sum.md").read_text()
    pool = json.loads((out / "table-validation-pool.json").read_text())
    assert pool["hiqarl"]["mean"] == pytest.approx(0.7) and pool["rarl"]["std"] == 0.0
    # Welch's t between [0.6, 0.8] and [0.5, 0.5]: the second has no variance, t = 0.2 /
    # sqrt(0.02 / 2) = 2 on 1 degree of freedom, two-sided p = 1 - 2 atan(2) / pi = 0.2952
    assert pool["rarl"]["hiqarl_vs_this"]["welch"]["p"] == pytest.approx(0.2952, abs=1e-4)
    md = (out / "table-validation-pool.md").read_text()
    assert "protocol `validation-pool` (`validation_pool.json`)" in md
    assert "| Hi-QARL (ours) | 2 | 0.70 +- 0.14 | [0.60, 0.80] | - |" in md  # no paper numbers
    assert "| RARL | 1 | 0.00 +- 0.00 | - |" in (out / "table-best-response.md").read_text()
    assert "| Hi-QARL (ours) | 2 | 0.30 +- 0.14 |" in (out / "table.md").read_text()
    assert "0.39 +- 0.09" in (out / "table.md").read_text()  # the paper's, on its protocol
    for run in group.glob("*/seed-*"):  # validation outcomes only: no paper table, no error
        (run / "benchmark.json").unlink()
        (run / "best_response.json").unlink(missing_ok=True)
        (run / "best_response_zero_sum.json").unlink(missing_ok=True)
    assert main(["--experiment", "exp", "--runs-dir", str(tmp_path), "--output-dir",
                 str(tmp_path / "only")]) == 0
    assert sorted(p.name for p in (tmp_path / "only").iterdir()) == [
        "cost.json", "cost.md", "table-validation-pool.json", "table-validation-pool.md",
        "table-validation-pool.tex"]
    for run in group.glob("*/seed-*"):
        (run / "validation_pool.json").unlink()
    capsys.readouterr()
    assert main(["--experiment", "exp", "--runs-dir", str(tmp_path)]) == 2
    assert "holds no evaluated runs" in capsys.readouterr().err


def test_calibration_protagonists_are_rows_of_the_table(tmp_path):
    group = make_results(tmp_path, {"hiqarl": [0.2, 0.4], "rarl": [0.1, 0.3]})
    for name, rate in (("straight", 0.3), ("swerve", 0.5)):
        folder = group / "calibration" / name
        folder.mkdir(parents=True)
        (folder / "benchmark.json").write_text(json.dumps({"success_rate": rate,
                                                           "episodes": episodes(rate)}))
    main = make_table.main
    assert main(["--experiment", "exp", "--runs-dir", str(tmp_path),
                 "--output-dir", str(tmp_path / "out")]) == 0
    # Wilson, 3 of 10: centre (0.3 + z^2/20) / (1 + z^2/10) = 0.3555, half-width 0.2477
    table = (tmp_path / "out" / "table.md").read_text()
    assert "| Straight walker (scripted) | - | 0.30 (10 episodes) | [0.11, 0.60] (Wilson) | - |" \
        in table
    assert "| Swerver (scripted) | - | 0.50 (10 episodes) |" in table
    stored = json.loads((tmp_path / "out" / "table.json").read_text())["calibration"]
    assert stored["straight"]["wilson_ci95"] == pytest.approx([0.1078, 0.6032], abs=1e-4)
    assert "Straight walker (scripted) & -- & $0.30$" in (tmp_path / "out" / "table.tex").read_text()


def test_calibration_of_other_benchmark_settings_is_left_out(tmp_path, capsys):
    group = make_results(tmp_path, {"hiqarl": [0.2, 0.4]})
    for run in (group / "hiqarl").glob("seed-*"):
        stored = json.loads((run / "benchmark.json").read_text())
        (run / "benchmark.json").write_text(json.dumps({**stored, "settings": {"episodes": 10}}))
    for name, settings in (("straight", {"episodes": 10, "locomotion_policy": "p"}),
                           ("swerve", {"episodes": 20, "locomotion_policy": "p"})):
        (group / "calibration" / name).mkdir(parents=True)
        (group / "calibration" / name / "benchmark.json").write_text(json.dumps(
            {"settings": settings, "success_rate": 0.3, "episodes": episodes(0.3)}))
    main = make_table.main
    assert main(["--experiment", "exp", "--runs-dir", str(tmp_path),
                 "--output-dir", str(tmp_path / "out")]) == 0
    table = (tmp_path / "out" / "table.md").read_text()
    assert "Straight walker (scripted)" in table and "Swerver" not in table
    assert "leaving out the calibration protagonist swerve" in capsys.readouterr().err
    # a best response stores the calibration's gait with the runs' settings too: not a difference
    for folder in [*(group / "hiqarl").glob("seed-*"), group / "calibration" / "straight"]:
        (folder / "best_response_collision.json").write_text(json.dumps(
            {"settings": {"episodes": 10, "locomotion_policy": "p"}, "success_rate": 0.3,
             "episodes": episodes(0.3)}))
    assert main(["--experiment", "exp", "--runs-dir", str(tmp_path),
                 "--output-dir", str(tmp_path / "out")]) == 0
    assert "| Straight walker (scripted) | - | 0.30 (10 episodes)" in (
        tmp_path / "out" / "table-best-response-collision.md").read_text()
    assert "leaving out the calibration protagonist straight" not in capsys.readouterr().err


def test_success_by_protocol_figure(tmp_path):
    group = make_results(tmp_path, {"hiqarl": [0.2, 0.4], "rarl": [0.1, 0.1]})
    for seed, rate in enumerate((0.0, 0.1)):
        (group / "hiqarl" / f"seed-{seed}" / "best_response.json").write_text(
            json.dumps({"success_rate": rate, "episodes": episodes(rate)}))
    (group / "rarl" / "seed-1" / "best_response_zero_sum.json").write_text(
        json.dumps({"success_rate": 0.0, "episodes": episodes(0.0)}))
    (group / "calibration" / "swerve").mkdir(parents=True)
    (group / "calibration" / "swerve" / "benchmark.json").write_text(
        json.dumps({"success_rate": 0.6, "episodes": episodes(0.6)}))
    results = training_plots.protocol_results(group)
    assert results == {"fixed benchmark": {"RARL": [0.1, 0.1], "Hi-QARL (ours)": [0.2, 0.4],
                                           "Swerver (scripted)": [0.6, 10]},
                       "best response": {"Hi-QARL (ours)": [0.0, 0.1]},
                       "zero-sum best response": {"RARL": [0.0]}}
    paths = training_plots.protocol_figure(group, tmp_path / "fig")
    assert [p.name for p in paths] == ["success_by_protocol.png", "success_by_protocol.pdf"]
    assert all(p.stat().st_size > 1000 for p in paths)
    empty = make_results(tmp_path / "other", {"rarl": [0.1]})
    for run in empty.glob("*/seed-*"):
        (run / "benchmark.json").unlink()
    assert training_plots.protocol_figure(empty, tmp_path / "fig2") == []  # nothing evaluated: no figure


def test_adversary_curves_from_a_pool_log_and_a_best_response(tmp_path, capsys):
    # the means of 3 consecutive values of 1, 2, 4, 8: (1 + 2 + 4) / 3 and (2 + 4 + 8) / 3
    assert adversary_curves.moving_average([1, 2, 4, 8], 3) == pytest.approx([7 / 3, 14 / 3])
    assert adversary_curves.moving_average([1, 2], 20) == pytest.approx([1.5])  # shorter: its mean
    adversary = tmp_path / "adv"
    adversary.mkdir()
    rows = ["episode,adversary_return,collided,reached,protagonist_success,protagonist"]
    rows += [f"{i},{i * 0.5},0,1,1,{'straight' if i % 2 else 'runs/pool/rarl/seed-100'}"
             for i in range(1, 9)]
    (adversary / "train_log.csv").write_text("\n".join(rows) + "\n")
    (adversary / "config.json").write_text(json.dumps({"plateau_episode": None}))
    curve = adversary_curves.adversary_curve(adversary)
    assert [r["protagonist"] for r in curve["rows"][:2]] == ["straight", "runs/pool/rarl/seed-100"]
    assert curve["rows"][3]["adversary_return"] == 2.0 and curve["plateau_episode"] is None
    group = make_results(tmp_path, {"rarl": [0.1]})
    run = group / "rarl" / "seed-0"
    (run / "best_response.json").write_text(json.dumps({
        "success_rate": 0.0, "episodes": [], "plateau_episode": 2,
        "learning_curve": [{"episode": i, "adversary_return": float(i)} for i in (1, 2, 3)]}))
    assert adversary_curves.adversary_curve(run)["label"] == "best response to rarl seed-0"
    (run / "best_response_zero_sum.json").write_text((run / "best_response.json").read_text())
    zero_sum = adversary_curves.adversary_curve(run / "best_response_zero_sum.json")
    assert zero_sum["label"] == "zero-sum best response to rarl seed-0"
    assert [r["adversary_return"] for r in zero_sum["rows"]] == [1.0, 2.0, 3.0]
    assert plot_adversary_curves.main([str(adversary), str(run), "--window", "2",
                       "--output-dir", str(tmp_path / "fig")]) == 0
    assert all((tmp_path / "fig" / f"adversary_curves.{e}").stat().st_size > 1000
               for e in ("png", "pdf"))
    capsys.readouterr()
    assert plot_adversary_curves.main([str(tmp_path), "--output-dir", str(tmp_path / "fig2")]) == 2
    assert "holds neither train_log.csv" in capsys.readouterr().err
    assert not (tmp_path / "fig2").exists()
    assert plot_adversary_curves.main([str(run), "--window", "0"]) == 2
