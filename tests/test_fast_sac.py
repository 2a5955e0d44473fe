"""FastSAC: fused critics equal two separate ones; it learns; save/load; bf16; temperatures."""
import io
import zipfile

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from mushroom_rl.core import MDPInfo
from mushroom_rl.utils.spaces import Box

from agents.batched_mlp import BatchedMLP
from agents.fast_sac import FastSAC
from agents.networks import MLP
from agents.sac_config import SACConfig
from foundation.checkpoint import agent_from_bytes, agent_to_bytes, load_saved_agent
from foundation.paths import RUNS_DIR


def test_batched_critic_equals_two_separate_networks_and_their_gradients():
    torch.manual_seed(0)
    fused = BatchedMLP(2, [5, 16, 16, 1])
    nets = [MLP((5,), (1,), hidden=(16, 16), activation="relu") for _ in range(2)]
    with torch.no_grad():
        for i, net in enumerate(nets):
            linears = [m for m in net.body if isinstance(m, torch.nn.Linear)] + [net.out]
            for layer, w, b in zip(linears, fused.weights, fused.biases):
                layer.weight.copy_(w[i].T)
                layer.bias.copy_(b[i, 0])
    x, target = torch.randn(7, 5), torch.randn(7)
    q = fused(x).squeeze(-1)
    loss = torch.nn.functional.mse_loss(q[0], target) + torch.nn.functional.mse_loss(q[1], target)
    loss.backward()
    for i, net in enumerate(nets):
        out = net(x).squeeze(-1)
        assert torch.allclose(out, q[i], atol=1e-6)
        torch.nn.functional.mse_loss(out, target).backward()  # each critic on its own
        assert torch.allclose(net.out.weight.grad, fused.weights[-1].grad[i].T, atol=1e-6)
        assert torch.allclose(net.body[0].weight.grad, fused.weights[0].grad[i].T, atol=1e-6)


def autograd_grads(net: BatchedMLP, x: torch.Tensor, grad_out: torch.Tensor):
    """Reference: autograd through the fp32 forward pass."""
    x = x.clone().requires_grad_(True)
    (net(x) * grad_out).sum().backward()
    grads = [p.grad.clone() for p in net.parameters()]
    net.zero_grad(set_to_none=True)
    return grads, x.grad


def test_written_out_backward_equals_autograd():
    torch.manual_seed(0)
    net = BatchedMLP(2, [5, 16, 12, 3])
    x, grad_out = torch.randn(7, 5), torch.randn(2, 7, 3)
    ref_grads, ref_x = autograd_grads(net, x, grad_out)
    with torch.no_grad():
        out, cache = net.forward_cached(x)
        g_cols = net.backward(cache, grad_out, input_columns=slice(3, None))
    assert torch.allclose(out, net(x))
    for p, ref in zip(net.parameters(), ref_grads):
        assert p.grad.shape == ref.shape and torch.allclose(p.grad, ref, atol=1e-6)
    assert torch.allclose(g_cols, ref_x[:, 3:], atol=1e-6)  # summed over the two members


def test_bf16_shadows_carry_gradients_to_fp32_masters():
    torch.manual_seed(0)
    net = BatchedMLP(2, [5, 32, 32, 1])
    ref = BatchedMLP(2, [5, 32, 32, 1])
    ref.load_state_dict(net.state_dict())
    net.set_bf16(True)
    x, grad_out = torch.randn(64, 5), torch.rand(2, 64, 1) + 0.5  # same-sign: no cancellation
    ref_grads, _ = autograd_grads(ref, x, grad_out)
    with torch.no_grad():
        out, cache = net.forward_cached(x)
        g_x = net.backward(cache, grad_out, input_columns=slice(0, None))
    assert out.dtype == torch.float32 and net._shadow[0][0].dtype == torch.bfloat16
    assert torch.allclose(out, ref(x), atol=0.05)
    for p, q in zip(net.parameters(), ref_grads):
        assert p.dtype == torch.float32 and p.grad.dtype == torch.float32
        assert (p.grad - q).norm() / q.norm() < 0.05  # bf16: ~3 significant digits
    # exactly what autograd computes through the same bf16 hidden layers and fp32 last layer
    hidden = [(w.detach().bfloat16().requires_grad_(), b.detach().bfloat16().requires_grad_())
              for w, b in zip(ref.weights[:-1], ref.biases[:-1])]
    x = x.clone().requires_grad_(True)
    h = x.unsqueeze(0).expand(2, -1, -1).bfloat16()
    for w, b in hidden:
        h = torch.relu(torch.baddbmm(b, h, w))
    (torch.baddbmm(ref.biases[-1], h.float(), ref.weights[-1]) * grad_out).sum().backward()
    bf16_autograd = [w.grad for w, _ in hidden] + [ref.weights[-1].grad] + \
        [b.grad for _, b in hidden] + [ref.biases[-1].grad]
    for p, q in zip(net.parameters(), bf16_autograd):
        assert torch.equal(p.grad, q.float())
    assert torch.equal(g_x, x.grad)
    with torch.no_grad():
        net.weights[0].add_(1.0)
    net.refresh()
    assert torch.allclose(net._shadow[0][0].float(), net.weights[0], atol=0.05)


@pytest.mark.parametrize("per_sample_temperature", [False, True])
def test_actor_and_critic_gradients_equal_autograd_of_the_sac_losses(per_sample_temperature):
    torch.manual_seed(3)
    info = MDPInfo(Box(-np.ones(4), np.ones(4)), Box(-2 * np.ones(2), np.ones(2)), 0.9, 5)
    cfg = SACConfig(hidden=(16, 16), log_std_min=-0.5, log_std_max=0.3)  # some clamped
    agent = FastSAC(info, cfg, per_sample_temperature=per_sample_temperature)
    with torch.no_grad():
        agent.log_alpha.fill_(-0.4)
        agent.actor.biases[-1][1].add_(torch.tensor([-1.0, 1.0]))  # push log-stds past the bounds
    s, noise = torch.rand(32, 4) + 0.05, torch.randn(32, 2)
    # reference: the losses as MushroomRL's SAC writes them, differentiated by autograd
    mu, log_std = agent.actor(s).unbind(0)
    assert (log_std < cfg.log_std_min).any() and (log_std > cfg.log_std_max).any()
    dist = torch.distributions.Normal(mu, log_std.clamp(cfg.log_std_min, cfg.log_std_max).exp())
    raw = dist.mean + dist.stddev * noise
    a = torch.tanh(raw)
    logp = dist.log_prob(raw).sum(1) - torch.log(1 - a.pow(2) + 1e-6).sum(1)
    action = a * agent._scale + agent._centre
    q = agent.critic(torch.cat([s, action], 1)).squeeze(-1).min(0).values
    alpha = s[:, -1] if per_sample_temperature else agent.log_alpha.exp().detach()
    ref_loss = (alpha * logp - q).mean()
    ref_loss.backward()
    ref_actor = [p.grad.clone() for p in agent.actor.parameters()]
    agent.actor.zero_grad(set_to_none=True)
    agent.critic.zero_grad(set_to_none=True)
    with torch.no_grad():
        loss, my_logp, _, grads = agent._actor_terms(s, noise)
        agent.actor.set_grads(grads)
    assert torch.allclose(loss, ref_loss.detach()) and torch.allclose(my_logp, logp.detach())
    for p, ref in zip(agent.actor.parameters(), ref_actor):
        assert torch.allclose(p.grad, ref, atol=1e-6, rtol=1e-4)
    assert all(p.grad is None for p in agent.critic.parameters())  # never the critics'
    # the critic step: both MSE losses towards one target
    a_batch, target = torch.rand(32, 2) * 3 - 2, torch.randn(32)
    q_all = agent.critic(torch.cat([s, a_batch], 1)).squeeze(-1)
    ref_loss = F.mse_loss(q_all[0], target) + F.mse_loss(q_all[1], target)
    ref_loss.backward()
    ref_critic = [p.grad.clone() for p in agent.critic.parameters()]
    with torch.no_grad():
        loss, grads = agent._critic_terms(s, a_batch, target)
        agent.critic.set_grads(grads)
    assert torch.allclose(loss, ref_loss.detach())
    for p, ref in zip(agent.critic.parameters(), ref_critic):
        assert torch.allclose(p.grad, ref, atol=1e-6, rtol=1e-4)
    # the same, with (s, a_batch) evaluated in the actor step's critic forward pass
    agent.critic.zero_grad(set_to_none=True)
    with torch.no_grad():
        *_, evaluated, grads = agent._actor_terms(s, noise, batch_actions=a_batch)
        agent.actor.set_grads(grads)
    assert all(p.grad is None for p in agent.critic.parameters())
    for p, ref in zip(agent.actor.parameters(), ref_actor):
        assert torch.allclose(p.grad, ref, atol=1e-6, rtol=1e-4)
    with torch.no_grad():
        loss, grads = agent._critic_terms(s, a_batch, target, evaluated)
        agent.critic.set_grads(grads)
    assert torch.allclose(loss, ref_loss.detach())
    for p, ref in zip(agent.critic.parameters(), ref_critic):
        assert torch.allclose(p.grad, ref, atol=1e-6, rtol=1e-4)


def test_adam_step_equals_the_optimiser_step():
    """adam_step's own path (the functional Adam on the optimiser's state, taken from the second
    step on) moves the parameters and the step counts bit for bit as ``Adam.step`` does."""
    from agents.fused_adam import adam_step
    torch.manual_seed(0)
    params = [torch.nn.Parameter(torch.randn(3, 4)), torch.nn.Parameter(torch.randn(4))]
    twins = [torch.nn.Parameter(p.detach().clone()) for p in params]
    ours = torch.optim.Adam(params, lr=1e-2, fused=True)
    theirs = torch.optim.Adam(twins, lr=1e-2, fused=True)
    for step in range(4):
        grads = [torch.randn_like(p) for p in params]
        for p, q, g in zip(params, twins, grads):
            p.grad, q.grad = g.clone(), g.clone()
        adam_step(ours)
        if step == 0:  # the state exists now: from here on Optimizer.step is not called
            ours.step = lambda *args, **kwargs: pytest.fail("adam_step called Optimizer.step")
        theirs.step()
        for p, q in zip(params, twins):
            assert torch.equal(p, q)
    assert all(torch.equal(ours.state[p]["step"], theirs.state[q]["step"])
               for p, q in zip(params, twins))


def test_a_compile_failure_names_the_option_to_turn_off():
    """The backend's failure (a private torch class: this fails on a release without it, where
    such failures pass through unexplained) becomes one error naming compile=False; other
    errors pass through."""
    from agents.fast_sac import _compile_failure, _explain_compile_failures
    import torch._dynamo.exc
    failure = _compile_failure()
    assert failure is torch._dynamo.exc.BackendCompilerFailed

    def fails(err):
        def compiled(*args):
            raise err
        return _explain_compile_failures(compiled)
    with pytest.raises(RuntimeError, match="use compile=False"):
        fails(failure(None, RuntimeError("no C++ compiler"), None))(1)
    with pytest.raises(ValueError, match="unrelated"):
        fails(ValueError("unrelated"))(1)


def bandit_info():
    return MDPInfo(Box(-np.ones(2), np.ones(2)), Box(-np.ones(1), np.ones(1)), 0.5, 1)


@pytest.mark.parametrize("bf16", [False, True])
def test_learns_a_one_step_task(bf16):
    # reward -(a - s0)^2 with a random state: the optimal action is a = s0
    torch.manual_seed(0)
    np.random.seed(0)
    cfg = SACConfig(batch_size=64, initial_replay_size=64, warmup_transitions=64, hidden=(32, 32),
                    actor_lr=3e-3, critic_lr=3e-3, lr_alpha=3e-3)
    agent = FastSAC(bandit_info(), cfg, bf16=bf16)
    rng = np.random.default_rng(0)
    for _ in range(1500):
        s = rng.uniform(-0.8, 0.8, 2)
        a = agent.draw_action(s)
        agent.fit([(s, a, -float((a[0] - s[0]) ** 2), s, True, True)])
    states = rng.uniform(-0.8, 0.8, (200, 2))
    errors = [abs(agent.draw_action(s)[0] - s[0]) for s in states]
    assert np.mean(errors) < 0.2
    assert "critic_loss" in agent.last_losses and "actor_loss" in agent.last_losses


def test_save_load_round_trip():
    torch.manual_seed(0)
    agent = FastSAC(bandit_info(), SACConfig(batch_size=4, initial_replay_size=4,
                                             warmup_transitions=4, hidden=(8,)))
    for i in range(10):
        s = np.array([0.1 * i, 0.0])
        agent.fit([(s, np.array([0.2]), 1.0, s, False, False)])
    loaded = agent_from_bytes(agent_to_bytes(agent))
    assert loaded.replay_size == 10 and np.array_equal(loaded.replay["s"][:10], agent.replay["s"][:10])
    for p, q in zip(agent.actor.parameters(), loaded.actor.parameters()):
        assert torch.equal(p, q)
    torch.manual_seed(5)
    a = agent.draw_action(np.zeros(2))
    torch.manual_seed(5)
    assert np.array_equal(a, loaded.draw_action(np.zeros(2)))
    light = agent_from_bytes(agent_to_bytes(agent, full_save=False))
    assert light.replay_size == 0
    # a loaded agent goes on learning exactly as the saved one (optimisers and their state
    # follow the loaded parameters)
    for learner in (agent, loaded):
        torch.manual_seed(7)
        np.random.seed(7)
        for i in range(5):
            s = np.array([0.0, 0.1 * i])
            learner.fit([(s, np.array([-0.3]), 0.5, s, False, False)])
    for net in ("actor", "critic", "target_critic"):
        for p, q in zip(getattr(agent, net).parameters(), getattr(loaded, net).parameters()):
            assert torch.equal(p, q)
    assert torch.equal(agent.log_alpha, loaded.log_alpha)
    assert not torch.equal(agent.log_alpha, torch.zeros(()))  # the temperature did move


def test_per_sample_temperature_is_not_learned():
    agent = FastSAC(bandit_info(), SACConfig(batch_size=4, initial_replay_size=4,
                                             warmup_transitions=4, hidden=(8,)),
                    per_sample_temperature=True)
    before = agent.log_alpha.item()
    for i in range(12):
        s = np.array([0.0, 0.05])  # last entry: the temperature
        agent.fit([(s, np.array([0.2]), 1.0, s, False, False)])
    assert agent.log_alpha.item() == before
    assert torch.allclose(agent._alpha(torch.tensor([[0.0, 0.05]])), torch.tensor([0.05]))


def test_written_out_temperature_gradient_equals_autograd():
    from agents.fast_sac import alpha_loss_grad
    torch.manual_seed(1)
    log_alpha = torch.tensor(-0.7, requires_grad=True)
    logp = torch.randn(256) * 2
    loss = -(log_alpha.exp() * (logp + (-3.0))).mean()  # MushroomRL SAC._update_alpha's loss
    loss.backward()
    assert torch.allclose(alpha_loss_grad(log_alpha.detach(), logp, -3.0), log_alpha.grad)


@pytest.mark.parametrize("bf16", [False, True])
def test_compiled_update_follows_the_eager_one(bf16):
    """compile=True runs the same update through torch.compile: the same noise is drawn and
    the parameters stay within rounding of the eager agent's, through the warm-up (critic
    only) and the actor phase; a save/load keeps the option and compiles afresh."""
    cfg = SACConfig(batch_size=32, initial_replay_size=16, warmup_transitions=24, hidden=(16, 16))
    info = MDPInfo(Box(-np.ones(4), np.ones(4)), Box(-np.ones(2), np.ones(2)), 0.9, 5)
    rng = np.random.default_rng(0)
    data = [(rng.uniform(-1, 1, 4), rng.uniform(-1, 1, 2), float(rng.standard_normal()),
             rng.uniform(-1, 1, 4), bool(rng.random() < 0.1), False) for _ in range(40)]

    def flat(agent):
        return torch.cat([p.detach().flatten() for net in (agent.actor, agent.critic)
                          for p in net.parameters()] + [agent.log_alpha.detach()[None]])

    params, streams = [], []
    for compile_ in (False, True):
        torch.manual_seed(0)
        np.random.seed(0)
        agent = FastSAC(info, cfg, bf16=bf16, compile=compile_)
        initial = flat(agent)
        for sample in data:
            agent.fit([sample])
        params.append(flat(agent))
        streams.append(torch.randn(3))  # the random stream was drawn the same way
    assert torch.equal(streams[0], streams[1])
    assert not torch.allclose(params[1], initial)  # it did learn something
    assert torch.allclose(params[0], params[1], atol=1e-5, rtol=1e-4)
    loaded = agent_from_bytes(agent_to_bytes(agent))
    assert loaded.compile and "_compiled" not in loaded.__dict__
    loaded.fit([data[0]])
    assert set(loaded.__dict__["_compiled"]) == {"_actor_terms", "_critic_region"}


def _copy_mlp_into_member(net: MLP, batched: BatchedMLP, member: int) -> None:
    """Put an agents.networks.MLP's layers into one member of a BatchedMLP ((in, out) weights)."""
    linears = [m for m in net.body if isinstance(m, torch.nn.Linear)] + [net.out]
    with torch.no_grad():
        for layer, linear in enumerate(linears):
            batched.weights[layer][member].copy_(linear.weight.T)
            batched.biases[layer][member, 0].copy_(linear.bias)


@pytest.mark.parametrize("per_sample_temperature", [False, True])
def test_fast_sac_fit_is_mushroom_sacs_fit(per_sample_temperature):
    """From the same weights, replay memory, batch indices and noise, a fit of FastSAC moves
    actor, temperature, critics and target critics where MushroomRL's SAC moves them."""
    from agents.sac import build_stock_sac
    obs, act = 5, 2
    info = MDPInfo(Box(-np.inf * np.ones(obs), np.inf * np.ones(obs)),
                   Box(-2 * np.ones(act), np.ones(act)), 0.9, 50)
    cfg = SACConfig(hidden=(16, 16), batch_size=32, initial_replay_size=40, warmup_transitions=40,
                    tau=0.5)  # a large Polyak step: the targets visibly move
    torch.manual_seed(0)
    stock = build_stock_sac(info, cfg, per_sample_temperature)
    fast = FastSAC(info, cfg, per_sample_temperature=per_sample_temperature)
    policy = stock.policy
    _copy_mlp_into_member(policy._mu_approximator.model.network, fast.actor, 0)
    _copy_mlp_into_member(policy._sigma_approximator.model.network, fast.actor, 1)
    for i in range(2):
        _copy_mlp_into_member(stock._critic_approximator.model[i].network, fast.critic, i)
        _copy_mlp_into_member(stock._target_critic_approximator.model[i].network,
                              fast.target_critic, i)
    rng = np.random.default_rng(1)
    data = []
    for _ in range(60):
        s, ss = rng.normal(size=obs), rng.normal(size=obs)
        s[-1] = ss[-1] = rng.uniform(0.1, 1.0)  # a temperature slot, read when per sample
        data.append((s, rng.uniform(-1, 1, act), float(rng.normal()), ss,
                     bool(rng.random() < 0.2), False))
    stock.store(data[:50])
    fast.store(data[:50])
    before = {k: torch.cat([p.detach().flatten().clone() for p in net.parameters()])
              for k, net in (("actor", fast.actor), ("critic", fast.critic),
                             ("target", fast.target_critic))}
    for step in range(3):  # three fits, each storing one more transition first
        np.random.seed(10 + step)
        torch.manual_seed(20 + step)
        stock.fit([data[50 + step]])
        np.random.seed(10 + step)
        torch.manual_seed(20 + step)
        fast.fit([data[50 + step]])
    flat = lambda ps: torch.cat([p.detach().flatten() for p in ps]).numpy()  # noqa: E731
    mine = BatchedMLP(2, [obs, 16, 16, act])
    _copy_mlp_into_member(policy._mu_approximator.model.network, mine, 0)
    _copy_mlp_into_member(policy._sigma_approximator.model.network, mine, 1)
    assert np.allclose(flat(fast.actor.parameters()), flat(mine.parameters()), atol=2e-6)
    for net, approximator in ((fast.critic, stock._critic_approximator),
                              (fast.target_critic, stock._target_critic_approximator)):
        reference = BatchedMLP(2, [obs + act, 16, 16, 1])
        for i in range(2):
            _copy_mlp_into_member(approximator.model[i].network, reference, i)
        assert np.allclose(flat(net.parameters()), flat(reference.parameters()), atol=2e-6)
    for k, net in (("actor", fast.actor), ("critic", fast.critic), ("target", fast.target_critic)):
        moved = (torch.cat([p.detach().flatten() for p in net.parameters()]) - before[k]).abs()
        assert moved.max() > 1e-5, k  # each network learned in the three fits
    if not per_sample_temperature:
        assert fast.log_alpha.item() == pytest.approx(stock._log_alpha.item(), abs=1e-7)
        assert fast.log_alpha.item() != 0.0  # the temperature learned


def test_initialisation_is_the_stock_learners():
    """Both learners start from the same distribution: every weight and hidden bias uniform in
    +-1/sqrt(fan_in) (nn.Linear's default), the output layers' biases zero; the target critics
    equal the critics."""
    from agents.sac import build_stock_sac
    obs, act = 7, 3
    info = MDPInfo(Box(-np.ones(obs), np.ones(obs)), Box(-np.ones(act), np.ones(act)), 0.9, 50)
    cfg = SACConfig(hidden=(64, 32))
    torch.manual_seed(0)
    stock, fast = build_stock_sac(info, cfg), FastSAC(info, cfg)
    fan_ins = {"actor": [7, 64, 32], "critic": [10, 64, 32]}  # obs; obs + act for the critic
    stock_nets = {"actor": [stock.policy._mu_approximator.model.network,
                            stock.policy._sigma_approximator.model.network],
                  "critic": [m.network for m in stock._critic_approximator.model]}
    for name, batched in (("actor", fast.actor), ("critic", fast.critic)):
        for member, net in enumerate(stock_nets[name]):
            linears = [m for m in net.body if isinstance(m, torch.nn.Linear)] + [net.out]
            for layer, (linear, fan_in) in enumerate(zip(linears, fan_ins[name])):
                bound = 1 / np.sqrt(fan_in)
                last = layer == len(linears) - 1
                for w, b in ((linear.weight.T, linear.bias),
                             (batched.weights[layer][member], batched.biases[layer][member, 0])):
                    assert w.abs().max() <= bound and w.abs().max() > 0.8 * bound
                    if last:
                        assert torch.all(b == 0)
                    else:
                        assert b.abs().max() <= bound and b.abs().max() > 0.5 * bound
    for p, q in zip(fast.critic.parameters(), fast.target_critic.parameters()):
        assert torch.equal(p, q)


KEPT_RUN = RUNS_DIR / "nav200-lanes" / "hiqarl" / "seed-100"
KEPT_DRAWS = {"protagonist": [[0.5988052, 0.9167883, 0.4475838], [0.6865456, 0.4438980, -0.8933127],
                              [0.9396866, 0.2077903, -0.1635924]],
              "adversary": [[0.7492045], [0.8806276], [-0.5309436]]}
"""What the committed agents' FastSACs drew (``draw_action`` on :func:`kept_states`, torch seed
11) with the code of the time, when their networks' class lived in ``agents.fast_sac``."""


def kept_states(n_obs: int) -> np.ndarray:
    states = np.random.default_rng(7).normal(size=(3, n_obs))
    states[:, -1] = np.abs(states[:, -1])  # the temperature slot (the adversary's) is positive
    return states


def actor_pickle(archive: bytes, member: str = "inner.mushroom/actor.torch") -> bytes:
    """The pickle of an agent archive's actor (``torch.save``: a zip inside the zip)."""
    actor = zipfile.ZipFile(io.BytesIO(archive)).read(member)
    inner = zipfile.ZipFile(io.BytesIO(actor))
    return inner.read(next(n for n in inner.namelist() if n.endswith("data.pkl")))


def by_hand(agent: FastSAC, states: np.ndarray, noises: list[np.ndarray]) -> np.ndarray:
    """The tanh-Gaussian's draws in float64 from the actor's weights: member 0 the mean, 1 the
    log-std (clamped), ReLU between layers."""
    layers = [(w.detach().double().numpy(), b.detach().double().numpy())
              for w, b in zip(agent.actor.weights, agent.actor.biases)]
    out = []
    for s, noise in zip(states, noises):
        heads = []
        for member in (0, 1):
            x = s
            for i, (w, b) in enumerate(layers):
                x = x @ w[member] + b[member, 0]
                x = np.maximum(x, 0.0) if i < len(layers) - 1 else x
            heads.append(x)
        log_std = np.clip(heads[1], agent.cfg.log_std_min, agent.cfg.log_std_max)
        a = np.tanh(heads[0] + np.exp(log_std) * noise)
        out.append(a * agent._scale.double().numpy() + agent._centre.double().numpy())
    return np.array(out)


@pytest.mark.parametrize("role", ["protagonist", "adversary"])
def test_a_kept_agent_saved_before_the_split_loads_and_acts_as_it_did(role):
    """The committed agents' archives name the networks' class by its module of the time,
    ``agents.fast_sac.BatchedMLP``: they load, draw the actions they drew then (within 1e-6: a
    CPU's matrix products may round otherwise) and the tanh-Gaussian's draws by hand; saved
    again, they name ``agents.batched_mlp`` and draw the same bits."""
    assert b"cagents.fast_sac\nBatchedMLP\n" in actor_pickle((KEPT_RUN / f"{role}.msh").read_bytes())
    inner = load_saved_agent(KEPT_RUN, role).inner
    assert type(inner) is FastSAC and type(inner.actor) is BatchedMLP
    states = kept_states(inner.mdp_info.observation_space.shape[0])
    torch.manual_seed(11)
    drawn = np.array([inner.draw_action(s) for s in states])
    assert np.allclose(drawn, KEPT_DRAWS[role], rtol=0, atol=1e-6)
    torch.manual_seed(11)
    noises = [torch.randn(1, inner._dims[1]).double().numpy()[0] for _ in states]
    assert np.allclose(drawn, by_hand(inner, states, noises), rtol=0, atol=1e-5)
    archive = agent_to_bytes(inner)
    assert b"cagents.batched_mlp\nBatchedMLP\n" in actor_pickle(archive, "actor.torch")
    again = agent_from_bytes(archive)
    torch.manual_seed(11)
    assert np.array_equal(np.array([again.draw_action(s) for s in states]), drawn)
