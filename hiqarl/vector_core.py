"""A MushroomRL ``Core`` that steps a batch of environments with one policy call per step.

The environment is batched (``n_envs``, ``reset_all(mask)``, ``step_all(actions)``, e.g.
:class:`environments.locomotion.Go1Locomotion`); the agent is any MushroomRL agent whose
``draw_action`` accepts a batch of states (true for MushroomRL's torch policies). The dataset handed
to ``agent.fit`` is an ordinary MushroomRL dataset (a list of ``(s, a, r, s', absorbing, last)``)
laid out environment by environment, each environment's segment contiguous and its final sample
flagged ``last``; algorithms that walk the dataset backwards (GAE in ``PPO.fit``) therefore bootstrap
at segment ends and consume it unchanged. Environments keep running across ``learn`` calls, so an
episode may span several fits.

An environment may also split its step in two: ``advance_all(actions) -> (obs, absorbing, info,
reward_inputs)`` and ``rewards_of([reward_inputs, ...]) -> (rewards, reward_info)``, rows step after
step. :meth:`VectorCore.collect` then runs only the first between physics calls and computes the
rewards of the whole collection in one pass at its end (the same values: the inputs must be arrays
that nothing changes afterwards).
"""
from __future__ import annotations

from collections import defaultdict
from typing import Any

import numpy as np
from mushroom_rl.core import Core
from tqdm import tqdm


class VectorCore(Core):
    """Collects ``n_steps_per_fit`` transitions from ``mdp.n_envs`` environments per fit."""

    def __init__(self, agent, mdp, callbacks_fit=None):
        super().__init__(agent, mdp, callbacks_fit=callbacks_fit)
        self.n_envs = int(mdp.n_envs)
        self._states: np.ndarray | None = None
        self._ep_steps = np.zeros(self.n_envs, dtype=np.int64)
        self._ep_return = np.zeros(self.n_envs)
        self.episode_stats: list[dict[str, float]] = []
        """One entry per finished episode since the last :meth:`pop_episode_stats`."""

    # ------------------------------------------------------------------ learning
    def learn(self, n_steps: int | None = None, n_episodes: int | None = None,
              n_steps_per_fit: int | None = None, n_episodes_per_fit: int | None = None,
              render: bool = False, quiet: bool = True, record: bool = False) -> None:
        """Collect ``n_steps`` transitions, fitting every ``n_steps_per_fit`` (both multiples of
        ``n_envs``). Episode-based counts are not supported by a batched collector."""
        if n_episodes is not None or n_episodes_per_fit is not None or n_steps is None:
            raise ValueError("VectorCore.learn counts steps: pass n_steps and n_steps_per_fit")
        n_steps_per_fit = n_steps if n_steps_per_fit is None else n_steps_per_fit
        for name, value in (("n_steps", n_steps), ("n_steps_per_fit", n_steps_per_fit)):
            if value <= 0 or value % self.n_envs:
                raise ValueError(f"{name}={value} must be a positive multiple of n_envs={self.n_envs}")
        done = 0
        with tqdm(total=n_steps, disable=quiet, leave=False, dynamic_ncols=True) as bar:
            while done < n_steps:
                dataset, info = self.collect(n_steps_per_fit // self.n_envs)
                self.agent.fit(dataset, **info)
                for callback in self.callbacks_fit:
                    callback(dataset)
                done += n_steps_per_fit
                bar.update(n_steps_per_fit)

    def collect(self, steps_per_env: int) -> tuple[list[tuple], dict[str, list]]:
        """Step every environment ``steps_per_env`` times; return an env-major dataset and info.

        With an environment that splits its step (``advance_all``/``rewards_of``), only what the
        next action needs runs between physics calls; the rewards of all the steps are computed
        in one pass at the end, equal to the per-step ones.
        """
        if self._states is None:
            self._reset_envs(None)
        n = self.n_envs
        horizon = self.mdp.info.horizon
        deferred = callable(getattr(self.mdp, "advance_all", None))
        reward_inputs: list = []
        finished: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # step -> (envs, lengths)
        steps: list[dict[str, np.ndarray]] = []  # each step's fresh arrays, stacked at the end
        for t in range(steps_per_env):
            states = self._states
            actions = np.asarray(self.agent.draw_action(states)).reshape(n, -1)
            if deferred:
                next_states, absorbing, info, inputs = self.mdp.advance_all(actions)
                reward_inputs.append(inputs)
                step = {}
            else:
                next_states, rewards, absorbing, info = self.mdp.step_all(actions)
                step = {"r": rewards}
            next_states = self._preprocess(next_states.copy())
            self._ep_steps += 1
            last = absorbing | (self._ep_steps >= horizon)
            step.update({"s": states, "a": actions, "ss": next_states, "ab": absorbing,
                         "last": last, **{"info_" + key: value for key, value in info.items()}})
            steps.append(step)
            self._states = next_states
            if last.any():
                ended = np.flatnonzero(last)
                finished[t] = (ended, self._ep_steps[ended].copy())
                self._reset_envs(last)
        # (n_envs, T, ...) per key: each environment's segment contiguous
        buf = {key: np.stack([step[key] for step in steps], axis=1) for key in steps[0]}
        if deferred:  # rows of reward_inputs are step-major, as the steps
            rewards, reward_info = self.mdp.rewards_of(reward_inputs)
            for key, value in (("r", rewards), *(("info_" + k, v) for k, v in reward_info.items())):
                value = value.reshape((steps_per_env, n) + value.shape[1:])
                buf[key] = np.ascontiguousarray(np.swapaxes(value, 0, 1))
        self._add_returns(buf["r"], buf["ab"], finished)
        buf["last"][:, -1] = True  # segment ends bootstrap from V(s')
        flat = {k: v.reshape((n * steps_per_env,) + v.shape[2:]) for k, v in buf.items()}
        dataset = list(zip(flat["s"], flat["a"], flat["r"].tolist(), flat["ss"],
                           flat["ab"].tolist(), flat["last"].tolist()))
        # info values are arrays aligned with the dataset (MushroomRL's Core gives lists)
        info = {k[5:]: v for k, v in flat.items() if k.startswith("info_")}
        return dataset, info

    def _add_returns(self, rewards: np.ndarray, absorbing: np.ndarray,
                     finished: dict[int, tuple[np.ndarray, np.ndarray]]) -> None:
        """Add a collection's (n_envs, T) rewards to the running returns step by step, and
        record the episodes that ended (at step t: ``finished[t]``, envs and lengths)."""
        for t in range(rewards.shape[1]):
            self._ep_return += rewards[:, t]
            if t in finished:
                ended, lengths = finished[t]
                for e, length in zip(ended, lengths):
                    self.episode_stats.append({"return": float(self._ep_return[e]),
                                               "length": int(length),
                                               "absorbing": bool(absorbing[e, t])})
                self._ep_return[ended] = 0.0

    # ------------------------------------------------------------------ evaluation
    def evaluate(self, initial_states=None, n_steps=None, n_episodes: int | None = None,
                 render: bool = False, quiet: bool = True, record: bool = False,
                 get_env_info: bool = False):
        """Run exactly ``n_episodes`` whole episodes, in rounds of ``n_envs`` started together.

        Returns the dataset (episodes contiguous, each ending with ``last``) and, with
        ``get_env_info``, the per-step info in the same order.
        """
        if n_episodes is None or n_episodes <= 0 or initial_states is not None or n_steps:
            raise ValueError("VectorCore.evaluate runs whole episodes: pass n_episodes > 0")
        n, horizon = self.n_envs, self.mdp.info.horizon
        dataset: list[tuple] = []
        dataset_info: dict[str, list] = defaultdict(list)
        remaining = n_episodes
        with tqdm(total=n_episodes, disable=quiet, leave=False, dynamic_ncols=True) as bar:
            while remaining > 0:
                active = np.arange(n) < min(n, remaining)
                self._reset_envs(None)
                episodes: list[list] = [[] for _ in range(n)]
                infos: list[dict[str, list]] = [defaultdict(list) for _ in range(n)]
                while active.any():
                    states = self._states
                    actions = np.asarray(self.agent.draw_action(states)).reshape(n, -1)
                    next_states, rewards, absorbing, info = self.mdp.step_all(actions)
                    next_states = self._preprocess(next_states.copy())
                    self._ep_steps += 1
                    last = absorbing | (self._ep_steps >= horizon)
                    for e in np.flatnonzero(active):
                        episodes[e].append((states[e], actions[e], float(rewards[e]),
                                            next_states[e], bool(absorbing[e]), bool(last[e])))
                        for key, value in info.items():
                            infos[e][key].append(value[e])
                    self._states = next_states
                    active &= ~last
                for e in range(min(n, remaining)):
                    dataset.extend(episodes[e])
                    for key, values in infos[e].items():
                        dataset_info[key].extend(values)
                bar.update(min(n, remaining))
                remaining -= n
        self._states = None  # the next learn() starts fresh episodes
        return (dataset, dataset_info) if get_env_info else dataset

    # ------------------------------------------------------------------ bookkeeping
    def _reset_envs(self, mask: np.ndarray | None) -> None:
        if mask is None:
            self.agent.episode_start()
        states = self.mdp.reset_all(mask)
        if mask is None:
            self._states = self._preprocess(states.copy())
            self._ep_steps[:] = 0
            self._ep_return[:] = 0.0
        else:
            fresh = self._preprocess(states[mask].copy())
            self._states = self._states.copy()
            self._states[mask] = fresh
            self._ep_steps[mask] = 0

    def state_dict(self) -> dict[str, Any]:
        """The in-flight episodes' states, step counts and returns (exact resume)."""
        return {"states": None if self._states is None else self._states.copy(),
                "ep_steps": self._ep_steps.copy(), "ep_return": self._ep_return.copy(),
                "episode_stats": list(self.episode_stats)}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self._states = None if state["states"] is None else state["states"].copy()
        self._ep_steps, self._ep_return = state["ep_steps"].copy(), state["ep_return"].copy()
        self.episode_stats = list(state["episode_stats"])

    def pop_episode_stats(self) -> list[dict[str, Any]]:
        out, self.episode_stats = self.episode_stats, []
        return out

    def reset_episodes(self) -> None:
        """Start fresh episodes at the next collect."""
        self._states = None
