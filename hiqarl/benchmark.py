"""The paper's benchmark (section 5): the unseen maze, two random static obstacles and a trained,
highly rational adversary; the metric is the success rate.

Every protagonist is evaluated on the same episodes: one environment seeded with the fixed
evaluation seed plays ``episodes`` episodes in turn (start, target and static obstacles come from
that seed alone). Success (strict): the target reached with no collision and no fall; a
collision ends the episode, and so does reaching the target. The benchmark adversary acts with
its mean action at the temperature it was trained with (1e-3), which is also what a Hi-QARL
protagonist reads as the adversary's temperature.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any, ClassVar, Iterator

import numpy as np
import torch
from mushroom_rl.core import Agent

from agents.locomotion_policy import LocomotionPolicy
from agents.navigation_agents import (adversary_for, build_adversary, build_protagonist,
                                      protagonist_for)
from environments.navigation import Go1Navigation
from environments.navigation_config import NavigationEnvConfig
from foundation.atomic_io import atomic_write_json
from foundation.checkpoint import load_saved_agent
from foundation.config import from_dict, require, to_dict
from foundation.errors import CheckpointError, ConfigError, StoredRunsError
from foundation.paths import (
    PRETRAINED_DIR,
    copy_source,
    repo_path,
    require_clone,
    shipped_folder,
    shown_path,
)
from hiqarl.methods import METHODS
from hiqarl.spdl import SPDLConfig
from hiqarl.stored_runs import CALIBRATION_DIR, evaluated_with
from hiqarl.two_agent_core import TwoAgentCore

BENCHMARK_ADVERSARY = repo_path(PRETRAINED_DIR / "benchmark_adversary")
"""The shipped benchmark adversary's folder; without a clone, the package's acting-only copy of
it (:func:`foundation.paths.packaged_copy`), which acts as it does and is stored in evaluation
settings under its name (:func:`benchmark_settings`)."""
BENCHMARK_ENV = NavigationEnvConfig(layout="benchmark", terminate_on_collision=True,
                                    terminate_on_reach=True)
CALIBRATION = {"straight": "scripted", "swerve": "swerve"}
"""The calibration protagonists (:data:`hiqarl.stored_runs.CALIBRATION_LABELS`), by name: the
protagonist policy of :func:`agents.navigation_agents.build_protagonist` each one is."""


@dataclasses.dataclass(frozen=True)
class BenchmarkConfig:
    """How protagonists are evaluated."""

    episodes: int = 100
    """Episodes per trained protagonist (100: a seed's Wilson interval about +-0.1 wide at
    the success rates seen)."""
    seed: int = 20260
    """Fixed evaluation seed: the same layouts, starts and targets for every run."""
    temperature: float = 1e-3
    """The benchmark adversary's temperature (the curriculum's target mean)."""
    deterministic: bool = True
    """Protagonists act with their SAC mean action."""
    env: NavigationEnvConfig = BENCHMARK_ENV
    """The benchmark maze, strict success."""
    STORED_WITHOUT: ClassVar[dict[str, Any]] = {"still_obstacle": False,
                                                "greedy_blocker": False,
                                                "protagonist_temperature": None}
    """Evaluations stored before the fields existed played against a trained adversary, the
    protagonist reading the adversary's temperature."""

    still_obstacle: bool = False
    """No adversary: the moving box stays where each episode places it (at random in its
    lane), as Static trains. What the navigation alone carries over to the room."""
    greedy_blocker: bool = False
    """No trained adversary: the box is the greedy blocker (:mod:`agents.greedy_blocker`),
    each decision the exact maximiser of Table 5's next reward. Deterministic, needs no
    training, and plays at any obstacle speed."""
    protagonist_temperature: float | None = None
    """What a Hi-QARL protagonist reads as the adversary's temperature; None: the adversary's
    own, :attr:`temperature` (the package's choice: the paper is silent). Set, an ablation of
    that choice; protagonists that read no temperature are unaffected."""

    def validate(self) -> None:
        require(self.episodes >= 1, f"episodes={self.episodes} must be >= 1")
        require(self.seed >= 0, f"seed={self.seed} must be a non-negative integer")
        require(not (self.still_obstacle and self.greedy_blocker),
                "still_obstacle and greedy_blocker exclude each other: one box, one policy")

    @property
    def trained_adversary(self) -> bool:
        """Whether the box is a trained adversary loaded from a folder (else a scripted one)."""
        return not (self.still_obstacle or self.greedy_blocker)


VALIDATION_SEED = 10007
"""The validation protocol's episode seed: benchmark rooms, static boxes, starts and targets
that the benchmark's seed never draws. Settings are chosen on these, never on the benchmark."""
POOL_ADVERSARY = repo_path(PRETRAINED_DIR / "benchmark_adversary_pool")
"""The second benchmark adversary: trained against a pool of protagonists that belong to no
reported run (launchers/train_benchmark_adversary.py, its ``COMMAND``). No copy of it ships
with the package: the pool protocols need a clone."""


@dataclasses.dataclass(frozen=True)
class Protocol:
    """One fixed-adversary evaluation protocol: its episodes and rules, its adversary, and the
    file a run folder keeps its outcomes in."""

    file: str
    """The outcomes' file in each run folder (and in each calibration folder)."""
    cfg: BenchmarkConfig
    """The episodes, the room and the rules."""
    adversary: Path = BENCHMARK_ADVERSARY
    """The folder of the adversary's ``agent.msh`` (unused where the box is scripted:
    ``cfg.still_obstacle`` or ``cfg.greedy_blocker``)."""


_VALIDATION = dataclasses.replace(BenchmarkConfig(), episodes=50, seed=VALIDATION_SEED)
TWO_MOVING_ENV = dataclasses.replace(BENCHMARK_ENV, layout="benchmark_lanes", n_moving=2)
"""Beyond the paper (section 6's future work, docs/many_obstacles.md): the benchmark room and
rules with two moving boxes, each in a lane drawn per episode, under one shared adversary, and
the benchmark's two static boxes."""
TWO_MOVING_SEED = 30011
"""The two-moving-box benchmark's episode seed (its own episodes)."""
TWO_MOVING_VALIDATION_SEED = 40009
"""The two-moving-box validation's episode seed: settings are chosen on these."""
PROTOCOLS: dict[str, Protocol] = {
    "benchmark": Protocol("benchmark.json", BenchmarkConfig()),
    "benchmark-pool": Protocol("benchmark_pool.json", BenchmarkConfig(), POOL_ADVERSARY),
    "validation": Protocol("validation.json", _VALIDATION),
    "validation-pool": Protocol("validation_pool.json", _VALIDATION, POOL_ADVERSARY),
    "validation-still": Protocol("validation_still.json",
                                 dataclasses.replace(_VALIDATION, still_obstacle=True)),
    "validation-read-initial": Protocol("validation_read_initial.json", dataclasses.replace(
        _VALIDATION, protagonist_temperature=SPDLConfig().init_shape / SPDLConfig().init_rate)),
    "benchmark-greedy": Protocol("benchmark_greedy.json",
                                 dataclasses.replace(BenchmarkConfig(), greedy_blocker=True)),
    "validation-greedy": Protocol("validation_greedy.json",
                                  dataclasses.replace(_VALIDATION, greedy_blocker=True)),
    "benchmark-two-moving": Protocol("benchmark_two_moving.json", BenchmarkConfig(
        seed=TWO_MOVING_SEED, env=TWO_MOVING_ENV)),
    "validation-two-moving": Protocol("validation_two_moving.json", dataclasses.replace(
        _VALIDATION, seed=TWO_MOVING_VALIDATION_SEED, env=TWO_MOVING_ENV)),
}
"""Each fixed-adversary protocol by name. ``benchmark`` is the paper's (section 5) with the
first, shipped adversary (trained against the straight walker); ``benchmark-pool`` the same
episodes against the adversary trained against a pool of protagonists (both are reported,
docs/evaluation.md). The validation draws other episodes of the same room (settings are chosen
on it); ``validation-still`` plays them with the box never moving, and
``validation-read-initial`` with a Hi-QARL protagonist reading the curriculum's initial mean
temperature (1) where it reads the adversary's (1e-3) in every other protocol: how much that
choice, on which the paper is silent, weighs. ``benchmark-two-moving`` and
``validation-two-moving`` (beyond the paper) put two moving boxes, both moved by the first
adversary's policy, and two static boxes in the benchmark room (:data:`TWO_MOVING_ENV`)."""
OBSERVED_ENV_FIELDS = ("position_frame", "observe_walls", "history", "nav_hz",
                       "observed_obstacles", "observe_extent")
"""What a protagonist observes of its environment beyond the room: it is evaluated with its
training run's values of these."""
GAME_ENV_FIELDS = ("obstacle_speed",)
"""What changes the game the moving box plays, beyond the room and the rules: a protagonist
is evaluated at its training run's values of these, against an adversary trained at the same
(:func:`check_same_game`). The room, the static boxes, the episode length and the success rule
are the protocol's own."""


def stored_env(folder: Path) -> NavigationEnvConfig:
    """The navigation environment a run folder (or an exported adversary's folder) was trained
    in, from its ``config.json``."""
    return from_dict(NavigationEnvConfig,
                     json.loads((Path(folder) / "config.json").read_text()).get("env", {}))


def as_played_by(env: NavigationEnvConfig, run: Path) -> NavigationEnvConfig:
    """``env`` with the training run's observation settings (:data:`OBSERVED_ENV_FIELDS`), so
    that the protagonist reads the evaluation room as it read its training room, and its game
    settings (:data:`GAME_ENV_FIELDS`: the obstacle's speed), so that it meets the box it
    trained against."""
    trained = stored_env(run)
    return dataclasses.replace(env, **{k: getattr(trained, k)
                                       for k in OBSERVED_ENV_FIELDS + GAME_ENV_FIELDS})


def game_of(env: NavigationEnvConfig) -> dict[str, Any]:
    """The game settings (:data:`GAME_ENV_FIELDS`) of ``env``."""
    return {k: getattr(env, k) for k in GAME_ENV_FIELDS}


def group_game(group: Path, methods: list[str]) -> dict[str, Any] | None:
    """The game settings (:data:`GAME_ENV_FIELDS`) that the finished runs of
    ``group/<method>/seed-*`` share; None when it holds none; ConfigError when they differ
    (one experiment is one game)."""
    games = {}
    for method in methods:
        for run in sorted((Path(group) / method).glob("seed-*")):
            if (run / "done.json").exists():
                games[str(run)] = game_of(stored_env(run))
    distinct = {json.dumps(g, sort_keys=True) for g in games.values()}
    if len(distinct) > 1:
        raise ConfigError(f"{group} mixes runs of different games ({sorted(distinct)}): "
                          "evaluate one game per experiment")
    return next(iter(games.values()), None)


def adversary_game(folder: Path) -> dict[str, Any]:
    """The game settings the adversary saved in ``folder`` was trained with, from the
    ``config.json`` its training wrote; a folder without one is refused in one line."""
    if not (Path(folder) / "config.json").is_file():
        raise ConfigError(f"the adversary {shown_path(folder)} holds no config.json: "
                          "the game it was trained in (its obstacle speed) is unknown")
    return game_of(stored_env(folder))


def check_same_game(adversary_folder: Path, env: NavigationEnvConfig, who: str) -> None:
    """Refuse, in one line, to play ``who`` in ``env`` against the adversary saved in
    ``adversary_folder`` when it was trained with other game settings (another obstacle
    speed): its policy would steer a box it never learnt to move. A folder without the
    ``config.json`` its training wrote is refused too (its game is unknown)."""
    trained = adversary_game(adversary_folder)
    if trained != game_of(env):
        wanted = ", ".join(f"{k}={v}" for k, v in game_of(env).items())
        raise ConfigError(
            f"{who} plays {wanted}, but the adversary {shown_path(adversary_folder)} was trained "
            f"with {', '.join(f'{k}={v}' for k, v in trained.items())}: pass --adversary with "
            f"one trained at {wanted} (hiqarl train-benchmark-adversary "
            f"--obstacle-speed {env.obstacle_speed} --output DIR)")


def evaluate_protagonist(protagonist: Agent, adversary: Agent | None,
                         cfg: BenchmarkConfig = BenchmarkConfig()) -> list[dict[str, Any]]:
    """Each benchmark episode's outcome for one protagonist (``adversary``: None where the box
    is scripted: ``cfg.still_obstacle``, a box that never moves, or ``cfg.greedy_blocker``).
    With several moving boxes, a single-box adversary's policy moves each of them
    (:func:`agents.navigation_agents.adversary_for`)."""
    cfg.validate()
    torch.set_num_threads(1)  # one sample per call: more threads only add overhead
    env = Go1Navigation(cfg.env, n_envs=1, seed=cfg.seed)
    if cfg.still_obstacle:
        adversary = build_adversary(env, "still")
    elif cfg.greedy_blocker:
        adversary = build_adversary(env, "greedy")
    require(adversary is not None, "a protocol with a moving box needs an adversary")
    adversary = adversary_for(adversary, env)
    protagonist = protagonist_for(protagonist, env)  # its temperature slot, in this room
    torch.manual_seed(cfg.seed)
    np.random.seed(cfg.seed)
    protagonist.deterministic = cfg.deterministic
    adversary.deterministic = True
    core = TwoAgentCore(protagonist, adversary, env)
    core.temperature = cfg.temperature
    core.protagonist_temperature = cfg.protagonist_temperature
    out = []
    for i in range(cfg.episodes):  # one at a time: the same episodes as one call for all
        r = core.run(n_episodes=1, record_trajectory=True)[0]
        switches = nearest_switches(r.trajectory)
        out.append({"episode": i, "success": r.success, "reached": r.reached,
                    "collided": r.collided, "collided_with": r.collided_with, "fell": r.fell,
                    "timeout": r.timeout, "length": r.length,
                    "duration_s": round(r.length * env._dt, 4), "return": r.protagonist_return,
                    "nearest_switches": len(switches),
                    "last_switch_s": (None if not switches else
                                      round((r.length - 1 - switches[-1]) * env._dt, 4))})
    return out


def nearest_switches(trajectory: dict[str, list]) -> list[int]:
    """The control steps of a recorded episode at which the nearest obstacle box, the one the
    protagonist observes, changed (the environment's ``nearest_obstacle`` per step)."""
    nearest = np.asarray(trajectory["nearest_obstacle"])
    return (np.nonzero(nearest[1:] != nearest[:-1])[0] + 1).tolist()


def success_rate(episodes: list[dict[str, Any]]) -> float:
    """Fraction of episodes that reached the target with no collision and no fall."""
    if not episodes:
        raise ValueError("no episodes to score")
    return float(np.mean([bool(e["success"]) and not e["collided"] and not e["fell"]
                          for e in episodes]))


def load_adversary(folder: str | Path) -> Agent:
    """The benchmark adversary saved in ``folder/agent.msh`` (without a clone, a shipped one
    from the package's acting-only copy where one ships, else refused in one line)."""
    folder = shipped_folder(folder)
    if folder.parent == PRETRAINED_DIR:
        require_clone(f"the shipped adversary results/pretrained/{folder.name}")
    copy_source(folder)  # an acting-only copy whose files changed is refused
    if not (folder / "agent.msh").is_file():
        raise CheckpointError(f"benchmark adversary {folder / 'agent.msh'} does not exist: "
                              "train it with launchers/train_benchmark_adversary.py")
    return load_saved_agent(folder, "adversary")


def protocol_adversary(cfg: BenchmarkConfig, folder: str | Path) -> Agent | None:
    """The adversary ``cfg`` plays against: the one saved in ``folder``, none for a scripted
    box (built by :func:`evaluate_protagonist`)."""
    return load_adversary(folder) if cfg.trained_adversary else None


def benchmark_settings(cfg: BenchmarkConfig, adversary_path: str | Path) -> dict[str, Any]:
    """What an evaluation depends on, stored with its outcomes: a stored ``benchmark.json``
    with other settings (another episode count, a retrained adversary) is evaluated again."""
    if not cfg.trained_adversary:
        return {**to_dict(cfg), "adversary": None, "adversary_sha256": None}
    source = copy_source(adversary_path)
    if source is not None:  # an acting-only copy plays as the folder it was made from
        return {**to_dict(cfg), "adversary": source["made_from"],
                "adversary_sha256": source["sha256"]}
    blob = (Path(adversary_path) / "agent.msh").read_bytes()
    return {**to_dict(cfg), "adversary": shown_path(adversary_path),
            "adversary_sha256": hashlib.sha256(blob).hexdigest()}


def evaluate_run(run: Path, method: str, cfg: BenchmarkConfig, adversary_path: Path,
                 settings: dict[str, Any], file: str = "benchmark.json",
                 out_dir: Path | None = None) -> str:
    """Play the protocol's episodes with the run's protagonist, in the run's observation
    settings; write them to ``file`` in the run folder (or ``out_dir``) atomically."""
    protagonist = load_saved_agent(run, "protagonist")
    observed = as_played_by(cfg.env, run)
    if cfg.trained_adversary:
        check_same_game(adversary_path, observed, str(run))
    episodes = evaluate_protagonist(protagonist, protocol_adversary(cfg, adversary_path),
                                    dataclasses.replace(cfg, env=observed))
    rate = success_rate(episodes)
    atomic_write_json(Path(out_dir or run) / file, {
        "settings": settings, "method": method, "run": run.name, "success_rate": rate,
        "observation": {k: getattr(observed, k) for k in OBSERVED_ENV_FIELDS},
        "game": game_of(observed), "episodes": episodes})
    return f"{run}: success rate {rate:.3f} over {len(episodes)} episodes"


def evaluate_calibration(group: Path, cfg: BenchmarkConfig, adversary_path: Path,
                         locomotion_path: Path, force: bool = False,
                         file: str = "benchmark.json",
                         game: dict[str, Any] | None = None) -> Iterator[str]:
    """Play the protocol's episodes with each calibration protagonist over
    ``locomotion_path``'s gait, as the experiment's runs are played (same settings), into
    ``group/calibration/<name>/<file>``; yields one line per protagonist. Already evaluated
    with these settings: skipped. ``game`` (:data:`GAME_ENV_FIELDS`, e.g. an obstacle speed)
    is the walkers' game where the experiment holds no finished run; one its runs do not play
    is refused in one line."""
    # the walkers play the experiment's game: its runs' obstacle speed, else the one asked
    # for, else the adversary's (the task's default against a scripted box)
    runs_game = group_game(group, list(METHODS))
    if game is not None and runs_game is not None and game != runs_game:
        raise ConfigError(f"{group}'s runs play {runs_game}, not {game}: the calibration "
                          "walkers play the experiment's game")
    game = runs_game or game
    if game is None and cfg.trained_adversary:
        game = adversary_game(adversary_path)
    cfg = dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, **(game or {})))
    if cfg.trained_adversary:
        check_same_game(adversary_path, cfg.env, "the calibration walkers")
    settings = {**benchmark_settings(cfg, adversary_path),
                "locomotion_policy": shown_path(locomotion_path)}
    for name, policy in CALIBRATION.items():
        folder = group / CALIBRATION_DIR / name
        if not force and evaluated_with(folder, file, settings, BenchmarkConfig):
            yield f"{folder}: already evaluated"
            continue
        env = Go1Navigation(cfg.env, n_envs=1, seed=cfg.seed)
        protagonist = build_protagonist(env, LocomotionPolicy.load(locomotion_path), policy)
        episodes = evaluate_protagonist(protagonist, protocol_adversary(cfg, adversary_path), cfg)
        rate = success_rate(episodes)
        atomic_write_json(folder / file, {
            "settings": settings, "method": f"{CALIBRATION_DIR}-{name}", "run": name,
            "success_rate": rate, "episodes": episodes})
        yield f"{folder}: success rate {rate:.3f} over {len(episodes)} episodes"


def evaluate_experiment(group: Path, methods: list[str], cfg: BenchmarkConfig,
                        adversary_path: Path, force: bool = False, jobs: int = 1,
                        file: str = "benchmark.json") -> Iterator[str]:
    """Evaluate every finished run of ``group/<method>/seed-*`` not yet evaluated with these
    settings (all with ``force``), ``jobs`` runs at a time in separate processes; yields one
    line per run."""
    settings = benchmark_settings(cfg, adversary_path)
    runs = [run for method in methods for run in (group / method).glob("seed-*")]
    if not runs:
        raise StoredRunsError(f"{group} holds no run folders of {list(methods)}: is the "
                              "experiment's name right?")
    todo = []
    for method in methods:
        for run in sorted((group / method).glob("seed-*")):
            out = run / file
            if not (run / "done.json").exists():
                yield f"{run}: not finished, skipped"
            elif not force and evaluated_with(run, file, settings, BenchmarkConfig):
                yield f"{run}: already evaluated"
            else:
                if cfg.trained_adversary:  # every run checked before any is played
                    check_same_game(adversary_path, as_played_by(cfg.env, run), str(run))
                todo.append((run, method))
    if jobs > 1 and len(todo) > 1:
        with ProcessPoolExecutor(max_workers=jobs,
                                 mp_context=multiprocessing.get_context("spawn")) as pool:
            futures = [pool.submit(evaluate_run, run, method, cfg, adversary_path, settings,
                                   file) for run, method in todo]
            for future in futures:
                yield future.result()
    else:
        for run, method in todo:
            yield evaluate_run(run, method, cfg, adversary_path, settings, file)
