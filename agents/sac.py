"""MushroomRL's SAC for the navigation and adversary policies, with Table 2 settings (the
``stock`` learner of :class:`agents.sac_config.SACConfig`)."""
from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from mushroom_rl.algorithms.actor_critic import SAC as MushroomSAC

from agents.networks import MLP
from agents.temperature_slot import temperature_of
from agents.sac_config import SACConfig


class SAC(MushroomSAC):
    """MushroomRL's SAC, and :meth:`store` for transitions that take no gradient step."""

    def store(self, dataset) -> None:
        """Add transitions to the replay memory without a gradient step (an episode's tail)."""
        self._replay_memory.add(dataset)

    @property
    def replay_size(self) -> int:
        """Transitions in the replay memory."""
        return self._replay_memory.size

    def diagnostics(self, states: np.ndarray, batch: int = 256) -> dict[str, float]:
        """Of the current policy: its entropy, -E[log pi(a|s)] over actions drawn at ``states``,
        and its temperature; the critics' and the actor's losses on a replay batch. Empty
        without a memory of 2 or more samples or without states. Draws from numpy's and
        torch's global generators."""
        memory = self._replay_memory
        if memory is None or memory.size < 2 or len(states) == 0:
            return {}
        with torch.no_grad():
            s, a, r, ss, ab, _ = memory.get(min(batch, memory.size))
            target = r + self.mdp_info.gamma * self._next_q(ss, ab)
            q = np.stack([self._critic_approximator.predict(s, a, idx=i) for i in range(2)])
            action, log_prob = self.policy.compute_action_and_log_prob_t(s)
            actor = float(self._loss(s, action, log_prob))
            _, log_prob_now = self.policy.compute_action_and_log_prob_t(states)
        return {"critic_loss": float(np.mean((q - target[None]) ** 2)), "actor_loss": actor,
                "entropy": float(-log_prob_now.mean()), "alpha": self._temperature(states)}

    def _temperature(self, states: np.ndarray) -> float:
        return float(self._log_alpha.detach().exp())


class TemperatureSAC(SAC):
    """SAC whose entropy temperature is not learned but read, per sample, from the observation's
    temperature slot (:mod:`agents.temperature_slot`): Hi-QARL's adversary, the per-sample
    temperature of the paper's equation 1. Each replay sample carries the temperature of its
    episode, used in the actor loss and in the soft target."""

    def _loss(self, state, action_new, log_prob):
        q_0 = self._critic_approximator(state, action_new, output_tensor=True, idx=0)
        q_1 = self._critic_approximator(state, action_new, output_tensor=True, idx=1)
        alpha = torch.as_tensor(temperature_of(np.asarray(state)), dtype=torch.float32)
        return (alpha * log_prob - torch.min(q_0, q_1)).mean()

    def _next_q(self, next_state, absorbing):
        a, log_prob_next = self.policy.compute_action_and_log_prob(next_state)
        q = self._target_critic_approximator.predict(next_state, a, prediction="min")
        q = q - temperature_of(np.asarray(next_state)) * log_prob_next
        return q * (1 - absorbing)

    def _update_alpha(self, log_prob):
        pass  # the temperature comes with the samples

    def _temperature(self, states: np.ndarray) -> float:
        return float(np.mean(temperature_of(np.asarray(states))))


def build_stock_sac(mdp_info, cfg: SACConfig, per_sample_temperature: bool = False) -> SAC:
    """MushroomRL SAC for ``mdp_info`` (its gamma is the per-decision discount); with
    ``per_sample_temperature`` a :class:`TemperatureSAC` (alpha read from the observation's temperature slot)."""
    cfg.validate()
    obs, act = mdp_info.observation_space.shape, mdp_info.action_space.shape
    actor = dict(network=MLP, input_shape=obs, output_shape=act, hidden=cfg.hidden,
                 activation="relu")
    critic = dict(network=MLP, input_shape=(obs[0] + act[0],), output_shape=(1,),
                  hidden=cfg.hidden, activation="relu", squeeze_output=True,
                  optimizer={"class": torch.optim.Adam, "params": {"lr": cfg.critic_lr}},
                  loss=F.mse_loss)
    cls = TemperatureSAC if per_sample_temperature else SAC
    return cls(mdp_info, actor_mu_params=dict(actor), actor_sigma_params=dict(actor),
               actor_optimizer={"class": torch.optim.Adam, "params": {"lr": cfg.actor_lr}},
               critic_params=critic, batch_size=cfg.batch_size,
               initial_replay_size=cfg.initial_replay_size, max_replay_size=cfg.max_replay_size,
               warmup_transitions=cfg.warmup_transitions, tau=cfg.tau, lr_alpha=cfg.lr_alpha,
               log_std_min=cfg.log_std_min, log_std_max=cfg.log_std_max)
