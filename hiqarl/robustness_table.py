"""The paper's robustness table (Table in section 5) and every other protocol's, from stored
results (``hiqarl table``, :mod:`launchers.make_table`).

Reads each run's ``benchmark.json`` (written by launchers/evaluate.py) and writes ``table.md``,
``table.tex`` and ``table.json`` into the experiment's folder; each other protocol with stored
outcomes (:func:`protocol_files`: the pool adversary's benchmark, the best response, the
validations) gets the same three files as ``table-<protocol>.*``. Each: the success rate per method
as mean +- std over seeds (sample std) with a 95 % percentile bootstrap confidence interval of the
mean (``scipy.stats.bootstrap``, 10,000 resamples of the seeds; percentile rather than BCa, whose
jackknife acceleration is unreliable with a handful of seeds; no interval for a single seed), the
paper's numbers beside ours on the benchmark protocols; a second table of statistics over seeds (the
95 % t-interval, rliable's interquartile mean, and Hi-QARL against each method: Welch's t test, the
exact permutation test over seeds, the probability of improvement;
:mod:`hiqarl.success_statistics`), and each seed's Wilson interval in ``table.json``. Reads stored
results only.
"""
from __future__ import annotations

import sys
from pathlib import Path

from foundation.atomic_io import atomic_write_json, atomic_write_text
from foundation.errors import StoredRunsError
from hiqarl.benchmark import PROTOCOLS
from hiqarl.best_response import NESTED_SETTINGS, OBJECTIVES, result_file
from hiqarl.best_response import ROOMS as BEST_RESPONSE_ROOMS
from hiqarl.benchmark_summary import CI_NAME, COLLISIONS, OUTCOMES, ci_text, summarise
from hiqarl.stored_runs import (
    CALIBRATION_LABELS,
    LABELS,
    METHOD_ORDER,
    finished_runs,
)


def cross_episodes(cross: dict[str, dict]) -> str:
    """The episodes per pair of a cross-play table, as its heading says it."""
    counts = {c["episodes"] for by_a in cross.values() for c in by_a.values()}
    return f"{'/'.join(map(str, sorted(counts)))} episodes per pair, mean over seeds"


PAPER_PROTOCOLS = ("benchmark", "benchmark-pool")
"""The protocols that play the paper's benchmark (section 5): their tables show its numbers."""


def protocol_files() -> dict[str, str]:
    """Every protocol whose outcomes a run folder can keep, by name: its file."""
    return {**{name: p.file for name, p in PROTOCOLS.items()},
            **{best_response_protocol(o, room): result_file(o, room)
               for room in BEST_RESPONSE_ROOMS for o in OBJECTIVES}}


BEST_RESPONSE_PROTOCOLS = {"table5": "best-response", "zero_sum": "best-response-zero-sum",
                           "collision": "best-response-collision"}
"""The best-response protocols' names on the paper's benchmark, by the best responder's
objective."""


def best_response_protocol(objective: str, room: str = "benchmark") -> str:
    """The name of the best-response protocol of ``objective`` in ``room``
    (:data:`hiqarl.best_response.ROOMS`): ``best-response-zero-sum`` on the benchmark,
    ``best-response-zero-sum-two-moving`` in the two-moving-box room."""
    name = BEST_RESPONSE_PROTOCOLS[objective]
    return name if room == "benchmark" else f"{name}-{room.removeprefix('benchmark-')}"


def evaluated(folders: dict[str, list[Path]], file: str) -> bool:
    """Whether any of the finished runs ``folders`` (:func:`run_folders`) keeps outcomes in
    ``file``."""
    return any((run / file).exists() for runs in folders.values() for run in runs)


def table_stem(protocol: str) -> str:
    """The table files' name without suffix: ``table`` for the paper's protocol."""
    return "table" if protocol == "benchmark" else f"table-{protocol}"


TEX_MEAN_STD = r"${:.2f}\pm{:.2f}$"


def paper_text(r: dict, protocol: str, fmt: str = "{:.2f} +- {:.2f}") -> str:
    return fmt.format(*r["paper"]) if protocol in PAPER_PROTOCOLS else "-"


def markdown(rows: dict[str, dict], experiment: str, protocol: str = "benchmark") -> str:
    room = ("the validation episodes" if protocol.startswith("validation")
            else "the benchmark maze")
    lines = [f"Robustness on {room} (success rate), protocol `{protocol}` "
             f"(`{protocol_files()[protocol]}`), experiment `{experiment}`",
             "", f"| Algorithm | seeds | ours: mean +- std | ours: {CI_NAME} | paper (10 seeds) |",
             "|---|---|---|---|---|"]
    for m in METHOD_ORDER:
        if m in rows:
            r = rows[m]
            lines.append(f"| {LABELS[m]} | {r['seeds']} | {r['mean']:.2f} +- {r['std']:.2f} | "
                         f"{ci_text(r['ci95'])} | "
                         f"{paper_text(r, protocol)} |")
    for name, c in rows.get("calibration", {}).items():
        lines.append(f"| {CALIBRATION_LABELS[name]} | - | {c['success_rate']:.2f} "
                     f"({c['episodes']} episodes) | {ci_text(c['wilson_ci95'])} (Wilson) | - |")
    lines += ["", "Statistics over seeds (the seed is the unit; n = seeds, each of the episodes "
              "named): 95 % t-interval, rliable's interquartile mean, Hi-QARL against each "
              "method (Welch's t test, exact permutation test over seeds, probability of "
              "improvement)", "",
              "| Algorithm | seeds x episodes | 95 % t-interval | IQM | Welch p | permutation p | "
              "P(Hi-QARL > it) |", "|---|---|---|---|---|---|---|"]
    for m in METHOD_ORDER:
        if m in rows:
            r, vs = rows[m], rows[m].get("hiqarl_vs_this")
            episodes = sorted(set(r["episodes_per_seed"]))
            lines.append(f"| {LABELS[m]} | {r['seeds']} x {'/'.join(map(str, episodes))} | "
                         f"{ci_text(r['t_ci95'])} | {r['iqm']:.2f} | "
                         + (" | ".join([f"{vs['welch']['p']:.2f}", f"{vs['permutation_p']:.2f}",
                                        f"{vs['probability_of_improvement']:.2f}"])
                            if vs else "- | - | -") + " |")
    cross = rows.get("cross_play")
    if cross:
        adversaries = [m for m in METHOD_ORDER if any(m in by_a for by_a in cross.values())]
        lines += ["", "Cross-play: success rate of each method's protagonists (rows) against "
                  "other seeds' final training adversaries (columns), training room, "
                  f"{cross_episodes(cross)}", "",
                  "| Protagonist | " + " | ".join(LABELS[m] + " adversary" for m in adversaries)
                  + " |", "|---" * (1 + len(adversaries)) + "|"]
        for m in [m for m in METHOD_ORDER if m in cross]:
            lines.append(f"| {LABELS[m]} | " + " | ".join(
                f"{cross[m][a]['mean']:.2f} ({cross[m][a]['seeds']} "
                f"seed{'s' if cross[m][a]['seeds'] != 1 else ''})" if a in cross[m]
                else "-" for a in adversaries) + " |")
    lines += ["", "Episode outcomes, pooled over seeds (fraction of episodes)", "",
              "| Algorithm | " + " | ".join(OUTCOMES) + " |", "|---" * (1 + len(OUTCOMES)) + "|"]
    for m in METHOD_ORDER:
        if m in rows:
            lines.append(f"| {LABELS[m]} | " + " | ".join(
                f"{rows[m]['outcomes'][k]:.2f}" for k in OUTCOMES) + " |")
    hit = [m for m in METHOD_ORDER if m in rows and rows[m]["collided_with"] is not None]
    if hit:
        lines += ["", "What the collisions hit first (fraction of episodes)", "",
                  "| Algorithm | " + " | ".join(k.replace("_", " ") for k in COLLISIONS) + " |",
                  "|---" * (1 + len(COLLISIONS)) + "|"]
        lines += [f"| {LABELS[m]} | " + " | ".join(
            f"{rows[m]['collided_with'][k]:.2f}" for k in COLLISIONS) + " |" for m in hit]
    return "\n".join(lines) + "\n"


def latex(rows: dict[str, dict], protocol: str = "benchmark") -> str:
    lines = [r"\begin{tabular}{l|c|cc|c}", r"\hline",
             "Algorithm & seeds & ours & " + CI_NAME.replace(" %", r"\%") + r" & paper \\",
             r"\hline"]
    for m in METHOD_ORDER:
        if m in rows:
            r = rows[m]
            name = r"\textbf{Hi-QARL (ours)}" if m == "hiqarl" else LABELS[m]
            lines.append(f"{name} & {r['seeds']} & ${r['mean']:.2f}\\pm{r['std']:.2f}$ & "
                         f"{ci_text(r['ci95'], '$[{:.2f}, {:.2f}]$')} & "
                         + paper_text(r, protocol, TEX_MEAN_STD) + r" \\")
    for name, c in rows.get("calibration", {}).items():
        lines.append(f"{CALIBRATION_LABELS[name]} & -- & ${c['success_rate']:.2f}$ & "
                     f"{ci_text(c['wilson_ci95'], '$[{:.2f}, {:.2f}]$')} (Wilson) & -- \\\\")
    lines += [r"\hline", r"\end{tabular}"]
    return "\n".join(lines) + "\n"


def stored_tables(group: Path) -> dict[str, dict[str, dict]]:
    """Every evaluated protocol's table rows of the experiment folder ``group``, the paper's
    protocol first where it was played. Unfinished runs are left out and counted in the one
    line of the :class:`StoredRunsError` raised when no run was evaluated."""
    folders, left_out = finished_runs(group)
    tables = {protocol: summarise(group, file, NESTED_SETTINGS)
              for protocol, file in protocol_files().items() if evaluated(folders, file)}
    if not tables:
        raise StoredRunsError(f"{group} holds no evaluated runs (run hiqarl evaluate)"
                              + (f"; {left_out}" if left_out else ""))
    if left_out:
        print(left_out, file=sys.stderr)
    return tables


def write_tables(tables: dict[str, dict[str, dict]], experiment: str, out: Path) -> list[Path]:
    """Each protocol's ``table*.md``, ``.tex`` and ``.json`` in ``out``; the markdown files."""
    written = []
    for protocol, rows in tables.items():
        stem = table_stem(protocol)
        atomic_write_text(out / f"{stem}.md", markdown(rows, experiment, protocol))
        atomic_write_text(out / f"{stem}.tex", latex(rows, protocol))
        atomic_write_json(out / f"{stem}.json", rows)
        written.append(out / f"{stem}.md")
    return written
