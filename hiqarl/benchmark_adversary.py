"""The benchmark adversary (paper section 5, "a pre-trained highly rational adversary").

The adversary is SAC whose temperature is fixed at 1e-3 (the curriculum's target mean, so nearly
rational; :class:`agents.sac.TemperatureSAC` with the temperature in its observation), trained on
the benchmark maze against a reference protagonist that belongs to no compared method: the
scripted go-to-target navigator (:mod:`agents.scripted_navigator`) driving the Go1 through the
shipped locomotion policy. Its reward is Table 5's lateral tracking; it learns every 3 navigation
steps (Table 2 SAC, 500 warm-up transitions). The paper does not say how its adversary was
trained: docs/deviations.md.

With ``n_moving`` > 1 (beyond the paper, docs/many_obstacles.md) it trains in the room of the
``benchmark-two-moving`` protocol (:data:`hiqarl.benchmark.TWO_MOVING_ENV`: the benchmark room
with each box's lane drawn per episode) holding that many moving boxes, as one policy shared by
the boxes (:class:`agents.decimated.SharedAdversary`): each box acts on its own observation and
stores its own transitions, with its own Table 5 reward.
"""
from __future__ import annotations

import csv
import dataclasses
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch
from tqdm import tqdm

from agents.locomotion_policy import LocomotionPolicy
from agents.navigation_agents import build_adversary, build_protagonist, protagonist_for
from agents.sac_config import SACConfig
from environments.navigation import Go1Navigation
from environments.navigation_config import NavigationEnvConfig
from foundation.atomic_io import atomic_write, atomic_write_json
from foundation.checkpoint import load_saved_agent, save_agent
from foundation.config import require, to_dict
from environments.navigation_layouts import LAYOUTS
from hiqarl.benchmark import (BENCHMARK_ENV, CALIBRATION, TWO_MOVING_ENV, BenchmarkConfig,
                              as_played_by, stored_env)
from hiqarl.two_agent_core import TwoAgentCore


@dataclasses.dataclass(frozen=True)
class BenchmarkAdversaryConfig:
    """How the benchmark adversary is trained."""

    episodes: int = 150
    """Training episodes against the reference protagonist."""
    seed: int = 0
    """Seed of the environment, torch and numpy."""
    episode_s: float = 12.0
    """Episode length in seconds (no termination on collision or reach while training)."""
    fit_every: int = 3
    """Navigation steps between fits (one SAC gradient step per fit)."""
    pool: tuple[str, ...] = ("straight",)
    """The protagonists it trains against, in turn, one episode each: calibration protagonists
    by name (``straight``, ``swerve``) and run folders whose kept protagonist joins (runs of
    seeds set aside for this, outside the reproduction's seeds 0-9). The default is the shipped
    adversary's: the straight walker alone."""
    obstacle_speed: float = NavigationEnvConfig.obstacle_speed
    """The box's lateral speed (m/s, ``env.obstacle_speed``): an adversary plays only runs of
    its own speed (:func:`hiqarl.benchmark.check_same_game`); pool runs must share it."""
    n_moving: int = 1
    """Moving boxes it trains with: 1, the paper's benchmark room (the shipped adversaries'); n
    > 1 (beyond the paper), n boxes in lanes drawn per episode in the benchmark room (the
    ``benchmark-two-moving`` protocol's room, :data:`hiqarl.benchmark.TWO_MOVING_ENV`: the
    paper's room has one fixed lane), moved by one shared policy (module docstring;
    docs/deviations.md)."""
    sac: SACConfig = dataclasses.replace(SACConfig(), initial_replay_size=256,
                                         warmup_transitions=500)
    """The adversary's SAC (Table 2, 500 warm-up transitions; the shipped adversaries')."""

    def validate(self) -> None:
        require(self.episodes >= 1, f"episodes={self.episodes} must be >= 1")
        require(len(self.pool) >= 1, "pool must name at least one protagonist")
        for member in self.pool:
            require(member in CALIBRATION or (Path(member) / "done.json").is_file(),
                    f"pool member {member!r} is neither a calibration protagonist "
                    f"({', '.join(CALIBRATION)}) nor a finished run folder")
        require(self.seed >= 0, f"seed={self.seed} must be a non-negative integer")
        require(self.episode_s > 0, f"episode_s={self.episode_s} must be > 0")
        require(self.fit_every >= 1, f"fit_every={self.fit_every} must be >= 1")
        require(self.obstacle_speed >= 0,
                f"obstacle_speed={self.obstacle_speed} must be a speed >= 0 (m/s)")
        most = LAYOUTS[TWO_MOVING_ENV.layout].max_moving
        require(1 <= self.n_moving <= most,
                f"n_moving={self.n_moving}: the benchmark room holds 1 moving box in its fixed "
                f"lane, or 2..{most} in lanes of their own ({TWO_MOVING_ENV.layout})")
        for member in self.pool:
            if member not in CALIBRATION:
                speed = stored_env(Path(member)).obstacle_speed
                require(speed == self.obstacle_speed, f"pool member {member} was trained at "
                        f"obstacle_speed={speed}, not the adversary's {self.obstacle_speed}")


def benchmark_room(n_moving: int = 1) -> NavigationEnvConfig:
    """The benchmark room and rules with ``n_moving`` moving boxes: the paper's (one box in its
    fixed lane) for one, the two-moving-box protocols' room (each box's lane drawn per episode)
    with ``n_moving`` boxes for more."""
    if n_moving == 1:
        return BENCHMARK_ENV
    return dataclasses.replace(TWO_MOVING_ENV, n_moving=n_moving)


def training_env(episode_s: float, base: NavigationEnvConfig = BENCHMARK_ENV
                 ) -> NavigationEnvConfig:
    """The benchmark room (``base``: as a protagonist observes it, see
    :func:`hiqarl.benchmark.as_played_by`) as an adversary trains in it: episodes of
    ``episode_s`` seconds that go on after a collision or the target (it keeps learning)."""
    return dataclasses.replace(base, terminate_on_collision=False,
                               terminate_on_reach=False, episode_s=episode_s)


def train_adversary_against(core: TwoAgentCore | list[TwoAgentCore], episodes: int,
                            fit_every: int, desc: str = "adversary", quiet: bool = False,
                            names: list[str] | None = None) -> list[dict[str, Any]]:
    """Fit the adversary, and only it, for ``episodes`` episodes (one SAC step every
    ``fit_every`` navigation steps); the protagonists act and never learn. With several cores
    (one per protagonist, the same adversary and environment), episode i is played by core
    i mod n. One log row per episode."""
    cores = core if isinstance(core, list) else [core]
    rows = []
    for episode in tqdm(range(episodes), desc=desc, disable=quiet):
        i = episode % len(cores)
        r = cores[i].run(n_episodes=1, learners=("adversary",),
                         n_steps_per_fit=fit_every * cores[i].mdp.k)[0]
        row = {"episode": episode + 1, "adversary_return": round(r.adversary_return, 4),
               "collided": int(r.collided), "reached": int(r.reached),
               "protagonist_success": int(r.success)}
        if names is not None:
            row["protagonist"] = names[i]
        rows.append(row)
    return rows


def pool_protagonist(member: str, env: Go1Navigation, locomotion: LocomotionPolicy):
    """A pool member as an acting protagonist (mean actions, as evaluated), reading ``env``'s
    temperature slot where it reads one (a run's protagonist trained with one box plays a room
    of several)."""
    if member in CALIBRATION:
        return build_protagonist(env, locomotion, CALIBRATION[member])
    protagonist = protagonist_for(load_saved_agent(Path(member), "protagonist"), env)
    protagonist.deterministic = True
    return protagonist


def train_benchmark_adversary(cfg: BenchmarkAdversaryConfig, locomotion: LocomotionPolicy,
                              output: Path, quiet: bool = False) -> list[dict[str, Any]]:
    """Train the adversary against ``cfg.pool`` in turn and write ``agent.msh``,
    ``config.json`` (with where its return plateaus) and ``train_log.csv`` into ``output``;
    returns the log rows (one per episode). With ``cfg.n_moving`` > 1 the saved agent is the
    shared adversary of that many boxes; its ``config.json``'s ``env`` holds the count, and its
    log's ``adversary_return`` is the mean of the boxes' returns."""
    cfg.validate()
    torch.set_num_threads(1)  # one sample per call: more threads only add overhead
    torch.manual_seed(cfg.seed)
    np.random.seed(cfg.seed)
    env_cfg = training_env(cfg.episode_s, dataclasses.replace(
        benchmark_room(cfg.n_moving), obstacle_speed=cfg.obstacle_speed))
    # each member in its own room, as it observes it (its run's position frame); member i's
    # episodes are drawn from seed + i
    envs = [Go1Navigation(env_cfg if m in CALIBRATION else as_played_by(env_cfg, Path(m)),
                          n_envs=1, seed=cfg.seed + i) for i, m in enumerate(cfg.pool)]
    sac = cfg.sac
    protagonists = [pool_protagonist(m, env, locomotion) for m, env in zip(cfg.pool, envs)]
    adversary = build_adversary(envs[0], "temperature_sac", sac)
    cores = [TwoAgentCore(p, adversary, env) for p, env in zip(protagonists, envs)]
    for core in cores:
        core.temperature = BenchmarkConfig().temperature
    names = list(cfg.pool) if len(cfg.pool) > 1 else None
    rows = train_adversary_against(cores, cfg.episodes, cfg.fit_every, "benchmark adversary",
                                   quiet, names)
    save_agent(output / "agent.msh", adversary)
    atomic_write_json(output / "config.json", {
        "env": to_dict(env_cfg), "sac": to_dict(sac), "temperature": cores[0].temperature,
        "episodes": cfg.episodes, "seed": cfg.seed,
        "reference_protagonist": ("scripted go-to-target" if cfg.pool == ("straight",)
                                  else list(cfg.pool)),
        "plateau_episode": plateau_episode([r["adversary_return"] for r in rows])})
    atomic_write(output / "train_log.csv", _csv_writer(rows))
    return rows


def plateau_episode(returns: list[float], window: int = 20,
                    tolerance: float = 0.05) -> int | None:
    """The first training episode from which the moving average of the return (over
    ``window`` episodes) stays within ``tolerance`` x its range of the final moving average;
    None when the curve is shorter than two windows (too short to tell)."""
    values = np.asarray(returns, dtype=float)
    if values.size < 2 * window:
        return None
    smooth = np.convolve(values, np.ones(window) / window, mode="valid")
    band = tolerance * max(float(np.ptp(smooth)), 1e-12)
    outside = np.flatnonzero(np.abs(smooth - smooth[-1]) > band)
    first = 0 if outside.size == 0 else int(outside[-1]) + 1
    return first + window  # the episode (1-based) that completes the first window inside


def _csv_writer(rows: list[dict[str, Any]]) -> Callable[[str], None]:
    def write(tmp: str) -> None:
        with open(tmp, "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    return write
