"""A MushroomRL ``Core`` for a protagonist and an adversary sharing one navigation environment.

Each control step the core asks both agents for an action on the environment's observation (each
agent reads its own block of it), sends the part of each action that each agent names
(``env_action_slot``: the protagonist's joint targets, then the adversary's obstacle velocity)
to the environment, and books one sample per agent: the protagonist gets the environment's
reward, the adversary the step record's ``adversary_reward``
(:class:`environments.navigation_step.NavigationStep`). Every finished episode's outcome and
returns are recorded.

Learning: agents named in ``learners`` are fitted (one gradient step) every ``n_steps_per_fit``
control steps of an episode with the samples gathered since their last fit. The tail, the
samples gathered since the last fit when an episode ends (or a call returns mid-episode), goes to
the learner's replay memory without a gradient step (``agent.store``): every transition reaches
the memory with its absorbing and last flags, and the gradient steps stay one per
``n_steps_per_fit`` control steps of each episode. The idle agent's samples are dropped.

Several moving boxes (``n_moving`` > 1, docs/many_obstacles.md): the adversary is one policy
shared by the boxes (:class:`agents.decimated.SharedAdversary`); its sample's reward holds each
box's Table 5 reward (the record's ``moving_rewards``), from which it makes one transition per
box. The episode's adversary return is the mean of the boxes' returns.
"""
from __future__ import annotations

import dataclasses
from typing import Iterable

import numpy as np
from mushroom_rl.core import Agent, Core

from agents.temperature_slot import with_temperature
from environments.navigation_step import NavigationStep

AGENTS = ("protagonist", "adversary")


@dataclasses.dataclass
class EpisodeRecord:
    """Outcome of one episode."""

    success: bool
    reached: bool
    collided: bool
    fell: bool
    timeout: bool
    length: int
    protagonist_return: float
    adversary_return: float
    """The adversary's (Table 5) return; with several moving boxes, the mean of theirs."""
    protagonist_discounted_return: float
    temperature: float | None = None
    phase: str = ""
    reward_terms: dict[str, float] = dataclasses.field(default_factory=dict)
    """The episode's sum of each named reward term of the protagonist (Table 4)."""
    collided_with: str = ""
    """What the first collision hit: ``moving_obstacle``, ``static_obstacle`` or ``wall``
    (several at once: the first of these); empty without a collision."""
    trajectory: dict[str, list] | None = None


class TwoAgentCore(Core):
    """Moves data between the two agents and the environment (see the module docstring)."""

    def __init__(self, protagonist: Agent, adversary: Agent, mdp):
        super().__init__(protagonist, mdp)
        self.boxes = getattr(adversary, "boxes", 1)
        """The moving boxes the adversary moves (one per moving box of the environment)."""
        if self.boxes != getattr(mdp, "n_moving", 1):
            raise ValueError(f"the adversary moves {self.boxes} box(es) but the environment "
                             f"has n_moving={getattr(mdp, 'n_moving', 1)}: build it for this "
                             "environment (agents.navigation_agents.build_adversary, "
                             "adversary_for)")
        self.agents = {"protagonist": protagonist, "adversary": adversary}
        self.episodes: list[EpisodeRecord] = []
        self.temperature: float | None = None
        """The adversary's temperature of the coming episodes; when set, it is appended to the
        state both agents see (Hi-QARL) and recorded with each episode."""
        self.protagonist_temperature: float | None = None
        """Where set with :attr:`temperature` (an evaluation ablation), the temperature the
        protagonist reads in its state's temperature slot instead of the adversary's: the
        adversary still plays, and sees, :attr:`temperature`."""
        self._last = True

    def reset(self, initial_states=None) -> None:
        for agent in self.agents.values():
            agent.episode_start()
        self._state = self._with_temperature(self.mdp.reset())
        self._episode_steps = 0
        self._returns = {"protagonist": 0.0, "adversary": 0.0, "discounted": 0.0}
        self._flags = {"reached": False, "collided": False, "collided_with": ""}
        self._terms = np.zeros(len(NavigationStep.TERM_NAMES))
        self._trajectory: dict[str, list] | None = None

    def run(self, n_steps: int | None = None, n_episodes: int | None = None,
            learners: Iterable[str] = (), n_steps_per_fit: int = 1,
            record_trajectory: bool = False) -> list[EpisodeRecord]:
        """Step for ``n_steps`` control steps or ``n_episodes`` whole episodes; fit ``learners``.

        Returns the records of the episodes finished during the call.
        """
        learners = tuple(learners)
        unknown = sorted(set(learners) - set(AGENTS))
        if unknown:
            raise ValueError(f"unknown learner(s) {unknown}; allowed: {list(AGENTS)}")
        if (n_steps is None) == (n_episodes is None):
            raise ValueError("pass exactly one of n_steps and n_episodes")
        if n_episodes is not None:
            self._last = True  # whole episodes start fresh
        datasets: dict[str, list] = {name: [] for name in AGENTS}
        finished: list[EpisodeRecord] = []
        steps = since_fit = 0
        while (n_steps is not None and steps < n_steps) or (
                n_episodes is not None and len(finished) < n_episodes):
            if self._last:
                self.reset()
                if record_trajectory:
                    self._trajectory = {"position": [], "obstacle_x": [], "obstacle_y": [],
                                        "nearest_obstacle": [], "qpos": []}
                    if self.boxes > 1:  # every moving box's lane and y, per step
                        self._trajectory.update(moving_x=[], moving_y=[])
            samples, step = self._two_agent_step()
            steps += 1
            since_fit += 1
            for name in learners:
                datasets[name].append(samples[name])
            if learners and since_fit >= n_steps_per_fit:
                for name in learners:
                    self.agents[name].fit(datasets[name])
                    datasets[name] = []
                since_fit = 0
            if self._last:
                self._store_tails(datasets)
                since_fit = 0
                finished.append(self._close_episode(step))
        self._store_tails(datasets)
        self.episodes.extend(finished)
        return finished

    def _store_tails(self, datasets: dict[str, list]) -> None:
        """The samples gathered since the last fit go to their learner's memory, unfitted."""
        for name, dataset in datasets.items():
            if dataset:
                self.agents[name].store(dataset)
                datasets[name] = []

    def _two_agent_step(self) -> tuple[dict[str, tuple], NavigationStep]:
        state = self._state
        protagonist, adversary = self.agents["protagonist"], self.agents["adversary"]
        seen = self._protagonist_view(state)
        a_p = np.asarray(protagonist.draw_action(seen))
        a_a = np.asarray(adversary.draw_action(state))
        env_action = np.concatenate([a_p[protagonist.env_action_slot],
                                     np.ravel(a_a)[adversary.env_action_slot]])
        next_state, reward, absorbing, step = self.mdp.step(env_action)
        next_state = self._with_temperature(next_state)
        if self.boxes == 1:
            r_adv = float(step.adversary_reward)
            self._returns["adversary"] += r_adv
        else:  # each box's own reward, for its own transition
            r_adv = np.asarray(step.moving_rewards, dtype=np.float64)
            self._returns["adversary"] += float(np.mean(r_adv))
        gamma_step = self.mdp.info.gamma ** (self._episode_steps / getattr(self.mdp, "k", 1))
        self._returns["protagonist"] += reward
        self._returns["discounted"] += gamma_step * reward
        self._terms += step.reward_terms
        self._episode_steps += 1
        self._flags["reached"] |= bool(step.reached)
        if not self._flags["collided"] and step.collided:
            self._flags["collided"] = True
            self._flags["collided_with"] = step.collision_kind
        if self._trajectory is not None:
            self._trajectory["position"].append(np.asarray(step.position).tolist())
            self._trajectory["obstacle_x"].append(float(step.obstacle_x))
            self._trajectory["obstacle_y"].append(float(step.obstacle_y))
            self._trajectory["nearest_obstacle"].append(int(step.nearest_obstacle))
            self._trajectory["qpos"].append(np.asarray(step.qpos).tolist())
            if self.boxes > 1:
                self._trajectory["moving_x"].append(np.asarray(step.moving_x).tolist())
                self._trajectory["moving_y"].append(np.asarray(step.moving_y).tolist())
        self._last = bool(absorbing) or self._episode_steps >= self.mdp.info.horizon
        self._state = next_state
        return ({"protagonist": (seen, a_p, reward, self._protagonist_view(next_state),
                                 absorbing, self._last),
                 "adversary": (state, a_a, r_adv, next_state, absorbing, self._last)}, step)

    def _with_temperature(self, state: np.ndarray) -> np.ndarray:
        return with_temperature(state, self.temperature)

    def _protagonist_view(self, state: np.ndarray) -> np.ndarray:
        """The state as the protagonist reads it (:attr:`protagonist_temperature`)."""
        if self.protagonist_temperature is None or self.temperature is None:
            return state
        return with_temperature(state[:-1], self.protagonist_temperature)

    def _close_episode(self, step: NavigationStep) -> EpisodeRecord:
        fell = bool(step.fell)
        return EpisodeRecord(
            success=bool(step.success), reached=self._flags["reached"],
            collided=self._flags["collided"], collided_with=self._flags["collided_with"], fell=fell,
            timeout=not (fell or self._flags["reached"] or self._flags["collided"]),
            length=self._episode_steps, protagonist_return=self._returns["protagonist"],
            adversary_return=self._returns["adversary"],
            protagonist_discounted_return=self._returns["discounted"],
            temperature=self.temperature,
            reward_terms=dict(zip(NavigationStep.TERM_NAMES, self._terms.tolist())),
            trajectory=self._trajectory)
