"""Cluster runs: the stop hook of the trainings and the time-limit refusal (no SLURM needed), then
job arrays on a real SLURM: a tiny array, a cancelled task resumed by a resubmission, the plain
sbatch script, the array parallelism, a run finished through requeues at its time limit and a
task preempted by a job of a higher-priority partition, requeued by SLURM.

The SLURM tests run where ``sbatch`` answers (``bash launchers/local_slurm.sh`` starts a
single-node SLURM on this machine) and are skipped otherwise. SLURM holds a requeued job for
about two minutes (its BeginTime); :func:`wait_for_jobs` lets the test's own jobs start at once
(``scontrol update StartTime=now``), as an operator may, to keep the tests short.
"""
import contextlib
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import TINY_SAC
from foundation.checkpoint import load_checkpoint
from foundation.config import ConfigError, override
from foundation.stopping import TrainingStopped
from hiqarl.adversarial_training import AdversarialTrainer, trainer_for
from hiqarl.sweep import (NodeTask, attempt_times, check_time_limit, read_attempts, slurm_queue,
                          submit, task_environment)
from launchers import sweep
from test_adversarial_training import learner_weights, read_log, tiny  # tests/ is on the path


def without_timing(rows, timing=("wall_s", "steps_per_s")):
    return [{k: v for k, v in r.items() if k not in timing} for r in rows]


def same_agents(a: Path, b: Path) -> None:
    """The two run folders' checkpoints hold the same networks, bit for bit."""
    agents_a, state_a = load_checkpoint(a / "checkpoint.pkl", restore_rng=False)
    agents_b, state_b = load_checkpoint(b / "checkpoint.pkl", restore_rng=False)
    assert state_a["iteration"] == state_b["iteration"]
    assert state_a["env_rng"] == state_b["env_rng"]
    for role in agents_a:
        wa, wb = learner_weights(agents_a[role].inner), learner_weights(agents_b[role].inner)
        for part in wa:
            assert np.array_equal(wa[part], wb[part]), (role, part)


# ---------------------------------------------------------------------- without SLURM
def test_a_stop_signal_ends_the_iteration_with_a_checkpoint_and_the_run_resumes_identically(
        locomotion_dir, tmp_path, monkeypatch):
    # checkpoint_every=10: the only checkpoint before the end is the one the stop writes
    cfg = tiny("hiqarl", locomotion_dir, iterations=4, checkpoint_every=10)
    AdversarialTrainer(cfg, tmp_path / "straight").train(quiet=True)
    calls = []
    original = AdversarialTrainer._iteration

    def signalled_in_the_second(self, *a):
        calls.append(1)
        if len(calls) == 2:  # SLURM's warning arrives while iteration 2 runs
            os.kill(os.getpid(), signal.SIGUSR2)
        return original(self, *a)
    monkeypatch.setattr(AdversarialTrainer, "_iteration", signalled_in_the_second)
    with pytest.raises(TrainingStopped) as stopped:
        AdversarialTrainer(cfg, tmp_path / "stopped").train(quiet=True)
    assert stopped.value.code == 128 + signal.SIGUSR2 and len(calls) == 2  # iteration 2 ended
    assert signal.getsignal(signal.SIGUSR2) == signal.SIG_DFL  # the handler is given back
    assert len(read_log(tmp_path / "stopped" / "log.csv")) == 2
    _, state = load_checkpoint(tmp_path / "stopped" / "checkpoint.pkl", restore_rng=False)
    assert state["iteration"] == 2 and not (tmp_path / "stopped" / "done.json").exists()
    monkeypatch.setattr(AdversarialTrainer, "_iteration", original)
    AdversarialTrainer(cfg, tmp_path / "stopped").train(quiet=True)  # the same command resumes
    same_agents(tmp_path / "straight", tmp_path / "stopped")
    assert without_timing(read_log(tmp_path / "straight" / "log.csv")) == \
        without_timing(read_log(tmp_path / "stopped" / "log.csv"))


def test_sigterm_stops_a_locomotion_run_after_its_iteration_and_it_resumes_identically(
        tmp_path, monkeypatch):
    from agents.locomotion_policy import LocomotionPolicy
    from hiqarl.locomotion_training import LocomotionTrainer, preset
    cfg = override(preset("quick"), {"n_envs": 32, "steps_per_env": 32,
                                     "total_env_steps": 32 * 32 * 4})
    LocomotionTrainer(cfg, tmp_path / "straight").train(quiet=True)
    trainer = LocomotionTrainer(cfg, tmp_path / "stopped")
    original = trainer.run.append_log

    def terminated_after_two(row):
        original(row)
        if row["iteration"] == 2:  # a preemption while iteration 2 is logged
            os.kill(os.getpid(), signal.SIGTERM)
    monkeypatch.setattr(trainer.run, "append_log", terminated_after_two)
    with pytest.raises(TrainingStopped) as stopped:
        trainer.train(quiet=True)
    assert stopped.value.code == 128 + signal.SIGTERM
    _, state = load_checkpoint(tmp_path / "stopped" / "checkpoint.pkl", restore_rng=False)
    assert state["iteration"] == 2 and not (tmp_path / "stopped" / "done.json").exists()
    LocomotionTrainer(cfg, tmp_path / "stopped").train(quiet=True)
    assert without_timing(read_log(tmp_path / "straight" / "log.csv")) == \
        without_timing(read_log(tmp_path / "stopped" / "log.csv"))
    a = LocomotionPolicy.load(tmp_path / "straight" / "policy").policy._gaussian
    b = LocomotionPolicy.load(tmp_path / "stopped" / "policy").policy._gaussian
    assert np.array_equal(a.get_weights(), b.get_weights())


def test_a_time_limit_too_short_for_an_iteration_before_the_warning_is_refused(
        locomotion_dir, tmp_path, capsys):
    cfg = tiny("rarl", locomotion_dir, iterations=50)  # 2 temperatures of 0.4 s, fit_every 1
    times = attempt_times(cfg)
    # per learner: 2 x 4 navigation steps x 5 control steps x 0.008 s, and 8 fits of
    # 24 x (64*16 + 16*64) weights x 8 samples / 4e9 flop/s
    assert times.iteration_s == pytest.approx(2 * (8 * 5 * 0.008 + 8 * 24 * 2048 * 8 / 4e9))
    # 2 s + 2 learners x 8 transitions x 50 iterations x 1024 B / 20 MB/s
    assert times.checkpoint_s == pytest.approx(2 + 800 * 1024 / 20e6)
    assert times.warning_s == 8  # ceil(0.64 + 2.04 + 5)
    assert times.min_limit_s == pytest.approx(30 + times.checkpoint_s + times.iteration_s + 8 + 60)
    assert check_time_limit(2, [times]) == 8  # 101 s fit in 2 minutes, not in 1
    with pytest.raises(ConfigError, match=r"^--time 1: too short .* give --time 2 or more"):
        check_time_limit(1, [times])
    overrides = [f"locomotion_policy={locomotion_dir}", "iterations=50", "env.episode_s=0.4"]
    assert sweep.main(["--backend", "slurm", "--dry-run", "--methods", "rarl", "--seeds", "0",
                       "--runs-dir", str(tmp_path), "--time", "1", *overrides]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --time 1: too short") and err.count("\n") == 1
    assert sweep.main(["--backend", "slurm", "--dry-run", "--methods", "rarl", "--seeds", "0",
                       "--runs-dir", str(tmp_path), "--cpus", "1", "torch_threads=2",
                       *overrides]) == 2
    assert "torch_threads=2 is more than --cpus 1" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())  # refused before anything is written


@pytest.mark.parametrize("finished", [True, False])
def test_a_stop_signal_after_the_last_iteration_leaves_the_attempt_finished(
        tmp_path, monkeypatch, finished):
    """A training killed by SIGTERM after it wrote ``done.json`` (a preemption landing while the
    finished process exits) ended a finished attempt; killed before, a stopped one."""
    for name in ("SLURM_JOB_ID", "SLURM_RESTART_COUNT"):  # not an attempt of a SLURM job here
        monkeypatch.delenv(name, raising=False)
    run = tmp_path / "run"
    run.mkdir()
    write = f"(Path({str(run)!r}) / 'done.json').write_text('{{}}'); " if finished else ""
    task = NodeTask([sys.executable, "-c", f"import os, signal; from pathlib import Path; {write}"
                     "os.kill(os.getpid(), signal.SIGTERM)"], run, {})
    if finished:
        assert task() == str(run)
    else:
        with pytest.raises(RuntimeError, match="stopped on a signal after iteration 0"):
            task()
    (attempt,) = read_attempts(run)
    assert attempt["exit_code"] == -signal.SIGTERM  # killed by the signal, not caught
    assert attempt["outcome"] == ("finished" if finished else "stopped")


# ---------------------------------------------------------------------- on SLURM
def is_commit(recorded: str) -> bool:
    """Whether ``recorded`` (git_commit's, ``<sha>`` or ``<sha>-dirty``) names a commit here."""
    sha = recorded.removesuffix("-dirty")
    return len(sha) == 40 and subprocess.run(["git", "cat-file", "-e", f"{sha}^{{commit}}"],
                                             cwd=Path(__file__).parent).returncode == 0


def slurm_answers() -> bool:
    if not shutil.which("sbatch"):
        return False
    try:
        ping = subprocess.run(["scontrol", "ping"], capture_output=True, text=True, timeout=20)
        nodes = subprocess.run(["sinfo", "-h", "-o", "%T"], capture_output=True, text=True,
                               timeout=20).stdout.split()
    except (OSError, subprocess.TimeoutExpired):
        return False
    return "is UP" in ping.stdout and any(n.rstrip("*~#") in ("idle", "mixed", "allocated")
                                          for n in nodes)


slurm = pytest.mark.skipif(not slurm_answers(), reason="no SLURM answers here (sbatch, scontrol "
                           "ping); bash launchers/local_slurm.sh starts one on this machine")

WAIT_S = 1800
"""Longest wait for a test's jobs: generous, the node's jobs run at a low priority."""


def tiny_overrides(locomotion_dir, iterations=3, *extra):
    """A tiny run (conftest's train_tiny): one 0.4 s episode per phase, TINY_SAC learners."""
    return [f"locomotion_policy={locomotion_dir}", f"iterations={iterations}",
            "env.episode_s=0.4", "schedule.temperatures_per_iteration=1", *extra] + [
        f"{a}.{k}={v}" for a in ("protagonist", "adversary") for k, v in TINY_SAC.items()]


@pytest.fixture
def jobs():
    """The ids of the jobs a test submits (add to it); those still queued are cancelled after."""
    ids: list[str] = []
    yield ids
    if ids:
        subprocess.run(["scancel", *{i.split("_")[0] for i in ids}], capture_output=True)


def ours(ids: list[str]) -> list[dict]:
    arrays = {i.split("_")[0] for i in ids}
    return [r for r in slurm_queue() or [] if r["job_id"] in ids or r["array_job_id"] in arrays]


def wait_for_jobs(ids: list[str], until=None, timeout: float = WAIT_S) -> int:
    """Wait until SLURM no longer holds the jobs ``ids`` (or ``until()`` is true); a task
    SLURM holds after a requeue starts at once. Returns the most tasks seen running at once."""
    deadline, most = time.monotonic() + timeout, 0
    while time.monotonic() < deadline:
        rows = ours(ids)
        most = max(most, sum(r["state"] == "RUNNING" for r in rows))
        if not rows or (until and until()):
            return most
        for r in rows:
            if r["state"] == "PENDING" and r["reason"] == "BeginTime":
                subprocess.run(["scontrol", "update", f"jobid={r['job_id']}", "StartTime=now"],
                               capture_output=True)
        time.sleep(2)
    pytest.fail(f"SLURM jobs {ids} still queued after {timeout:.0f} s: {ours(ids)}")


def submitted_ids(group: Path) -> list[str]:
    return [e["job_id"] for e in json.loads((group / "slurm" / "submitted.json").read_text())]


def status_lines(capsys, *argv) -> dict[str, str]:
    capsys.readouterr()
    assert sweep.main([*argv, "--status"]) == 0
    return dict(line.split(": ", 1) for line in capsys.readouterr().out.splitlines()
                if " seed " in line)


@slurm
def test_a_tiny_array_finishes_with_its_records_and_the_task_environment(
        locomotion_dir, tmp_path, jobs, capsys, monkeypatch):
    base = ["--backend", "slurm", "--methods", "hiqarl", "static", "--seeds", "0",
            "--runs-dir", str(tmp_path), "--experiment", "exp", "--time", "10", "--cpus", "1",
            "--mem", "1G", *tiny_overrides(locomotion_dir)]
    assert sweep.main(base) == 0
    group = tmp_path / "exp"
    jobs += submitted_ids(group)
    assert len(jobs) == 2
    # and a run that diverges at once (learning rates of 1e3): a failed task, with its error
    diverging = ["--backend", "slurm", "--methods", "rarl", "--seeds", "0", "--runs-dir",
                 str(tmp_path), "--experiment", "diverging", "--time", "10", "--cpus", "1",
                 "--mem", "1G", *tiny_overrides(locomotion_dir), *[
                     f"{a}.{k}=1e3" for a in ("protagonist", "adversary")
                     for k in ("actor_lr", "critic_lr", "lr_alpha")]]
    assert sweep.main(diverging) == 0
    jobs += submitted_ids(tmp_path / "diverging")
    # a probe of what a task sees on its node, without this session's variables
    probe = ("import json, os, torch; from pathlib import Path; out = Path(os.environ['PROBE']); "
             "(out / 'seen.json').write_text(json.dumps({"
             "'threads': torch.get_num_threads(), 'env': dict(os.environ)})); "
             "(out / 'done.json').write_text('{}')")
    env = {**task_environment(2), "PROBE": str(tmp_path / "probe")}
    for name in ("MENAGERIE_ROOT", "HIQARL_ROOT", "OMP_NUM_THREADS"):  # not from this session
        monkeypatch.delenv(name, raising=False)
    _, ids = submit(tmp_path / "probe-slurm", {"time": 5, "cpus_per_task": 2, "mem": "1G"},
                    [NodeTask([sys.executable, "-c", probe], tmp_path / "probe", env)], 30, 1)
    jobs += ids
    wait_for_jobs(jobs)
    [failed] = read_attempts(tmp_path / "diverging" / "rarl" / "seed-0")
    assert failed["outcome"] == "failed" and failed["exit_code"] == 2
    assert failed["error"].startswith("error: ") and "diverged" in failed["error"]
    assert status_lines(capsys, *diverging) == {
        "rarl seed 0": f"failed: attempt 1 on {failed['node']}: {failed['error']}"}
    for method in ("hiqarl", "static"):
        run = group / method / "seed-0"
        assert (run / "done.json").exists() and len(read_log(run / "log.csv")) == 3
        assert (run / "protagonist.msh").exists() and (run / "adversary.msh").exists()
        [attempt] = read_attempts(run)
        assert attempt["outcome"] == "finished" and attempt["exit_code"] == 0
        assert attempt["node"] == socket.gethostname().split(".")[0]
        assert attempt["cpus"] == "1" and is_commit(attempt["git_commit"])
        assert attempt["iteration_start"] == 0 and attempt["iteration_end"] == 3
        assert f"{attempt['array_job_id']}_{attempt['array_task_id']}" in jobs
        assert is_commit(json.loads((run / "run_info.json").read_text())["git_commit"])
    seen = json.loads((tmp_path / "probe" / "seen.json").read_text())
    assert seen["threads"] == 2 and seen["env"]["OMP_NUM_THREADS"] == "2"
    assert seen["env"]["HIQARL_ROOT"] == env["HIQARL_ROOT"]
    assert seen["env"]["MENAGERIE_ROOT"] == env["MENAGERIE_ROOT"]
    assert Path(env["MENAGERIE_ROOT"]).is_absolute()
    assert status_lines(capsys, *base) == {"hiqarl seed 0": "finished (3 iterations)",
                                           "static seed 0": "finished (3 iterations)"}
    assert sweep.main(base) == 0  # nothing left to submit
    assert "2 tasks, 2 finished, 0 running, 0 to run" in capsys.readouterr().out


@slurm
def test_a_resubmission_reruns_only_the_cancelled_task_which_resumes_identically(
        locomotion_dir, tmp_path, jobs, capsys):
    base = ["--backend", "slurm", "--methods", "rarl", "--seeds", "0", "1", "--runs-dir",
            str(tmp_path), "--experiment", "exp", "--time", "20", "--cpus", "1", "--mem", "1G",
            *tiny_overrides(locomotion_dir, 40)]
    assert sweep.main(base) == 0
    group = tmp_path / "exp"
    jobs += submitted_ids(group)
    cancelled = group / "rarl" / "seed-0"
    wait_for_jobs(jobs, until=lambda: (cancelled / "log.csv").exists() and
                  len(read_log(cancelled / "log.csv")) >= 3)
    subprocess.run(["scancel", jobs[0]], check=True)  # SIGTERM: stops after its iteration
    wait_for_jobs(jobs)
    first = read_attempts(cancelled)
    assert [a["outcome"] for a in first] == ["stopped"] and first[0]["exit_code"] == 143
    assert 3 <= first[0]["iteration_end"] < 40
    states = status_lines(capsys, *base)
    assert states["rarl seed 1"] == "finished (40 iterations)"
    assert states["rarl seed 0"].startswith(f"stopped (at iteration {first[0]['iteration_end']};")
    assert sweep.main(base) == 0
    assert "2 tasks, 1 finished, 0 running, 1 to run" in capsys.readouterr().out
    [resubmitted] = submitted_ids(group)[2:]
    jobs.append(resubmitted)
    wait_for_jobs(jobs)
    second = read_attempts(cancelled)[1]
    assert second["outcome"] == "finished" and second["iteration_start"] == first[0]["iteration_end"]
    # the same run uninterrupted, here
    trainer_for("rarl", 0, "quick", tiny_overrides(locomotion_dir, 40), "straight",
                tmp_path).train(quiet=True)
    straight = tmp_path / "straight" / "rarl" / "seed-0"
    assert without_timing(read_log(straight / "log.csv")) == \
        without_timing(read_log(cancelled / "log.csv"))
    same_agents(straight, cancelled)


@slurm
def test_the_plain_sbatch_script_runs_the_same_tasks_at_most_n_at_once(
        locomotion_dir, tmp_path, jobs, capsys):
    base = ["--backend", "slurm", "--methods", "static", "--seeds", "0", "1", "2", "--runs-dir",
            str(tmp_path), "--experiment", "exp", "--time", "10", "--cpus", "1", "--mem", "1G",
            "--array-parallelism", "1", *tiny_overrides(locomotion_dir, 2)]
    assert sweep.main([*base, "--dry-run"]) == 0
    folder = tmp_path / "exp" / "slurm"
    tasks = json.loads((folder / "tasks.json").read_text())
    # no variable of this session reaches the node: the script exports what a task needs
    out = subprocess.run(["sbatch", "--parsable", "--export=NONE", str(folder / "sweep.sbatch")],
                         capture_output=True, text=True, check=True).stdout
    array = out.strip().split(";")[0]
    jobs.append(array)
    time.sleep(3)
    states = [state.split(" (")[0] for state in status_lines(capsys, *base).values()]
    assert set(states) <= {"queued", "running"} and states.count("queued") >= 2
    assert wait_for_jobs(jobs) == 1  # never two tasks running at once
    for i, task in enumerate(tasks):
        run = Path(task["run_dir"])
        assert (run / "done.json").exists() and len(read_log(run / "log.csv")) == 2
        [attempt] = read_attempts(run)
        assert (attempt["array_job_id"], attempt["array_task_id"]) == (array, str(i))
        assert attempt["outcome"] == "finished"
        info = json.loads((run / "run_info.json").read_text())
        assert info["command"][1:] == task["command"][1:]  # the task's training command
    assert (folder / f"{array}_0.out").exists()


@slurm
def test_a_run_longer_than_its_time_limit_finishes_through_requeues_identically(
        locomotion_dir, tmp_path, jobs, capsys):
    """About 3 minutes of training under a 2-minute limit: each attempt stops at SLURM's warning
    after its iteration and checkpoint, is requeued and resumes. The iterations that take 3
    minutes on this machine are counted first, from a 10-iteration run of the same config."""
    def overrides(iterations):
        return [f"locomotion_policy={locomotion_dir}", f"iterations={iterations}",
                "env.episode_s=1.2", "schedule.temperatures_per_iteration=2"] + [
            f"{a}.{k}={v}" for a in ("protagonist", "adversary") for k, v in TINY_SAC.items()]
    trainer_for("hiqarl", 0, "quick", overrides(10), "calibration", tmp_path).train(quiet=True)
    per_iteration = float(read_log(tmp_path / "calibration" / "hiqarl" / "seed-0" /
                                   "log.csv")[-1]["wall_s"]) / 10
    overrides = overrides(min(2000, max(20, round(180 / per_iteration))))
    base = ["--backend", "slurm", "--methods", "hiqarl", "--seeds", "0", "--runs-dir",
            str(tmp_path), "--experiment", "exp", "--time", "2", "--cpus", "1", "--mem", "1G",
            *overrides]
    assert sweep.main(base) == 0
    group = tmp_path / "exp"
    jobs += submitted_ids(group)
    run = group / "hiqarl" / "seed-0"
    # meanwhile the same run uninterrupted, here
    straight = subprocess.Popen([sys.executable, "launchers/train.py", "--method", "hiqarl",
                                 "--seed", "0", "--config", "quick", "--runs-dir", str(tmp_path),
                                 "--experiment", "straight", "--quiet", *overrides],
                                cwd=Path(sweep.__file__).parent.parent)
    wait_for_jobs(jobs, until=lambda: bool(read_attempts(run)) and
                  read_attempts(run)[-1]["outcome"] == "requeued")
    assert status_lines(capsys, *base)["hiqarl seed 0"].startswith(("requeued", "running"))
    wait_for_jobs(jobs)
    assert straight.wait(timeout=WAIT_S) == 0
    attempts = read_attempts(run)
    assert len(attempts) >= 2 and attempts[-1]["outcome"] == "finished"
    assert all(a["outcome"] == "requeued" for a in attempts[:-1])
    for before, after in zip(attempts, attempts[1:]):  # each resumed where the last stopped
        assert after["iteration_start"] == before["iteration_end"] > before["iteration_start"]
        assert after["restart_count"] == before["restart_count"] + 1
    other = tmp_path / "straight" / "hiqarl" / "seed-0"
    assert without_timing(read_log(other / "log.csv")) == without_timing(read_log(run / "log.csv"))
    same_agents(other, run)


def preempting_partition() -> str | None:
    """The partition whose jobs preempt those of the default one (``urgent``, which
    ``launchers/local_slurm.sh`` configures), or None where SLURM has no such partition."""
    done = subprocess.run(["scontrol", "show", "partition", "-o"], capture_output=True, text=True)
    tiers = {}
    for line in done.stdout.splitlines():
        fields = dict(w.split("=", 1) for w in line.split() if "=" in w)
        tiers[fields.get("PartitionName")] = int(fields.get("PriorityTier", 1))
    preempt = subprocess.run(["scontrol", "show", "config"], capture_output=True, text=True).stdout
    if "urgent" in tiers and "preempt/partition_prio" in preempt and \
            tiers["urgent"] > tiers.get("debug", 1):
        return "urgent"
    return None


PREEMPTED_ITERATIONS = 40
"""The preempted run's length: it is paused after its second iteration until SLURM's SIGTERM."""


def training_pid(runs_dir: Path) -> int:
    """The process id of the one training (``launchers/train.py``) writing under ``runs_dir``."""
    found = []
    for proc in Path("/proc").iterdir():
        try:
            argv = (proc / "cmdline").read_bytes().decode().split("\0")
        except (OSError, ValueError):
            continue
        if len(argv) > 1 and argv[1] == "launchers/train.py" and str(runs_dir) in argv:
            found.append(int(proc.name))
    assert len(found) == 1, f"trainings under {runs_dir}: {found}"
    return found[0]


def process_status(pid: int) -> dict[str, str]:
    """The fields of ``/proc/<pid>/status`` ({}: the process has ended)."""
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return {}
    return dict(line.split(":\t", 1) for line in text.splitlines() if ":\t" in line)


def process_state(pid: int) -> str:
    """``/proc/<pid>/status``'s state: ``T (stopped)`` for a paused process, "" once ended."""
    return process_status(pid).get("State", "")


def signalled(pid: int, signum: int) -> bool:
    """Whether ``signum`` is pending for the paused process ``pid``, or it has continued or
    ended."""
    status = process_status(pid)
    if not status.get("State", "").startswith("T"):
        return True
    pending = int(status["SigPnd"], 16) | int(status["ShdPnd"], 16)
    return bool(pending >> (signum - 1) & 1)


@slurm
def test_a_preempted_task_is_requeued_by_slurm_and_resumes_identically(
        locomotion_dir, tmp_path, jobs, capsys):
    """A RARL run on the ``debug`` partition is preempted by an ``urgent`` job that needs all
    of the node's CPUs: SLURM sends SIGTERM, the training stops after its iteration with its
    checkpoint, the task's CPUs go to the urgent job, SLURM requeues the task and its next attempt
    resumes; the run ends as the same run trained uninterrupted."""
    if preempting_partition() is None:
        pytest.skip("no partition 'urgent' preempts 'debug' (PreemptType=preempt/partition_prio); "
                    "bash launchers/local_slurm.sh configures them")
    base = ["--backend", "slurm", "--methods", "rarl", "--seeds", "0", "--runs-dir",
            str(tmp_path), "--experiment", "exp", "--partition", "debug", "--time", "20",
            "--cpus", "1", "--mem", "1G", *tiny_overrides(locomotion_dir, PREEMPTED_ITERATIONS)]
    assert sweep.main(base) == 0
    group = tmp_path / "exp"
    jobs += submitted_ids(group)
    run = group / "rarl" / "seed-0"
    # the log itself polled, not squeue every 2 s: a fast node trains many tiny iterations in
    # 2 s, and the urgent job must land while most of the run is still ahead
    wait_for_jobs(jobs, until=lambda: (run / "log.csv").exists())
    deadline = time.monotonic() + WAIT_S
    while len(read_log(run / "log.csv")) < 2 and time.monotonic() < deadline:
        time.sleep(0.05)
    # the training paused until SLURM's SIGTERM is on its way: however long the urgent job
    # waits for the scheduler, the preemption lands with most of the run still ahead
    training = training_pid(tmp_path)
    os.kill(training, signal.SIGSTOP)
    while not process_state(training).startswith("T"):
        time.sleep(0.01)
    cpus = subprocess.run(["sinfo", "-h", "-N", "-p", "urgent", "-o", "%c"], capture_output=True,
                          text=True, check=True).stdout.split()[0]
    urgent = subprocess.run(
        ["sbatch", "--parsable", "--partition", "urgent", f"--cpus-per-task={cpus}",
         "--output", str(tmp_path / "urgent.out"), "--wrap",
         f"python3 -c 'import time; print(time.time())' > {tmp_path / 'urgent.start'}; sleep 2"],
        capture_output=True, text=True, check=True).stdout.strip()
    jobs.append(urgent)
    wait_for_jobs(jobs, until=lambda: signalled(training, signal.SIGTERM))
    with contextlib.suppress(ProcessLookupError):  # SLURM sends one before its SIGTERM as well,
        os.kill(training, signal.SIGCONT)          # and the training may have stopped already
    wait_for_jobs(jobs, until=lambda: bool(read_attempts(run)) and
                  read_attempts(run)[0]["outcome"] != "running")
    assert status_lines(capsys, *base)["rarl seed 0"].startswith(
        ("requeued", "running", "finished"))  # on an idle node the resumed attempt may be done
    wait_for_jobs(jobs)
    first, second = read_attempts(run)  # one preempted attempt, one that finished the run
    assert first["outcome"] == "preempted" and first["exit_code"] == 143  # SIGTERM, caught
    assert 2 <= first["iteration_end"] < PREEMPTED_ITERATIONS and first["restart_count"] == 0
    assert second["outcome"] == "finished" and second["restart_count"] == 1
    assert second["iteration_start"] == first["iteration_end"]
    assert second["job_id"] == first["job_id"]  # the same job, requeued by SLURM
    started = float((tmp_path / "urgent.start").read_text())
    assert first["ended"] <= started <= second["started"]  # the urgent job ran in between
    assert status_lines(capsys, *base) == {"rarl seed 0": f"finished ({PREEMPTED_ITERATIONS} iterations)"}
    # the same run uninterrupted, here
    trainer_for("rarl", 0, "quick", tiny_overrides(locomotion_dir, PREEMPTED_ITERATIONS), "straight",
                tmp_path).train(quiet=True)
    straight = tmp_path / "straight" / "rarl" / "seed-0"
    assert without_timing(read_log(straight / "log.csv")) == \
        without_timing(read_log(run / "log.csv"))
    same_agents(straight, run)
