"""PPO for the low-level locomotion policy: MushroomRL's ``PPO`` with the paper's Table 1 settings.

The subclass adds what Table 1 asks for and stock MushroomRL 1.10 PPO lacks: the target KL (0.03),
used as in rsl_rl to adapt the learning rate after every minibatch, and gradient-norm clipping. It
records the losses of each fit for the training log.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import torch
import torch.nn.functional as F
from mushroom_rl.algorithms.actor_critic import PPO
from mushroom_rl.policy import GaussianTorchPolicy

from agents.networks import MLP
from agents.observation_normalizer import BatchObservationNormalizer
from foundation.config import require


@dataclasses.dataclass(frozen=True)
class PPOConfig:
    """PPO hyper-parameters; Table 1 values where the paper gives them."""

    minibatch_size: int = 64
    """Table 1 'mini batch'."""
    eps_ppo: float = 0.2
    """Table 1 'ratio clipping'."""
    lam: float = 0.95
    """Table 1 'lam' (GAE lambda)."""
    target_kl: float = 0.03
    """Table 1 'target kl': before each minibatch step the learning rate is divided by 1.5 when
    the minibatch KL(old || current) exceeds 2x this and multiplied by 1.5 when it is below half
    (rsl_rl's adaptive schedule)."""
    ent_coeff: float = 0.0
    """Table 1 'entropy coefficient'."""
    n_epochs_policy: int = 2
    """Passes over each batch for the actor (not in the paper): with Table 1's 64-sample
    minibatches, 2 passes are 64 updates per batch, more than rsl_rl's 5 x 4."""
    n_epochs_critic: int = 2
    """Passes over each batch for the critic."""
    actor_lr: float = 1e-3
    """Initial actor learning rate (adapted by the KL schedule)."""
    critic_lr: float = 1e-3
    """Critic learning rate (Adam)."""
    lr_bounds: tuple[float, float] = (1e-5, 1e-3)
    """The KL schedule keeps the actor learning rate in this range (with 64-sample minibatches
    rsl_rl's upper bound of 1e-2 collapsed the policy std: docs/notes/locomotion.md)."""
    max_grad_norm: float = 1.0
    """Actor gradient-norm clip."""
    actor_hidden: tuple[int, ...] = (128, 128, 128)
    """Actor hidden layers (not in the paper). 3 x 128, not the critic's (256, 256, 128): the
    actor runs once per collection step, where its pass is the largest cost beside physics
    (docs/performance.md); the shipped policy has (256, 256, 128)."""
    critic_hidden: tuple[int, ...] = (256, 256, 128)
    """Critic hidden layers (not in the paper)."""
    activation: str = "relu"
    """Hidden activation: elu, relu or tanh (ELU is far slower than ReLU in torch's CPU build:
    docs/notes/performance.md)."""
    init_std: float = 0.8
    """Initial policy standard deviation in normalised action units."""
    normalize_observations: bool = True
    """Running mean/std normalisation of observations (saved with the policy)."""

    def validate(self) -> None:
        require(self.minibatch_size >= 1, f"minibatch_size={self.minibatch_size} must be >= 1")
        require(0 < self.eps_ppo < 1, f"eps_ppo={self.eps_ppo} must be in (0, 1)")
        require(0 <= self.lam <= 1, f"lam={self.lam} must be in [0, 1]")
        require(self.target_kl > 0, f"target_kl={self.target_kl} must be > 0")
        for name in ("actor_lr", "critic_lr"):
            value = getattr(self, name)
            require(math.isfinite(value) and value > 0,
                    f"{name}={value} must be a finite positive learning rate")
        require(self.init_std > 0, f"init_std={self.init_std} must be > 0")


class DiagonalGaussianTorchPolicy(GaussianTorchPolicy):
    """MushroomRL's Gaussian policy with its diagonal covariance used as such: the same
    distribution, log-probabilities and entropy, computed with an independent Normal instead of a
    full-covariance MultivariateNormal (cheaper sampling and log-probabilities)."""

    def distribution_t(self, state):
        mu = self._mu(state, **self._predict_params, output_tensor=True)
        return torch.distributions.Independent(
            torch.distributions.Normal(mu, torch.exp(self._log_sigma)), 1)

    def mean_t(self, state: torch.Tensor) -> torch.Tensor:
        """The mean action, calling the torch network directly (no Regressor bookkeeping)."""
        return self._mu.model.network(state)

    def draw_action(self, state):
        """A sampled action: mean and noise in one acting pass of the network (an
        :class:`agents.networks.MLP`, ``MLP.act``)."""
        # numpy's float32 cast (the same rounding as torch's), cheaper in the collection loop
        s = torch.from_numpy(np.asarray(state, dtype=np.float32))
        with torch.inference_mode():
            action = self._mu.model.network.act(s, noise_log_std=self._log_sigma)
        return action.numpy()


class KLAdaptivePPO(PPO):
    """MushroomRL PPO whose actor step size follows the target KL (Table 1). The minibatch KL of
    the two diagonal Gaussians is written out: ``torch.distributions.kl_divergence`` agrees with it
    only to float32 rounding (relative differences ~1e-6, which change the logged KL and can move
    the step-size schedule) and takes longer."""

    def __init__(self, mdp_info, policy, actor_optimizer, critic_params, n_epochs_policy,
                 batch_size, eps_ppo, lam, ent_coeff=0.0, critic_fit_params=None,
                 target_kl: float = 0.03, lr_bounds=(1e-5, 1e-2), max_grad_norm: float = 1.0):
        super().__init__(mdp_info, policy, actor_optimizer, critic_params, n_epochs_policy,
                         batch_size, eps_ppo, lam, ent_coeff, critic_fit_params)
        self._target_kl = float(target_kl)
        self._lr_bounds = tuple(lr_bounds)
        self._max_grad_norm = float(max_grad_norm)
        self.fit_stats: dict[str, float] = {}
        self._add_save_attr(_target_kl="primitive", _lr_bounds="primitive",
                            _max_grad_norm="primitive", fit_stats="pickle")

    @property
    def learning_rate(self) -> float:
        return float(self._optimizer.param_groups[0]["lr"])

    def fit(self, dataset, **info):
        super().fit(dataset, **info)
        x = np.array([sample[0] for sample in dataset], dtype=np.float32)
        # value loss after the critic fit, on this batch (for the log)
        with torch.no_grad():
            self.fit_stats["entropy"] = float(self.policy.entropy())
            self.fit_stats["policy_std"] = float(torch.exp(self.policy._log_sigma).mean())
        self.fit_stats["value_mean"] = float(np.mean(self._V(x)))

    def _update_policy(self, obs, act, adv, old_log_p):
        with torch.no_grad():
            old_mu = self.policy.mean_t(obs)
            old_sigma = torch.exp(self.policy._log_sigma)
        n = len(obs)
        batch = self._batch_size()
        losses, kls, clip_fracs = [], [], []
        for _ in range(self._n_epochs_policy()):
            perm = torch.randperm(n)
            for start in range(0, n, batch):
                idx = perm[start:start + batch]
                mu = self.policy.mean_t(obs[idx])
                sigma = torch.exp(self.policy._log_sigma)
                dist = torch.distributions.Independent(torch.distributions.Normal(mu, sigma), 1)
                log_p = dist.log_prob(act[idx])[:, None]
                with torch.no_grad():  # KL(old || current) on this minibatch, before the step (rsl_rl)
                    kl = torch.sum(torch.log(sigma / old_sigma) + (old_sigma ** 2 + (
                        old_mu[idx] - mu) ** 2) / (2 * sigma ** 2) - 0.5, dim=-1).mean().item()
                self._adapt_lr(kl)
                ratio = torch.exp(log_p - old_log_p[idx])
                clipped = torch.clamp(ratio, 1 - self._eps_ppo(), 1 + self._eps_ppo())
                loss = -torch.mean(torch.min(ratio * adv[idx], clipped * adv[idx]))
                loss = loss - self._ent_coeff() * self.policy.entropy_t(obs[idx])
                self._optimizer.zero_grad()
                loss.backward()
                torch.nn.utils.clip_grad_norm_(self.policy.parameters(), self._max_grad_norm)
                self._optimizer.step()
                losses.append(loss.item())
                kls.append(kl)
                clip_fracs.append(float(((ratio.detach() - 1).abs() > self._eps_ppo()).float().mean()))
        self.fit_stats = {"actor_loss": float(np.mean(losses)), "kl": float(np.mean(kls)),
                          "clip_fraction": float(np.mean(clip_fracs)), "lr": self.learning_rate}

    def _adapt_lr(self, kl: float) -> None:
        lr = self.learning_rate
        if kl > 2.0 * self._target_kl:
            lr = max(self._lr_bounds[0], lr / 1.5)
        elif 0.0 < kl < 0.5 * self._target_kl:
            lr = min(self._lr_bounds[1], lr * 1.5)
        for group in self._optimizer.param_groups:
            group["lr"] = lr


def build_ppo_agent(mdp_info, cfg: PPOConfig) -> KLAdaptivePPO:
    """A PPO agent for ``mdp_info`` with ``cfg``; its observation normaliser is a preprocessor."""
    cfg.validate()
    obs_shape = mdp_info.observation_space.shape
    act_shape = mdp_info.action_space.shape
    policy = DiagonalGaussianTorchPolicy(MLP, obs_shape, act_shape, std_0=cfg.init_std,
                                 hidden=cfg.actor_hidden, activation=cfg.activation,
                                 output_gain=0.01)
    critic_params = dict(network=MLP, optimizer={"class": torch.optim.Adam,
                                                 "params": {"lr": cfg.critic_lr}},
                         loss=F.mse_loss, batch_size=cfg.minibatch_size, input_shape=obs_shape,
                         output_shape=(1,), hidden=cfg.critic_hidden, activation=cfg.activation)
    agent = KLAdaptivePPO(
        mdp_info, policy, actor_optimizer={"class": torch.optim.Adam,
                                           "params": {"lr": cfg.actor_lr}},
        critic_params=critic_params, n_epochs_policy=cfg.n_epochs_policy,
        batch_size=cfg.minibatch_size, eps_ppo=cfg.eps_ppo, lam=cfg.lam,
        ent_coeff=cfg.ent_coeff, critic_fit_params={"n_epochs": cfg.n_epochs_critic},
        target_kl=cfg.target_kl, lr_bounds=cfg.lr_bounds, max_grad_norm=cfg.max_grad_norm)
    if cfg.normalize_observations:
        agent.add_preprocessor(BatchObservationNormalizer(obs_shape[0]))
    return agent
