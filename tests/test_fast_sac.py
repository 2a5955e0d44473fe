"""FastSAC: fused critics equal two separate ones; it learns; save/load; bf16; temperatures."""
import numpy as np
import pytest
import torch
from mushroom_rl.core import MDPInfo
from mushroom_rl.utils.spaces import Box

from agents.fast_sac import BatchedMLP, FastSAC
from agents.networks import MLP
from agents.sac import SACConfig
from hiqarl.checkpoint import agent_from_bytes, agent_to_bytes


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


def test_bf16_shadows_carry_gradients_to_fp32_masters():
    torch.manual_seed(0)
    net = BatchedMLP(2, [5, 32, 1])
    ref = BatchedMLP(2, [5, 32, 1])
    ref.load_state_dict(net.state_dict())
    net.set_bf16(True)
    x = torch.randn(64, 5)
    y_bf16, y_ref = net(x), ref(x)
    assert y_bf16.dtype == torch.float32 and net._shadow[0][0].dtype == torch.bfloat16
    assert torch.allclose(y_bf16, y_ref, atol=0.05)
    y_bf16.sum().backward()
    y_ref.sum().backward()
    net.sync_grads()
    for p, q in zip(net.parameters(), ref.parameters()):
        assert p.dtype == torch.float32 and p.grad.dtype == torch.float32
        assert (p.grad - q.grad).norm() / q.grad.norm() < 0.03  # bf16: ~3 significant digits
    with torch.no_grad():
        net.weights[0].add_(1.0)
    net.refresh()
    assert torch.allclose(net._shadow[0][0].float(), net.weights[0], atol=0.05)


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
    agent = FastSAC(bandit_info(), SACConfig(batch_size=4, initial_replay_size=4, hidden=(8,)))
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
