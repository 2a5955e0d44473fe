"""Cross-play: each method's protagonists against the final training adversaries of the others.

For every protagonist method P and every method A whose adversary learns (RARL, Hi-QARL), each
finished run of P (seed i) plays ``episodes`` episodes against the kept adversary of A's run of
another seed (the next seed of A's finished runs after i, cyclically; never the protagonist's
own training partner), in the training room with strict success (a collision or reaching the
target ends the episode), every pair on the same episodes (one evaluation seed). Adversaries act
with their mean action; an adversary or protagonist that reads the adversary's temperature sees
``temperature`` (1e-3, nearly rational). A cell of the method x method table is the mean over
P's seeds of their success rates.
"""
from __future__ import annotations

import dataclasses
import json
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any, Iterator

import numpy as np
import torch

from environments.navigation import Go1Navigation
from environments.navigation_config import NavigationEnvConfig
from foundation.atomic_io import atomic_write_json
from foundation.checkpoint import load_saved_agent
from foundation.config import require, to_dict
from foundation.errors import StoredRunsError
from hiqarl.benchmark import as_played_by, check_same_game, success_rate
from hiqarl.methods import METHODS
from hiqarl.stored_runs import comparable_settings
from hiqarl.two_agent_core import TwoAgentCore

RESULT_FILE = "cross_play.json"
"""Where an experiment keeps its cross-play outcomes: ``<experiment>/cross_play.json``."""


@dataclasses.dataclass(frozen=True)
class CrossPlayConfig:
    """How the cross-play pairs are played."""

    episodes: int = 50
    """Episodes per (protagonist, adversary) pair."""
    seed: int = 20261
    """Evaluation seed: the same episodes for every pair."""
    temperature: float = 1e-3
    """What temperature readers see (the adversaries act with their mean action)."""
    env: NavigationEnvConfig = NavigationEnvConfig(terminate_on_collision=True,
                                                   terminate_on_reach=True)
    """The training room, strict success."""

    def validate(self) -> None:
        require(self.episodes >= 1, f"episodes={self.episodes} must be >= 1")
        require(self.seed >= 0, f"seed={self.seed} must be a non-negative integer")
        require(self.temperature > 0, f"temperature={self.temperature} must be > 0")


def pairs(runs: dict[str, list[Path]]) -> list[tuple[str, Path, str, Path]]:
    """(protagonist method, its run, adversary method, the adversary's run) of every pair: each
    protagonist run of seed i meets, of each learning-adversary method, the run of the next
    seed after i among that method's runs (cyclically), never one of seed i."""
    out = []
    seed = lambda run: int(run.name.split("-")[1])  # noqa: E731
    for p_method, p_runs in runs.items():
        for a_method, a_runs in runs.items():
            if not METHODS[a_method].adversary_learns:
                continue
            a_seeds = sorted(seed(r) for r in a_runs)
            by_seed = {seed(r): r for r in a_runs}
            for p_run in p_runs:
                others = [s for s in a_seeds if s != seed(p_run)]
                if not others:
                    continue
                later = [s for s in others if s > seed(p_run)]
                out.append((p_method, p_run, a_method, by_seed[(later or others)[0]]))
    return out


def play_pair(protagonist_run: Path, adversary_run: Path, cfg: CrossPlayConfig) -> float:
    """The success rate of one run's protagonist against another run's kept adversary, in
    the training room as the protagonist's run observes and plays it (its observation and
    game settings: :func:`hiqarl.benchmark.as_played_by`)."""
    torch.set_num_threads(1)
    env_cfg = as_played_by(cfg.env, protagonist_run)
    protagonist = load_saved_agent(protagonist_run, "protagonist")
    adversary = load_saved_agent(adversary_run, "adversary")
    protagonist.deterministic = adversary.deterministic = True
    env = Go1Navigation(env_cfg, n_envs=1, seed=cfg.seed)
    torch.manual_seed(cfg.seed)
    np.random.seed(cfg.seed)
    core = TwoAgentCore(protagonist, adversary, env)
    core.temperature = cfg.temperature
    records = core.run(n_episodes=cfg.episodes)
    return success_rate([{"success": r.success, "collided": r.collided, "fell": r.fell}
                         for r in records])


def cross_play(group: Path, runs: dict[str, list[Path]], cfg: CrossPlayConfig,
               force: bool = False, jobs: int = 1) -> Iterator[str]:
    """Play every pair (:func:`pairs`) of the experiment's finished runs, ``jobs`` at a time in
    separate processes, and write ``group/cross_play.json``: each pair's success rate and each
    cell's mean over protagonist seeds. Stored outcomes with these settings and runs are kept
    unless ``force``. Yields one line per pair."""
    cfg.validate()
    todo = pairs(runs)
    if not todo:
        raise StoredRunsError(f"{group}: cross-play needs finished runs of a method whose "
                              "adversary learns (rarl, hiqarl), two seeds or more")
    for _, p_run, _, a_run in todo:  # every pair checked before any is played
        check_same_game(a_run, as_played_by(cfg.env, p_run), str(p_run))
    settings = to_dict(cfg)
    key = [[str(p.relative_to(group)), str(a.relative_to(group))] for _, p, _, a in todo]
    stored = group / RESULT_FILE
    if stored.exists() and not force:
        old = json.loads(stored.read_text())
        if (comparable_settings(old.get("settings"), CrossPlayConfig) == settings
                and [r["pair"] for r in old["pairs"]] == key):
            yield f"{stored}: already played"
            return
    if jobs > 1 and len(todo) > 1:
        with ProcessPoolExecutor(max_workers=jobs,
                                 mp_context=multiprocessing.get_context("spawn")) as pool:
            rates = list(pool.map(play_pair, [p for _, p, _, _ in todo],
                                  [a for _, _, _, a in todo], [cfg] * len(todo)))
    else:
        rates = [play_pair(p, a, cfg) for _, p, _, a in todo]
    rows = [{"protagonist": pm, "adversary": am, "pair": pair, "success_rate": rate}
            for (pm, _, am, _), pair, rate in zip(todo, key, rates)]
    cells: dict[str, dict[str, Any]] = {}
    for row in rows:
        cell = cells.setdefault(row["protagonist"], {}).setdefault(row["adversary"], [])
        cell.append(row["success_rate"])
    table = {pm: {am: {"mean": float(np.mean(v)), "seeds": len(v)} for am, v in by_a.items()}
             for pm, by_a in cells.items()}
    atomic_write_json(stored, {"settings": settings, "pairs": rows, "table": table})
    for row in rows:
        yield f"{row['pair'][0]} vs {row['pair'][1]}: success rate {row['success_rate']:.3f}"
