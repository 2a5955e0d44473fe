"""Sweeps of methods x seeds: the task list, local parallel processes, SLURM job arrays (submitit).

Each task is ``python launchers/train.py --method M --seed S --config C [overrides]`` in its run
folder ``<runs_dir>/<experiment>/<method>/seed-<n>/``; tasks whose run is finished are skipped, so
a resubmitted sweep reruns only the failed or missing ones (an interrupted run resumes from its
checkpoint).
"""
from __future__ import annotations

import argparse
import json
import shlex
import signal
import subprocess
import sys
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from foundation.atomic_io import atomic_write_json
from foundation.config import ConfigError, parse_overrides
from foundation.paths import REPO_ROOT
from hiqarl.adversarial_training import trainer_for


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


def run_command(command: list[str]) -> str:
    """What one SLURM array task runs: the training command, in the repository."""
    import submitit
    return submitit.helpers.CommandFunction(command, cwd=str(REPO_ROOT))()


def _sbatch_line(key: str, value) -> str | None:
    if value is None or value is False:
        return None
    flag = f"#SBATCH --{key.replace('_', '-')}"
    return flag if value is True else f"{flag}={shlex.quote(str(value))}"


def sbatch_script(folder: Path, params: dict, tasks: list[dict]) -> str:
    """A plain sbatch script running ``tasks`` as one job array (``sbatch`` it directly): an
    ``#SBATCH`` line per SLURM option of ``params``, ``--array=0-(N-1)%P`` with P the
    array_parallelism, logs ``<folder>/<job>_<index>.out|.err``, and a ``case`` on
    ``$SLURM_ARRAY_TASK_ID`` that runs task i's command from the repository root (after the
    ``setup`` lines)."""
    n = len(tasks)
    if n < 1:
        raise ConfigError("a SLURM array needs at least one task")
    parallel = min(n, int(params.get("array_parallelism", n)))
    folder = Path(folder).absolute()
    sbatch = {k: v for k, v in params.items() if k not in SCRIPT_OPTIONS}
    sbatch.update({"array": f"0-{n - 1}%{parallel}", "output": str(folder / "%A_%a.out"),
                   "error": str(folder / "%A_%a.err"), "open_mode": "append"})
    lines = ["#!/bin/bash",
             f"# {n} training runs of a sweep as one SLURM job array (submit: sbatch <this file>);",
             "# array index i runs task i of the sweep's tasks.json."]
    lines += [line for key in sorted(sbatch) if (line := _sbatch_line(key, sbatch[key]))]
    lines += ["", "set -e", f"cd {shlex.quote(str(REPO_ROOT))}"]
    lines += list(params.get("setup") or [])
    lines += ["", 'case "$SLURM_ARRAY_TASK_ID" in']
    for i, task in enumerate(tasks):
        lines += [f"  {i})  # {task['method']} seed {task['seed']}",
                  f"    exec {' '.join(shlex.quote(str(c)) for c in task['command'])} ;;"]
    lines += ['  *) echo "no task for array index $SLURM_ARRAY_TASK_ID" >&2; exit 1 ;;', "esac", ""]
    return "\n".join(lines)


def submit(folder: Path, params: dict, commands: list[list[str]]) -> str:
    """Submit ``commands`` as one job array through submitit (``map_array``); needs a cluster."""
    import submitit
    executor = submitit.SlurmExecutor(folder=str(folder))
    for key, value in params.items():
        try:
            executor.update_parameters(**{key: value})
        except (ValueError, TypeError) as err:
            reason = str(err).splitlines()[0] if str(err) else type(err).__name__
            raise ConfigError(f"SLURM option {key}={value!r} refused by submitit: "
                              f"{reason}") from None
    jobs = executor.map_array(run_command, commands)
    return f"submitted array job {jobs[0].job_id.split('_')[0]} with {len(jobs)} tasks", \
        [job.job_id for job in jobs]


def record_submission(folder: Path, job_ids: list[str], run_dirs: list[str]) -> None:
    """Add the submitted tasks (SLURM job id and run folder) to ``folder/submitted.json``."""
    path = folder / "submitted.json"
    known = json.loads(path.read_text()) if path.exists() else []
    atomic_write_json(path, known + [{"job_id": j, "run_dir": r}
                                     for j, r in zip(job_ids, run_dirs)])


def queued_run_dirs(folder: Path) -> set[str]:
    """Run folders of tasks submitted from ``folder`` that SLURM still holds (pending or
    running, by ``squeue``): a resubmitted sweep must not queue them again. Without
    ``squeue`` (not on a cluster), none."""
    path = folder / "submitted.json"
    if not path.exists():
        return set()
    submitted = json.loads(path.read_text())
    arrays = sorted({entry["job_id"].split("_")[0] for entry in submitted})
    try:
        out = subprocess.run(["squeue", "-h", "-r", "-o", "%i %T", "-j", ",".join(arrays)],
                             capture_output=True, text=True, timeout=60).stdout
    except (OSError, subprocess.TimeoutExpired):
        return set()
    alive = {line.split()[0] for line in out.splitlines() if line.strip()}
    return {entry["run_dir"] for entry in submitted if entry["job_id"] in alive}
