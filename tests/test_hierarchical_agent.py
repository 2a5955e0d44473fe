"""Decimated agents: k-step aggregation against a hand-worked example; the hierarchical agent's
commands; SAC learning in the two-agent core, each update checked against the SAC equations."""
import numpy as np
import pytest
import torch
from mushroom_rl.core import Agent, MDPInfo
from mushroom_rl.policy import Policy
from mushroom_rl.utils.spaces import Box

from agents.decimated import DecimatedAgent
from agents.hierarchical import NAV_ACTION, command_from_action
from agents.locomotion_policy import LocomotionPolicy, export_policy
from agents.navigation_agents import build_adversary, build_protagonist
from agents.ppo import PPOConfig, build_ppo_agent
from agents.sac_config import SACConfig
from environments.locomotion import Go1Locomotion, obs_slice
from environments.locomotion_config import CommandRange
from environments.navigation import Go1Navigation
from environments.navigation_config import NavigationEnvConfig
from foundation.config import ConfigError, override
from hiqarl.two_agent_core import TwoAgentCore


class Recorder(Agent):
    def __init__(self):
        info = MDPInfo(Box(-1, 1, (1,)), Box(-1, 1, (1,)), 0.9, 10)

        class P(Policy):
            calls = 0

            def draw_action(self, state):
                P.calls += 1
                return np.array([float(P.calls)])
        super().__init__(info, P())
        self.fitted = []

    def fit(self, dataset, **info):
        self.fitted.extend(dataset)


def sample(t, reward, absorbing=False, last=False):
    s = np.array([10.0 * t, -1.0]); ss = np.array([10.0 * (t + 1), -1.0])
    return (s, np.array([100.0 + t]), reward, ss, absorbing, last)


def test_k_step_aggregation_by_hand():
    inner = Recorder()
    agent = DecimatedAgent(inner.mdp_info, inner, k=3, obs_slice=slice(0, 1))
    data = [sample(0, 1.0), sample(1, 2.0), sample(2, 3.0),             # full block
            sample(3, 4.0), sample(4, 5.0, absorbing=True, last=True),  # cut by the episode end
            sample(5, 6.0), sample(6, 7.0)]                             # unfinished: kept
    agent.fit(data)
    assert len(inner.fitted) == 2
    s, a, r, ss, ab, last = inner.fitted[0]
    assert s == [0.0] and a == [100.0] and r == 6.0 and ss == [30.0] and not ab and not last
    s, a, r, ss, ab, last = inner.fitted[1]
    assert s == [30.0] and a == [103.0] and r == 9.0 and ss == [50.0] and ab and last
    agent.fit([sample(7, 8.0)])
    s, a, r, ss, ab, last = inner.fitted[2]
    assert s == [50.0] and a == [105.0] and r == 21.0 and ss == [80.0]


def test_decisions_are_held_for_k_steps():
    inner = Recorder()
    agent = DecimatedAgent(inner.mdp_info, inner, k=3, obs_slice=slice(0, 1))
    agent.episode_start()
    actions = [float(agent.draw_action(np.zeros(2))[0]) for _ in range(7)]
    assert actions == [1, 1, 1, 2, 2, 2, 3]
    agent.episode_start()
    assert float(agent.draw_action(np.zeros(2))[0]) == 4  # a new episode decides at once


def test_command_mapping():
    c = CommandRange()
    assert command_from_action([-1, 0, 1], c) == pytest.approx([-0.8, 0.0, 1.0])
    assert command_from_action([0.5, -0.5, 2.0], c) == pytest.approx([0.4, -0.2, 1.0])


@pytest.fixture(scope="module")
def locomotion(tmp_path_factory):
    path = tmp_path_factory.mktemp("loco")
    env = Go1Locomotion(n_envs=1)
    export_policy(build_ppo_agent(env.info, PPOConfig()), env.cfg, path)
    return LocomotionPolicy.load(path)


@pytest.mark.parametrize("limited", [False, True])
def test_hierarchical_agent_puts_its_command_into_the_locomotion_observation(locomotion, limited):
    cfg = override(NavigationEnvConfig(), {"limit_command_rate": limited})
    env = Go1Navigation(cfg, n_envs=1, seed=0)
    agent = build_protagonist(env, locomotion, "random", seed=0)
    agent.episode_start()
    state = env.reset()
    seen, actions = [], []
    original = locomotion.act
    locomotion.act = lambda obs: (seen.append(obs.copy()), original(obs))[1]
    try:
        for _ in range(env.k):  # one navigation decision, held for k control steps
            actions.append(agent.draw_action(state))
    finally:
        locomotion.act = original
    assert actions[0].shape == (15,) and all(np.array_equal(a[NAV_ACTION], actions[0][NAV_ACTION])
                                             for a in actions)
    expected = command_from_action(actions[0][NAV_ACTION], locomotion.env_config.commands)
    # from rest, at most (2, 2, 4) per second x 0.02 s per control step when limited
    step = np.array([0.04, 0.04, 0.08])
    for j, obs in enumerate(seen):
        want = np.clip(expected, -(j + 1) * step, (j + 1) * step) if limited else expected
        assert obs[obs_slice("command")] == pytest.approx(want)
    others = np.ones(57, dtype=bool)
    others[obs_slice("command")] = False
    assert np.allclose(seen[0][others], state[env.loco_slice][others])


def test_locomotion_policy_of_other_options_is_refused(locomotion):
    env = Go1Navigation(override(NavigationEnvConfig(), {"locomotion.sim.kp": 50}), n_envs=1)
    with pytest.raises(ConfigError, match="kp: policy 35.0 vs env 50.0"):
        build_protagonist(env, locomotion)
    wide = override(NavigationEnvConfig(), {"locomotion.commands.vx": "(-1.5, 1.5)"})
    with pytest.raises(ConfigError, match="exceeds the range"):
        build_protagonist(Go1Navigation(wide, n_envs=1), locomotion)


def sac_update_by_hand(sac, batch, seed: int) -> None:
    """One SAC update of ``sac`` on ``batch``, from the SAC equations (Haarnoja et al. 2018),
    with the agent's networks and optimisers and torch seeded with ``seed``: the actor steps on
    E[alpha log pi(a~|s) - min_i Q_i(s, a~)] (a~ reparametrised), the temperature on
    E[-alpha (log pi(a~|s) + target entropy)] (by log alpha), each critic on the squared error
    to y = r + gamma (1 - absorbing) (min_i Q'_i(s', a') - alpha log pi(a'|s')), a' drawn from the
    stepped actor, then the target critics move by tau towards the critics."""
    import torch.nn.functional as F
    state, action, reward, next_state, absorbing, _ = batch
    critic, target = sac._critic_approximator, sac._target_critic_approximator
    torch.manual_seed(seed)
    a_new, log_p = sac.policy.compute_action_and_log_prob_t(state)
    q_new = torch.min(critic(state, a_new, output_tensor=True, idx=0),
                      critic(state, a_new, output_tensor=True, idx=1))
    sac._optimizer.zero_grad()
    (sac._log_alpha.exp().detach() * log_p - q_new).mean().backward()
    sac._optimizer.step()
    sac._alpha_optim.zero_grad()
    (-(sac._log_alpha.exp() * (log_p.detach() + sac._target_entropy)).mean()).backward()
    sac._alpha_optim.step()
    a_next, log_p_next = sac.policy.compute_action_and_log_prob(next_state)
    q_next = np.minimum(target.predict(next_state, a_next, idx=0),
                        target.predict(next_state, a_next, idx=1))
    alpha = sac._log_alpha.exp().item()
    y = torch.as_tensor(reward + sac.mdp_info.gamma * (1 - absorbing) * (q_next - alpha * log_p_next),
                        dtype=torch.float32)
    for i, model in enumerate(critic.model):
        model._optimizer.zero_grad()
        F.mse_loss(critic(state, action, output_tensor=True, idx=i), y).backward()
        model._optimizer.step()
    tau = sac._tau.get_value()
    for online, slow in zip(critic.model, target.model):
        slow.set_weights(tau * online.get_weights() + (1 - tau) * slow.get_weights())


def sac_weights(sac) -> dict[str, np.ndarray]:
    return {"actor": sac.policy.get_weights(), "log_alpha": np.array([sac._log_alpha.item()]),
            "critics": np.concatenate([m.get_weights() for m in sac._critic_approximator.model]),
            "targets": np.concatenate([m.get_weights() for m in sac._target_critic_approximator.model])}


def test_both_sacs_learn_a_few_hundred_steps(locomotion):
    """Both learners fit during a two-agent run, and each one's update is the SAC update: on a
    batch of its replay memory, ``fit`` moves actor, temperature, critics and target critics to
    exactly where :func:`sac_update_by_hand` moves a copy of it."""
    import copy
    torch.manual_seed(0)
    env = Go1Navigation(NavigationEnvConfig(), n_envs=1, seed=0)
    small = SACConfig(batch_size=16, initial_replay_size=16, warmup_transitions=24, hidden=(32, 32),
                      max_replay_size=100, learner="stock")  # small: quick to copy
    protagonist = build_protagonist(env, locomotion, "sac", small)
    adversary = build_adversary(env, "sac", small)
    core = TwoAgentCore(protagonist, adversary, env)
    core.run(n_steps=400, learners=("protagonist", "adversary"), n_steps_per_fit=env.k)
    for agent in (protagonist, adversary):
        sac = agent.inner
        assert sac._replay_memory.size == 400 // env.k > small.warmup_transitions  # actor trains
        batch = sac._replay_memory.get(small.batch_size)
        sac._replay_memory.get = lambda n, batch=batch: batch
        by_hand = copy.deepcopy(sac)
        before = sac_weights(sac)
        torch.manual_seed(1)
        sac.fit([])
        sac_update_by_hand(by_hand, batch, seed=1)
        fitted, expected = sac_weights(sac), sac_weights(by_hand)
        for part in before:
            step = np.abs(fitted[part] - before[part]).max()
            assert step > 1e-5, part  # each part learned (Adam steps of ~3e-4) ...
            assert np.allclose(fitted[part], expected[part], rtol=0, atol=1e-7), part  # as SAC does
    assert np.isfinite(protagonist.inner._log_alpha.item())


def test_hierarchical_and_adversary_agents_save_and_load(locomotion, tmp_path):
    from foundation.checkpoint import agent_from_bytes, agent_to_bytes
    env = Go1Navigation(NavigationEnvConfig(), n_envs=1, seed=0)
    small = SACConfig(hidden=(16,))
    for agent in (build_protagonist(env, locomotion, "sac", small), build_adversary(env, "sac", small)):
        loaded = agent_from_bytes(agent_to_bytes(agent))
        assert type(loaded) is type(agent) and loaded.k == agent.k
        assert np.array_equal(loaded.inner.policy.get_weights(), agent.inner.policy.get_weights())
        state = env.reset()
        loaded.episode_start()
        assert loaded.draw_action(state).shape == agent.draw_action(state).shape


def test_temperature_sac_uses_each_samples_alpha():
    from agents.sac import build_stock_sac
    torch.manual_seed(0)
    info = MDPInfo(Box(-np.inf * np.ones(3), np.inf * np.ones(3)), Box(-np.ones(1), np.ones(1)), 0.9, 10)
    sac = build_stock_sac(info, SACConfig(hidden=(8,)), per_sample_temperature=True)
    state = np.array([[0.1, 0.2, 0.5], [0.3, -0.1, 0.01]])  # last entry: the temperature
    absorbing = np.array([0.0, 1.0])
    torch.manual_seed(1)
    q = sac._next_q(state, absorbing)
    torch.manual_seed(1)
    a, logp = sac.policy.compute_action_and_log_prob(state)
    q_min = sac._target_critic_approximator.predict(state, a, prediction="min")
    assert q == pytest.approx([q_min[0] - 0.5 * logp[0], 0.0], rel=1e-5)
    torch.manual_seed(2)
    loss = sac._loss(state, *sac.policy.compute_action_and_log_prob_t(state)).item()
    torch.manual_seed(2)
    a_t, logp_t = sac.policy.compute_action_and_log_prob_t(state)
    q0 = sac._critic_approximator(state, a_t, output_tensor=True, idx=0)
    q1 = sac._critic_approximator(state, a_t, output_tensor=True, idx=1)
    manual = ((torch.tensor([0.5, 0.01]) * logp_t - torch.min(q0, q1)).mean()).item()
    assert loss == pytest.approx(manual, rel=1e-5)
    log_alpha = sac._log_alpha.item()
    sac._update_alpha(logp_t.detach())
    assert sac._log_alpha.item() == log_alpha  # nothing learned


def test_temperature_is_appended_for_both_agents(locomotion):
    env = Go1Navigation(NavigationEnvConfig(), n_envs=1, seed=0)
    small = SACConfig(hidden=(8,))
    protagonist = build_protagonist(env, locomotion, "sac", small, with_temperature=True)
    adversary = build_adversary(env, "temperature_sac", small)
    core = TwoAgentCore(protagonist, adversary, env)
    core.temperature = 0.037
    seen = []
    inner_draw = adversary.inner.draw_action
    adversary.inner.draw_action = lambda s: (seen.append(s), inner_draw(s))[1]
    core.run(n_steps=2 * env.k)
    assert len(seen) == 2 and all(s[-1] == 0.037 for s in seen)
    assert len(seen[0]) == 7  # 6 adversary entries + alpha
    assert protagonist.inner.mdp_info.observation_space.shape == (3 * 11 + 1,)
    still = build_adversary(env, "still")
    still.episode_start()
    assert still.draw_action(env.reset()) == pytest.approx([0.0])
