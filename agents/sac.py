"""SAC for the navigation and adversary policies: MushroomRL's ``SAC`` with Table 2 settings."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import torch
import torch.nn.functional as F
from mushroom_rl.algorithms.actor_critic import SAC as MushroomSAC

from agents.networks import MLP
from agents.temperature_slot import temperature_of
from foundation.config import require


@dataclasses.dataclass(frozen=True)
class SACConfig:
    """SAC hyper-parameters; Table 2 values where the paper gives them."""

    batch_size: int = 256
    """Table 2 'batch'."""
    max_replay_size: int = 1_000_000
    """Table 2 'max replay buffer'."""
    warmup_transitions: int = 3000
    """Table 2 'warmup transitions': the actor is trained once this many are stored."""
    initial_replay_size: int = 1000
    """Transitions stored before the critic starts fitting (not in the paper)."""
    tau: float = 0.005
    """Table 2 Polyak coefficient."""
    lr_alpha: float = 3e-4
    """Table 2 'learning rate entropy' (the temperature is learned: Table 2 'learned entropy')."""
    actor_lr: float = 3e-4
    """Table 2 'learning rate policy'."""
    critic_lr: float = 3e-4
    """Table 2 'learning rate critic'."""
    log_std_min: float = -20.0
    """Table 2 policy log-std bounds."""
    log_std_max: float = 2.0
    """Table 2 policy log-std bounds."""
    hidden: tuple[int, ...] = (256, 256)
    """Hidden layers of actor and critics (not in the paper)."""

    def validate(self) -> None:
        require(self.batch_size >= 1, f"batch_size={self.batch_size} must be >= 1")
        require(1 <= self.initial_replay_size <= self.max_replay_size,
                "initial_replay_size must be in [1, max_replay_size]")
        require(0 < self.tau <= 1, f"tau={self.tau} must be in (0, 1]")
        require(self.log_std_min < self.log_std_max, "log_std_min must be < log_std_max")
        for name in ("actor_lr", "critic_lr", "lr_alpha"):
            value = getattr(self, name)
            require(math.isfinite(value) and value > 0,
                    f"{name}={value} must be a finite positive learning rate")


class SAC(MushroomSAC):
    """MushroomRL's SAC, and :meth:`store` for transitions that take no gradient step."""

    def store(self, dataset) -> None:
        """Add transitions to the replay memory without a gradient step (an episode's tail)."""
        self._replay_memory.add(dataset)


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


def build_sac(mdp_info, cfg: SACConfig, per_sample_temperature: bool = False) -> SAC:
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
