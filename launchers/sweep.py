"""Run methods x seeds: locally in parallel processes, or on SLURM as one job array (submitit).

    python launchers/sweep.py --methods hiqarl rarl static random --seeds 0 1 2 --config quick
        [--backend local --jobs 2]
        [--backend slurm --partition P --time 240 --cpus 2 --gpus 0 --mem 8G [--slurm key=value]
         [--dry-run]] [key=value ...]

Each task is ``python launchers/train.py --method M --seed S --config C [overrides]`` in its run
folder results/runs/<experiment>/<method>/seed-<n>/. Tasks whose run is finished are skipped, so
resubmitting a sweep reruns only the failed or missing ones (an interrupted run resumes from its
checkpoint). ``--dry-run`` writes and prints the sbatch array script (and the per-task commands,
one per array index) without submitting anything.
"""
from __future__ import annotations

import argparse
import os
import shlex
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from hiqarl.adversarial_training import METHODS
from hiqarl.config import ConfigError, parse_overrides
from hiqarl.run_folder import atomic_write_json, atomic_write_text
from launchers.train import make_trainer, parse_seed

ROOT = Path(__file__).resolve().parent.parent


def plan(methods: list[str], seeds: list[int], config: str, overrides: list[str],
         experiment: str | None, runs_dir: Path) -> list[dict]:
    """Every (method, seed) task with its command and whether it still has to run; validates
    the whole grid (methods, keys, run folders of another config) before anything is written."""
    tasks = []
    for method in methods:
        for seed in seeds:
            trainer = make_trainer(method, seed, config, overrides, experiment, runs_dir)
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
            code = subprocess.run(task["command"], cwd=ROOT, stdout=fh, stderr=subprocess.STDOUT).returncode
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
    return submitit.helpers.CommandFunction(command, cwd=str(ROOT))()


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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--methods", nargs="+", default=list(METHODS))
    parser.add_argument("--seeds", nargs="+", default=["0", "1", "2"])
    parser.add_argument("--config", default="quick")
    parser.add_argument("--experiment", default=None)
    parser.add_argument("--runs-dir", type=Path, default=ROOT / "results" / "runs")
    parser.add_argument("--backend", choices=("local", "slurm"), default="local")
    parser.add_argument("--jobs", type=int, default=max(1, len(os.sched_getaffinity(0))),
                        help="local: parallel runs (default: the cores)")
    parser.add_argument("--partition", default=None)
    parser.add_argument("--time", type=int, default=240, help="SLURM minutes per task")
    parser.add_argument("--cpus", type=int, default=2)
    parser.add_argument("--gpus", type=int, default=0)
    parser.add_argument("--mem", default="8G")
    parser.add_argument("--array-parallelism", type=int, default=64)
    parser.add_argument("--slurm", nargs="*", default=[], help="extra submitit SLURM key=value")
    parser.add_argument("--dry-run", action="store_true")
    parser.add_argument("overrides", nargs="*", help="config overrides key=value")
    args = parser.parse_args(argv)
    try:
        seeds = [parse_seed(s) for s in args.seeds]
        tasks = plan(args.methods, seeds, args.config, args.overrides, args.experiment,
                     args.runs_dir)
        group = args.runs_dir / (args.experiment or args.config)
        params = slurm_parameters(args) if args.backend == "slurm" else {}
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    todo = [t for t in tasks if not t["finished"]]
    print(f"{len(tasks)} tasks, {len(tasks) - len(todo)} finished, {len(todo)} to run")
    if not todo:
        return 0
    if args.backend == "local":
        if args.dry_run:
            for t in todo:
                print(" ".join(shlex.quote(c) for c in t["command"]))
            return 0
        return run_local(todo, args.jobs, group / "sweep-logs")
    script = sbatch_script(group / "slurm", params, len(todo))
    atomic_write_text(group / "slurm" / "sweep.sbatch", script)
    atomic_write_json(group / "slurm" / "tasks.json",
                      [{"array_index": i, **t} for i, t in enumerate(todo)])
    if args.dry_run:
        print(script)
        for i, t in enumerate(todo):
            print(f"# array index {i}: " + " ".join(shlex.quote(c) for c in t["command"]))
        print(f"(dry run: wrote {group / 'slurm' / 'sweep.sbatch'}, submitted nothing)")
        return 0
    try:
        print(submit(group / "slurm", params, [t["command"] for t in todo]))
    except (ConfigError, RuntimeError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
