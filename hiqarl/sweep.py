"""Sweeps of methods x seeds: the task list, local parallel processes, SLURM job arrays (submitit
or a plain sbatch script), and each task's state.

Each task is ``python launchers/train.py --method M --seed S --config C [overrides]`` in its run
folder ``<runs_dir>/<experiment>/<method>/seed-<n>/``; tasks whose run is finished are skipped, so
a resubmitted sweep reruns only the failed or missing ones (an interrupted run resumes from its
checkpoint).

On SLURM a task runs its training as the child of a :class:`NodeTask`, which records each
attempt (node, commit, job, outcome) in the run folder's ``attempts.json``. SLURM's warning
before the time limit (SIGUSR2, :attr:`AttemptTimes.warning_s` before it) reaches the training,
which stops after its current iteration and checkpoint (:mod:`foundation.stopping`); the task
is requeued and its next attempt resumes from the checkpoint, until the run is done. A
preemption (SIGTERM, and SLURM requeues the job itself: a partition's ``PreemptMode=REQUEUE``)
stops the training the same way; the attempt is recorded as ``preempted`` and the requeued job
resumes it. A time limit too short for an attempt to finish an iteration before that warning is
refused at submission (:func:`check_time_limit`).
"""
from __future__ import annotations

import argparse
import dataclasses
import getpass
import json
import math
import os
import shlex
import signal
import socket
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from foundation.atomic_io import atomic_write_json
from foundation.config import ConfigError, parse_overrides
from foundation.paths import REPO_ROOT, ROOT_VARIABLE, is_clone
from foundation.run_folder import git_commit
from foundation.stopping import STOP_SIGNALS
from hiqarl.adversarial_training import AdversarialTrainConfig, LOG_FIELDS, trainer_for
from hiqarl.methods import METHODS


def plan(methods: list[str], seeds: list[int], config: str, overrides: list[str],
         experiment: str | None, runs_dir: Path) -> list[dict]:
    """Every (method, seed) task with its command and whether it still has to run; validates
    the whole grid (methods, keys, run folders of another config) before anything is written."""
    tasks = []
    for method in methods:
        for seed in seeds:
            trainer = trainer_for(method, seed, config, overrides, experiment, runs_dir)
            command = [sys.executable, "launchers/train.py", "--method", method, "--seed", str(seed),
                       "--config", config, "--runs-dir", str(runs_dir), "--quiet"]
            if experiment:
                command += ["--experiment", experiment]
            tasks.append({"method": method, "seed": seed, "command": command + list(overrides),
                          "run_dir": str(trainer.run.path), "finished": trainer.finished,
                          "running": not trainer.finished and trainer.run.locked})
    return tasks


def run_local(tasks: list[dict], jobs: int, log_dir: Path) -> int:
    """Run the tasks, ``jobs`` at a time; returns 0 if every task succeeded, else 1 after naming
    each failed one (a task killed by a signal fails too). SIGTERM or SIGINT to the sweep stops
    the running tasks and starts no other."""
    if jobs < 1:
        raise ConfigError(f"--jobs {jobs} must be >= 1")
    log_dir.mkdir(parents=True, exist_ok=True)
    running: set[subprocess.Popen] = set()
    lock = threading.Lock()
    stopping = threading.Event()

    def one(task: dict) -> int | None:
        if stopping.is_set():
            return None  # not started
        log = log_dir / f"{task['method']}-seed-{task['seed']}.log"
        with open(log, "a") as fh:
            with lock:
                child = subprocess.Popen(task["command"], cwd=REPO_ROOT, stdout=fh,
                                         stderr=subprocess.STDOUT)
                running.add(child)
            code = child.wait()
            with lock:
                running.discard(child)
        print(f"{task['method']} seed {task['seed']}: {'done' if code == 0 else f'FAILED ({code})'}"
              f" (log: {log})", flush=True)
        return code

    def stop(signum, frame):
        stopping.set()
        with lock:
            for child in running:
                child.terminate()

    previous = {sig: signal.signal(sig, stop) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        with ThreadPoolExecutor(jobs) as pool:
            codes = list(pool.map(one, tasks))
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    failed = [f"{t['method']} seed {t['seed']} ({code})" for t, code in zip(tasks, codes)
              if code is not None and code != 0]
    skipped = [f"{t['method']} seed {t['seed']}" for t, code in zip(tasks, codes) if code is None]
    if failed:
        print(f"{len(failed)} of {len(tasks)} tasks failed: {', '.join(failed)}", flush=True)
    if skipped:
        print(f"stopped by a signal; not started: {', '.join(skipped)}", flush=True)
    return 1 if failed or skipped or stopping.is_set() else 0


# ---------------------------------------------------------------------- time of an attempt
CONTROL_STEP_S = 0.008
"""Upper seconds of one low-level control step of a training: a locomotion-policy call and the
physics under it (about twice what one core shared with two other trainings takes)."""
FIT_FLOPS_PER_S = 4e9
"""Lower arithmetic rate of one core in a SAC gradient step (float32 matrix products)."""
NETWORK_IO = 64
"""Upper input and output width of the navigation networks (observation, action, temperature)."""
STARTUP_S = 30.0
"""Upper seconds a task takes to start before its checkpoint is read: the interpreter, torch and
MuJoCo, the model, the networks (about twice what it takes on one shared core)."""
CHECKPOINT_BASE_S = 2.0
"""Upper seconds of writing (or reading) a checkpoint apart from its replay memories."""
TRANSITION_BYTES = 1024
"""Upper bytes of one stored transition in a checkpoint (a few hundred: states, action, reward)."""
DISK_BYTES_PER_S = 20e6
"""Lower speed of writing or reading a checkpoint on a cluster's shared file system."""
WARNING_MARGIN_S = 5.0
"""Seconds added to the iteration and the checkpoint in SLURM's warning."""
SLURM_EARLY_S = 60.0
"""How much earlier than asked SLURM may send its warning (sbatch(1), ``--signal``: "up to 60
seconds earlier than specified")."""


def _fit_seconds(sac) -> float:
    """Upper seconds of one gradient step of a SAC learner: per weight and sample, 6 flops in
    each of the actor and the two critics (forward and backward) and 2 in each of the three
    forward passes to the next state's target (actor, two target critics)."""
    widths = [NETWORK_IO, *sac.hidden, NETWORK_IO]
    weights = sum(a * b for a, b in zip(widths, widths[1:]))
    return 24 * weights * sac.batch_size / FIT_FLOPS_PER_S


@dataclasses.dataclass(frozen=True)
class AttemptTimes:
    """Upper estimates of what one SLURM attempt of a run spends, from its config
    (:func:`attempt_times`)."""

    startup_s: float
    """Seconds from the task's start to its first iteration (reading the checkpoint included)."""
    iteration_s: float
    """Seconds of one training iteration: its control steps and gradient steps."""
    checkpoint_s: float
    """Seconds of writing the checkpoint of the run's last iteration (its largest)."""

    @property
    def warning_s(self) -> int:
        """How long before the time limit SLURM's warning comes: time to end the iteration
        under way and write the checkpoint."""
        return math.ceil(self.iteration_s + self.checkpoint_s + WARNING_MARGIN_S)

    @property
    def min_limit_s(self) -> float:
        """The shortest time limit in which an attempt finishes an iteration before the warning,
        also when SLURM sends it :data:`SLURM_EARLY_S` early."""
        return self.startup_s + self.iteration_s + self.warning_s + SLURM_EARLY_S


def attempt_times(cfg: AdversarialTrainConfig) -> AttemptTimes:
    """Upper estimates for a run of ``cfg``: per iteration, each temperature's episode of each
    learning phase (``episode_s * nav_hz`` navigation steps of ``decimation`` control steps) at
    :data:`CONTROL_STEP_S`, and a gradient step every ``fit_every`` navigation steps at
    :func:`_fit_seconds`; the checkpoint: every transition the run's learners ever store
    (capped at ``max_replay_size``) at :data:`TRANSITION_BYTES` and :data:`DISK_BYTES_PER_S`."""
    env, schedule = cfg.env, cfg.schedule
    nav_steps = math.ceil(env.episode_s * env.nav_hz) * schedule.temperatures_per_iteration
    learners = [cfg.protagonist] + ([cfg.adversary] if METHODS[cfg.method].adversary_learns
                                    else [])
    iteration = sum(nav_steps * env.decimation * CONTROL_STEP_S
                    + math.ceil(nav_steps / schedule.fit_every) * _fit_seconds(sac)
                    for sac in learners)
    stored = sum(min(sac.max_replay_size, nav_steps * cfg.iterations) for sac in learners)
    checkpoint = CHECKPOINT_BASE_S + stored * TRANSITION_BYTES / DISK_BYTES_PER_S
    return AttemptTimes(startup_s=STARTUP_S + checkpoint, iteration_s=iteration,
                        checkpoint_s=checkpoint)


def check_time_limit(minutes, times: list[AttemptTimes]) -> int:
    """SLURM's warning delay for the sweep (seconds before the limit), or a one-line
    ConfigError where ``minutes`` (``--time``) is too short for some task's attempt to finish
    an iteration before it (:attr:`AttemptTimes.min_limit_s`)."""
    if not isinstance(minutes, int) or isinstance(minutes, bool) or minutes < 1:
        raise ConfigError(f"--time {minutes!r}: give the SLURM time limit in whole minutes >= 1")
    worst = max(times, key=lambda t: t.min_limit_s)
    need = math.ceil(worst.min_limit_s / 60)
    if minutes < need:
        raise ConfigError(
            f"--time {minutes}: too short for an attempt of this sweep's runs to make progress; "
            f"give --time {need} or more (estimated upper bounds: start {worst.startup_s:.0f} s, "
            f"one iteration {worst.iteration_s:.0f} s, the warning {worst.warning_s} s before "
            f"the limit, which SLURM may send {SLURM_EARLY_S:.0f} s early)")
    return max(t.warning_s for t in times)


SLURM_NAME_OF = {"name": "job_name", "timeout_min": "time", "mem_gb": "mem",
                 "tasks_per_node": "ntasks_per_node", "num_gpus": "gpus_per_node"}
"""submitit's cluster-independent (and legacy) names, which its SLURM executor refuses or renames:
the SLURM name to give instead."""
SCRIPT_OPTIONS = ("array_parallelism", "setup")
"""submitit SLURM parameters that are no sbatch option and that the array script implements: the
array's ``%P`` and shell lines run before the task (one line, or a list)."""
RUNNER_OPTIONS = ("additional_parameters", "signal_delay_s", "srun_args", "stderr_to_stdout",
                  "teardown", "use_srun")
"""submitit parameters of its own job runner: refused, the array script has no equivalent."""


def slurm_parameters(args: argparse.Namespace) -> dict:
    """The sweep's SLURM parameters, by submitit's names, checked by
    :func:`check_slurm_parameters`."""
    params = {"time": args.time, "cpus_per_task": args.cpus, "mem": args.mem,
              "job_name": "hiqarl-sweep", "array_parallelism": args.array_parallelism}
    if args.partition:
        params["partition"] = args.partition
    if args.gpus:
        params["gpus_per_node"] = args.gpus
    params.update(parse_overrides(args.slurm))
    if isinstance(params.get("setup"), str):
        params["setup"] = [params["setup"]]
    check_slurm_parameters(params)
    return params


def check_slurm_parameters(params: dict) -> None:
    """Refuse, with one line naming it, an option submitit's SLURM executor does not take or the
    array script cannot express. Needs no cluster: submitit's ``AutoExecutor`` checks
    ``slurm_<name>`` against the SLURM executor's parameters on any machine (``SlurmExecutor``
    itself can only be built where ``srun`` exists; it checks again at submission)."""
    import submitit
    for key in params:
        if key in SLURM_NAME_OF:
            raise ConfigError(f"SLURM option {key!r}: give it by its SLURM name "
                              f"{SLURM_NAME_OF[key]!r}")
        if key in RUNNER_OPTIONS:
            raise ConfigError(f"SLURM option {key!r} belongs to submitit's job runner; the "
                              f"sweep's array script has no equivalent")
    executor = submitit.AutoExecutor(folder="unused", cluster="debug")  # writes nothing
    for key, value in params.items():
        try:
            executor.update_parameters(**{f"slurm_{key}": value})
        except NameError:
            raise ConfigError(f"SLURM option {key!r} is not a submitit SLURM parameter "
                              f"(submitit.SlurmExecutor.update_parameters)") from None


# ---------------------------------------------------------------------- a task on its node
ATTEMPTS = "attempts.json"
"""In a run folder: one record per SLURM attempt of its task (:class:`NodeTask`)."""
THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")
"""Set to the task's ``--cpus``: torch's and the BLAS libraries' thread pools follow them
(a training's own ``torch_threads`` is at most ``--cpus``: :func:`check_node_threads`)."""
STOPPED_CODES = {128 + sig for sig in STOP_SIGNALS} | {-sig for sig in STOP_SIGNALS}
"""Exit statuses of a training a stop signal ended: after its checkpoint (foundation.stopping),
or killed by the signal before its training started or after it ended (nothing was lost)."""
RESEND_S = 2.0
"""Seconds between repeats of SLURM's warning to a training still starting: it ignores the
signal until its loop can stop on it (the first one would otherwise be lost)."""


def task_environment(cpus: int) -> dict[str, str]:
    """The variables a task takes to its node, whatever the cluster exports: the repository
    (``HIQARL_ROOT``: the clone the sweep runs from) and the Go1 model (``MENAGERIE_ROOT``) as
    they are here, and the thread counts of :data:`THREAD_VARIABLES`."""
    env = {name: str(cpus) for name in THREAD_VARIABLES}
    if os.environ.get(ROOT_VARIABLE) or is_clone():
        env[ROOT_VARIABLE] = os.environ.get(ROOT_VARIABLE) or str(REPO_ROOT)
    if os.environ.get("MENAGERIE_ROOT"):
        env["MENAGERIE_ROOT"] = str(Path(os.environ["MENAGERIE_ROOT"]).absolute())
    return env


def check_node_threads(cfg: AdversarialTrainConfig, cpus: int) -> None:
    """Refuse a run whose torch threads exceed the CPUs its task asks for."""
    if cpus < 1:
        raise ConfigError(f"--cpus {cpus} must be >= 1")
    if cfg.torch_threads > cpus:
        raise ConfigError(f"torch_threads={cfg.torch_threads} is more than --cpus {cpus}: give "
                          f"--cpus {cfg.torch_threads} or a smaller torch_threads")


def read_attempts(run_dir: str | Path) -> list[dict]:
    """The attempt records of a run folder (none before its first SLURM attempt)."""
    path = Path(run_dir) / ATTEMPTS
    try:
        records = json.loads(path.read_text())
    except FileNotFoundError:
        return []
    except ValueError as err:
        raise ConfigError(f"{path} is corrupt ({err}); delete it (it only records the SLURM "
                          "attempts)") from None
    return records if isinstance(records, list) else []


def slurm_restarts(job_id: str) -> int | None:
    """How many times SLURM has requeued job ``job_id`` (``scontrol show job``'s ``Restarts``);
    None where SLURM does not say. A job that SLURM requeues, on a preemption or an operator's
    ``scontrol requeue``, counts the restart as soon as it sends the job its SIGTERM."""
    try:
        done = subprocess.run(["scontrol", "show", "job", "-o", job_id], capture_output=True,
                              text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired):
        return None
    for word in done.stdout.split() if done.returncode == 0 else []:
        if word.startswith("Restarts=") and word[len("Restarts="):].isdigit():
            return int(word[len("Restarts="):])
    return None


def logged_iterations(run_dir: str | Path) -> int:
    """The last iteration the run folder's log holds (0: none)."""
    path = Path(run_dir) / "log.csv"
    if not path.exists():
        return 0
    last = 0
    for line in path.read_text().splitlines()[1:]:
        first = line.split(",", 1)[0]
        if first.isdigit() and line.count(",") == len(LOG_FIELDS) - 1:
            last = int(first)
    return last


class NodeTask:
    """One sweep task as it runs on a SLURM node: the training command in a child process with
    :func:`task_environment`, and a record per attempt in the run folder's ``attempts.json``
    (node, commit, SLURM job, iterations, outcome and, for a failure, the training's last line
    on stderr). SLURM's warning (SIGUSR2) and a SIGTERM (preemption, ``scancel``) are passed to
    the training, which stops after its current iteration and checkpoint. A training stopped
    while SLURM requeues its job (a preemption: :func:`slurm_restarts` has grown during the
    attempt) is recorded as ``preempted``; SLURM starts the job again and the next attempt
    resumes from the checkpoint.

    Submitted through submitit, it is the array task's function: on the warning submitit calls
    :meth:`checkpoint`, which waits for the training to stop and has submitit requeue the task.
    Run by the plain sbatch script as the batch shell (:meth:`run_here`), it requeues the task
    itself (``scontrol requeue``). Either way a task is requeued only after an attempt that
    advanced the run: one that did not fails, naming the time limit, instead of looping."""

    def __init__(self, command: list[str], run_dir: str | Path, env: dict[str, str]):
        self.command = [str(c) for c in command]
        self.run_dir = str(run_dir)
        self.env = dict(env)
        self._child: subprocess.Popen | None = None
        self._code: int | None = None
        self._record: dict = {}
        self._last_line = ""
        self._warned = False

    def __getstate__(self) -> dict:  # what submitit stores: the task, not this attempt
        return {"command": self.command, "run_dir": self.run_dir, "env": self.env}

    def __setstate__(self, state: dict) -> None:
        self.__init__(**state)

    # ------------------------------------------------------------------ the attempt
    def _save(self, **fields) -> None:
        self._record.update(fields)
        records = [r for r in read_attempts(self.run_dir)
                   if r.get("attempt") != self._record["attempt"]]
        atomic_write_json(Path(self.run_dir) / ATTEMPTS, records + [self._record])

    def _start(self) -> None:
        before = read_attempts(self.run_dir)
        start = logged_iterations(self.run_dir)
        if before and isinstance(before[-1].get("iteration_end"), int):
            start = min(start, before[-1]["iteration_end"])  # rows past a killed checkpoint
        self._record = {
            "attempt": len(before) + 1, "node": os.environ.get("SLURMD_NODENAME")
            or socket.gethostname(), "git_commit": git_commit(),
            "job_id": os.environ.get("SLURM_JOB_ID"),
            "array_job_id": os.environ.get("SLURM_ARRAY_JOB_ID"),
            "array_task_id": os.environ.get("SLURM_ARRAY_TASK_ID"),
            "restart_count": int(os.environ.get("SLURM_RESTART_COUNT") or 0),
            "cpus": os.environ.get("SLURM_CPUS_PER_TASK"), "started": time.time(),
            "iteration_start": start, "outcome": "running"}
        self._save()
        self._child = subprocess.Popen(  # SIGUSR2 ignored until the training catches it
            self.command, cwd=REPO_ROOT, env={**os.environ, **self.env}, stderr=subprocess.PIPE,
            text=True, bufsize=1, preexec_fn=lambda: signal.signal(signal.SIGUSR2, signal.SIG_IGN))
        threading.Thread(target=self._relay_stderr, args=(self._child.stderr,),
                         daemon=True).start()

    def _relay_stderr(self, stream) -> None:
        for line in stream:  # to the task's log, keeping the last line for a failure
            sys.stderr.write(line)
            sys.stderr.flush()
            if line.strip():
                self._last_line = line.strip()

    def _forward(self, signum: int) -> None:
        self._warned = self._warned or signum == signal.SIGUSR2
        if self._child is not None and self._code is None:
            try:
                os.kill(self._child.pid, signum)
            except ProcessLookupError:
                pass

    def _wait(self) -> int:
        """The training's exit status, waiting for it (by ``waitpid`` without blocking, so that
        a signal handler may wait as well); after SLURM's warning, repeating it every
        :data:`RESEND_S`."""
        sent = time.monotonic()
        while self._code is None:
            if self._warned and time.monotonic() - sent > RESEND_S:
                self._forward(signal.SIGUSR2)
                sent = time.monotonic()
            try:
                pid, status = os.waitpid(self._child.pid, os.WNOHANG)
            except ChildProcessError:  # reaped by a handler that interrupted this wait
                pid, status = self._child.pid, None
            if pid and self._code is None:
                self._code = -1 if status is None else os.waitstatus_to_exitcode(status)
                self._child.returncode = self._code
            elif not pid:
                time.sleep(0.2)
        return self._code

    def _end(self, outcome: str, error: str = "") -> None:
        self._save(outcome=outcome, exit_code=self._code, error=error, ended=time.time(),
                   iteration_end=logged_iterations(self.run_dir))

    def _outcome(self) -> tuple[str, str]:
        """(outcome, error) of the ended training. A run whose ``done.json`` is written is
        finished even when a stop signal ended its process afterwards (a preemption landing
        while the finished training exits)."""
        done = (Path(self.run_dir) / "done.json").exists()
        if done and (self._code == 0 or self._code in STOPPED_CODES):
            return "finished", ""
        if self._code in STOPPED_CODES:
            return ("preempted" if self._requeued_by_slurm() else "stopped"), ""
        return "failed", self._last_line or f"the training ended with exit status {self._code}"

    def _requeued_by_slurm(self) -> bool:
        """Whether SLURM requeued this attempt's job while it ran (a preemption)."""
        job = os.environ.get("SLURM_JOB_ID")
        restarts = slurm_restarts(job) if job else None
        return restarts is not None and restarts > self._record["restart_count"]

    def _advanced(self) -> bool:
        return logged_iterations(self.run_dir) > self._record["iteration_start"]

    def _requeue_outcome(self) -> tuple[str, str]:
        """After SLURM's warning: requeue a stopped training that advanced (or a finished one:
        its next attempt ends at once), else fail."""
        outcome, error = self._outcome()
        if outcome == "preempted":  # SLURM requeued it already
            return outcome, error
        if outcome == "stopped" and not self._advanced():
            return "failed", ("no iteration finished before SLURM's warning: the time limit is "
                              "too short for this run (raise --time)")
        return ("requeued", "") if outcome in ("stopped", "finished") else (outcome, error)

    # ------------------------------------------------------------------ submitit
    def __call__(self) -> str:
        """Run the attempt (submitit's job function): the run folder when the run is finished,
        else an error naming why not."""
        self._start()
        self._wait()
        outcome, error = self._outcome()
        self._end(outcome, error)
        if outcome == "finished":
            return self.run_dir
        if outcome == "preempted":
            raise RuntimeError(f"{self.run_dir}: preempted after iteration "
                               f"{logged_iterations(self.run_dir)}; SLURM requeued the task, which "
                               "resumes from its checkpoint")
        if outcome == "stopped":
            raise RuntimeError(f"{self.run_dir}: the training stopped on a signal after iteration "
                               f"{logged_iterations(self.run_dir)}; it resumes from its "
                               "checkpoint when requeued or resubmitted")
        raise RuntimeError(f"{self.run_dir}: {error}")

    def checkpoint(self, *args, **kwargs):
        """submitit's call on SLURM's warning: stop the training after its iteration and
        checkpoint, then the same task for submitit to requeue (None: not requeued)."""
        import submitit
        if self._child is None:  # warned before the training started: nothing is lost
            return submitit.helpers.DelayedSubmission(self)
        self._forward(signal.SIGUSR2)
        self._wait()
        outcome, error = self._requeue_outcome()
        self._end(outcome, error)
        return submitit.helpers.DelayedSubmission(self) if outcome == "requeued" else None

    # ------------------------------------------------------------------ plain sbatch
    def run_here(self) -> int:
        """Run the attempt as the batch shell of the plain sbatch script: SIGUSR2 (SLURM's
        warning, ``--signal=B:USR2@...``) and SIGTERM go to the training; after the warning a
        stopped training that advanced is requeued with ``scontrol requeue``. Returns the exit
        status: 0 for a finished, requeued or preempted run."""
        received: list[int] = []

        def forward(signum, frame):
            received.append(signum)
            self._forward(signum)
        for sig in STOP_SIGNALS:
            signal.signal(sig, forward)
        self._start()
        for sig in received:  # a signal that came before the training existed
            self._forward(sig)
        self._wait()
        if signal.SIGUSR2 in received:
            outcome, error = self._requeue_outcome()
        else:
            outcome, error = self._outcome()
        self._end(outcome, error)
        if outcome == "requeued":
            job = os.environ.get("SLURM_JOB_ID", "")
            done = subprocess.run(["scontrol", "requeue", job], capture_output=True, text=True)
            if done.returncode != 0:
                reason = (done.stderr.strip().splitlines() or ["no reason given"])[-1]
                self._end("failed", f"scontrol requeue {job} failed: {reason}")
                return 1
            return 0
        if outcome in ("finished", "preempted"):
            return 0
        return self._code if self._code not in (0, None) else 1


def _sbatch_line(key: str, value) -> str | None:
    if value is None or value is False:
        return None
    flag = f"#SBATCH --{key.replace('_', '-')}"
    return flag if value is True else f"{flag}={shlex.quote(str(value))}"


RUN_TASK = "--run-task"
"""``python launchers/sweep.py --run-task RUN_DIR -- COMMAND...``: run one task as the batch
shell of the plain sbatch script (:meth:`NodeTask.run_here`)."""


def node_command(task: dict) -> list[str]:
    """What the plain sbatch script runs for ``task``: its training command under
    :meth:`NodeTask.run_here`."""
    return [sys.executable, "launchers/sweep.py", RUN_TASK, task["run_dir"], "--",
            *task["command"]]


def sbatch_script(folder: Path, params: dict, tasks: list[dict], warning_s: int,
                  env: dict[str, str]) -> str:
    """A plain sbatch script running ``tasks`` as one job array (``sbatch`` it directly): an
    ``#SBATCH`` line per SLURM option of ``params``, ``--array=0-(N-1)%P`` with P the
    array_parallelism, logs ``<folder>/<job>_<index>.out|.err``, ``--requeue`` and SLURM's
    warning to the batch shell ``warning_s`` before the time limit (``--signal=B:USR2@...``),
    ``env`` exported (:func:`task_environment`), and a ``case`` on ``$SLURM_ARRAY_TASK_ID``
    that runs task i's command from the repository root under :meth:`NodeTask.run_here`
    (after the ``setup`` lines)."""
    n = len(tasks)
    if n < 1:
        raise ConfigError("a SLURM array needs at least one task")
    parallel = min(n, int(params.get("array_parallelism", n)))
    folder = Path(folder).absolute()
    sbatch = {k: v for k, v in params.items() if k not in SCRIPT_OPTIONS}
    sbatch.update({"array": f"0-{n - 1}%{parallel}", "output": str(folder / "%A_%a.out"),
                   "error": str(folder / "%A_%a.err"), "open_mode": "append", "requeue": True,
                   "signal": f"B:USR2@{warning_s}"})
    lines = ["#!/bin/bash",
             f"# {n} training runs of a sweep as one SLURM job array (submit: sbatch <this file>);",
             "# array index i runs task i of the sweep's tasks.json. SLURM's warning (USR2) stops",
             "# a training after its iteration and checkpoint; the task is then requeued."]
    lines += [line for key in sorted(sbatch) if (line := _sbatch_line(key, sbatch[key]))]
    lines += ["", "set -e", f"cd {shlex.quote(str(REPO_ROOT))}"]
    lines += [f"export {k}={shlex.quote(v)}" for k, v in sorted(env.items())]
    lines += list(params.get("setup") or [])
    lines += ["", 'case "$SLURM_ARRAY_TASK_ID" in']
    for i, task in enumerate(tasks):
        lines += [f"  {i})  # {task['method']} seed {task['seed']}",
                  f"    exec {' '.join(shlex.quote(str(c)) for c in node_command(task))} ;;"]
    lines += ['  *) echo "no task for array index $SLURM_ARRAY_TASK_ID" >&2; exit 1 ;;', "esac", ""]
    return "\n".join(lines)


def submit(folder: Path, params: dict, tasks: list[NodeTask], warning_s: int,
           max_requeues: int) -> tuple[str, list[str]]:
    """Submit ``tasks`` as one job array through submitit, with SLURM's warning ``warning_s``
    before the time limit and up to ``max_requeues`` requeues on it per task; needs a
    cluster."""
    import submitit
    executor = submitit.SlurmExecutor(folder=str(folder), max_num_timeout=max_requeues)
    for key, value in params.items():
        try:
            executor.update_parameters(**{key: value})
        except (ValueError, TypeError) as err:
            reason = str(err).splitlines()[0] if str(err) else type(err).__name__
            raise ConfigError(f"SLURM option {key}={value!r} refused by submitit: "
                              f"{reason}") from None
    executor.update_parameters(signal_delay_s=warning_s, additional_parameters={"requeue": True})
    with executor.batch():
        jobs = [executor.submit(task) for task in tasks]
    return f"submitted array job {jobs[0].job_id.split('_')[0]} with {len(jobs)} tasks", \
        [job.job_id for job in jobs]


def record_submission(folder: Path, job_ids: list[str], run_dirs: list[str]) -> None:
    """Add the submitted tasks (SLURM job id and run folder) to ``folder/submitted.json``."""
    path = folder / "submitted.json"
    known = json.loads(path.read_text()) if path.exists() else []
    atomic_write_json(path, known + [{"job_id": j, "run_dir": r}
                                     for j, r in zip(job_ids, run_dirs)])


# ---------------------------------------------------------------------- the queue and states
QUEUE_FIELDS = ("job_id", "state", "reason", "node", "script", "array_job_id", "array_index")
"""What :func:`slurm_queue` reads of each job (squeue's ``%i %T %r %N %o %F %K``)."""


def slurm_queue() -> list[dict] | None:
    """This user's SLURM jobs, one row per array task (:data:`QUEUE_FIELDS`); None where
    ``squeue`` is missing or does not answer (not on a cluster)."""
    try:
        done = subprocess.run(["squeue", "-h", "-r", "-u", getpass.getuser(), "-o",
                               "%i|%T|%r|%N|%o|%F|%K"], capture_output=True, text=True,
                              timeout=60)
    except (OSError, subprocess.TimeoutExpired):
        return None
    if done.returncode != 0:
        return None
    return [dict(zip(QUEUE_FIELDS, line.split("|"))) for line in done.stdout.splitlines()
            if line.strip()]


def script_run_dirs(job_id: str) -> dict[str, str]:
    """Array index -> run folder of the plain sweep script SLURM holds for job ``job_id``
    (``scontrol write batch_script``: the script as it was submitted, whatever
    ``sweep.sbatch`` holds now); empty where SLURM does not give it."""
    try:
        done = subprocess.run(["scontrol", "write", "batch_script", job_id, "-"],
                              capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired):
        return {}
    out, index = {}, None
    for line in done.stdout.splitlines() if done.returncode == 0 else []:
        head = line.strip().split(")", 1)[0]
        if head.isdigit():
            index = head
        elif index is not None and line.strip().startswith("exec ") and RUN_TASK in line:
            words = shlex.split(line.strip().rstrip(";").strip())
            out[index] = words[words.index(RUN_TASK) + 1]
            index = None
    return out


def queued_jobs(folder: Path) -> dict[str, dict]:
    """Run folder -> its job in SLURM's queue (pending, running or another state squeue
    lists), of the tasks this sweep submitted from ``folder``: through submitit (their ids in
    ``submitted.json``) or with the plain ``sweep.sbatch`` (by the array index in the script
    SLURM holds for the job: :func:`script_run_dirs`)."""
    folder = Path(folder)
    submitted = folder / "submitted.json"
    by_id = {e["job_id"]: e["run_dir"] for e in json.loads(submitted.read_text())} \
        if submitted.exists() else {}
    script = str((folder / "sweep.sbatch").absolute())
    jobs, scripts = {}, {}
    for row in slurm_queue() or []:
        if row["job_id"] in by_id:
            jobs[by_id[row["job_id"]]] = row
        elif row.get("script") == script:
            array = row["array_job_id"]
            if array not in scripts:
                scripts[array] = script_run_dirs(array)
            if row.get("array_index") in scripts[array]:
                jobs[scripts[array][row["array_index"]]] = row
    return jobs


def queued_run_dirs(folder: Path) -> set[str]:
    """Run folders of tasks submitted from ``folder`` that SLURM still holds (pending or
    running, by ``squeue``): a resubmitted sweep must not queue them again. Without
    ``squeue`` (not on a cluster), none."""
    return set(queued_jobs(folder))


TASK_STATES = ("finished", "running", "queued", "requeued", "failed", "stopped", "not started")
"""What :func:`task_states` says of a task."""


def task_state(task: dict, job: dict | None) -> tuple[str, str]:
    """(state of :data:`TASK_STATES`, detail) of one task: its run folder's ``done.json``, its
    job in SLURM's queue (``job``: a row of :func:`slurm_queue`, or None), its writer lock, its
    last attempt record; a failed task's detail is its error line."""
    run = Path(task["run_dir"])
    attempts = read_attempts(run)
    last = attempts[-1] if attempts else {}
    where = f"attempt {len(attempts)} on {last.get('node')}" if last else ""
    if (run / "done.json").exists():
        return "finished", f"{logged_iterations(run)} iterations"
    if job is not None:
        state = job["state"].lower()
        if state in ("running", "completing"):
            return "running", f"job {job['job_id']} on {job['node']}, iteration " \
                f"{logged_iterations(run)}"
        if state == "pending":  # requeued: this job ran an attempt before
            ran = {r.get("job_id") for r in attempts} | {
                f"{r.get('array_job_id')}_{r.get('array_task_id')}" for r in attempts}
            return ("requeued" if job["job_id"] in ran else "queued"), \
                f"job {job['job_id']} pending ({job['reason']}), iteration {logged_iterations(run)}"
        return state, f"job {job['job_id']} ({job['reason']})"
    if task.get("running"):
        return "running", f"iteration {logged_iterations(run)} (its run folder is locked)"
    outcome = last.get("outcome")
    if outcome == "failed":
        return "failed", f"{where}: {last.get('error') or 'no error recorded'}"
    if outcome == "running":
        return "failed", (f"{where} ended without a record (killed: memory, time limit or node "
                          "failure); resubmit to resume it")
    if outcome in ("stopped", "requeued", "preempted") or (run / "checkpoint.pkl").exists():
        return "stopped", f"at iteration {logged_iterations(run)}; resubmit to resume it"
    return "not started", ""


def task_states(tasks: list[dict], folder: Path) -> list[tuple[dict, str, str]]:
    """(task, state, detail) of each task of a sweep whose SLURM files live in ``folder``."""
    jobs = queued_jobs(folder)
    return [(t, *task_state(t, jobs.get(t["run_dir"]))) for t in tasks]
