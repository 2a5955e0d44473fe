"""The paper's claims about training (section 5, Figs. 2-4) as numbers over seeds, from the
stored training logs only.

The paper says of its training curves: "Hi-QARL can clearly be seen to outperform RARL during
training" (Fig. 2, online success against each method's own adversary); "the gradual decrease
in Hi-QARL [of the adversary's entropy] clearly indicates the controlled increase in
rationality", RARL's adversary updating its temperature by SAC's rule (Fig. 3); and "the
curriculum progresses subject to the performance of the protagonist" (Fig. 4, the mean
temperature). The figures show means; here each claim is a per-run number, the seed the unit
of every interval and test (:mod:`hiqarl.success_statistics`):

- online success: each run's mean online success rate over :data:`WINDOWS` of iterations and
  over all of them, per method the mean with its 95 % t-interval, and Hi-QARL against RARL
  (Welch's t test, the exact permutation test over seeds);
- adversary entropy: each run's mean over the same windows, and the iteration at which it has
  fallen half of the way from its start to its end (:func:`halfway_iteration`): a gradual
  decrease reaches it late, a fast one early;
- curriculum (Hi-QARL): per run, the iteration of its first step, the online success before it,
  the updates held because the protagonist's return was below xi, the steps whose size the
  performance constraint (rather than the trust region) bound, and the iteration at which the
  temperature distribution came within :data:`TARGET_KL` of the target (eq. 2).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from foundation.errors import StoredRunsError
from hiqarl.stored_runs import LABELS, read_log, run_folders, seed_of
from hiqarl.success_statistics import permutation_test, t_interval, welch_test

WINDOWS = ((1, 50), (51, 100), (101, 150), (151, 200))
"""Iteration windows (first and last, inclusive) of the online success and entropy means: the
quarters of the `paper` preset's 200 iterations."""
ENDS = 5
"""Iterations averaged for an entropy curve's start (its first ones) and end (its last ones),
and the trailing window that :func:`halfway_iteration` smooths the curve with."""
TARGET_KL = 1.0
"""KL divergence (nats) from the target Gamma below which the curriculum counts as at its
target: the package's choice, the paper gives no such point."""
HELD = "below threshold: no update"
"""The curriculum's status where the protagonist's return was below xi (hiqarl/spdl.py)."""
CURRICULUM_COLUMNS = {"spdl_mean", "spdl_status", "spdl_kl_to_target", "spdl_performance_active",
                      "spdl_trust_active", "temperature_mean", "success_rate"}
"""The log columns :func:`curriculum` reads."""
LEARNING = ("rarl", "hiqarl")
"""The methods whose adversary learns: the only ones with online success against an adversary
and an adversary's entropy (the paper's Figs. 2 and 3 compare these two)."""


def window_means(log: list[dict[str, float]], key: str) -> list[float | None]:
    """The mean of ``key`` over each of :data:`WINDOWS` (None where the log holds none of it)."""
    out = []
    for first, last in WINDOWS:
        values = [r.get(key, math.nan) for r in log if first <= r["iteration"] <= last]
        values = [v for v in values if math.isfinite(v)]
        out.append(float(np.mean(values)) if values else None)
    return out


def halfway_iteration(log: list[dict[str, float]], key: str = "adversary_entropy") -> int | None:
    """The first iteration at which ``key``'s trailing :data:`ENDS`-iteration mean has fallen
    half of the way from the mean of its first :data:`ENDS` iterations to that of its last ones;
    None where it ends no lower than it starts."""
    values = np.array([r.get(key, math.nan) for r in log], dtype=float)
    if values.size < 2 * ENDS or not np.all(np.isfinite(values)):
        return None
    start, end = values[:ENDS].mean(), values[-ENDS:].mean()
    if end >= start:
        return None
    trailing = np.convolve(values, np.ones(ENDS) / ENDS, mode="valid")  # ends at index ENDS-1..
    below = np.flatnonzero(trailing <= start - (start - end) / 2)
    return int(log[int(below[0]) + ENDS - 1]["iteration"])


def curriculum(log: list[dict[str, float | str]]) -> dict[str, Any] | None:
    """One Hi-QARL run's curriculum milestones (the module docstring's list); None for a log
    without the curriculum's columns (runs of earlier code)."""
    if not log or not CURRICULUM_COLUMNS <= set(log[0]):
        return None
    updates = [r for r in log if r.get("spdl_status")]
    initial = log[0]["spdl_mean"]
    moved = [r for r in log if r["spdl_mean"] != initial]
    first = int(moved[0]["iteration"]) if moved else None
    before = [r["success_rate"] for r in log if first is None or r["iteration"] < first]
    steps = [r for r in updates if r["spdl_status"] != HELD]
    reached = [r for r in log if r["spdl_kl_to_target"] <= TARGET_KL]
    return {"first_step": first,
            "success_before_first_step": float(np.mean(before[-10:])) if before else None,
            "updates": len(updates), "held_below_xi": sum(r["spdl_status"] == HELD for r in updates),
            "steps_bound_by_performance": sum(r["spdl_performance_active"] == 1 for r in steps),
            "steps_bound_by_trust_region": sum(r["spdl_trust_active"] == 1 for r in steps),
            "at_target": int(reached[0]["iteration"]) if reached else None,
            "final_mean_temperature": float(log[-1]["temperature_mean"])}


def spread(values: list[float]) -> dict[str, Any]:
    """Mean and 95 % t-interval over seeds."""
    return {"mean": float(np.mean(values)), "t_ci95": t_interval(values) if values else None}


def comparison(a: list[float], b: list[float]) -> dict[str, Any] | None:
    """``a`` against ``b`` over seeds: the difference of means, Welch's test, the permutation p;
    None with fewer than two seeds on a side."""
    if min(len(a), len(b)) < 2:
        return None
    return {"difference": float(np.mean(a) - np.mean(b)), "welch": welch_test(a, b),
            "permutation_p": permutation_test(a, b)}


def per_method(runs: list[Path], key: str) -> dict[str, Any]:
    """Per window and over all iterations: each seed's mean of ``key``, their mean and interval."""
    logs = {seed_of(run): read_log(run) for run in runs}
    windows = {f"{a}-{b}": [w[i] for w in (window_means(log, key) for log in logs.values())
                            if w[i] is not None]
               for i, (a, b) in enumerate(WINDOWS)}
    windows["all"] = [float(np.mean(v)) for log in logs.values()
                      if (v := [x for r in log if math.isfinite(x := r.get(key, math.nan))])]
    return {"seeds": sorted(logs), "per_seed": windows,
            **{name: spread(v) for name, v in windows.items() if v}}


def claims(group: Path, folders: dict[str, list[Path]] | None = None) -> dict[str, Any]:
    """The three claims' numbers for experiment ``group`` (its finished runs, or ``folders``
    of them); refused in one line where it holds neither RARL nor Hi-QARL runs."""
    folders = run_folders(group) if folders is None else folders
    learning = {m: folders[m] for m in LEARNING if m in folders}
    if not learning:
        raise StoredRunsError(f"{group} holds no finished run of {list(LEARNING)}: the training "
                              "claims compare the methods whose adversary learns")
    out: dict[str, Any] = {"experiment": group.name, "windows": [list(w) for w in WINDOWS],
                           "online_success": {}, "adversary_entropy": {}, "curriculum": {}}
    for method, runs in learning.items():
        out["online_success"][method] = per_method(runs, "success_rate")
        entropy = per_method(runs, "adversary_entropy")
        halfway = {seed_of(r): halfway_iteration(read_log(r)) for r in runs}
        entropy["halfway_per_seed"] = halfway
        found = [v for v in halfway.values() if v is not None]
        entropy["halfway"] = spread(found) if found else None
        out["adversary_entropy"][method] = entropy
    if len(learning) == 2:
        out["online_success"]["hiqarl_vs_rarl"] = {
            name: comparison(out["online_success"]["hiqarl"]["per_seed"][name],
                             out["online_success"]["rarl"]["per_seed"][name])
            for name in out["online_success"]["hiqarl"]["per_seed"]}
        halves = [[v for v in out["adversary_entropy"][m]["halfway_per_seed"].values()
                   if v is not None] for m in ("hiqarl", "rarl")]
        out["adversary_entropy"]["halfway_hiqarl_vs_rarl"] = comparison(*halves)
    for run in learning.get("hiqarl", []):
        milestones = curriculum(read_log(run, text=("spdl_status",)))
        if milestones is not None:
            out["curriculum"][str(seed_of(run))] = milestones
    return out


def _ci(r: dict[str, Any] | None, fmt: str = "{:.2f}") -> str:
    if not r:
        return "-"
    ci = r["t_ci95"]
    return fmt.format(r["mean"]) + (f" [{fmt.format(ci[0])}, {fmt.format(ci[1])}]" if ci else "")


def _vs(c: dict[str, Any] | None) -> str:
    return "-" if not c else (f"{c['difference']:+.2f} (Welch p {c['welch']['p']:.2f}, "
                              f"permutation p {c['permutation_p']:.2f})")


def markdown(c: dict[str, Any]) -> str:
    names = [f"{a}-{b}" for a, b in c["windows"]] + ["all"]
    success, entropy = c["online_success"], c["adversary_entropy"]
    methods = [m for m in LEARNING if m in success]
    lines = [f"Training claims of `{c['experiment']}` (paper section 5, Figs. 2-4), from the "
             "stored logs; mean over seeds [95 % t-interval], the seed the unit.", "",
             "Online success rate (Fig. 2: \"Hi-QARL can clearly be seen to outperform RARL "
             "during training\"), per window of iterations:", "",
             "| method | seeds | " + " | ".join(names) + " |", "|---" * (len(names) + 2) + "|"]
    for m in methods:
        lines.append(f"| {LABELS[m]} | {len(success[m]['seeds'])} | "
                     + " | ".join(_ci(success[m].get(n)) for n in names) + " |")
    if "hiqarl_vs_rarl" in success:
        lines.append("| Hi-QARL - RARL | | "
                     + " | ".join(_vs(success["hiqarl_vs_rarl"].get(n)) for n in names) + " |")
    lines += ["", "Adversary entropy (Fig. 3: \"the gradual decrease in Hi-QARL clearly "
              "indicates the controlled increase in rationality\"), per window, and the "
              f"iteration at which it had fallen half way from its first {ENDS} iterations' "
              f"mean to its last {ENDS}' (a trailing {ENDS}-iteration mean):", "",
              "| method | " + " | ".join(names) + " | half way (iteration) | per seed |",
              "|---" * (len(names) + 3) + "|"]
    for m in methods:
        per_seed = ", ".join(f"{s}: {'-' if v is None else v}"
                             for s, v in entropy[m]["halfway_per_seed"].items())
        lines.append(f"| {LABELS[m]} | " + " | ".join(_ci(entropy[m].get(n)) for n in names)
                     + f" | {_ci(entropy[m]['halfway'], '{:.0f}')} | {per_seed} |")
    if entropy.get("halfway_hiqarl_vs_rarl"):
        h = entropy["halfway_hiqarl_vs_rarl"]
        lines += ["", f"Half-way iteration, Hi-QARL - RARL: {h['difference']:+.1f} iterations "
                  f"(Welch p {h['welch']['p']:.3f}, permutation p {h['permutation_p']:.3f})."]
    if c["curriculum"]:
        lines += ["", "Hi-QARL's curriculum (Fig. 4: \"the curriculum progresses subject to "
                  "the performance of the protagonist\"): its first step, the online success of "
                  "the 10 iterations before it, its updates (held: the return below xi; the "
                  "steps bound by the performance constraint or the trust region), the first "
                  f"iteration within {TARGET_KL:g} nat of the target Gamma, and the last "
                  "iteration's mean temperature:", "",
                  "| seed | first step | success before it | updates | held below xi | "
                  "bound by performance | bound by trust region | at target | final mean "
                  "temperature |", "|---" * 9 + "|"]
        for seed, r in c["curriculum"].items():
            before = r["success_before_first_step"]
            lines.append(f"| {seed} | {r['first_step'] or '-'} | "
                         f"{'-' if before is None else f'{before:.2f}'} | {r['updates']} | "
                         f"{r['held_below_xi']} | {r['steps_bound_by_performance']} | "
                         f"{r['steps_bound_by_trust_region']} | {r['at_target'] or 'not reached'}"
                         f" | {r['final_mean_temperature']:.4f} |")
        reached = [r["at_target"] for r in c["curriculum"].values() if r["at_target"]]
        firsts = [r["first_step"] for r in c["curriculum"].values() if r["first_step"]]
        lines += ["", f"At target in {len(reached)} of {len(c['curriculum'])} runs"
                  + (f", at iteration {_ci(spread(reached), '{:.0f}')}" if reached else "")
                  + (f"; first step at iteration {_ci(spread(firsts), '{:.0f}')}."
                     if firsts else ".")]
    return "\n".join(lines) + "\n"
