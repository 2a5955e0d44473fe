"""An ablation table: several experiments (one setting changed each) on one evaluation protocol
(``hiqarl ablation-table``, :mod:`launchers.make_ablation_table`).

Each experiment is one arm: the same method and seeds trained with one config difference,
which the table names (the keys where the arm's stored config differs from the first arm's).
Per arm and method: the stored evaluation (``validation.json`` or ``benchmark.json``) as the
mean over seeds with the 95 % t-interval and the stratified bootstrap interval (the
robustness table's, ``ci95``), each seed's
success with its Wilson interval, the online training success over the last 10 iterations,
when Hi-QARL's curriculum reached its target (:func:`hiqarl.training_claims.curriculum`),
what the first collisions hit, and each arm against the first (Welch's t test, the exact
permutation test over seeds). The first arm's calibration protagonists (the scripted walkers)
are rows with Wilson intervals. Reads stored results only.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from foundation.config import from_dict, to_dict
from foundation.errors import StoredRunsError
from hiqarl.adversarial_training import AdversarialTrainConfig
from hiqarl.benchmark_summary import COLLISIONS, SWITCH_WINDOW_S, ci_text, summarise
from hiqarl.stored_runs import CALIBRATION_LABELS, LABELS, METHOD_ORDER, read_log, run_folders
from hiqarl.success_statistics import permutation_test, welch_test
from hiqarl.training_claims import TARGET_KL, curriculum

LAST_ITERATIONS = 10
"""Training success is the mean online success rate of each run's last iterations."""
IGNORED_KEYS = ("seed", "method")


def flat(config: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """A nested config as dotted keys."""
    out = {}
    for key, value in config.items():
        if isinstance(value, dict):
            out.update(flat(value, f"{prefix}{key}."))
        else:
            out[prefix + key] = value
    return out


def config_of(group: Path) -> dict[str, Any]:
    """The dotted config of an experiment's first finished run, completed as it ran (fields
    added since take the values their config stores without them), so that two arms differ only
    where their runs did."""
    runs = [r for rs in run_folders(group).values() for r in rs]
    if not runs:
        raise StoredRunsError(f"{group} holds no finished runs")
    stored = json.loads((runs[0] / "config.json").read_text())
    return flat(to_dict(from_dict(AdversarialTrainConfig, stored)))


def differences(config: dict[str, Any], reference: dict[str, Any]) -> dict[str, Any]:
    """The keys (beyond seed and method) where ``config`` differs from ``reference``."""
    return {k: config.get(k) for k in sorted(set(config) | set(reference))
            if k not in IGNORED_KEYS and config.get(k) != reference.get(k)}


def training_success(runs: list[Path]) -> list[float]:
    """Per run, the mean online success rate of its last :data:`LAST_ITERATIONS` iterations."""
    return [float(np.mean([r["success_rate"] for r in read_log(run)[-LAST_ITERATIONS:]]))
            for run in runs]


def ablation(groups: list[Path], file: str) -> dict[str, Any]:
    """The table's data: per arm (experiment) and method, the summary of :func:`summarise`
    with the training success and the test against the first arm."""
    reference = config_of(groups[0])
    arms = []
    for group in groups:
        rows = summarise(group, file)
        folders = run_folders(group)
        arm = {"experiment": group.name, "differs_by": differences(config_of(group), reference),
               "methods": {}}
        for method in METHOD_ORDER:
            if method not in rows:
                continue
            row = dict(rows[method])
            row.pop("paper", None)
            row.pop("hiqarl_vs_this", None)
            row["training_success_per_seed"] = training_success(folders[method])
            row["training_success"] = float(np.mean(row["training_success_per_seed"]))
            if method == "hiqarl":  # when the curriculum reached its target (xi sets the pace)
                row["curriculum_at_target_per_seed"] = [
                    (m or {}).get("at_target") for m in
                    (curriculum(read_log(run, text=("spdl_status",))) for run in folders[method])]
            first = arms[0]["methods"].get(method) if arms else None
            if first is not None and min(len(first["per_seed"]), len(row["per_seed"])) >= 2:
                row["vs_first_arm"] = {"welch": welch_test(row["per_seed"], first["per_seed"]),
                                       "permutation_p": permutation_test(row["per_seed"],
                                                                         first["per_seed"])}
            arm["methods"][method] = row
        if not arms:
            arm["calibration"] = rows.get("calibration", {})
        arms.append(arm)
    return {"protocol_file": file, "arms": arms}


def diagnostics_cells(row: dict[str, Any]) -> str:
    """What the first collisions hit, the nearest-box changes, and the falls and timeouts."""
    hit, sw, out = row.get("collided_with"), row.get("nearest_switch"), row["outcomes"]
    hit_text = " / ".join(f"{hit[k]:.2f}" for k in COLLISIONS) if hit else "-"
    sw_text = ("-" if not sw or sw["switch_before_collision"] is None else
               f"{sw['switch_before_collision']:.2f} ({sw['obstacle_collisions']}) | "
               f"{sw['switches_per_s']:.2f}")
    return f"{hit_text} | {sw_text if sw_text != '-' else '- | -'} | {out['fell']:.2f} | " \
           f"{out['timeout']:.2f}"


def markdown(table: dict[str, Any]) -> str:
    arms = table["arms"]
    lines = [f"Ablation on `{table['protocol_file']}`: success rate, the seed is the unit", "",
             "| arm | differs from the first by | method | seeds x episodes | training success "
             "(last 10 it.) | success: mean | 95 % t-interval | stratified bootstrap 95 % | "
             "per seed (Wilson 95 %) | against the first arm: Welch p, permutation p |",
             "|---" * 10 + "|"]
    for arm in arms:
        diff = ", ".join(f"{k}={v}" for k, v in arm["differs_by"].items()) or "-"
        for method, r in arm["methods"].items():
            episodes = "/".join(map(str, sorted(set(r["episodes_per_seed"]))))
            seeds = ", ".join(f"{v:.2f} [{lo:.2f}, {hi:.2f}]" for v, (lo, hi) in
                              zip(r["per_seed"], r["wilson_ci95_per_seed"]))
            vs = r.get("vs_first_arm")
            vs_text = (f"{vs['welch']['p']:.2f}, {vs['permutation_p']:.2f}" if vs else "-")
            lines.append(f"| `{arm['experiment']}` | {diff} | {LABELS[method]} | "
                         f"{r['seeds']} x {episodes} | {r['training_success']:.2f} | "
                         f"{r['mean']:.2f} | {ci_text(r['t_ci95'])} | "
                         f"{ci_text(r['ci95'])} | {seeds} | {vs_text} |")
    calibration = arms[0].get("calibration", {})
    for name, c in calibration.items():
        lines.append(f"| calibration | - | {CALIBRATION_LABELS[name]} | 1 x {c['episodes']} | - | "
                     f"{c['success_rate']:.2f} | - | - | {ci_text(c['wilson_ci95'])} | - |")
    reached = [(arm["experiment"], arm["methods"]["hiqarl"]["curriculum_at_target_per_seed"])
               for arm in arms if "hiqarl" in arm["methods"]]
    if reached:
        lines += ["", f"Hi-QARL's curriculum: the first iteration within {TARGET_KL:g} nat of the "
                  "target Gamma, per seed (- where never reached)", "",
                  "| arm | at target (per seed) |", "|---|---|"]
        lines += [f"| `{name}` | {', '.join('-' if v is None else str(v) for v in values)} |"
                  for name, values in reached]
    lines += ["", "How the episodes ended, pooled over seeds (fractions of episodes; the nearest "
              f"box is the one the protagonist observes, a change counts within "
              f"{SWITCH_WINDOW_S:g} s before an obstacle collision)", "",
              "| arm | method | first collision: moving / static / wall | nearest box changed "
              "before an obstacle collision (collisions) | nearest-box changes per s | fell | "
              "timeout |", "|---" * 7 + "|"]
    for arm in arms:
        for method, r in arm["methods"].items():
            lines.append(f"| `{arm['experiment']}` | {LABELS[method]} | {diagnostics_cells(r)} |")
    for name, c in calibration.items():
        lines.append(f"| calibration | {CALIBRATION_LABELS[name]} | {diagnostics_cells(c)} |")
    return "\n".join(lines) + "\n"
