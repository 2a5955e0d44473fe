"""Run methods x seeds: locally in parallel processes, or on SLURM as one job array (submitit).

    python launchers/sweep.py --methods hiqarl rarl static random --seeds 0 1 2 --config quick
        [--backend local --jobs 2]
        [--backend slurm --partition P --time 240 --cpus 2 --gpus 0 --mem 8G [--slurm key=value]
         [--dry-run]] [--status] [key=value ...]

Each task is ``python launchers/train.py --method M --seed S --config C [overrides]`` in its run
folder results/<experiment>/<method>/seed-<n>/. Tasks whose run is finished are skipped, so
resubmitting a sweep reruns only the failed or missing ones (an interrupted run resumes from its
checkpoint). The SLURM backend writes <runs>/<experiment>/slurm/sweep.sbatch, a plain sbatch
array script (one ``case`` branch per task; it can be submitted with ``sbatch`` as it is), and
tasks.json, then submits the same tasks and options through submitit; ``--dry-run`` writes and
prints the script and submits nothing (no cluster needed). On SLURM a task records each attempt
(node, commit, job, outcome) in its run folder's attempts.json; SLURM's warning before the time
limit stops the training after its iteration and checkpoint and requeues the task, until the run
is done; a ``--time`` too short for an attempt to finish an iteration first is refused.
``--status`` lists each task as finished, running, queued, requeued, failed (with its error),
stopped or not started, and submits nothing. docs/cluster.md: the paper's sweep on a cluster.
"""
from __future__ import annotations

import os
import shlex
import sys
from pathlib import Path

from foundation.atomic_io import atomic_write_json, atomic_write_text
from foundation.config import parse_seed
from foundation.paths import RUNS_DIR
from hiqarl.adversarial_training import trainer_for
from hiqarl.command_arguments import (CommandParser, add_methods, check_jobs, check_methods,
                                      reports_refusals)
from hiqarl.sweep import (
    RUN_TASK,
    NodeTask,
    attempt_times,
    check_node_threads,
    check_time_limit,
    plan,
    queued_run_dirs,
    record_submission,
    run_local,
    sbatch_script,
    slurm_parameters,
    submit,
    task_environment,
    task_states,
)


def run_task(argv: list[str]) -> int:
    """``--run-task RUN_DIR -- COMMAND...``: one task of the plain sbatch script, run as its
    batch shell (:meth:`hiqarl.sweep.NodeTask.run_here`)."""
    if len(argv) < 3 or argv[1] != "--":
        print(f"error: usage: {RUN_TASK} RUN_DIR -- COMMAND...", file=sys.stderr)
        return 2
    return NodeTask(argv[2:], argv[0], {}).run_here()


@reports_refusals
def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == [RUN_TASK]:
        return run_task(argv[1:])
    parser = CommandParser(__doc__)
    add_methods(parser)
    parser.add_argument("--seeds", nargs="+", default=["0", "1", "2"])
    parser.add_argument("--config", default="quick")
    parser.add_argument("--experiment", default=None)
    parser.add_argument("--runs-dir", type=Path, default=RUNS_DIR)
    parser.add_argument("--backend", choices=("local", "slurm"), default="local")
    parser.add_argument("--jobs", type=int, default=max(1, len(os.sched_getaffinity(0))),
                        help="local: parallel runs (default: the cores)")
    parser.add_argument("--partition", default=None)
    parser.add_argument("--time", type=int, default=240, help="SLURM minutes per task")
    parser.add_argument("--cpus", type=int, default=2)
    parser.add_argument("--gpus", type=int, default=0)
    parser.add_argument("--mem", default="8G")
    parser.add_argument("--array-parallelism", type=int, default=64)
    parser.add_argument("--slurm", nargs="*", default=[],
                        help="more submitit SLURM parameters key=value (setup=LINE: a shell line "
                             "run before each task)")
    parser.add_argument("--dry-run", action="store_true")
    parser.add_argument("--status", action="store_true",
                        help="list each task's state (and a failed one's error); submit nothing")
    parser.add_argument("overrides", nargs="*", help="config overrides key=value")
    args = parser.parse_args(argv)
    check_methods(args.methods)
    check_jobs(args.jobs)
    seeds = [parse_seed(s) for s in args.seeds]
    tasks = plan(args.methods, seeds, args.config, args.overrides, args.experiment,
                 args.runs_dir)
    group = args.runs_dir / (args.experiment or args.config)
    if args.status:
        return show_status(tasks, group / "slurm")
    params = slurm_parameters(args) if args.backend == "slurm" else {}
    if args.backend == "slurm":
        configs = [trainer_for(t["method"], t["seed"], args.config, args.overrides,
                               args.experiment, args.runs_dir).cfg for t in tasks]
        for cfg in configs:
            check_node_threads(cfg, int(params.get("cpus_per_task", args.cpus)))
        warning_s = check_time_limit(params.get("time"), [attempt_times(c) for c in configs])
        max_requeues = max(c.iterations for c in configs) + 1  # each requeue follows progress
        env = task_environment(int(params.get("cpus_per_task", args.cpus)))
    queued = queued_run_dirs(group / "slurm")
    for t in tasks:
        t["running"] = t["running"] or t["run_dir"] in queued
        if t["running"]:
            print(f"{t['method']} seed {t['seed']}: still queued or running (a SLURM job of "
                  "this sweep, or its run folder's lock); not started again")
    todo = [t for t in tasks if not t["finished"] and not t["running"]]
    print(f"{len(tasks)} tasks, {sum(t['finished'] for t in tasks)} finished, "
          f"{sum(t['running'] for t in tasks)} running, {len(todo)} to run")
    if not todo:
        return 0
    if args.backend == "local":
        if args.dry_run:
            for t in todo:
                print(" ".join(shlex.quote(c) for c in t["command"]))
            return 0
        return run_local(todo, args.jobs, group / "sweep-logs")
    script = sbatch_script(group / "slurm", params, todo, warning_s, env)
    atomic_write_text(group / "slurm" / "sweep.sbatch", script)
    atomic_write_json(group / "slurm" / "tasks.json",
                      [{"array_index": i, **t} for i, t in enumerate(todo)])
    if args.dry_run:
        print(script)
        print(f"(dry run: wrote {group / 'slurm' / 'sweep.sbatch'}, submitted nothing)")
        return 0
    try:
        message, job_ids = submit(group / "slurm", params,
                                  [NodeTask(t["command"], t["run_dir"], env) for t in todo],
                                  warning_s, max_requeues)
    except RuntimeError as err:  # submitit's refusal
        print(f"error: {err}", file=sys.stderr)
        return 2
    record_submission(group / "slurm", job_ids, [t["run_dir"] for t in todo])
    print(message)
    return 0


def show_status(tasks: list[dict], folder: Path) -> int:
    """Print each task's state (:func:`hiqarl.sweep.task_states`) and a count per state."""
    states = task_states(tasks, folder)
    for task, state, detail in states:
        print(f"{task['method']} seed {task['seed']}: {state}" + (f" ({detail})" if detail and
                                                                  state != "failed" else
                                                                  f": {detail}" if detail else ""))
    counts: dict[str, int] = {}
    for _, state, _ in states:
        counts[state] = counts.get(state, 0) + 1
    print(f"{len(states)} tasks: " + ", ".join(f"{n} {s}" for s, n in counts.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
