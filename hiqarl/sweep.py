"""Sweeps of methods x seeds: the task list, local parallel processes, SLURM job arrays (submitit).

Each task is ``python launchers/train.py --method M --seed S --config C [overrides]`` in its run
folder ``<runs_dir>/<experiment>/<method>/seed-<n>/``; tasks whose run is finished are skipped, so
a resubmitted sweep reruns only the failed or missing ones (an interrupted run resumes from its
checkpoint).
"""
from __future__ import annotations

import argparse
import shlex
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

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
                          "run_dir": str(trainer.run.path), "finished": trainer.finished})
    return tasks


def run_local(tasks: list[dict], jobs: int, log_dir: Path) -> int:
    log_dir.mkdir(parents=True, exist_ok=True)

    def one(task: dict) -> int:
        log = log_dir / f"{task['method']}-seed-{task['seed']}.log"
        with open(log, "a") as fh:
            code = subprocess.run(task["command"], cwd=REPO_ROOT, stdout=fh, stderr=subprocess.STDOUT).returncode
        print(f"{task['method']} seed {task['seed']}: {'done' if code == 0 else f'FAILED ({code})'}"
              f" (log: {log})", flush=True)
        return code

    with ThreadPoolExecutor(max(1, jobs)) as pool:
        codes = list(pool.map(one, tasks))
    return max(codes, default=0)


def slurm_parameters(args: argparse.Namespace) -> dict:
    """The submitit SLURM parameters; names submitit does not know are refused."""
    from submitit.slurm.slurm import SlurmExecutor
    params = {"time": args.time, "cpus_per_task": args.cpus, "mem": args.mem,
              "job_name": "hiqarl-sweep", "array_parallelism": args.array_parallelism}
    if args.partition:
        params["partition"] = args.partition
    if args.gpus:
        params["gpus_per_node"] = args.gpus
    params.update(parse_overrides(args.slurm))
    unknown = sorted(set(params) - SlurmExecutor._valid_parameters())
    if unknown:
        raise ConfigError(f"SLURM option(s) {unknown} are not submitit SLURM parameters; "
                          f"allowed: {sorted(SlurmExecutor._valid_parameters())}")
    return params


def run_command(command: list[str]) -> str:
    """What one SLURM array task runs: the training command, in the repository."""
    import submitit
    return submitit.helpers.CommandFunction(command, cwd=str(REPO_ROOT))()


def sbatch_script(folder: Path, params: dict, n_tasks: int) -> str:
    """The array script submitit submits for ``n_tasks`` tasks (built without a cluster)."""
    from submitit.slurm import slurm
    command = " ".join([shlex.quote(sys.executable), "-u -m submitit.core._submit",
                        shlex.quote(str(folder))])
    return slurm._make_sbatch_string(command=command, folder=folder, map_count=n_tasks, **params)


def submit(folder: Path, params: dict, commands: list[list[str]]) -> str:
    import submitit
    executor = submitit.SlurmExecutor(folder=str(folder))
    try:
        executor.update_parameters(**params)
    except (ValueError, TypeError) as err:
        raise ConfigError(f"SLURM option refused by submitit: {err}") from None
    jobs = executor.map_array(run_command, commands)
    return f"submitted array job {jobs[0].job_id.split('_')[0]} with {len(jobs)} tasks"
