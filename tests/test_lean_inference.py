"""The lean single-row passes give the bits of the paths they replace: the MLP's forward, the
locomotion policy's mean, FastSAC's actor and its sampled actions, also after learning steps."""
import pickle

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from mushroom_rl.core import MDPInfo
from mushroom_rl.utils.spaces import Box

from agents.batched_mlp import BatchedMLP
from agents.fast_sac import FastSAC
from agents.locomotion_policy import LocomotionPolicy
from agents.networks import MLP
from agents.sac_config import SACConfig
from foundation.paths import repo_path


@pytest.mark.parametrize("activation", ["relu", "elu", "tanh"])
def test_mlp_infer_is_forward_bit_for_bit(activation):
    torch.manual_seed(0)
    net = MLP((9,), (4,), hidden=(32, 16), activation=activation)
    x = torch.randn(50, 9, dtype=torch.float64)
    with torch.no_grad():
        for rows in (x[:1], x[0], x):  # one row, an unbatched state, a batch
            assert torch.equal(net.infer(rows), net(rows))
    optimiser = torch.optim.Adam(net.parameters(), lr=0.1)  # in-place updates are seen
    net(x).pow(2).sum().backward()
    optimiser.step()
    with torch.no_grad():
        assert torch.equal(net.infer(x[:1]), net(x[:1]))
        copy = pickle.loads(pickle.dumps(net))  # the cached layers are rebuilt, not pickled
        assert "_infer_layers" not in copy.__dict__
        assert torch.equal(copy.infer(x[:1]), net(x[:1]))


def test_elu_is_the_private_op_with_the_public_function_as_fallback():
    """The single-row pass calls ``torch._C._nn.elu``, the op ``F.elu`` wraps (this fails on a
    torch release without it); without the op, ``F.elu`` itself serves."""
    from agents.networks import _ACTIVATION_OPS, _nn_op
    assert _ACTIVATION_OPS["elu"] is torch._C._nn.elu
    assert _nn_op("no_such_op", F.elu) is F.elu
    x = torch.randn(4, 9, dtype=torch.float64)
    assert torch.equal(_ACTIVATION_OPS["elu"](x), F.elu(x))


@pytest.mark.parametrize("folder", ["fresh", "results/pretrained/locomotion"])
def test_locomotion_policy_mean_is_the_networks_forward(folder, locomotion_dir):
    policy = LocomotionPolicy.load(locomotion_dir if folder == "fresh" else repo_path(folder))
    network = policy.policy._gaussian._mu.model.network
    obs = np.random.default_rng(0).normal(size=(20, network.body[0].in_features))
    for row in obs:
        with torch.inference_mode():
            expected = network(torch.as_tensor(row, dtype=torch.float32)).numpy()
        assert np.array_equal(policy.policy.draw_action(row), expected.astype(np.float64))


@pytest.mark.parametrize("bf16", [False, True])
def test_batched_mlp_infer_is_forward_bit_for_bit(bf16):
    torch.manual_seed(0)
    net = BatchedMLP(2, [7, 24, 24, 3])
    net.set_bf16(bf16)
    x = torch.randn(5, 7)
    with torch.no_grad():
        assert torch.equal(net.infer(x[:1]), net(x[:1]))
        for p in net.parameters():  # a changed master, refreshed shadows: still the same
            p.add_(0.1)
        net.refresh()
        assert torch.equal(net.infer(x), net(x))


@pytest.mark.parametrize("bf16", [False, True])
def test_fast_sac_draws_the_actions_of_its_act_path(bf16):
    obs, act = 6, 2
    info = MDPInfo(Box(-np.inf * np.ones(obs), np.inf * np.ones(obs)),
                   Box(-2 * np.ones(act), np.ones(act)), 0.9, 50)
    cfg = SACConfig(hidden=(16, 16), batch_size=4, initial_replay_size=4, warmup_transitions=4,
                    learner="fast", compile=False)
    torch.manual_seed(0)
    agent = FastSAC(info, cfg, bf16=bf16)
    rng = np.random.default_rng(1)
    agent.fit([(rng.normal(size=obs), rng.uniform(-1, 1, act), 1.0, rng.normal(size=obs),
                False, False) for _ in range(8)])  # learning steps change the actor in place
    states = rng.normal(size=(30, obs))

    def act_path(state):
        with torch.no_grad():
            a, _ = agent._act(torch.as_tensor(state[None], dtype=torch.float32), log_prob=False)
        return a.numpy().astype(np.float64)[0]
    torch.manual_seed(5)
    expected = [act_path(s) for s in states]
    torch.manual_seed(5)
    drawn = [agent.policy.draw_action(s) for s in states]
    assert all(np.array_equal(a, b) for a, b in zip(drawn, expected))
    assert len({tuple(a) for a in drawn}) == len(drawn)  # sampled, not the mean
