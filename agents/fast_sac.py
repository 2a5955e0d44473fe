"""A fast SAC: the algorithm of MushroomRL's ``SAC``, with fused networks and optional bf16.

Same update as ``mushroom_rl.algorithms.actor_critic.SAC.fit`` (store the samples; once the
replay holds ``initial_replay_size``: if it holds more than ``warmup_transitions``, one actor step
on ``alpha * log pi - min(Q0, Q1)`` and one temperature step; then one critic step towards
``r + gamma * (min target Q(s', a') - alpha * log pi(a'|s'))`` and a Polyak update), made cheaper:

* the twin critics are one batched network (:class:`agents.batched_mlp.BatchedMLP`: weights
  ``(2, in, out)``, ``torch.baddbmm``) and the sum of their two MSE losses is one backward pass;
  since the two critics share no parameters and Adam acts element-wise, this equals
  MushroomRL's two separately fitted critics with their own Adam optimisers;
* the actor's mean and log-std networks are likewise one batched pair;
* the replay memory is preallocated numpy arrays;
* the actor step does not compute the critics' weight gradients (MushroomRL computes and
  discards them);
* the backward passes are written out (:meth:`agents.batched_mlp.BatchedMLP.backward` and the
  actor step's chain rule through the tanh-Gaussian), so an update builds no autograd graph;
  tests check every gradient against autograd;
* each Adam step is one call of the fused kernel (:func:`agents.fused_adam.adam_step`);
* with ``bf16=True`` the hidden layers run on bfloat16 copies of the weights (fast on AMX CPUs),
  while the last layers, the master weights, the Adam state and the Polyak update stay in fp32;
* with ``compile=True`` the two tensor regions of an update (the actor step's forward and
  backward passes; the soft target and the critic step's) run through ``torch.compile``, which
  fuses their small element-wise operations (and bf16's slow eager casts) into a few kernels.
  The noise is drawn outside them, so a compiled agent draws the same random numbers as an
  eager one and its parameters stay within rounding of the eager agent's (tested); compiling
  takes a few seconds on the first update and needs a C++ compiler.

With ``per_sample_temperature`` the temperature is not learned but read from each sample's
observation (:mod:`agents.temperature_slot`; Hi-QARL's adversary, the paper's equation 1), as
:class:`agents.sac.TemperatureSAC` does.
"""
from __future__ import annotations

import math

import numpy as np
import torch
from mushroom_rl.core import Agent
from mushroom_rl.policy import Policy

# BatchedMLP is also imported here for the agents saved before it had a module of its own: their
# archives name it agents.fast_sac.BatchedMLP, which unpickling looks up in this module
from agents.batched_mlp import BatchedMLP
from agents.fused_adam import adam_step, rebind
from agents.sac_config import SACConfig
from foundation.checkpoint import copy_without
from agents.temperature_slot import temperature_of

_HALF_LOG_2PI = 0.5 * math.log(2 * math.pi)


def alpha_loss_grad(log_alpha: torch.Tensor, logp: torch.Tensor, target_entropy: float
                    ) -> torch.Tensor:
    """Gradient in ``log_alpha`` of MushroomRL's temperature loss
    ``-(exp(log_alpha) * (log pi + target_entropy)).mean()``, written out (no autograd graph)."""
    with torch.no_grad():
        return -(log_alpha.exp() * (logp.detach() + target_entropy).mean())


def _compile_failure() -> type[Exception] | tuple:
    """The error torch.compile raises when its backend cannot build the kernels
    (``torch._dynamo.exc.BackendCompilerFailed``, a private class); ``()``, which matches no
    error, on a torch release without it."""
    exc = getattr(getattr(torch, "_dynamo", None), "exc", None)
    return getattr(exc, "BackendCompilerFailed", ())


def _explain_compile_failures(compiled):
    """``compiled``, whose compilation failures say which option to turn off."""
    failure = _compile_failure()

    def call(*args):
        try:
            return compiled(*args)
        except failure as err:
            raise RuntimeError("FastSAC(compile=True): torch.compile could not build its CPU "
                               "kernels (it needs a C++ compiler, e.g. g++); use "
                               f"compile=False. Cause: {err}") from err
    return call


class _FastSACPolicy(Policy):
    """Tanh-squashed Gaussian over the batched actor (what ``draw_action`` uses)."""

    def __init__(self, agent: "FastSAC"):
        self._agent = agent
        self._add_save_attr()  # rebuilt by FastSAC._post_load

    def draw_action(self, state):
        agent = self._agent
        with torch.no_grad():
            s = torch.as_tensor(np.atleast_2d(state), dtype=torch.float32)
            mu, raw_log_std = agent.actor.infer(s).unbind(0)  # _act's ops, leaner
            a, _, _ = agent._squash(mu, raw_log_std, torch.randn_like(mu))
            a = a * agent._scale + agent._centre
        out = a.numpy().astype(np.float64)
        return out[0] if np.ndim(state) == 1 else out

    def reset(self):
        pass

    def get_weights(self) -> np.ndarray:
        """The actor's parameters, flat (as MushroomRL policies give theirs)."""
        return torch.cat([p.detach().flatten() for p in self._agent.actor.parameters()]).numpy()


LEARNING_ONLY = ("critic", "target_critic", "actor_optim", "critic_optim", "alpha_optim",
                 "replay", "_compiled")
"""What FastSAC needs only to learn (left out of :meth:`FastSAC.acting_copy`)."""


class FastSAC(Agent):
    """See the module docstring; a MushroomRL ``Agent`` (``draw_action``, ``fit``, save/load)."""

    def __init__(self, mdp_info, cfg: SACConfig = SACConfig(), bf16: bool = False,
                 per_sample_temperature: bool = False, target_entropy: float | None = None,
                 compile: bool = False):
        cfg.validate()
        self.compile = bool(compile)
        obs_dim = mdp_info.observation_space.shape[0]
        act_dim = mdp_info.action_space.shape[0]
        hidden = list(cfg.hidden)
        self.cfg, self.bf16, self.per_sample_temperature = cfg, bool(bf16), per_sample_temperature
        self.actor = BatchedMLP(2, [obs_dim] + hidden + [act_dim])  # member 0: mean, 1: log-std
        self.critic = BatchedMLP(2, [obs_dim + act_dim] + hidden + [1])
        with torch.no_grad():  # output biases zero, as agents.networks.MLP starts stock SAC
            self.actor.biases[-1].zero_()
            self.critic.biases[-1].zero_()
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
        self._add_save_attr(cfg="pickle", _dims="primitive", bf16="primitive", compile="primitive",
                            per_sample_temperature="primitive",
                            actor="torch", critic="torch", target_critic="torch",
                            actor_optim="torch", critic_optim="torch", log_alpha="torch",
                            alpha_optim="torch", target_entropy="primitive", _scale="torch",
                            _centre="torch", replay_data="pickle!", last_losses="pickle")

    @property
    def replay_data(self) -> dict:
        """The filled part of the replay memory (what a full save stores)."""
        if self.replay is None:
            return None
        return {"arrays": {k: v[:self.replay_size].copy() for k, v in self.replay.items()},
                "size": self.replay_size, "idx": self._replay_idx}

    @replay_data.setter
    def replay_data(self, data: dict | None) -> None:
        """Loading: a fresh memory, filled with the saved part (None: saved without it; an
        acting copy, saved without critics, gets none)."""
        if data is None and getattr(self, "critic", None) is None:
            self.replay, self.replay_size, self._replay_idx = None, 0, 0
            return
        self._allocate_replay()
        if data is not None:
            for k, v in data["arrays"].items():
                self.replay[k][:len(v)] = v
            self.replay_size, self._replay_idx = data["size"], data["idx"]

    def _post_load(self):
        self.policy = _FastSACPolicy(self)
        # the optimisers were saved apart from the networks: point them (and their Adam
        # state) at the loaded parameters, or a loaded agent could not take a step
        for optim, net in ((self.actor_optim, self.actor), (self.critic_optim, self.critic),
                           (self.alpha_optim, None)):
            if optim is not None:  # an acting copy has no optimisers
                rebind(optim, list(net.parameters()) if net is not None else [self.log_alpha])
        self.compile = getattr(self, "compile", False)  # saves made before the option existed
        self.__dict__.pop("_compiled", None)
        self._set_precision()

    def _set_precision(self) -> None:
        for net in (self.actor, self.critic, self.target_critic):
            if net is not None:
                net.set_bf16(self.bf16)

    def acting_copy(self) -> "FastSAC":
        """A copy that acts as this agent does and cannot learn: no critics, optimisers or
        replay memory (none of them is copied on the way)."""
        copy = copy_without(self, LEARNING_ONLY)
        copy.__dict__.pop("_compiled", None)
        copy.policy = _FastSACPolicy(copy)
        return copy

    def diagnostics(self, states: np.ndarray, batch: int = 256) -> dict[str, float]:
        """Of the current policy: its entropy, -E[log pi(a|s)] over actions drawn at ``states``,
        and its temperature (the learned one, or the mean of ``states``' temperatures); the
        critics' and the actor's losses on a replay batch. Empty without a memory of 2 or more
        samples or without states. Draws from numpy's and torch's global generators."""
        if self.replay is None or self.replay_size < 2 or len(states) == 0:
            return {}
        idx = np.random.randint(self.replay_size, size=min(batch, self.replay_size))
        s, a, r, ss, ab = (torch.as_tensor(self.replay[k][idx]) for k in ("s", "a", "r", "ss", "ab"))
        now = torch.as_tensor(np.asarray(states), dtype=torch.float32)
        with torch.no_grad():
            a_next, logp_next = self._act(ss)
            q_next = self._q(self.target_critic, ss, a_next).min(dim=0).values
            target = r + self.mdp_info.gamma * (q_next - self._alpha(ss) * logp_next) * (1 - ab)
            critic = float((self._q(self.critic, s, a) - target).pow(2).mean())
            action, logp = self._act(s)
            actor = float((self._alpha(s) * logp
                           - self._q(self.critic, s, action).min(dim=0).values).mean())
            _, logp_now = self._act(now)
            temperature = float(self._alpha(now).mean())
        return {"critic_loss": critic, "actor_loss": actor, "entropy": float(-logp_now.mean()),
                "alpha": temperature}

    def _allocate_replay(self) -> None:
        n, (obs_dim, act_dim) = self.cfg.max_replay_size, self._dims
        self.replay = {"s": np.zeros((n, obs_dim), np.float32), "a": np.zeros((n, act_dim), np.float32),
                       "r": np.zeros(n, np.float32), "ss": np.zeros((n, obs_dim), np.float32),
                       "ab": np.zeros(n, np.float32)}
        self.replay_size, self._replay_idx = 0, 0

    # ------------------------------------------------------------------ networks
    def _act(self, s: torch.Tensor, log_prob: bool = True, noise: torch.Tensor | None = None):
        mu, raw_log_std = self.actor(s).unbind(0)
        noise = torch.randn_like(mu) if noise is None else noise
        a, log_std, _ = self._squash(mu, raw_log_std, noise)
        action = a * self._scale + self._centre
        if not log_prob:
            return action, None
        return action, self._log_prob(noise, log_std, a)

    def _squash(self, mu: torch.Tensor, raw_log_std: torch.Tensor, noise: torch.Tensor):
        """The tanh of the reparametrised sample (as Normal.rsample), the clamped log-std and
        its exp."""
        log_std = raw_log_std.clamp(self.cfg.log_std_min, self.cfg.log_std_max)
        std = log_std.exp()
        return torch.tanh(mu + std * noise), log_std, std

    @staticmethod
    def _log_prob(noise: torch.Tensor, log_std: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        # Normal(mu, std).log_prob(raw) = -noise^2/2 - log std - log(2 pi)/2, then the tanh Jacobian
        return (-0.5 * noise.pow(2) - log_std - _HALF_LOG_2PI).sum(dim=1) \
            - torch.log(1.0 - a.pow(2) + 1e-6).sum(dim=1)

    @staticmethod
    def _q(net: BatchedMLP, s: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        return net(torch.cat([s, a], dim=1)).squeeze(-1)  # (2, B), fp32

    def _alpha(self, s: torch.Tensor) -> torch.Tensor:
        return temperature_of(s) if self.per_sample_temperature else self.log_alpha.exp()

    # ------------------------------------------------------------------ gradients
    def _actor_terms(self, s: torch.Tensor, noise: torch.Tensor,
                     batch_actions: torch.Tensor | None = None):
        """MushroomRL's actor loss ``mean(alpha * log pi(a|s) - min(Q0, Q1)(s, a))`` for the
        reparametrised ``a`` of ``noise``: returns (loss, log pi, evaluated, the actor's
        gradients); the critics' weight gradients are never computed. With ``batch_actions`` the critics are evaluated on
        (s, batch_actions) in the same forward pass (the critic step's, whose weights the actor
        step does not change), returned as ``evaluated`` for :meth:`_critic_terms`.
        The chain rule, written out:
        a = tanh(u), u = mu + exp(l) * noise, l = clamp(raw log-std), action = a * scale + centre;
        d loss/d log pi = alpha / B, d loss/d Q_min = -1 / B (to the critic that is the min);
        d log pi/d a = 2a / (1 - a^2 + 1e-6), d a/d u = 1 - a^2, d log pi/d l = -1."""
        out, cache = self.actor.forward_cached(s)
        mu, raw_log_std = out[0], out[1]
        a, log_std, std = self._squash(mu, raw_log_std, noise)
        logp = self._log_prob(noise, log_std, a)
        x = torch.cat([s, a * self._scale + self._centre], 1)
        batch = s.shape[0]
        if batch_actions is not None:
            x = torch.cat([x, torch.cat([s, batch_actions], 1)], 0)
        q_all, q_cache = self.critic.forward_cached(x)
        evaluated = None
        if batch_actions is not None:  # rows [B, 2B) belong to the critic step
            evaluated = (q_all[:, batch:], [t[:, batch:] for t in q_cache])
            q_all, q_cache = q_all[:, :batch], [t[:, :batch] for t in q_cache]
        q, which = q_all.squeeze(-1).min(dim=0)
        alpha = self._alpha(s)
        loss = (alpha * logp - q).mean()
        g_q = torch.zeros_like(q_all).scatter_(0, which.view(1, -1, 1), -1.0 / batch)
        g_action = self.critic.backward(q_cache, g_q, weight_grads=False,
                                        input_columns=slice(s.shape[1], None))
        g_logp = (alpha / batch).reshape(-1, 1)  # (1, 1) or (B, 1)
        one_minus = 1.0 - a.pow(2)
        g_u = (g_action * self._scale + g_logp * 2.0 * a / (one_minus + 1e-6)) * one_minus
        inside = (raw_log_std >= self.cfg.log_std_min) & (raw_log_std <= self.cfg.log_std_max)
        g_log_std = (g_u * noise * std - g_logp) * inside  # the clamp passes gradient inside
        grads, _ = self.actor.gradients(cache, torch.stack([g_u, g_log_std]))
        return loss, logp, evaluated, grads

    def _critic_terms(self, s: torch.Tensor, a: torch.Tensor, target: torch.Tensor,
                      evaluated=None):
        """Sum of the two critics' MSE losses towards ``target`` and their gradients
        (d loss/d Q_i = 2 (Q_i - target) / B). ``evaluated``: the critics' forward pass on
        (s, a), if :meth:`_actor_terms` made it."""
        q_all, cache = evaluated or self.critic.forward_cached(torch.cat([s, a], dim=1))
        diff = q_all.squeeze(-1) - target
        grads, _ = self.critic.gradients(cache, (2.0 / s.shape[0] * diff).unsqueeze(-1))
        return diff.pow(2).mean(dim=1).sum(), grads

    def _critic_region(self, s, a, r, ss, ab, noise_next, evaluated=None):
        """The critic step's tensor work: the soft target
        ``r + gamma (1 - absorbing) (min target Q(s', a') - alpha log pi(a'|s'))`` with
        ``a'`` drawn from ``noise_next``, then :meth:`_critic_terms`."""
        a_next, logp_next = self._act(ss, noise=noise_next)
        q_next = self._q(self.target_critic, ss, a_next).min(dim=0).values
        q_next = (q_next - self._alpha(ss) * logp_next) * (1 - ab)
        return self._critic_terms(s, a, r + self.mdp_info.gamma * q_next, evaluated)

    def _region(self, name: str):
        """``_actor_terms`` or ``_critic_region``, through ``torch.compile`` when asked for
        (compiled once per agent and input structure, on first use; never saved)."""
        fn = getattr(self, name)
        if not self.compile:
            return fn
        compiled = self.__dict__.setdefault("_compiled", {})
        if name not in compiled:
            compiled[name] = _explain_compile_failures(torch.compile(fn, dynamic=False))
        return compiled[name]

    # ------------------------------------------------------------------ learning
    def fit(self, dataset, **info):
        self._store(dataset)
        if self.replay_size < self.cfg.initial_replay_size:
            return
        with torch.no_grad():  # every gradient is written out: no autograd graph
            self._update()

    def _update(self) -> None:
        idx = np.random.randint(self.replay_size, size=self.cfg.batch_size)
        s, a, r, ss, ab = (torch.as_tensor(self.replay[k][idx]) for k in ("s", "a", "r", "ss", "ab"))
        losses, evaluated = {}, None
        if self.replay_size > self.cfg.warmup_transitions:
            noise = torch.randn(s.shape[0], self._dims[1])
            actor_loss, logp, evaluated, grads = self._region("_actor_terms")(s, noise, a)
            self.actor.set_grads(grads)
            adam_step(self.actor_optim)
            self.actor.refresh()
            losses["actor_loss"] = float(actor_loss)
            if not self.per_sample_temperature:
                self.log_alpha.grad = alpha_loss_grad(self.log_alpha, logp, self.target_entropy)
                adam_step(self.alpha_optim)
        noise_next = torch.randn(s.shape[0], self._dims[1])  # as _act's randn_like would draw
        critic_loss, grads = self._region("_critic_region")(s, a, r, ss, ab, noise_next, evaluated)
        self.critic.set_grads(grads)  # one backward pass for both critics
        adam_step(self.critic_optim)
        self.critic.refresh()
        # Polyak, fp32 masters: target += tau (critic - target)
        for target, source in zip(self.target_critic.parameters(), self.critic.parameters()):
            target.lerp_(source, self.cfg.tau)
        self.target_critic.refresh()
        losses["critic_loss"] = float(critic_loss) / 2
        self.last_losses = losses

    def store(self, dataset) -> None:
        """Add transitions to the replay memory without a gradient step."""
        self._store(dataset)

    def _store(self, dataset) -> None:
        n = self.cfg.max_replay_size
        for s, a, r, ss, ab, _ in dataset:
            i = self._replay_idx
            self.replay["s"][i], self.replay["a"][i], self.replay["r"][i] = s, a, r
            self.replay["ss"][i], self.replay["ab"][i] = ss, float(ab)
            self._replay_idx = (i + 1) % n
            self.replay_size = min(self.replay_size + 1, n)
