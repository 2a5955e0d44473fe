"""Best response (worst case) of a protagonist: an adversary trained against it alone.

For one frozen protagonist (a trained run's, or a calibration protagonist), an adversary is
trained on the benchmark room against it, as the benchmark adversary is trained against the
scripted walker (:mod:`hiqarl.benchmark_adversary`: temperature 1e-3, one SAC step every 3
navigation steps), from scratch or starting from the fixed benchmark adversary (``start``). Its
reward (``objective``) is Table 5's, the paper's adversary reward; the negative of the
protagonist's Table 4 reward (zero-sum: the worst case for the protagonist's own objective); or
Table 5's with a bonus when the protagonist's episode fails by a collision (the benchmark's
failure, paid on top of the dense signal that teaches the box to block).
The protagonist acts with its mean action, as in the benchmark, and never learns. The best
responder is then played against the protagonist on the fixed benchmark episodes
(:func:`hiqarl.benchmark.evaluate_protagonist`). Its learning curve (adversary return per
training episode) is kept, so that the training length can be read off where it plateaus
(:func:`plateau_episode`).

With several moving boxes (the room of the ``benchmark-two-moving`` protocol, beyond the paper:
docs/many_obstacles.md), the best responder is one policy shared by the boxes
(:class:`agents.decimated.SharedAdversary`, as :func:`agents.navigation_agents.build_adversary`
builds it for the room), and each box's transition carries that box's own reward under the
objective: its own Table 5 reward, minus the protagonist's reward, or its own Table 5 reward
plus the bonus on the failing step (the record's ``moving_rewards``).
"""
from __future__ import annotations

import dataclasses
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any, ClassVar, Iterator, Literal

import numpy as np
import torch
from mushroom_rl.core import Agent

from agents.locomotion_policy import LocomotionPolicy
from agents.navigation_agents import build_adversary, build_protagonist, protagonist_for
from agents.sac_config import SACConfig
from environments.navigation import Go1Navigation
from environments.navigation_config import NavigationEnvConfig
from foundation.atomic_io import atomic_write_json
from foundation.checkpoint import load_saved_agent
from foundation.config import require, to_dict
from foundation.paths import repo_path, shown_path
from hiqarl.benchmark import (CALIBRATION, PROTOCOLS, BenchmarkConfig, as_played_by,
                              benchmark_settings, check_same_game, evaluate_protagonist,
                              group_game, load_adversary, success_rate)
from hiqarl.stored_runs import CALIBRATION_DIR, evaluated_with
from hiqarl.benchmark_adversary import plateau_episode, train_adversary_against, training_env
from hiqarl.two_agent_core import TwoAgentCore


@dataclasses.dataclass(frozen=True)
class BestResponseConfig:
    """How a best-response adversary is trained."""

    STORED_WITHOUT: ClassVar[dict[str, str]] = {"objective": "table5"}

    episodes: int = 150
    """Training episodes against the frozen protagonist (the benchmark adversary's length)."""
    start: Literal["scratch", "benchmark"] = "scratch"
    """``scratch``: a fresh SAC adversary; ``benchmark``: the fixed benchmark adversary, trained
    further (its critics and memory are not kept with it, so they start afresh)."""
    seed: int = 0
    """Seed of the training environment, torch and numpy."""
    episode_s: float = 12.0
    """Training episode length in seconds (no termination on collision or reach)."""
    fit_every: int = 3
    """Navigation steps between fits (one SAC gradient step per fit)."""
    sac: SACConfig = dataclasses.replace(SACConfig(), initial_replay_size=256,
                                         warmup_transitions=500)
    """The adversary's SAC (the benchmark adversary's settings)."""
    objective: Literal["table5", "zero_sum", "collision"] = "table5"
    """The adversary's reward: ``table5`` (the paper's, staying in the robot's y), ``zero_sum``
    (minus the protagonist's navigation reward, Table 4) or ``collision`` (Table 5 plus
    ``collision_bonus`` once, when the protagonist first collides before reaching the target);
    docs/evaluation.md."""
    collision_bonus: float = 10.0
    """The ``collision`` objective's bonus: ten navigation steps of Table 5's largest reward (1
    per step), so that a collision outweighs a second of blocking while the critic's targets
    stay on Table 5's scale (a whole episode's, 120, made weaker best responders;
    docs/evaluation.md)."""

    def validate(self) -> None:
        require(self.episodes >= 1, f"episodes={self.episodes} must be >= 1")
        require(self.start in ("scratch", "benchmark"),
                f"start={self.start!r} unknown; allowed: scratch, benchmark")
        require(self.seed >= 0, f"seed={self.seed} must be a non-negative integer")
        require(self.episode_s > 0, f"episode_s={self.episode_s} must be > 0")
        require(self.fit_every >= 1, f"fit_every={self.fit_every} must be >= 1")
        require(self.objective in OBJECTIVES,
                f"objective={self.objective!r} unknown; allowed: {', '.join(OBJECTIVES)}")
        require(self.collision_bonus >= 0,
                f"collision_bonus={self.collision_bonus} must be >= 0")


RESULT_FILES = {"table5": "best_response.json", "zero_sum": "best_response_zero_sum.json",
                "collision": "best_response_collision.json"}
"""Where a run folder (or a calibration protagonist's folder) keeps its best-response outcome on
the paper's benchmark, by objective."""
OBJECTIVES = tuple(RESULT_FILES)
ROOMS = ("benchmark", "benchmark-two-moving")
"""The fixed-adversary protocols (:data:`hiqarl.benchmark.PROTOCOLS`) whose room, rules and
episodes a best response is trained and played in: the paper's benchmark (the default) and its
two-moving-box room (beyond the paper, docs/many_obstacles.md)."""


def result_file(objective: str, protocol: str = "benchmark") -> str:
    """Where a run folder keeps its best response of ``objective`` in ``protocol``'s room: the
    benchmark's :data:`RESULT_FILES`, and for another room the same name followed by what that
    protocol's own file adds to ``benchmark`` (``benchmark_two_moving.json``:
    ``best_response_two_moving.json``, ``best_response_zero_sum_two_moving.json``...)."""
    require(protocol in ROOMS,
            f"protocol {protocol!r} has no best response; allowed: {', '.join(ROOMS)}")
    require(objective in OBJECTIVES,
            f"objective={objective!r} unknown; allowed: {', '.join(OBJECTIVES)}")
    suffix = PROTOCOLS[protocol].file.removeprefix("benchmark").removesuffix(".json")
    return RESULT_FILES[objective].removesuffix(".json") + suffix + ".json"


LABELS = {"table5": "best response", "zero_sum": "zero-sum best response",
          "collision": "collision best response"}
"""How tables and figures name each objective's best response."""
RESULT_FILE = RESULT_FILES["table5"]


class ZeroSumNavigation(Go1Navigation):
    """The navigation task whose adversary is rewarded with minus the protagonist's reward
    (the single-environment step, which the best responder's core uses); with several moving
    boxes, every box's transition carries it, undivided (the protagonist's reward is what each
    box's play changes; docs/deviations.md)."""

    def step(self, action):
        obs, reward, absorbing, step = super().step(action)
        return obs, reward, absorbing, dataclasses.replace(
            step, adversary_reward=np.float64(-reward),
            moving_rewards=np.full(self.n_moving, -reward, dtype=np.float64))


class CollisionNavigation(Go1Navigation):
    """The navigation task whose adversary earns Table 5's reward plus a bonus on the control
    step at which the protagonist's episode fails by a collision (its first contact with a box
    or a wall before it has reached the target; the single-environment step). With several
    moving boxes, each box earns its own Table 5 reward plus the bonus on that step, whichever
    box, static box or wall was hit: the failure is the protagonist's, as with one box, where a
    static box or a wall pays it too (docs/deviations.md)."""

    def __init__(self, cfg: NavigationEnvConfig, bonus: float, n_envs: int = 1,
                 seed: int = 0):
        super().__init__(cfg, n_envs=n_envs, seed=seed)
        self.bonus = float(bonus)

    def step(self, action):
        decided = bool(self.collided_ever[0] | self.reached_ever[0])  # before this step
        obs, reward, absorbing, step = super().step(action)
        failed = not decided and bool(step.hit_obstacle | step.hit_wall)
        return obs, reward, absorbing, dataclasses.replace(
            step, adversary_reward=np.float64(step.adversary_reward + self.bonus * failed),
            moving_rewards=step.moving_rewards + self.bonus * failed)


def _task(cfg: BestResponseConfig, env_cfg: NavigationEnvConfig) -> Go1Navigation:
    """The training task of ``cfg.objective``."""
    if cfg.objective == "collision":
        return CollisionNavigation(env_cfg, n_envs=1, seed=cfg.seed, bonus=cfg.collision_bonus)
    task = ZeroSumNavigation if cfg.objective == "zero_sum" else Go1Navigation
    return task(env_cfg, n_envs=1, seed=cfg.seed)


def train_best_response(protagonist: Agent, cfg: BestResponseConfig,
                        benchmark: BenchmarkConfig = BenchmarkConfig(),
                        adversary_path=None, quiet: bool = True
                        ) -> tuple[Agent, list[dict[str, Any]]]:
    """The adversary trained against the frozen ``protagonist`` and its log (one row per
    training episode). ``adversary_path``: the benchmark adversary to start from. The room's
    moving boxes (``benchmark.env.n_moving``) are the best responder's: with several, one
    policy shared by them, each box storing its own transitions (module docstring)."""
    cfg.validate()
    torch.set_num_threads(1)
    torch.manual_seed(cfg.seed)
    np.random.seed(cfg.seed)
    env = _task(cfg, training_env(cfg.episode_s, benchmark.env))
    if cfg.start == "benchmark":
        check_same_game(adversary_path, benchmark.env, "the best response")
        adversary = _with_learner(load_adversary(adversary_path), env, cfg.sac)
    else:
        adversary = build_adversary(env, "temperature_sac", cfg.sac)
    protagonist = protagonist_for(protagonist, env)  # its temperature slot, in this room
    protagonist.deterministic = benchmark.deterministic
    core = TwoAgentCore(protagonist, adversary, env)
    core.temperature = benchmark.temperature
    rows = train_adversary_against(core, cfg.episodes, cfg.fit_every, "best response", quiet)
    return adversary, rows


def _with_learner(saved: Agent, env: Go1Navigation, sac: SACConfig) -> Agent:
    """A learning adversary whose policy starts as ``saved``'s (fresh critics and memory); with
    several moving boxes, shared by them (a single-box ``saved`` policy moves each box)."""
    adversary = build_adversary(env, "temperature_sac", sac)
    if type(saved.inner) is not type(adversary.inner):
        raise ValueError(f"cannot continue a {type(saved.inner).__name__} adversary with the "
                         f"{type(adversary.inner).__name__} learner")
    weights, size = saved.inner.policy.get_weights(), adversary.inner.policy.get_weights().size
    if weights.size != size:
        raise ValueError(f"the saved adversary's policy has {weights.size} parameters, the "
                         f"learner of sac.hidden={sac.hidden} {size}: give the saved "
                         "adversary's network sizes")
    adversary.inner.policy.set_weights(weights)
    return adversary


def best_response_outcome(protagonist: Agent, cfg: BestResponseConfig,
                          benchmark: BenchmarkConfig = BenchmarkConfig(),
                          adversary_path=None) -> dict[str, Any]:
    """Train the best response, then play it against the protagonist on the fixed benchmark
    episodes: the success rate, each episode and the best responder's learning curve."""
    adversary, curve = train_best_response(protagonist, cfg, benchmark, adversary_path)
    episodes = evaluate_protagonist(protagonist, adversary, benchmark)
    return {"success_rate": success_rate(episodes), "episodes": episodes,
            "learning_curve": curve, "plateau_episode": plateau_episode(
                [r["adversary_return"] for r in curve])}


def _best_response_task(folder: Path, protagonist_source: str, cfg: BestResponseConfig,
                        benchmark: BenchmarkConfig, adversary_path: Path,
                        settings: dict[str, Any], file: str) -> str:
    """Train and play one protagonist's best response; write it to ``folder / file``."""
    if protagonist_source.startswith(CALIBRATION_DIR + "-"):
        env = Go1Navigation(benchmark.env, n_envs=1, seed=benchmark.seed)
        name = protagonist_source.split("-", 1)[1]
        locomotion = LocomotionPolicy.load(repo_path(settings["locomotion_policy"]))
        protagonist = build_protagonist(env, locomotion, CALIBRATION[name])
    else:  # trained and played in the room as the run's protagonist observes it
        protagonist = load_saved_agent(folder, "protagonist")
        benchmark = dataclasses.replace(benchmark, env=as_played_by(benchmark.env, folder))
    out = best_response_outcome(protagonist, cfg, benchmark, adversary_path)
    atomic_write_json(folder / file,
                      {"settings": settings, "protagonist": protagonist_source, **out})
    return (f"{folder}: success rate {out['success_rate']:.3f} against its best response over "
            f"{len(out['episodes'])} episodes (plateau at episode {out['plateau_episode']})")


NESTED_SETTINGS = {"best_response": BestResponseConfig}
"""The config of the stored settings' ``best_response`` part (see
:func:`hiqarl.stored_runs.comparable_settings`)."""


def evaluate_best_responses(group: Path, methods: list[str], cfg: BestResponseConfig,
                            benchmark: BenchmarkConfig, adversary_path: Path,
                            locomotion_path: Path, calibration: bool = True,
                            force: bool = False, jobs: int = 1,
                            protocol: str = "benchmark") -> Iterator[str]:
    """The best response of every finished run of ``group/<method>/seed-*`` (and of the
    calibration protagonists), ``jobs`` at a time in separate processes; outcomes already
    stored with these settings are kept. ``benchmark`` is ``protocol``'s room, rules and
    episodes (one of :data:`ROOMS`), which names the outcomes' file (:func:`result_file`).
    Yields one line per protagonist."""
    file = result_file(cfg.objective, protocol)
    game = group_game(group, methods)
    if game is not None:  # the calibration walkers meet the box at the runs' speed
        benchmark = dataclasses.replace(benchmark, env=dataclasses.replace(benchmark.env, **game))
    if cfg.start == "benchmark":  # refused before any training
        check_same_game(adversary_path, benchmark.env, str(group))
    settings = {"best_response": to_dict(cfg), **benchmark_settings(benchmark, adversary_path),
                "locomotion_policy": shown_path(locomotion_path)}
    todo = []
    folders = [(run, method) for method in methods
               for run in sorted((group / method).glob("seed-*"))]
    if calibration:
        folders += [(group / CALIBRATION_DIR / name, f"{CALIBRATION_DIR}-{name}")
                    for name in CALIBRATION]
    for folder, source in folders:
        stored = folder / file
        if not source.startswith(CALIBRATION_DIR) and not (folder / "done.json").exists():
            yield f"{folder}: not finished, skipped"
        elif not force and evaluated_with(folder, file, settings, BenchmarkConfig,
                                          NESTED_SETTINGS):
            yield f"{folder}: best response already evaluated"
        else:
            folder.mkdir(parents=True, exist_ok=True)
            todo.append((folder, source))
    if not todo:
        return
    args = [(folder, source, cfg, benchmark, adversary_path, settings, file)
            for folder, source in todo]
    if jobs > 1 and len(todo) > 1:
        with ProcessPoolExecutor(max_workers=jobs,
                                 mp_context=multiprocessing.get_context("spawn")) as pool:
            for future in [pool.submit(_best_response_task, *a) for a in args]:
                yield future.result()
    else:
        for a in args:
            yield _best_response_task(*a)
