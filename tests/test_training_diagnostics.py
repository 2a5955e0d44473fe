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


def test_reward_bounds_follow_the_runs_reward_scales():
    """Table 4 at its extremes: 1 * |(0.8, 0.4)| m/s + 0.5 + 10 + 1 * (10 + 5) + 10; Table 5: 1.
    Over 1 - gamma = 0.01 and times the margin 10: 36394.4 and 1000."""
    from foundation.config import override
    from environments.navigation_config import NavigationEnvConfig
    from hiqarl.adversarial_training import reward_bounds, value_limits
    env = NavigationEnvConfig()
    assert reward_bounds(env) == pytest.approx({"protagonist": 5 ** 0.5 * 0.4 + 35.5,
                                                "adversary": 1.0})
    assert value_limits(env) == pytest.approx({"protagonist": 36394.43, "adversary": 1000.0})
    other = override(env, {"scales.reach_target": 20, "scales.stall": -5,
                           "scales.adversary_tracking": 2, "gamma": 0.9})
    assert reward_bounds(other) == pytest.approx({"protagonist": 5 ** 0.5 * 0.4 + 40.5,
                                                  "adversary": 2.0})
    assert value_limits(other)["adversary"] == pytest.approx(200.0)
    assert value_limits(override(env, {"gamma": 1.0}))["adversary"] == float("inf")


def test_losses_beyond_what_the_rewards_allow_are_named():
    """Adversary limit 1000: critic loss up to (2 * 1000)^2 = 4e6, |actor loss| up to 1000."""
    from hiqarl.adversarial_training import beyond_rewards
    limits = {"protagonist": 36394.43, "adversary": 1000.0}
    healthy = {"protagonist_critic_loss": 3433.0, "protagonist_actor_loss": -872.9,
               "adversary_critic_loss": 3.99e6, "adversary_actor_loss": -999.0}
    assert beyond_rewards(healthy, limits) is None
    assert beyond_rewards({**healthy, "adversary_critic_loss": 4.01e6}, limits) == (
        "adversary_critic_loss = 4.01e+06 is beyond what the rewards allow (|Q| <= 10 r_max / "
        "(1 - gamma) = 1000, so |adversary_critic_loss| <= 4e+06)")
    assert "adversary_actor_loss = -1001" in beyond_rewards(
        {**healthy, "adversary_actor_loss": -1001.0}, limits)
    assert "protagonist_critic_loss = 3.8e+29" in beyond_rewards(
        {**healthy, "protagonist_critic_loss": 3.8e29}, limits)
    assert beyond_rewards({"adversary_critic_loss": ""}, limits) is None  # not logged


def test_the_committed_healthy_logs_stay_well_inside_the_value_limits():
    """Every iteration of every committed navigation run, against its own config's limits:
    none would have been stopped, and the largest critic value seen (the actor loss's
    |E[alpha log pi - min Q]|, the critic loss's sqrt / 2) stays under a fifth of the limit."""
    import csv
    import json
    from foundation.config import from_dict
    from foundation.paths import REPO_ROOT
    from hiqarl.adversarial_training import AdversarialTrainConfig, beyond_rewards, value_limits
    rows, worst = 0, 0.0
    for log in sorted((REPO_ROOT / "results").glob("*/*/seed-*/log.csv")):
        stored = json.loads((log.parent / "config.json").read_text())
        cfg = from_dict(AdversarialTrainConfig, stored)
        limits = value_limits(cfg.env)
        with open(log, newline="") as fh:
            for r in csv.DictReader(fh):
                row = {k: float(v) for k, v in r.items() if k.endswith("_loss") and v}
                assert beyond_rewards(row, limits) is None, (log, r["iteration"])
                for role, q in limits.items():
                    if f"{role}_critic_loss" in row:
                        worst = max(worst, abs(row[f"{role}_actor_loss"]) / q,
                                    row[f"{role}_critic_loss"] ** 0.5 / 2 / q)
                rows += 1
    assert rows > 5000 and 0.0 < worst < 0.2
