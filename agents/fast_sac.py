"""A fast SAC: the algorithm of MushroomRL's ``SAC``, with fused networks and optional bf16.

Same update as ``mushroom_rl.algorithms.actor_critic.SAC.fit`` (store the samples; once the
replay holds ``initial_replay_size``: if it holds more than ``warmup_transitions``, one actor step
on ``alpha * log pi - min(Q0, Q1)`` and one temperature step; then one critic step towards
``r + gamma * (min target Q(s', a') - alpha * log pi(a'|s'))`` and a Polyak update), made cheaper:

* the twin critics are one batched network (weights ``(2, in, out)``, ``torch.baddbmm``) and the
  sum of their two MSE losses is one backward pass; since the two critics share no parameters and
  Adam acts element-wise, this equals MushroomRL's two separately fitted critics with their own
  Adam optimisers;
* the actor's mean and log-std networks are likewise one batched pair;
* the replay memory is preallocated numpy arrays;
* the actor step does not compute the critics' weight gradients (MushroomRL computes and
  discards them);
* with ``bf16=True`` the hidden layers run on bfloat16 copies of the weights (fast on AMX CPUs),
  while the last layers, the master weights, the Adam state and the Polyak update stay in fp32.

With ``per_sample_temperature`` the temperature is not learned but read from the last entry of
each sample's observation (Hi-QARL's adversary), as :class:`agents.sac.TemperatureSAC` does.
"""
from __future__ import annotations

import math

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F
from mushroom_rl.core import Agent
from mushroom_rl.policy import Policy

from agents.sac import SACConfig


_HALF_LOG_2PI = 0.5 * math.log(2 * math.pi)


class BatchedMLP(nn.Module):
    """``n`` independent ReLU MLPs evaluated as one: input (B, in) or (n, B, in) -> (n, B, out).

    The parameters are fp32 masters. With :meth:`set_bf16`, the hidden layers run on bfloat16
    copies of them (refreshed by :meth:`refresh` after every optimiser step; their gradients are
    moved onto the fp32 masters by :meth:`sync_grads`), so the matrix products use the CPU's
    bf16 units without a cast per call; the last layer always runs in fp32 on its master weights.
    """

    def __init__(self, n: int, sizes: list[int]):
        super().__init__()
        self.n = n
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for a, b in zip(sizes[:-1], sizes[1:]):
            w = torch.empty(n, a, b)
            for i in range(n):  # nn.Linear's default initialisation, per member
                nn.init.kaiming_uniform_(w[i].T, a=math.sqrt(5))
            bound = 1 / math.sqrt(a)
            self.weights.append(nn.Parameter(w))
            self.biases.append(nn.Parameter(torch.empty(n, 1, b).uniform_(-bound, bound)))
        self.bf16 = False
        self._shadow: list[tuple[torch.Tensor, torch.Tensor]] = []

    def set_bf16(self, enabled: bool) -> None:
        self.bf16 = bool(enabled)
        self.refresh()

    def refresh(self) -> None:
        """Copy the hidden layers' fp32 masters into their bf16 shadows (one fused copy)."""
        if not self.bf16:
            self._shadow = []
            return
        masters = [t for w, b in zip(self.weights[:-1], self.biases[:-1]) for t in (w, b)]
        if not self._shadow:
            self._shadow = [(w.detach().to(torch.bfloat16).requires_grad_(w.requires_grad),
                             b.detach().to(torch.bfloat16).requires_grad_(b.requires_grad))
                            for w, b in zip(self.weights[:-1], self.biases[:-1])]
            return
        with torch.no_grad():
            torch._foreach_copy_([t for pair in self._shadow for t in pair], masters)

    def sync_grads(self) -> None:
        """Move the shadows' gradients onto the fp32 masters (after a backward pass)."""
        for (w, b), (ws, bs) in zip(zip(self.weights[:-1], self.biases[:-1]), self._shadow):
            for master, shadow in ((w, ws), (b, bs)):
                if shadow.grad is not None:
                    master.grad = shadow.grad.float()
                    shadow.grad = None

    def requires_grad_(self, requires_grad: bool = True):
        super().requires_grad_(requires_grad)
        for ws, bs in self._shadow:
            ws.requires_grad_(requires_grad)
            bs.requires_grad_(requires_grad)
        return self

    def forward(self, x: torch.Tensor, detached: bool = False) -> torch.Tensor:
        """``detached``: gradients flow to ``x`` only, never to the weights."""
        if x.dim() == 2:
            x = x.unsqueeze(0).expand(self.n, -1, -1)
        hidden = self._shadow if self.bf16 else list(zip(self.weights[:-1], self.biases[:-1]))
        last_w, last_b = self.weights[-1], self.biases[-1]
        if detached:
            hidden = [(w.detach(), b.detach()) for w, b in hidden]
            last_w, last_b = last_w.detach(), last_b.detach()
        if self.bf16:
            x = x.to(torch.bfloat16)
        for w, b in hidden:
            x = torch.relu(torch.baddbmm(b, x, w))
        return torch.baddbmm(last_b, x.float(), last_w)  # fp32 last layer


def alpha_loss_grad(log_alpha: torch.Tensor, logp: torch.Tensor, target_entropy: float
                    ) -> torch.Tensor:
    """Gradient in ``log_alpha`` of MushroomRL's temperature loss
    ``-(exp(log_alpha) * (log pi + target_entropy)).mean()``, written out (no autograd graph)."""
    with torch.no_grad():
        return -(log_alpha.exp() * (logp.detach() + target_entropy).mean())


def _clear_grads(optimizer: torch.optim.Optimizer) -> None:
    """``optimizer.zero_grad()`` (set to None) without its per-call bookkeeping."""
    for group in optimizer.param_groups:
        for p in group["params"]:
            p.grad = None


class _FastSACPolicy(Policy):
    """Tanh-squashed Gaussian over the batched actor (what ``draw_action`` uses)."""

    def __init__(self, agent: "FastSAC"):
        self._agent = agent
        self._add_save_attr()  # rebuilt by FastSAC._post_load

    def draw_action(self, state):
        with torch.no_grad():
            s = torch.as_tensor(np.atleast_2d(state), dtype=torch.float32)
            a, _ = self._agent._act(s, log_prob=False)
        out = a.numpy().astype(np.float64)
        return out[0] if np.ndim(state) == 1 else out

    def reset(self):
        pass


class FastSAC(Agent):
    """See the module docstring; a MushroomRL ``Agent`` (``draw_action``, ``fit``, save/load)."""

    def __init__(self, mdp_info, cfg: SACConfig = SACConfig(), bf16: bool = False,
                 per_sample_temperature: bool = False, target_entropy: float | None = None):
        cfg.validate()
        obs_dim = mdp_info.observation_space.shape[0]
        act_dim = mdp_info.action_space.shape[0]
        hidden = list(cfg.hidden)
        self.cfg, self.bf16, self.per_sample_temperature = cfg, bool(bf16), per_sample_temperature
        self.actor = BatchedMLP(2, [obs_dim] + hidden + [act_dim])  # member 0: mean, 1: log-std
        self.critic = BatchedMLP(2, [obs_dim + act_dim] + hidden + [1])
        self.target_critic = BatchedMLP(2, [obs_dim + act_dim] + hidden + [1])
        self.target_critic.load_state_dict(self.critic.state_dict())
        self.target_critic.requires_grad_(False)
        self._set_precision()
        adam = dict(fused=True)  # one kernel per optimiser step (same update as Adam)
        self.actor_optim = torch.optim.Adam(self.actor.parameters(), lr=cfg.actor_lr, **adam)
        self.critic_optim = torch.optim.Adam(self.critic.parameters(), lr=cfg.critic_lr, **adam)
        self.log_alpha = torch.zeros((), requires_grad=True)
        self.alpha_optim = torch.optim.Adam([self.log_alpha], lr=cfg.lr_alpha, **adam)
        self.target_entropy = float(-act_dim if target_entropy is None else target_entropy)
        low, high = mdp_info.action_space.low, mdp_info.action_space.high
        self._scale = torch.as_tensor(0.5 * (high - low), dtype=torch.float32)
        self._centre = torch.as_tensor(0.5 * (high + low), dtype=torch.float32)
        self._dims = (obs_dim, act_dim)
        self._allocate_replay()
        self.last_losses: dict[str, float] = {}
        super().__init__(mdp_info, _FastSACPolicy(self))
        self._add_save_attr(cfg="pickle", _dims="primitive", bf16="primitive", per_sample_temperature="primitive",
                            actor="torch", critic="torch", target_critic="torch",
                            actor_optim="torch", critic_optim="torch", log_alpha="torch",
                            alpha_optim="torch", target_entropy="primitive", _scale="torch",
                            _centre="torch", replay_data="pickle!", last_losses="pickle")

    @property
    def replay_data(self) -> dict:
        """The filled part of the replay memory (what a full save stores)."""
        return {"arrays": {k: v[:self.replay_size].copy() for k, v in self.replay.items()},
                "size": self.replay_size, "idx": self._replay_idx}

    @replay_data.setter
    def replay_data(self, data: dict | None) -> None:
        """Loading: a fresh memory, filled with the saved part (None: saved without it)."""
        self._allocate_replay()
        if data is not None:
            for k, v in data["arrays"].items():
                self.replay[k][:len(v)] = v
            self.replay_size, self._replay_idx = data["size"], data["idx"]

    def _post_load(self):
        self.policy = _FastSACPolicy(self)
        self._set_precision()

    def _set_precision(self) -> None:
        for net in (self.actor, self.critic, self.target_critic):
            net.set_bf16(self.bf16)

    def _allocate_replay(self) -> None:
        n, (obs_dim, act_dim) = self.cfg.max_replay_size, self._dims
        self.replay = {"s": np.zeros((n, obs_dim), np.float32), "a": np.zeros((n, act_dim), np.float32),
                       "r": np.zeros(n, np.float32), "ss": np.zeros((n, obs_dim), np.float32),
                       "ab": np.zeros(n, np.float32)}
        self.replay_size, self._replay_idx = 0, 0

    # ------------------------------------------------------------------ networks
    def _act(self, s: torch.Tensor, log_prob: bool = True):
        out = self.actor(s)
        mu, log_std = out[0], out[1]
        log_std = log_std.clamp(self.cfg.log_std_min, self.cfg.log_std_max)
        noise = torch.randn_like(mu)
        raw = mu + log_std.exp() * noise  # reparametrised sample, as Normal.rsample
        a = torch.tanh(raw)
        action = a * self._scale + self._centre
        if not log_prob:
            return action, None
        # Normal(mu, std).log_prob(raw) = -noise^2/2 - log std - log(2 pi)/2, then the tanh Jacobian
        logp = (-0.5 * noise.pow(2) - log_std - _HALF_LOG_2PI).sum(dim=1) \
            - torch.log(1.0 - a.pow(2) + 1e-6).sum(dim=1)
        return action, logp

    @staticmethod
    def _q(net: BatchedMLP, s: torch.Tensor, a: torch.Tensor, detached: bool = False
           ) -> torch.Tensor:
        return net(torch.cat([s, a], dim=1), detached).squeeze(-1)  # (2, B), fp32

    def _alpha(self, s: torch.Tensor) -> torch.Tensor:
        return s[:, -1] if self.per_sample_temperature else self.log_alpha.exp()

    # ------------------------------------------------------------------ learning
    def fit(self, dataset, **info):
        self._store(dataset)
        if self.replay_size < self.cfg.initial_replay_size:
            return
        idx = np.random.randint(self.replay_size, size=self.cfg.batch_size)
        s, a, r, ss, ab = (torch.as_tensor(self.replay[k][idx]) for k in ("s", "a", "r", "ss", "ab"))
        losses = {}
        if self.replay_size > self.cfg.warmup_transitions:
            a_new, logp = self._act(s)
            # MushroomRL discards the critics' weight gradients of this loss: never compute them
            q = self._q(self.critic, s, a_new, detached=True).min(dim=0).values
            actor_loss = (self._alpha(s).detach() * logp - q).mean()
            _clear_grads(self.actor_optim)
            actor_loss.backward()
            self.actor.sync_grads()
            self.actor_optim.step()
            self.actor.refresh()
            losses["actor_loss"] = float(actor_loss.detach())
            if not self.per_sample_temperature:
                self.log_alpha.grad = alpha_loss_grad(self.log_alpha, logp, self.target_entropy)
                self.alpha_optim.step()
        with torch.no_grad():
            a_next, logp_next = self._act(ss)
            q_next = self._q(self.target_critic, ss, a_next).min(dim=0).values
            q_next = (q_next - self._alpha(ss) * logp_next) * (1 - ab)
            target = r + self.mdp_info.gamma * q_next
        q = self._q(self.critic, s, a)
        critic_loss = F.mse_loss(q[0], target) + F.mse_loss(q[1], target)  # one backward, two critics
        _clear_grads(self.critic_optim)
        critic_loss.backward()
        self.critic.sync_grads()
        self.critic_optim.step()
        self.critic.refresh()
        with torch.no_grad():  # Polyak, fp32 masters: target += tau (critic - target)
            torch._foreach_lerp_(list(self.target_critic.parameters()),
                                 list(self.critic.parameters()), self.cfg.tau)
        self.target_critic.refresh()
        losses["critic_loss"] = float(critic_loss.detach()) / 2
        self.last_losses = losses

    def _store(self, dataset) -> None:
        n = self.cfg.max_replay_size
        for s, a, r, ss, ab, _ in dataset:
            i = self._replay_idx
            self.replay["s"][i], self.replay["a"][i], self.replay["r"][i] = s, a, r
            self.replay["ss"][i], self.replay["ab"][i] = ss, float(ab)
            self._replay_idx = (i + 1) % n
            self.replay_size = min(self.replay_size + 1, n)
