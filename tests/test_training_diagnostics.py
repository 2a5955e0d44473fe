"""The adversary diagnostics measure the current policy on the current states (paper Figs. 3 and
4), not the replay memory, and leave the training's random streams untouched."""
import numpy as np
import pytest
import torch
from mushroom_rl.core import MDPInfo
from mushroom_rl.utils.spaces import Box

from agents.fast_sac import FastSAC
from agents.learners import build_sac
from agents.sac_config import SACConfig
from hiqarl.adversarial_training import sac_diagnostics


def constant_policy(sac, log_std: float) -> None:
    """Every state: mean 0, standard deviation exp(log_std) before the tanh."""
    if isinstance(sac, FastSAC):  # actor member 0: the mean, member 1: the log-std
        with torch.no_grad():
            for p in sac.actor.parameters():
                p.zero_()
            sac.actor.biases[-1][1].fill_(log_std)
        return
    for approximator, bias in ((sac.policy._mu_approximator, 0.0),
                               (sac.policy._sigma_approximator, log_std)):
        network = approximator.model.network
        for p in network.parameters():
            p.data.zero_()
        network.out.bias.data.fill_(bias)


def tanh_gaussian_entropy(sigma: float, n: int = 400_000) -> float:
    """-E[log pi(a)] of a = tanh(u), u ~ N(0, sigma^2), by Monte Carlo with numpy."""
    u = np.random.default_rng(0).normal(0.0, sigma, n)
    log_n = -0.5 * (u / sigma) ** 2 - np.log(sigma) - 0.5 * np.log(2 * np.pi)
    return float(-np.mean(log_n - np.log(1 - np.tanh(u) ** 2 + 1e-6)))


@pytest.mark.parametrize("learner", ["stock", "fast"])
def test_temperature_and_entropy_come_from_the_given_states_not_the_memory(learner):
    info = MDPInfo(Box(-np.inf, np.inf, (3,)), Box(-1, 1, (1,)), 0.9, 10)
    sac = build_sac(info, SACConfig(hidden=(8,), batch_size=4, initial_replay_size=1000,
                                    learner=learner, compile=False),
                    per_sample_temperature=True)
    old = [(np.array([0.1 * i, 0.0, 0.5]), np.array([0.2]), 1.0, np.array([0.1 * i, 0.1, 0.5]),
            False, False) for i in range(20)]  # stored with temperature 0.5
    sac.store(old)
    constant_policy(sac, np.log(0.3))
    now = np.column_stack([np.linspace(-1, 1, 2000), np.zeros(2000), np.full(2000, 1e-3)])
    np.random.seed(7)
    torch.manual_seed(7)
    before = (np.random.get_state()[1].copy(), torch.get_rng_state().clone())
    out = sac_diagnostics(sac, now)
    assert out["alpha"] == pytest.approx(1e-3)  # the current temperature, not the stored 0.5
    assert out["entropy"] == pytest.approx(tanh_gaussian_entropy(0.3), abs=0.03)
    constant_policy(sac, np.log(1.5))
    assert sac_diagnostics(sac, now)["entropy"] == pytest.approx(tanh_gaussian_entropy(1.5),
                                                                 abs=0.03)
    after = (np.random.get_state()[1], torch.get_rng_state())
    assert np.array_equal(before[0], after[0]) and torch.equal(before[1], after[1])
    assert sac_diagnostics(sac, now[:0]) == {}
