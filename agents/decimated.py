"""An agent that decides every k control steps and learns from k-step transitions.

The navigation policy and the adversary act at the navigation rate (default 10 Hz) while the
environment steps at 50 Hz. :class:`DecimatedAgent` wraps a MushroomRL agent (SAC) that sees
``state[obs_slice]`` (a slice or an index array): it asks the inner agent for an action every ``k`` steps and repeats it in
between; ``fit`` turns the 50 Hz transitions it is given into navigation-level transitions

    (s_j, a_j, r_j + ... + r_{j+k-1}, s_{j+k}, absorbing, last)

(rewards summed over the block; the inner agent's own gamma discounts per decision, so discounting
is consistent), cutting a block short where an episode ends, and hands them to the inner agent.
The held action is part of the action this agent returns (``action_slot``), so the block's action
is read from the dataset that the Core passes, not from hidden state.

:class:`SharedAdversary` is the decimated agent of several moving boxes that share one policy
(parameter sharing, as multi-agent RL does for homogeneous agents; docs/many_obstacles.md):
each box acts on its own block of the observation, and each box's k-step transition, with its
own reward, goes to the one inner agent.
"""
from __future__ import annotations

import numpy as np
from mushroom_rl.core import Agent
from mushroom_rl.policy import Policy

from foundation.checkpoint import copy_without


LEARNING_ONLY = ("_critic_approximator", "_target_critic_approximator", "_replay_memory",
                 "_optimizer", "_alpha_optim")
"""What a MushroomRL SAC needs only to learn."""


class _HeldActionPolicy(Policy):
    """Placeholder policy: a decimated agent's action comes from its inner agent."""

    def __init__(self):
        self._add_save_attr()

    def draw_action(self, state):
        raise RuntimeError("DecimatedAgent draws through its inner agent")


class DecimatedAgent(Agent):
    """Acts with ``inner`` on ``state[obs_slice]`` every ``k`` steps; learns at that rate."""

    observation_log: list | None = None
    """When a list, each decision's observation is appended to it (diagnostics of the current
    policy on the states it meets); not saved."""

    def __init__(self, mdp_info, inner: Agent, k: int, obs_slice: slice | np.ndarray):
        if k < 1:
            raise ValueError(f"decimation k={k} must be >= 1")
        super().__init__(mdp_info, _HeldActionPolicy())
        self.inner = inner
        self.k = int(k)
        self.obs_slice = obs_slice
        self._t = 0
        self._held: np.ndarray | None = None
        self._block: list | None = None
        self.deterministic = False
        """Evaluation: act with the inner SAC policy's mean (tanh of the Gaussian mean)."""
        self._add_save_attr(inner="mushroom", k="primitive", obs_slice="pickle", _t="primitive",
                            _held="numpy", _block="pickle", deterministic="primitive")

    # ------------------------------------------------------------------ acting
    @property
    def action_slot(self) -> slice:
        """Where the held decision sits in the returned action (what this agent learns from)."""
        return slice(0, None)

    @property
    def env_action_slot(self) -> slice:
        """The part of the returned action that the environment receives."""
        return slice(0, None)

    def decide(self, state: np.ndarray) -> np.ndarray:
        """The held decision for this step, asking the inner agent on block starts."""
        if self._t % self.k == 0 or self._held is None:
            obs = state[self.obs_slice]
            if self.observation_log is not None:
                self.observation_log.append(obs)
            action = (mean_action(self.inner, obs) if self.deterministic
                      else self.inner.draw_action(obs))
            self._held = np.asarray(action, dtype=np.float64)
        self._t += 1
        return self._held

    def draw_action(self, state: np.ndarray) -> np.ndarray:
        return self.decide(state)

    def episode_start(self) -> None:
        self._t = 0
        self._held = None
        self._block = None
        self.inner.episode_start()

    def acting_copy(self) -> "DecimatedAgent":
        """A copy that acts as this agent does and cannot learn: the inner agent's critics,
        optimisers and replay memory are left out (what an evaluation needs, a quarter of the
        size), and never copied on the way."""
        inner = self.inner
        copy = copy_without(self, ("inner",))
        copy.inner = (inner.acting_copy() if hasattr(inner, "acting_copy")  # FastSAC
                      else copy_without(inner, LEARNING_ONLY))
        return copy

    # ------------------------------------------------------------------ learning
    def aggregate(self, dataset) -> list[tuple]:
        """Decision-level transitions of ``dataset`` (50 Hz samples of this agent, in order);
        an unfinished block is kept for the next call."""
        out = []
        for state, action, reward, next_state, absorbing, last in dataset:
            if self._block is None:
                self._block = [state[self.obs_slice], np.asarray(action)[self.action_slot], 0.0, 0]
            self._block[2] += float(reward)
            self._block[3] += 1
            if self._block[3] == self.k or absorbing or last:
                s, a, r, _ = self._block
                out.append((s, a, r, next_state[self.obs_slice], bool(absorbing), bool(last)))
                self._block = None
        return out

    def fit(self, dataset, **info) -> None:
        transitions = self.aggregate(dataset)
        if transitions:
            self.inner.fit(transitions)

    def store(self, dataset) -> None:
        """Add the decision-level transitions of ``dataset`` to the inner agent's replay memory
        without a gradient step (an episode's tail); agents without a memory keep nothing."""
        transitions = self.aggregate(dataset)
        if transitions and hasattr(self.inner, "store"):
            self.inner.store(transitions)


class SharedAdversary(DecimatedAgent):
    """Several moving boxes moved by one shared ``inner`` policy, every ``k`` steps: row j of
    ``box_index`` (boxes x observation size) is where box j's observation lies in the state.
    Each decision asks ``inner`` once for the batch of the boxes' observations; the returned
    action holds one velocity per box. :meth:`aggregate` turns each 50 Hz sample, whose reward
    holds one value per box, into one decision-level transition per box and block (box after
    box), so the inner agent learns from every box's experience."""

    def __init__(self, mdp_info, inner: Agent, k: int, box_index: np.ndarray):
        box_index = np.asarray(box_index)
        if box_index.ndim != 2 or len(box_index) < 1:
            raise ValueError(f"box_index of shape {box_index.shape} must be (boxes, entries)")
        super().__init__(mdp_info, inner, k, box_index)

    @property
    def boxes(self) -> int:
        """The moving boxes this agent moves."""
        return len(self.obs_slice)

    def decide(self, state: np.ndarray) -> np.ndarray:
        if self._t % self.k == 0 or self._held is None:
            obs = np.asarray(state)[self.obs_slice]  # (boxes, entries)
            if self.observation_log is not None:
                self.observation_log.extend(obs)
            action = (mean_action(self.inner, obs) if self.deterministic
                      else self.inner.draw_action(obs))
            self._held = np.asarray(action, dtype=np.float64).reshape(self.boxes)
        self._t += 1
        return self._held

    def aggregate(self, dataset) -> list[tuple]:
        """Decision-level transitions of ``dataset``, one per box and block (rewards: one per
        box, or one shared by all); an unfinished block is kept for the next call."""
        out = []
        for state, action, reward, next_state, absorbing, last in dataset:
            if self._block is None:
                self._block = [state[self.obs_slice],
                               np.asarray(action)[self.action_slot].reshape(self.boxes, 1),
                               np.zeros(self.boxes), 0]
            self._block[2] = self._block[2] + np.broadcast_to(
                np.asarray(reward, dtype=np.float64), (self.boxes,))
            self._block[3] += 1
            if self._block[3] == self.k or absorbing or last:
                s, a, r, _ = self._block
                ss = next_state[self.obs_slice]
                out.extend((s[j], a[j], float(r[j]), ss[j], bool(absorbing), bool(last))
                           for j in range(self.boxes))
                self._block = None
        return out


def mean_action(agent: Agent, state: np.ndarray) -> np.ndarray:
    """The deterministic action of a SAC agent (MushroomRL's or FastSAC) at ``state``, or at
    each row of a batch of states; other agents draw."""
    import torch
    one = np.ndim(state) == 1
    if hasattr(agent, "actor") and hasattr(agent, "_scale"):  # FastSAC
        with torch.no_grad():
            mu = agent.actor(torch.as_tensor(np.atleast_2d(state), dtype=torch.float32))[0]
            out = (torch.tanh(mu) * agent._scale + agent._centre).numpy()
            return out[0] if one else out
    policy = agent.policy
    if hasattr(policy, "_mu_approximator"):  # MushroomRL SACPolicy
        with torch.no_grad():
            mu = policy._mu_approximator.predict(np.atleast_2d(state), output_tensor=True)
            out = (torch.tanh(mu) * policy._delta_a + policy._central_a).numpy()
            return out[0] if one else out
    return agent.draw_action(state)
