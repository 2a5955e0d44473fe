"""The trained protagonist the package ships: one run's, chosen by a stated rule, not by hand.

The rule (docs/reproduction.md, "The method shown working"): among an experiment's finished
runs of one method, each evaluated with the same protocol settings, the run of the median
success rate, the lower of the two middle runs for an even count, ties broken by the lower
seed. The median, not the best, so that what a user plays is what a typical seed gives.

:func:`ship_run` copies that run's kept protagonist and its ``config.json`` into a shipped
folder (``results/pretrained/hiqarl_protagonist``), with ``SHIPPED.json``: the run it came
from, its commit, the protagonist's sha256 and every seed's success under the rule. The
quickstart plays it (``launchers/quickstart.py``).
"""
from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path
from typing import Any

from foundation.atomic_io import atomic_write_folder
from foundation.errors import StoredRunsError
from foundation.paths import PRETRAINED_DIR, shown_path
from hiqarl.benchmark import BenchmarkConfig, benchmark_settings, evaluate_run
from hiqarl.stored_runs import comparable_settings, evaluated_with, read_benchmark, seed_of

SHIPPED_PROTAGONIST = PRETRAINED_DIR / "hiqarl_protagonist"
"""The shipped Hi-QARL protagonist's folder."""
SHIPPED_FILE = "SHIPPED.json"
PROTAGONIST_FILE = "protagonist.msh"
COPIED = (PROTAGONIST_FILE, "config.json", "run_info.json")
"""What a shipped folder holds of its run: the kept protagonist, the resolved config (the
observation settings it is played with) and the run's commit and versions."""


def median_run(group: Path, method: str, file: str = "benchmark.json"
               ) -> tuple[Path, dict[int, float]]:
    """The run of the median success rate among ``group/<method>/seed-*`` (the lower middle
    one for an even count, ties to the lower seed) and every seed's rate. Refused in one line
    where a finished run has no stored ``file``, or the runs were evaluated with different
    settings (their rates would not compare)."""
    runs = sorted((r for r in (Path(group) / method).glob("seed-*")
                   if (r / "done.json").exists()), key=seed_of)
    if not runs:
        raise StoredRunsError(f"{group / method} holds no finished run")
    rates, settings = {}, set()
    for run in runs:
        stored = read_benchmark(run, file)
        if stored is None:
            raise StoredRunsError(f"{run} has no {file}: evaluate every run first "
                                  f"(hiqarl evaluate --experiment {Path(group).name})")
        settings.add(json.dumps(comparable_settings(stored["settings"], BenchmarkConfig),
                                sort_keys=True))
        rates[seed_of(run)] = float(stored["success_rate"])
    if len(settings) > 1:
        raise StoredRunsError(f"the runs of {group / method} were evaluated with "
                              f"{len(settings)} different settings in {file}: re-evaluate them "
                              "with --force")
    ordered = sorted(rates, key=lambda seed: (rates[seed], seed))
    chosen = ordered[(len(ordered) - 1) // 2]
    return Path(group) / method / f"seed-{chosen}", rates


def ship_run(run: Path, dest: Path, rates: dict[int, float], file: str,
             command: str = "") -> Path:
    """Copy ``run``'s protagonist into ``dest`` (atomically, the folder whole or as it was),
    with :data:`SHIPPED_FILE` recording where it came from and why it was chosen, and
    ``COMMAND`` the ``command`` that shipped it."""
    run = Path(run)
    missing = [name for name in COPIED if not (run / name).is_file()]
    if missing:
        raise StoredRunsError(f"{run} holds no {', '.join(missing)}: not a kept run")
    info = json.loads((run / "run_info.json").read_text())
    record: dict[str, Any] = {
        "made_from": shown_path(run), "git_commit": info.get("git_commit"),
        "sha256": hashlib.sha256((run / PROTAGONIST_FILE).read_bytes()).hexdigest(),
        "rule": f"the median of {len(rates)} seeds' success rates in {file} (the lower middle "
                "run for an even count, ties to the lower seed)",
        "success_rates": {str(seed): rate for seed, rate in sorted(rates.items())}}

    def write(folder: Path) -> None:
        for name in COPIED:
            shutil.copyfile(run / name, folder / name)
        (folder / SHIPPED_FILE).write_text(json.dumps(record, indent=1) + "\n")
        if command:
            (folder / "COMMAND").write_text(command + "\n")

    atomic_write_folder(dest, write)
    return Path(dest)


def shipped_record(folder: Path) -> dict[str, Any]:
    """A shipped folder's :data:`SHIPPED_FILE`, its protagonist checked against the sha256
    recorded there; a folder that is none, or whose protagonist changed, is refused in one
    line."""
    path = Path(folder) / SHIPPED_FILE
    if not path.is_file():
        raise StoredRunsError(f"{shown_path(folder)} holds no {SHIPPED_FILE}: not a shipped "
                              "protagonist (hiqarl ship-protagonist makes one)")
    record = json.loads(path.read_text())
    if not (Path(folder) / PROTAGONIST_FILE).is_file():
        raise StoredRunsError(f"{shown_path(folder)} holds no {PROTAGONIST_FILE}")
    found = hashlib.sha256((Path(folder) / PROTAGONIST_FILE).read_bytes()).hexdigest()
    if found != record["sha256"]:
        raise StoredRunsError(f"{shown_path(folder)}/{PROTAGONIST_FILE} is not the protagonist "
                              f"shipped from {record['made_from']} (sha256 {found[:12]})")
    return record


def evaluate_shipped(folder: Path, cfg: BenchmarkConfig, adversary: Path, out_dir: Path,
                     file: str = "benchmark.json") -> dict[str, Any]:
    """The shipped protagonist in ``folder`` played on ``cfg``'s episodes against
    ``adversary``, its outcomes in ``out_dir/file`` (the shipped folder is never written);
    already played with these settings: read back."""
    shipped_record(folder)
    settings = benchmark_settings(cfg, adversary)
    if not evaluated_with(out_dir, file, settings, BenchmarkConfig):
        evaluate_run(Path(folder), "hiqarl", cfg, adversary, settings, file, out_dir)
    return read_benchmark(out_dir, file)
