"""Adversarial training of the navigation policy: Hi-QARL and the RARL, Static, Random baselines.

One code path; the method only chooses the adversary and whether it learns (:data:`METHODS`).
Per iteration (QARL's schedule; the paper gives none: docs/deviations.md): draw ``temperatures_per_iteration`` temperatures (Hi-QARL:
from the SPDL Gamma curriculum; the others: none); the adversary learns one episode per
temperature, then the protagonist learns one episode per temperature with the same ones; the
learner fits every ``fit_every`` navigation steps (one SAC gradient step per fit), the idle
agent's transitions are dropped. Hi-QARL then adds each episode's (alpha, J) pair to the
curriculum, J being the protagonist's discounted return, and updates it once the buffer is full.
The Static and Random baselines have no adversary phase: their obstacle does not learn.
"""
from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch
from tqdm import tqdm

from agents.locomotion_policy import LocomotionPolicy
from agents.navigation_agents import build_adversary, build_protagonist
from agents.sac_config import SACConfig
from environments.locomotion import UnstableSimulation
from environments.navigation import Go1Navigation
from environments.navigation_step import NavigationStep
from environments.navigation_config import NavigationEnvConfig
from foundation.checkpoint import (CheckpointError, load_checkpoint, rng_state, save_agent,
                                   save_checkpoint, set_rng_state)
from foundation.config import ConfigError, override, parse_overrides, require, to_dict
from foundation.errors import DivergenceError
from foundation.paths import repo_path, run_dir
from foundation.run_folder import RunFolder, write_run_metadata
from foundation.stopping import StopRequest, stop_request
from hiqarl.methods import METHODS
from hiqarl.spdl import GammaCurriculum, SPDLConfig
from hiqarl.two_agent_core import EpisodeRecord, TwoAgentCore


@dataclasses.dataclass(frozen=True)
class ScheduleConfig:
    """The alternation of learners (QARL's; docs/deviations.md)."""

    temperatures_per_iteration: int = 5
    """Temperatures drawn per iteration; one adversary and one protagonist episode each."""
    fit_every: int = 3
    """Navigation steps between fits of the learning agent (one gradient step per fit)."""

    def validate(self) -> None:
        require(self.temperatures_per_iteration >= 1, "temperatures_per_iteration must be >= 1")
        require(self.fit_every >= 1, f"fit_every={self.fit_every} must be >= 1")


def xi_between_success_and_failure(env: NavigationEnvConfig, reach_s: float = 9.0,
                                   speed: float = 0.8) -> float:
    """The SPDL threshold xi on the protagonist's discounted return J (eq. 2): the midpoint of
    two idealised episodes' returns, from Table 4's terms as ``env`` pays them. A reference
    number, not a model of the logged returns (the paper gives no value: docs/deviations.md).

    The succeeding episode walks at ``speed`` m/s (0.8: the top forward command), facing the
    target, for ``reach_s`` seconds, then stands at the target; the failing one walks the same
    way all episode without reaching it. Neither collides or stalls, and 9 s at 0.8 m/s is
    longer than the 6-m room needs, so both are optimistic. Per navigation step walking pays
    ``moving_to_target * speed + heading``, standing at the target ``reach_target + heading``;
    with gamma per navigation step and H navigation steps per episode:

        J_success = sum_{t < T} gamma^t walking + sum_{T <= t < H} gamma^t at_target,
        J_failure = sum_{t < H} gamma^t walking,     xi = (J_success + J_failure) / 2.

    Computed for each run's own environment (:meth:`AdversarialTrainConfig.resolved`): the
    episode length, decimation, gamma and reward scales of the run. Where this xi lies in
    terms of online success (the logs' J against success rate) is in
    docs/adversarial_training.md."""
    gamma, k = env.gamma, env.decimation
    horizon = env.horizon // k
    reach = int(round(reach_s * env.nav_hz))
    walking = env.scales.moving_to_target * speed + env.scales.heading
    at_target = env.scales.reach_target + env.scales.heading
    discount = gamma ** np.arange(horizon)
    success = walking * discount[:reach].sum() + at_target * discount[reach:].sum()
    return float(round((success + walking * discount.sum()) / 2, 1))


TRAINING_SAC = SACConfig(learner="fast")
"""Table 2's SAC as training runs learn it: FastSAC (parity with stock: docs/performance.md)."""


@dataclasses.dataclass(frozen=True)
class AdversarialTrainConfig:
    """One adversarial navigation training run."""

    method: Literal["hiqarl", "rarl", "static", "random"] = "hiqarl"
    """hiqarl, rarl, static or random."""
    env: NavigationEnvConfig = NavigationEnvConfig()
    """The navigation task (training layout)."""
    protagonist: SACConfig = TRAINING_SAC
    """The navigation SAC (Table 2)."""
    adversary: SACConfig = TRAINING_SAC
    """The adversary SAC (Table 2)."""
    spdl: SPDLConfig = SPDLConfig()
    """The temperature curriculum (Hi-QARL only); ``spdl.xi`` unset (None) takes
    :func:`xi_between_success_and_failure` of ``env`` when the run starts (:meth:`resolved`)."""
    schedule: ScheduleConfig = ScheduleConfig()
    """Who learns when."""
    iterations: int = 200
    """Training iterations (QARL's 200)."""
    seed: int = 0
    """Seed of the environment, torch, numpy and the curriculum."""
    locomotion_policy: str = "results/pretrained/locomotion"
    """The frozen low-level policy folder (relative paths are from the repository root)."""
    checkpoint_every: int = 1
    """Iterations between checkpoints."""
    torch_threads: int = 1
    """Torch threads: the networks see one sample at a time (or a 256 batch), where more
    threads only add overhead, and sweeps run one process per core."""

    def validate(self) -> None:
        require(self.method in METHODS, f"unknown method {self.method!r}; allowed: {list(METHODS)}")
        require(self.iterations >= 1, f"iterations={self.iterations} must be >= 1")
        require(self.seed >= 0, f"seed={self.seed} must be a non-negative integer")
        require(self.checkpoint_every >= 1, "checkpoint_every must be >= 1")
        require(self.torch_threads >= 1, f"torch_threads={self.torch_threads} must be >= 1")

    @property
    def locomotion_path(self) -> Path:
        return repo_path(self.locomotion_policy)

    def resolved(self) -> "AdversarialTrainConfig":
        """This config with every derived value filled in, as a run folder stores it: an unset
        ``spdl.xi`` becomes the threshold rule's value for this run's ``env``, so that an
        override of the episode length or the reward scales moves xi with it."""
        if self.spdl.xi is not None:
            return self
        xi = xi_between_success_and_failure(self.env)
        return dataclasses.replace(self, spdl=dataclasses.replace(self.spdl, xi=xi))


def _small_sac(**kw) -> SACConfig:
    return dataclasses.replace(TRAINING_SAC, initial_replay_size=256, warmup_transitions=500,
                               **kw)


_QUICK_ENV = dataclasses.replace(NavigationEnvConfig(), episode_s=12.0)

PRESETS: dict[str, AdversarialTrainConfig] = {
    # Minutes per run on one core (docs/performance.md): the whole pipeline and the first steps
    # of learning, not the paper's numbers.
    "quick": AdversarialTrainConfig(
        iterations=30, env=_QUICK_ENV, protagonist=_small_sac(), adversary=_small_sac(),
        spdl=SPDLConfig(buffer_size=10)),
    # The paper's settings as far as it gives them (Table 2 SAC; QARL's 200 iterations).
    "paper": AdversarialTrainConfig(),
}


def preset(name: str) -> AdversarialTrainConfig:
    if name not in PRESETS:
        raise ConfigError(f"unknown config preset {name!r}; allowed: {sorted(PRESETS)}")
    return PRESETS[name]


LOG_FIELDS = ["iteration", "episodes", "env_steps", "wall_s", "success_rate",
              "success_rate_protagonist_phase", "collision_rate", "fall_rate", "reach_rate",
              "protagonist_return", "protagonist_discounted_return", "adversary_return",
              "episode_length", "temperature_mean", "spdl_shape", "spdl_rate", "spdl_mean",
              "spdl_kl_to_target", "spdl_status", "spdl_expected_return", "spdl_is_return",
              "spdl_ess", "spdl_performance_active", "spdl_trust_active", "spdl_starts",
              "adversary_entropy", "protagonist_beta",
              "adversary_alpha", "protagonist_critic_loss", "protagonist_actor_loss",
              "adversary_critic_loss", "adversary_actor_loss"] + [
    "reward_" + term for term in NavigationStep.TERM_NAMES]


class AdversarialTrainer:
    """Owns one run folder ``results/<experiment>/<method>/seed-<n>/``."""

    def __init__(self, cfg: AdversarialTrainConfig, run_dir: str | Path):
        cfg = cfg.resolved()
        cfg.validate()
        self.cfg = cfg
        self.spec = METHODS[cfg.method]
        self.run = RunFolder(run_dir, cfg, LOG_FIELDS, ignore=self.spec.unused_sections)

    @property
    def finished(self) -> bool:
        return self.run.finished

    # ------------------------------------------------------------------ building
    def _build(self):
        cfg, spec = self.cfg, self.spec
        env = Go1Navigation(cfg.env, n_envs=1, seed=cfg.seed)
        locomotion = LocomotionPolicy.load(cfg.locomotion_path)
        protagonist = build_protagonist(env, locomotion, "sac", cfg.protagonist,
                                        with_temperature=spec.curriculum)
        adversary = build_adversary(env, spec.adversary, cfg.adversary, seed=cfg.seed + 1)
        return env, protagonist, adversary

    # ------------------------------------------------------------------ training
    def train(self, quiet: bool = False, command: list[str] | None = None,
              stop_after: int | None = None) -> dict[str, Any]:
        """Train to ``cfg.iterations`` (or stop after ``stop_after`` more iterations, e.g. to
        simulate a kill in tests); resumes from the checkpoint, skips a finished run. SIGUSR2 or
        SIGTERM stops it after the current iteration and its checkpoint
        (:mod:`foundation.stopping`)."""
        if self.finished:
            return self.run.summary()
        with self.run.lock(), stop_request() as stop:  # one writer per run folder
            return self._train(quiet, command, stop_after, stop)

    def _train(self, quiet: bool, command: list[str] | None, stop_after: int | None,
               stop: StopRequest | None = None) -> dict[str, Any]:
        cfg = self.cfg
        torch.set_num_threads(cfg.torch_threads)
        torch.manual_seed(cfg.seed)
        np.random.seed(cfg.seed)
        env, protagonist, adversary = self._build()
        curriculum = GammaCurriculum(cfg.spdl, seed=cfg.seed)
        iteration, env_steps, wall = 0, 0, 0.0
        if self.run.checkpoint.exists():
            agents, state = load_checkpoint(self.run.checkpoint)
            if state.get("method") != cfg.method:
                raise CheckpointError(f"{self.run.checkpoint} is a checkpoint of method "
                                      f"{state.get('method')!r}, not {cfg.method!r}")
            protagonist, adversary = agents["protagonist"], agents["adversary"]
            env._rng.bit_generator.state = state["env_rng"]
            curriculum.load_state_dict(state["curriculum"])
            iteration, env_steps, wall = state["iteration"], state["env_steps"], state["wall_s"]
            self.run.truncate_log(iteration)
        else:
            write_run_metadata(self.run.path, to_dict(cfg), command)
            self.run.truncate_log(0)
        core = TwoAgentCore(protagonist, adversary, env)
        bar = tqdm(total=cfg.iterations, initial=iteration, disable=quiet, dynamic_ncols=True,
                   desc=f"{cfg.method} seed {cfg.seed}")
        done_now = 0
        while iteration < cfg.iterations and (stop_after is None or done_now < stop_after) \
                and not stop:
            start = time.perf_counter()
            try:
                records, spdl_info = self._iteration(core, curriculum)
            except UnstableSimulation as err:  # MuJoCo's warnings: the physics blew up
                raise DivergenceError(f"{self.run.path} diverged during iteration "
                                      f"{iteration + 1}: {err}") from err
            except (ValueError, RuntimeError) as err:  # e.g. torch refusing a NaN distribution
                bad = non_finite_policy(core)
                if bad is None and "invalid values" not in str(err):
                    raise
                what = (f"a parameter of the {bad}'s policy" if bad else
                        "a policy's output (torch: " + str(err).splitlines()[0][:80] + ")")
                raise DivergenceError(f"{self.run.path} diverged during iteration "
                                      f"{iteration + 1}: {what} is not finite; lower the "
                                      "learning rates or check the inputs") from err
            iteration += 1
            done_now += 1
            env_steps += sum(r.length for r in records)
            wall += time.perf_counter() - start
            row = self._log_row(iteration, env_steps, wall, records, spdl_info, core, curriculum)
            check_finite(self.run.path, iteration, row, core)  # before anything is written
            self.run.append_log(row)
            bar.update(1)
            bar.set_postfix(success=f"{row['success_rate']:.2f}",
                            alpha=f"{row['temperature_mean']:.3g}")
            if iteration % cfg.checkpoint_every == 0 or iteration == cfg.iterations or stop:
                save_checkpoint(self.run.checkpoint, core.agents, {
                    "method": cfg.method, "iteration": iteration, "env_steps": env_steps,
                    "wall_s": wall, "env_rng": env._rng.bit_generator.state,
                    "curriculum": curriculum.state_dict()})
        bar.close()
        summary = {"iterations": iteration, "env_steps": env_steps, "train_wall_s": wall}
        if iteration >= cfg.iterations:
            # the trained agents, small and kept with the run (evaluations need no checkpoint)
            for role, agent in core.agents.items():
                save_agent(self.run.path / f"{role}.msh", agent.acting_copy())
            self.run.mark_done(summary)
        elif stop:  # a stop signal came: this iteration's checkpoint is written
            stop.stop(self.run.path, iteration)
        return summary

    def _iteration(self, core: TwoAgentCore, curriculum: GammaCurriculum
                   ) -> tuple[list[EpisodeRecord], dict[str, Any]]:
        cfg, spec = self.cfg, self.spec
        n = cfg.schedule.temperatures_per_iteration
        temperatures = curriculum.sample(n) if spec.curriculum else [None] * n
        fit_steps = cfg.schedule.fit_every * core.mdp.k
        for agent in core.agents.values():
            agent.observation_log = []  # this iteration's decisions, for the diagnostics
        records: list[EpisodeRecord] = []
        phases = (["adversary"] if spec.adversary_learns else []) + ["protagonist"]
        for learner in phases:
            for alpha in temperatures:
                core.temperature = None if alpha is None else float(alpha)
                episode = core.run(n_episodes=1, learners=(learner,), n_steps_per_fit=fit_steps)
                records.extend(dataclasses.replace(r, phase=learner) for r in episode)
        spdl_info: dict[str, Any] = {}
        if spec.curriculum:
            for r in records:
                curriculum.add(r.temperature, r.protagonist_discounted_return)
            if curriculum.ready:
                spdl_info = curriculum.update()
        return records, spdl_info

    # ------------------------------------------------------------------ log
    def _log_row(self, iteration, env_steps, wall, records, spdl_info, core, curriculum):
        def mean(values):
            values = [v for v in values if v is not None]
            return float(np.mean(values)) if values else math.nan
        prot_phase = [r for r in records if r.phase == "protagonist"]
        row: dict[str, Any] = {
            "iteration": iteration, "episodes": len(records), "env_steps": env_steps,
            "wall_s": round(wall, 2),
            "success_rate": mean([r.success for r in records]),
            "success_rate_protagonist_phase": mean([r.success for r in prot_phase]),
            "collision_rate": mean([r.collided for r in records]),
            "fall_rate": mean([r.fell for r in records]),
            "reach_rate": mean([r.reached for r in records]),
            "protagonist_return": mean([r.protagonist_return for r in records]),
            "protagonist_discounted_return": mean([r.protagonist_discounted_return for r in records]),
            "adversary_return": mean([r.adversary_return for r in records]),
            "episode_length": mean([r.length for r in records]),
            "temperature_mean": mean([r.temperature for r in records]),
            "spdl_status": spdl_info.get("status", ""),
        }
        for key in ("expected_return", "is_return", "ess", "performance_active", "trust_active",
                    "starts"):  # at updates only: the gate and the importance sampling
            if key in spdl_info:
                row["spdl_" + key] = (int(spdl_info[key]) if isinstance(spdl_info[key], bool)
                                      else spdl_info[key])
        if self.spec.curriculum:
            row.update({"spdl_shape": curriculum.shape, "spdl_rate": curriculum.rate,
                        "spdl_mean": curriculum.mean, "spdl_kl_to_target": curriculum.kl_to_target()})
        for name, agent in core.agents.items():
            states = np.asarray(agent.observation_log or [])
            diagnostics = sac_diagnostics(agent.inner, states)
            if name == "protagonist" and "alpha" in diagnostics:  # eq. 1 names it beta
                diagnostics["beta"] = diagnostics.pop("alpha")
            row.update({f"{name}_{k}": v for k, v in diagnostics.items()})
        for term in NavigationStep.TERM_NAMES:  # per-episode sums of each Table 4 term, averaged
            row["reward_" + term] = mean([r.reward_terms.get(term) for r in records])
        return row


def sac_diagnostics(sac, states: np.ndarray, batch: int = 256) -> dict[str, float]:
    """The learner's ``diagnostics`` at ``states`` (the decisions of the current iteration,
    with their temperatures): the current policy's entropy and temperature, the critics' and
    actor's losses on a replay batch; empty for agents that do not learn. The random streams of
    training are left as they were."""
    diagnostics = getattr(sac, "diagnostics", None)
    if diagnostics is None:
        return {}
    saved = rng_state()
    try:
        return diagnostics(np.asarray(states), batch)
    finally:
        set_rng_state(saved)


FINITE_COLUMNS = ("protagonist_return", "adversary_return", "protagonist_critic_loss",
                  "protagonist_actor_loss", "adversary_critic_loss", "adversary_actor_loss",
                  "adversary_entropy", "protagonist_beta", "adversary_alpha")
"""Log columns that must be finite numbers where they are logged."""

VALUE_MARGIN = 10.0
"""How many times r_max / (1 - gamma) a critic's values may reach before the run counts as
diverged (:func:`value_limits`; the paper has no such check: chosen here). Healthy values are
soft: the discounted rewards plus the entropy bonus alpha * H per decision, which upwards is at
most alpha * log 2 per action dimension (a tanh policy spread evenly over its range), and
downwards large only where alpha is small (a learned temperature falls with the entropy, the
curriculum's draws move towards 1e-3). Ten times leaves room for that bonus at temperatures up
to several times the curriculum's start; a diverged critic's finite values lie orders of
magnitude beyond (tests/test_training_diagnostics.py checks the committed logs against it)."""


def reward_bounds(env: NavigationEnvConfig) -> dict[str, float]:
    """The largest |reward| per decision (navigation step) that ``env``'s reward scales allow,
    by role: for the protagonist every Table 4 term at its extreme at once (the trunk at the
    command range's top speed towards the target, facing it, at the target, touching the box
    and a wall, stalled; faster moments of the trunk, a push or a fall, are inside
    :data:`VALUE_MARGIN`), for the adversary Table 5's term at its maximum 1."""
    s, c = env.scales, env.commands
    speed = math.hypot(max(map(abs, c.vx)), max(map(abs, c.vy)))
    protagonist = (abs(s.moving_to_target) * speed + abs(s.heading) + abs(s.reach_target)
                   + abs(s.collision) * (abs(env.obstacle_penalty) + abs(env.wall_penalty))
                   + abs(s.stall))
    return {"protagonist": protagonist, "adversary": abs(s.adversary_tracking)}


def value_limits(env: NavigationEnvConfig) -> dict[str, float]:
    """The largest |Q| of each role's critic that a healthy run of ``env`` reaches:
    :data:`VALUE_MARGIN` times r_max / (1 - gamma), r_max of :func:`reward_bounds`, gamma per
    decision (none for gamma 1: the critics bootstrap past the episode's end)."""
    return {role: math.inf if env.gamma >= 1 else VALUE_MARGIN * r / (1 - env.gamma)
            for role, r in reward_bounds(env).items()}


def beyond_rewards(row: dict[str, Any], limits: dict[str, float]) -> str | None:
    """The first logged loss of a learner beyond what its rewards allow (``limits``:
    :func:`value_limits`), described, or None. Values and targets within +-q give a squared
    TD error, the critic loss, of at most (2 q)^2; the actor loss, E[alpha log pi - min Q],
    carries the critics' values at the policy's actions."""
    for role, q in limits.items():
        for column, limit in ((f"{role}_critic_loss", (2 * q) ** 2),
                              (f"{role}_actor_loss", q)):
            value = row.get(column)
            if isinstance(value, float) and abs(value) > limit:
                return (f"{column} = {value:.4g} is beyond what the rewards allow (|Q| <= "
                        f"{VALUE_MARGIN:g} r_max / (1 - gamma) = {q:.4g}, so |{column}| <= "
                        f"{limit:.4g})")
    return None


def check_finite(run: Path, iteration: int, row: dict[str, Any], core: TwoAgentCore) -> None:
    """Stop a diverged run: a logged loss, return, entropy or temperature, a policy parameter or
    the last observation that is NaN or infinite, or a learner's loss beyond what the rewards
    of the run's environment allow (:func:`beyond_rewards`), raises DivergenceError naming the
    run, the iteration and the quantity (the run is never marked done)."""
    def fail(what: str) -> None:
        raise DivergenceError(f"{run} diverged at iteration {iteration}: {what}; lower the "
                              "learning rates or check the inputs")
    for column in FINITE_COLUMNS:
        value = row.get(column)
        if isinstance(value, float) and not math.isfinite(value):
            fail(f"{column} = {value} is not finite")
    bad = non_finite_policy(core)  # the critics show in their logged losses
    if bad is not None:
        fail(f"a parameter of the {bad}'s policy is not finite")
    if not np.all(np.isfinite(core._state)):
        fail("the observation is not finite")
    beyond = beyond_rewards(row, value_limits(core.mdp.nav_cfg))
    if beyond is not None:
        fail(beyond)


def non_finite_policy(core: TwoAgentCore) -> str | None:
    """The agent ('protagonist' or 'adversary') whose policy has a NaN or infinite parameter."""
    for role, agent in core.agents.items():
        weights = getattr(getattr(agent.inner, "policy", None), "get_weights", None)
        if callable(weights) and not np.all(np.isfinite(weights())):
            return role
    return None


def check_method(method: str) -> str:
    if method not in METHODS:
        raise ConfigError(f"unknown method {method!r}; allowed: {list(METHODS)}")
    return method


def trainer_for(method: str, seed: int, config: str, overrides: list[str],
                experiment: str | None, runs_dir: str | Path) -> AdversarialTrainer:
    """The trainer of one (method, seed) run of preset ``config`` with ``key=value`` overrides,
    in ``<runs_dir>/<experiment or config>/<method>/seed-<seed>/``; bad input raises
    ConfigError or CheckpointError before anything is written."""
    check_method(method)
    given = parse_overrides(overrides)
    for key, flag in (("method", "--method"), ("seed", "--seed")):
        if key in given:
            raise ConfigError(f"override {key}={given[key]} is not allowed: give the {key} with "
                              f"{flag}")
    cfg = override(preset(config), {**given, "method": method, "seed": seed})
    for name in ("policy.msh", "env_config.json"):
        if not (cfg.locomotion_path / name).is_file():
            raise ConfigError(f"locomotion_policy={cfg.locomotion_policy}: {cfg.locomotion_path} "
                              f"holds no {name} (a folder written by launchers/train_locomotion.py "
                              "--export)")
    return AdversarialTrainer(cfg, run_dir(runs_dir, experiment or config, method, seed))
