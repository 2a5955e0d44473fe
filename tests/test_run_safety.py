"""Runs that cannot be spoiled: one writer per run folder, sweeps that report failed tasks and
stop their children."""
import re
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from foundation.errors import RunLockedError
from foundation.paths import REPO_ROOT
from foundation.run_folder import RunFolder
from hiqarl.sweep import run_local

HOLD = textwrap.dedent("""
    import sys, time
    from foundation.run_folder import RunFolder
    with RunFolder(sys.argv[1], {}, []).lock():
        print("holding", flush=True)
        time.sleep(60)
""")


def hold_lock(folder):
    child = subprocess.Popen([sys.executable, "-c", HOLD, str(folder)], cwd=REPO_ROOT,
                             stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "holding"
    return child


def test_a_second_writer_is_refused_until_the_first_dies(tmp_path):
    child = hold_lock(tmp_path)
    try:
        run = RunFolder(tmp_path, {}, [])
        assert run.locked
        with pytest.raises(RunLockedError, match=f"pid {child.pid}"):
            with run.lock():
                pass
    finally:
        child.kill()
        child.wait()
    assert not run.locked  # the lock died with its process
    with run.lock():
        assert (tmp_path / ".lock").read_text().strip() != str(child.pid)


def test_train_launcher_refuses_a_locked_run_folder_in_one_line(tmp_path, capsys):
    from launchers import train
    folder = tmp_path / "quick" / "rarl" / "seed-0"
    child = hold_lock(folder)
    try:
        assert train.main(["--method", "rarl", "--runs-dir", str(tmp_path), "--quiet"]) == 2
    finally:
        child.kill()
        child.wait()
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "being written by another process" in err[0]
    assert not (folder / "config.json").exists()  # nothing written


def test_a_sweep_with_a_killed_task_fails_and_names_it(tmp_path, capsys):
    tasks = [{"method": "ok", "seed": 0, "command": [sys.executable, "-c", "pass"]},
             {"method": "killed", "seed": 1, "command": [
                 sys.executable, "-c", "import os, signal; os.kill(os.getpid(), signal.SIGKILL)"]},
             {"method": "failed", "seed": 2, "command": [sys.executable, "-c", "raise SystemExit(3)"]}]
    assert run_local(tasks, 2, tmp_path) == 1
    out = capsys.readouterr().out
    assert "2 of 3 tasks failed: killed seed 1 (-9), failed seed 2 (3)" in out
    assert run_local(tasks[:1], 1, tmp_path) == 0


def test_sigterm_to_a_sweep_stops_its_children(tmp_path):
    marker = tmp_path / "child.pid"
    script = textwrap.dedent(f"""
        import sys
        from pathlib import Path
        from hiqarl.sweep import run_local
        child = ("import os, time; from pathlib import Path; "
                 "Path({str(marker)!r}).write_text(str(os.getpid())); time.sleep(60)")
        tasks = [{{"method": "sleep", "seed": i, "command": [sys.executable, "-c", child]}}
                 for i in range(3)]
        sys.exit(run_local(tasks, 1, Path({str(tmp_path)!r})))
    """)
    sweep = subprocess.Popen([sys.executable, "-c", script], cwd=REPO_ROOT,
                             stdout=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120  # two interpreters start first: slow on a loaded machine
    while not (marker.exists() and marker.read_text()) and time.monotonic() < deadline:
        time.sleep(0.05)
    pid = int(marker.read_text())
    sweep.terminate()
    out, _ = sweep.communicate(timeout=30)
    assert sweep.returncode == 1 and "FAILED" in out
    assert "sleep seed 0: FAILED (-15)" in out  # the running one was stopped
    assert "not started: sleep seed 1, sleep seed 2" in out
    with pytest.raises(ProcessLookupError):
        import os
        os.kill(pid, 0)


def test_a_diverging_run_stops_naming_the_iteration_and_is_not_marked_done(
        locomotion_dir, tmp_path, capsys):
    from launchers import train
    small = {"batch_size": 8, "initial_replay_size": 8, "warmup_transitions": 8, "hidden": "(16,)",
             "compile": "false"}
    overrides = [f"locomotion_policy={locomotion_dir}", "iterations=3", "env.episode_s=0.4",
                 "schedule.temperatures_per_iteration=2", "schedule.fit_every=1"] + [
        f"{a}.{k}={v}" for a in ("protagonist", "adversary") for k, v in small.items()] + [
        f"{a}.{lr}=1e30" for a in ("protagonist", "adversary")
        for lr in ("actor_lr", "critic_lr")]
    assert train.main(["--method", "rarl", "--runs-dir", str(tmp_path), "--quiet",
                       *overrides]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    # caught after the iteration (a logged quantity) or within it (torch refusing a NaN policy)
    assert len(err) == 1 and re.search(r"diverged (at|during) iteration \d+: .+ (is not finite|"
                                       r"is beyond what the rewards allow)", err[0])
    assert not (tmp_path / "quick" / "rarl" / "seed-0" / "done.json").exists()


@pytest.mark.parametrize("value", ["inf", "nan", "0", "-1e-3"])
def test_learning_rates_must_be_finite_and_positive(value, tmp_path, capsys):
    from launchers import train
    assert train.main(["--method", "rarl", "--runs-dir", str(tmp_path),
                       f"protagonist.critic_lr={value}"]) == 2
    err = capsys.readouterr().err
    assert "critic_lr" in err and not any(tmp_path.iterdir())


def test_method_and_seed_overrides_are_refused_not_ignored(tmp_path, capsys):
    from launchers import train
    for override in ("seed=-3", "method=rarl"):
        assert train.main(["--method", "hiqarl", "--runs-dir", str(tmp_path), override]) == 2
        assert f"override {override} is not allowed" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def test_evaluating_a_misspelled_or_empty_experiment_fails(tmp_path, capsys):
    from launchers import evaluate
    assert evaluate.main(["--experiment", "quikc", "--runs-dir", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "holds no run folders" in err[0]


_BAD_JOBS = (["--jobs", "0"], "--jobs 0 must be >= 1")
_BAD_METHODS = (["--methods", "hiqarl", "qarl"],
                "unknown method(s) ['qarl']; allowed: ['hiqarl', 'rarl', 'static', 'random']")


@pytest.mark.parametrize("launcher, argv, words", [  # cross-play plays every method it finds
    (launcher, *bad) for launcher in ("sweep", "evaluate", "best_response", "cross_play")
    for bad in ((_BAD_JOBS, _BAD_METHODS) if launcher != "cross_play" else (_BAD_JOBS,))])
def test_launchers_refuse_bad_jobs_and_methods_in_one_line(launcher, argv, words, tmp_path, capsys):
    """Every launcher with these arguments refuses them the same way, before any work."""
    import importlib
    main = importlib.import_module(f"launchers.{launcher}").main
    assert main(argv + ["--runs-dir", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0] == f"error: {words}"


LAUNCHERS = sorted(p.stem for p in (REPO_ROOT / "launchers").glob("*.py")
                   if p.stem not in ("__init__", "cli"))
"""Every command with an argument parser (cli.py dispatches to them)."""


@pytest.mark.parametrize("launcher", LAUNCHERS)
def test_an_unknown_option_to_any_launcher_is_one_line(launcher, capsys):
    import importlib
    main = importlib.import_module(f"launchers.{launcher}").main
    with pytest.raises(SystemExit) as refused:
        main(["--no-such-option"])
    assert refused.value.code == 2
    line = one_error_line(capsys)
    # named with the options; a command with required options names those first
    assert re.fullmatch(r"error: unrecognized arguments: --no-such-option; the options of \S+ "
                        r"are --help, .* --help describes them", line) or \
        line.startswith("error: the following arguments are required: "), line


@pytest.mark.parametrize("launcher, argv, line", [
    ("train_locomotion", ["--seed"],
     "error: argument --seed: expected one argument (--seed: a non-negative integer)"),
    ("train_locomotion", ["--config"],
     "error: argument --config: expected one argument (--config: preset: ['paper', 'quick'])"),
    ("quickstart", ["--seed", "abc"], "error: argument --seed: invalid int value: 'abc'"),
    ("evaluate", ["--jobs", "two"], "error: argument --jobs: invalid int value: 'two' (--jobs: "
     "runs evaluated in parallel processes)"),
    ("train", [], "error: the following arguments are required: --method (--method: one of "
     "['hiqarl', 'rarl', 'static', 'random'])"),
])
def test_a_bad_or_missing_option_value_is_one_line_naming_what_it_takes(launcher, argv, line,
                                                                        capsys):
    import importlib
    with pytest.raises(SystemExit) as refused:
        importlib.import_module(f"launchers.{launcher}").main(argv)
    assert refused.value.code == 2 and one_error_line(capsys) == line


def test_the_locomotion_script_refuses_an_unknown_option_in_one_line():
    done = subprocess.run([sys.executable, "launchers/train_locomotion.py", "--bogus", "x=1"],
                          cwd=REPO_ROOT, capture_output=True, text=True)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr == (
        "error: unrecognized arguments: --bogus; the options of train_locomotion.py are --help, "
        "--config, --seed, --run-dir, --export, --quiet, --extend, and overrides (config "
        "overrides key=value, e.g. ppo.actor_lr=3e-4); train_locomotion.py --help describes "
        "them\n")


def test_a_resume_refuses_a_log_that_lacks_rows_and_drops_a_half_written_one(tmp_path):
    from foundation.errors import CheckpointError
    fields = ["iteration", "a", "b"]
    run = RunFolder(tmp_path, {}, fields)
    for i in (1, 2, 3):
        run.append_log({"iteration": i, "a": 0.5, "b": "x"})
    with open(run.log, "a") as fh:
        fh.write("1")  # a kill in the middle of row 4: "1" would read as iteration 1
    run.truncate_log(2)
    assert [line.split(",")[0] for line in run.log.read_text().splitlines()] == \
        ["iteration", "1", "2"]
    with pytest.raises(CheckpointError, match="holds iterations 1-2 .* at iteration 3"):
        run.truncate_log(3)
    run.log.write_text("iteration,a,b\n")  # cut to its header
    with pytest.raises(CheckpointError, match="holds iterations none"):
        run.truncate_log(2)
    run.log.unlink()
    with pytest.raises(CheckpointError, match="damaged"):
        run.truncate_log(1)


def test_garbage_in_done_json_is_a_clear_error(tmp_path):
    from foundation.errors import CheckpointError
    run = RunFolder(tmp_path, {}, [])
    run.done.write_text("{not json")
    with pytest.raises(CheckpointError, match="done.json is corrupt"):
        run.summary()


def test_atomic_files_keep_the_usual_mode_and_stale_temporaries_go(tmp_path):
    import os
    import stat
    from foundation.atomic_io import atomic_write_text
    atomic_write_text(tmp_path / "log.csv", "x\n")
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE((tmp_path / "log.csv").stat().st_mode) == 0o666 & ~mask
    stale = tmp_path / ".checkpoint.pkl.abc123.tmp"
    stale.write_bytes(b"half a checkpoint")
    with RunFolder(tmp_path, {}, []).lock():
        assert not stale.exists()


@pytest.mark.parametrize("override, words", [("torch_threads=0", "torch_threads=0 must be >= 1"),
                                             ("env.episode_s=0.01", "at least one navigation")])
def test_bad_values_inside_the_config_are_one_line_errors(override, words, tmp_path, capsys):
    from launchers import train
    assert train.main(["--method", "rarl", "--runs-dir", str(tmp_path), override]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0] and not any(tmp_path.iterdir())


def test_errors_raised_inside_training_are_one_line(locomotion_dir, tmp_path, capsys, monkeypatch):
    from launchers import train
    base = ["--method", "rarl", "--runs-dir", str(tmp_path), "--quiet",
            f"locomotion_policy={locomotion_dir}", "iterations=1", "env.episode_s=0.4"]
    monkeypatch.setenv("MENAGERIE_ROOT", str(tmp_path / "nowhere"))
    monkeypatch.setattr("mujoco_menagerie.get", lambda *a, **k: (_ for _ in ()).throw(
        OSError("no internet")), raising=False)
    assert train.main(base) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot load the Menagerie 'unitree_go1' model" in err[0]
    monkeypatch.undo()
    run = tmp_path / "quick" / "rarl" / "seed-0"
    run.mkdir(parents=True, exist_ok=True)
    (run / "checkpoint.pkl").write_bytes(b"not a checkpoint")
    assert train.main(base) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "checkpoint.pkl is corrupt" in err[0]


def test_a_corrupt_benchmark_json_names_its_file(tmp_path):
    from foundation.errors import StoredRunsError
    from hiqarl.stored_runs import read_benchmark
    (tmp_path / "benchmark.json").write_text('{"episodes": [')
    with pytest.raises(StoredRunsError, match="benchmark.json is corrupt"):
        read_benchmark(tmp_path)


def test_a_resubmitted_sweep_skips_tasks_slurm_still_holds(tmp_path, monkeypatch, capsys):
    """A fake squeue (its ``%i|%T|%r|%N|%o|%F|%K`` rows): task 1 of array 77 pending, task 0 gone
    (finished or failed)."""
    from launchers import sweep
    from hiqarl.sweep import record_submission
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    squeue = bin_dir / "squeue"
    squeue.write_text("#!/bin/sh\necho '77_1|PENDING|Priority||/x.sbatch|77|1'\n")
    squeue.chmod(0o755)
    monkeypatch.setenv("PATH", f"{bin_dir}:{__import__('os').environ['PATH']}")
    runs = tmp_path / "runs"
    folder = runs / "quick" / "slurm"
    folder.mkdir(parents=True)
    record_submission(folder, ["77_0", "77_1"], [str(runs / "quick" / "rarl" / f"seed-{s}")
                                                 for s in (0, 1)])
    assert sweep.main(["--backend", "slurm", "--dry-run", "--methods", "rarl", "--seeds", "0",
                       "1", "--runs-dir", str(runs)]) == 0
    out = capsys.readouterr().out
    assert "rarl seed 1: still queued or running" in out
    assert "2 tasks, 0 finished, 1 running, 1 to run" in out and "#SBATCH --array=0-0%1" in out


def test_a_sweep_checks_the_locomotion_policy_before_any_task(tmp_path, capsys):
    from launchers import sweep
    assert sweep.main(["--methods", "rarl", "--seeds", "0", "--runs-dir", str(tmp_path),
                       f"locomotion_policy={tmp_path / 'none'}"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "holds no policy.msh" in err[0] and not any(tmp_path.iterdir())


def test_a_diverging_locomotion_run_stops(tmp_path, monkeypatch):
    from foundation.errors import DivergenceError
    from hiqarl.locomotion_training import LocomotionTrainer, preset
    from foundation.config import override
    cfg = override(preset("quick"), {"total_env_steps": 16 * 32 * 2})
    trainer = LocomotionTrainer(cfg, tmp_path)
    original = trainer._log_row
    monkeypatch.setattr(trainer, "_log_row", lambda *a: {**original(*a), "actor_loss": float("nan")})
    with pytest.raises(DivergenceError, match="diverged at iteration 1: actor_loss = nan"):
        trainer.train(quiet=True)
    log = tmp_path / "log.csv"
    assert not (tmp_path / "done.json").exists()
    assert not log.exists() or len(log.read_text().splitlines()) <= 1  # no row of iteration 1


TINY_LOCOMOTION = ["--quiet", "n_envs=8", "steps_per_env=16", "total_env_steps=128"]
"""One iteration of 8 environments x 16 steps (two PPO minibatches of 64)."""


def one_error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def test_a_navigation_run_whose_values_leave_what_the_rewards_allow_stops(
        locomotion_dir, tmp_path, capsys):
    """Learning rates of 1e3 give finite garbage at once: the protagonist's critic loss beyond
    (2 * 10 * 36.39 / 0.01)^2 = 5.3e9, Table 4's bound, in the first iteration."""
    from launchers import train
    from conftest import TINY_SAC
    overrides = [f"locomotion_policy={locomotion_dir}", "iterations=2", "env.episode_s=0.4",
                 "schedule.temperatures_per_iteration=2", "schedule.fit_every=1"] + [
        f"{a}.{k}={v}" for a in ("protagonist", "adversary")
        for k, v in {**TINY_SAC, "actor_lr": 1e3, "critic_lr": 1e3, "lr_alpha": 1e3}.items()]
    assert train.main(["--method", "rarl", "--runs-dir", str(tmp_path), "--quiet",
                       *overrides]) == 2
    line = one_error_line(capsys)
    assert re.search(r"diverged at iteration 1: \w+_(critic|actor)_loss = \S+ is beyond what the "
                     r"rewards allow \(\|Q\| <= 10 r_max / \(1 - gamma\) = (3\.639e\+04|1000), ",
                     line), line
    run = tmp_path / "quick" / "rarl" / "seed-0"
    assert not (run / "done.json").exists() and not (run / "log.csv").exists()


def test_a_locomotion_policy_whose_std_overflows_stops_in_one_line(tmp_path, capsys):
    """ppo.actor_lr=1e3: the first gradient step sends the log-std to where exp overflows;
    either torch refuses Normal(scale=inf) inside the fit or the fit's actor loss comes out NaN
    (which one depends on the rounding of that one step), and the run stops in one line before
    any row is logged."""
    from launchers import train_locomotion
    run = tmp_path / "run"
    assert train_locomotion.main(["--run-dir", str(run), *TINY_LOCOMOTION,
                                  "ppo.actor_lr=1e3"]) == 2
    line = one_error_line(capsys)
    assert re.search(rf"{re.escape(str(run))} diverged (during|at) iteration 1: "
                     r"(a policy|actor_loss = nan)", line) and "not finite" in line, line
    assert not (run / "done.json").exists() and not (run / "log.csv").exists()


def test_unstable_simulation_options_are_refused_before_anything_is_written(tmp_path, capsys):
    """kp 1e6 at a 0.02-s step: timestep * omega = 0.02 * sqrt(1e6 * 73.7) = 172 >> 2, where
    explicit Euler diverges (the force limits keep it finite, so MuJoCo never warns); the
    default kp 35 at 0.004 s gives 0.2."""
    from launchers import train_locomotion
    from environments.locomotion import Go1Locomotion, servo_stability
    run = tmp_path / "run"
    assert train_locomotion.main(["--run-dir", str(run), *TINY_LOCOMOTION, "env.sim.kp=1e6",
                                  "env.sim.timestep=0.02"]) == 2
    line = one_error_line(capsys)
    assert "sim.kp=1e+06 with sim.timestep=0.02 is unstable: the joint servos' timestep * omega " \
           "is 172, explicit Euler needs < 2; lower sim.kp below 136" in line
    assert not run.exists()
    assert servo_stability(Go1Locomotion(n_envs=1)._model) == pytest.approx(0.203, abs=1e-3)


def test_mujoco_warnings_stop_the_run_naming_the_warning_and_the_settings(tmp_path, capsys):
    """A push of up to 1e11 m/s every control step: MuJoCo finds a velocity beyond its 1e10,
    resets that simulation and warns (mjWARN_BADQVEL); a NaN action is a bad control."""
    import numpy as np
    from environments.locomotion import Go1Locomotion, UnstableSimulation
    from launchers import train_locomotion
    run = tmp_path / "run"
    assert train_locomotion.main(["--run-dir", str(run), *TINY_LOCOMOTION,
                                  "env.randomization.push_velocity=1e11",
                                  "env.randomization.push_interval_s=0.02"]) == 2
    line = one_error_line(capsys)
    assert f"{run} diverged during iteration 1: the simulation became unstable: MuJoCo warned " \
           "mjWARN_BADQVEL (NaN, infinite or huge velocity) in environment" in line
    assert "check the simulation options (sim.timestep=0.004, sim.kp=35" in line
    assert not (run / "done.json").exists()
    env = Go1Locomotion(n_envs=2)
    action = np.zeros((2, 12))
    env.step_all(action)  # a healthy step warns nothing
    action[1, 3] = np.nan
    with pytest.raises(UnstableSimulation, match="mjWARN_BADCTRL .* in environment 1 of 2"):
        env.step_all(action)
    env.reset_all()  # a reset clears MuJoCo's counts
    env.step_all(np.zeros((2, 12)))


def test_a_checkpoint_of_the_wrong_shape_or_kind_is_one_line(tmp_path, capsys, locomotion_dir):
    import pickle
    from agents.learners import build_sac
    from agents.sac_config import SACConfig
    from foundation.checkpoint import load_checkpoint, save_checkpoint
    from foundation.errors import CheckpointError
    from launchers import train
    from mushroom_rl.core import MDPInfo
    from mushroom_rl.utils.spaces import Box
    run = tmp_path / "quick" / "rarl" / "seed-0"
    run.mkdir(parents=True)
    with open(run / "checkpoint.pkl", "wb") as fh:
        pickle.dump({"agents": {}, "state": {}, "rng": None}, fh)
    assert train.main(["--method", "rarl", "--runs-dir", str(tmp_path), "--quiet",
                       f"locomotion_policy={locomotion_dir}", "iterations=1",
                       "env.episode_s=0.4"]) == 2
    assert one_error_line(capsys).endswith("is not a hiqarl checkpoint: it holds no agents")
    info = MDPInfo(Box(-1, 1, (3,)), Box(-1, 1, (1,)), 0.9, 10)
    agent = build_sac(info, SACConfig(hidden=(8,), batch_size=4, initial_replay_size=10,
                                      compile=False))
    save_checkpoint(tmp_path / "other.pkl", {"protagonist": agent}, {"iteration": 3})
    agents, state = load_checkpoint(tmp_path / "other.pkl")
    assert state["iteration"] == 3 and state.get("env") is None
    with pytest.raises(CheckpointError,
                       match=r"holds no agent 'ppo' \(it holds \['protagonist'\]\)"):
        agents["ppo"]
    with pytest.raises(CheckpointError, match="holds no state entry 'env_steps'"):
        state["env_steps"]


def test_a_log_of_random_bytes_is_a_damaged_run_folder(tmp_path):
    from foundation.errors import CheckpointError
    run = RunFolder(tmp_path, {}, ["iteration", "a"])
    run.log.write_bytes(bytes(range(128, 256)) * 3)  # not UTF-8
    with pytest.raises(CheckpointError, match="log.csv is not a CSV log \\(UnicodeDecodeError"):
        run.truncate_log(1)
    run.log.write_text("\x01\x02,x\n3,4\n")  # UTF-8, but no iteration column
    with pytest.raises(CheckpointError, match="holds iterations none"):
        run.truncate_log(1)


def test_a_full_disk_while_exporting_the_policy_is_one_line(tmp_path, capsys, monkeypatch):
    import errno
    import shutil
    from launchers import train_locomotion

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")
    run = tmp_path / "run"
    monkeypatch.setattr("hiqarl.locomotion_training.export_policy", full)
    assert train_locomotion.main(["--run-dir", str(run), *TINY_LOCOMOTION]) == 2
    assert one_error_line(capsys) == f"error: cannot write the run folder {run}: [Errno 28] No " \
                                     "space left on device"
    assert not (run / "done.json").exists()
    monkeypatch.undo()
    (run / "done.json").write_text("{}")  # a finished run: only the copy remains
    monkeypatch.setattr(shutil, "copytree", full)
    assert train_locomotion.main(["--run-dir", str(run), *TINY_LOCOMOTION, "--export",
                                  str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err.strip() == (f"error: cannot export the policy to {tmp_path}"
                                               "/out: [Errno 28] No space left on device")


def test_an_export_that_fails_mid_copy_leaves_no_partial_folder(tmp_path, capsys, monkeypatch):
    import errno
    import shutil
    from launchers import train_locomotion
    run, out = tmp_path / "run", tmp_path / "out"
    argv = ["--run-dir", str(run), *TINY_LOCOMOTION, "--export", str(out)]
    copy = shutil.copyfile

    def full_at_run_info(src, dst, **kwargs):  # after the policy folder and train_config.json
        if Path(dst).name == "train_run_info.json":
            raise OSError(errno.ENOSPC, "No space left on device")
        return copy(src, dst, **kwargs)
    monkeypatch.setattr(shutil, "copyfile", full_at_run_info)
    assert train_locomotion.main(argv) == 2  # trains, then the export fails
    assert one_error_line(capsys) == f"error: cannot export the policy to {out}: [Errno 28] No " \
                                     "space left on device"
    assert (run / "done.json").exists() and sorted(tmp_path.iterdir()) == [run]  # no out, no tmp
    monkeypatch.undo()
    assert train_locomotion.main(argv) == 0  # the finished run, exported whole
    exported = {"COMMAND", "env_config.json", "policy.msh", "train_config.json", "train_log.csv",
                "train_run_info.json"}
    assert {p.name for p in out.iterdir()} == exported
    (out / "eval.json").write_text("{}")  # an evaluation written beside the export
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    monkeypatch.setattr(shutil, "copyfile", full_at_run_info)
    assert train_locomotion.main(argv) == 2  # a re-export fails mid-copy
    capsys.readouterr()
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # as it was, byte for byte
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "run"]
    monkeypatch.undo()
    (out / "COMMAND").write_text("stale\n")
    assert train_locomotion.main(argv) == 0  # a re-export replaces its files, keeps the others
    assert {p.name for p in out.iterdir()} == exported | {"eval.json"}
    assert (out / "COMMAND").read_text().startswith("python launchers/train_locomotion.py --run-dir")
    assert (out / "eval.json").read_text() == "{}"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "run"]


def test_refused_runs_create_no_folder(tmp_path, capsys, monkeypatch, locomotion_dir):
    from launchers import train, train_locomotion
    monkeypatch.setenv("MENAGERIE_ROOT", str(tmp_path / "nowhere"))
    monkeypatch.setattr("mujoco_menagerie.get", lambda *a, **k: (_ for _ in ()).throw(
        OSError("no internet")), raising=False)
    runs = tmp_path / "runs"
    assert train.main(["--method", "rarl", "--runs-dir", str(runs), "--quiet"]) == 2
    assert "cannot load the Menagerie 'unitree_go1' model" in one_error_line(capsys)
    assert train_locomotion.main(["--run-dir", str(runs / "loco"), *TINY_LOCOMOTION]) == 2
    assert "cannot load the Menagerie 'unitree_go1' model" in one_error_line(capsys)
    assert not runs.exists()
    monkeypatch.undo()
    import shutil
    damaged = tmp_path / "damaged"
    shutil.copytree(locomotion_dir, damaged)
    (damaged / "policy.msh").write_bytes(b"PK\x03\x04 half a zip")
    assert train.main(["--method", "rarl", "--runs-dir", str(runs), "--quiet",
                       f"locomotion_policy={damaged}"]) == 2
    assert "policy.msh is corrupt or not a MushroomRL agent" in one_error_line(capsys)
    assert not runs.exists()


def test_a_seed_that_is_no_integer_and_a_table_of_unfinished_runs_are_one_line(tmp_path, capsys):
    from launchers import make_plots, make_table, train_locomotion
    assert train_locomotion.main(["--seed", "abc", "--run-dir", str(tmp_path / "run")]) == 2
    assert one_error_line(capsys) == "error: seed 'abc' is not a non-negative integer"
    for method, seed in (("rarl", 0), ("static", 1)):
        (tmp_path / "e" / method / f"seed-{seed}").mkdir(parents=True)
    left_out = (f"leaving out 2 unfinished run(s) of {tmp_path / 'e'} (no done.json): "
                "static/seed-1, rarl/seed-0")  # in the tables' order of methods
    assert make_table.main(["--experiment", "e", "--runs-dir", str(tmp_path)]) == 2
    assert one_error_line(capsys) == (f"error: {tmp_path / 'e'} holds no evaluated runs (run "
                                      f"hiqarl evaluate); {left_out}")
    assert make_plots.main(["--experiment", "e", "--runs-dir", str(tmp_path)]) == 2
    assert one_error_line(capsys) == (f"error: {tmp_path / 'e'} has no logs of ['rarl', "
                                      f"'hiqarl'] for success_rate; {left_out}")
