"""PPO on the Go1: the update (clipped surrogate, KL-adaptive step size) against hand-worked
numbers, a tiny training run, save/load, resume, finished runs, bad input."""
import csv
import json
import shlex

import numpy as np
import pytest
import torch

from agents.locomotion_policy import LocomotionPolicy, export_policy
from agents.ppo import PPOConfig, build_ppo_agent
from environments.go1_model import Go1SimConfig
from environments.locomotion import Go1Locomotion
from environments.locomotion_config import CommandRange
from foundation.checkpoint import CheckpointError, load_checkpoint
from foundation.config import ConfigError, override, to_dict
from foundation.paths import REPO_ROOT
from hiqarl.locomotion_training import LocomotionTrainer, preset
from launchers import train_locomotion

TINY = override(preset("quick"), {"n_envs": 32, "steps_per_env": 32, "total_env_steps": 32 * 32 * 16})


def read_log(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_tiny_training_run_logs_every_iteration(tmp_path):
    summary = LocomotionTrainer(TINY, tmp_path).train(quiet=True)
    assert summary["env_steps"] == 32 * 32 * 16
    rows = read_log(tmp_path / "log.csv")
    assert [int(r["iteration"]) for r in rows] == list(range(1, 17))
    lo, hi = TINY.ppo.lr_bounds
    assert all(lo <= float(r["lr"]) <= hi and np.isfinite(float(r["actor_loss"])) for r in rows)
    for term in ("reward_tracking_lin_vel", "reward_height", "reward_feet_symmetry"):
        assert term in rows[0]


def tiny_ppo(**ppo):
    """A PPO agent on a 3-dimensional state, 2-dimensional action problem; seeded, so two calls
    give the same networks."""
    from mushroom_rl.core import MDPInfo
    from mushroom_rl.utils.spaces import Box
    info = MDPInfo(Box(-np.ones(3), np.ones(3)), Box(-np.ones(2), np.ones(2)), 0.99, 10)
    torch.manual_seed(0)
    return build_ppo_agent(info, PPOConfig(normalize_observations=False, actor_hidden=(8,),
                                           critic_hidden=(8,), **ppo))


def test_kl_adaptive_learning_rate_rule_by_hand():
    """Table 1's target KL 0.03: divide by 1.5 above 0.06, multiply by 1.5 below 0.015 (a KL of
    exactly 0, the first minibatch of a fit, says nothing), inside lr_bounds."""
    agent = tiny_ppo(target_kl=0.03, actor_lr=1e-3, lr_bounds=(1e-5, 1e-3))
    steps = [(0.07, 1e-3 / 1.5), (0.06, 1e-3 / 1.5), (0.03, 1e-3 / 1.5), (0.015, 1e-3 / 1.5),
             (0.01, 1e-3), (0.001, 1e-3), (0.0, 1e-3)]  # the last two: capped, no information
    for kl, lr in steps:
        agent._adapt_lr(kl)
        assert agent.learning_rate == pytest.approx(lr, rel=1e-12), kl
    for _ in range(11):  # 1e-3 / 1.5 ** 11 = 1.16e-5, one more division would be 7.7e-6
        agent._adapt_lr(1.0)
    assert agent.learning_rate == pytest.approx(1e-3 / 1.5 ** 11, rel=1e-12)
    agent._adapt_lr(1.0)
    assert agent.learning_rate == 1e-5
    assert all(group["lr"] == 1e-5 for group in agent._optimizer.param_groups)


def test_policy_step_is_adams_step_on_the_clipped_surrogate():
    """One minibatch whose probability ratios are set to 0.5, 1.0, 1.5, 0.9 with advantages
    +1, -1, +1, -1: PPO's objective min(r A, clip(r, 0.8, 1.2) A) is 0.5, -1, 1.2, -0.9, so the
    loss is -(-0.2 / 4) = 0.05 and 2 of 4 ratios are outside the clip range; the actor's new
    parameters are one (clipped-gradient) Adam step on that loss, written here case by case
    (A > 0: min(r, 1.2) A; A < 0: max(r, 0.8) A)."""
    agent, twin = tiny_ppo(minibatch_size=4, n_epochs_policy=1), tiny_ppo()
    assert all(torch.equal(a, b) for a, b in zip(agent.policy.parameters(), twin.policy.parameters()))
    g = torch.Generator().manual_seed(3)
    obs, act = torch.randn(4, 3, generator=g), torch.randn(4, 2, generator=g)
    ratio = torch.tensor([[0.5], [1.0], [1.5], [0.9]])
    adv = torch.tensor([[1.0], [-1.0], [1.0], [-1.0]])
    with torch.no_grad():
        old_log_p = agent.policy.distribution_t(obs).log_prob(act)[:, None] - torch.log(ratio)
    agent._update_policy(obs, act, adv, old_log_p)
    stats = agent.fit_stats
    assert stats["actor_loss"] == pytest.approx(0.05, abs=1e-6)
    assert stats["clip_fraction"] == 0.5
    assert stats["kl"] == 0.0 and stats["lr"] == 1e-3  # nothing moved before the only step

    r = torch.exp(twin.policy.distribution_t(obs).log_prob(act)[:, None] - old_log_p)
    objective = torch.where(adv > 0, torch.minimum(r, torch.tensor(1.2)) * adv,
                            torch.maximum(r, torch.tensor(0.8)) * adv)
    before = [p.detach().clone() for p in twin.policy.parameters()]
    optimiser = torch.optim.Adam(twin.policy.parameters(), lr=1e-3)
    (-objective.mean()).backward()
    torch.nn.utils.clip_grad_norm_(twin.policy.parameters(), 1.0)
    optimiser.step()
    moved = max(float((p.detach() - b).abs().max()) for p, b in zip(twin.policy.parameters(), before))
    assert moved == pytest.approx(1e-3, rel=1e-3)  # Adam's first step: lr per coordinate
    for ours, expected in zip(agent.policy.parameters(), twin.policy.parameters()):
        assert torch.allclose(ours, expected, rtol=0, atol=1e-6)


def test_each_minibatch_step_size_follows_the_kl_to_the_policy_before_the_update():
    """Three minibatches: before each step the learning rate is adapted to KL(policy before the
    update || current policy), here recomputed in float64 from the policy's mean and std. The
    first KL is 0 (nothing moved); Adam's first step of lr 0.5 moves each log std by 0.5, a KL
    of at least 2 x (0.5 + exp(-1) / 2 - 0.5) = 0.37 > 2 x 0.03, so the rate drops to 0.5 / 1.5."""
    from torch.distributions import Independent, Normal, kl_divergence
    agent = tiny_ppo(minibatch_size=4, n_epochs_policy=1, actor_lr=0.5, lr_bounds=(1e-5, 1.0))
    g = torch.Generator().manual_seed(5)
    obs = torch.randn(1, 3, generator=g).repeat(12, 1)  # one state: any minibatch has its KL
    act, adv = torch.randn(12, 2, generator=g), torch.randn(12, 1, generator=g)
    with torch.no_grad():
        old_log_p = agent.policy.distribution_t(obs).log_prob(act)[:, None]
    seen = []
    adapt = agent._adapt_lr

    def spy(kl):
        with torch.no_grad():
            seen.append({"kl": kl, "lr": agent.learning_rate,
                         "mu": agent.policy.mean_t(obs[:1]).double(),
                         "sigma": torch.exp(agent.policy._log_sigma).double()})
        adapt(kl)
        seen[-1]["lr_after"] = agent.learning_rate
    agent._adapt_lr = spy
    agent._update_policy(obs, act, adv, old_log_p)
    assert len(seen) == 3
    old = Independent(Normal(seen[0]["mu"], seen[0]["sigma"]), 1)
    for step in seen:
        kl = float(kl_divergence(old, Independent(Normal(step["mu"], step["sigma"]), 1)))
        assert step["kl"] == pytest.approx(kl, rel=1e-5, abs=1e-12)
        expected = (max(1e-5, step["lr"] / 1.5) if step["kl"] > 0.06 else
                    min(1.0, step["lr"] * 1.5) if 0 < step["kl"] < 0.015 else step["lr"])
        assert step["lr_after"] == pytest.approx(expected, rel=1e-12)
    assert seen[0]["kl"] == 0.0 and seen[0]["lr_after"] == 0.5
    assert seen[1]["kl"] > 0.37 and seen[1]["lr_after"] == pytest.approx(0.5 / 1.5)
    assert agent.fit_stats["kl"] == pytest.approx(np.mean([s["kl"] for s in seen]))


def test_policy_save_load_round_trip(tmp_path):
    env = Go1Locomotion(n_envs=4, seed=3)
    agent = build_ppo_agent(env.info, PPOConfig())
    obs = env.reset_all()
    agent.preprocessors[0](obs + 1.0)  # move the normaliser away from its initial state
    export_policy(agent, env.cfg, tmp_path)
    loaded = LocomotionPolicy.load(tmp_path)
    expected = agent.policy.get_mean_and_chol(
        torch.as_tensor(agent.preprocessors[0].normalize(obs), dtype=torch.float32))[0]
    assert np.allclose(loaded.act(obs), expected.detach().numpy(), atol=1e-6)
    assert loaded.env_config == env.cfg
    # frozen: acting does not move the normaliser
    before = loaded.preprocessors[0].mean.copy()
    loaded.act(obs * 3)
    assert np.array_equal(before, loaded.preprocessors[0].mean)
    with pytest.raises(RuntimeError, match="frozen"):
        loaded.fit([])


def test_compatibility_checks_name_the_difference(tmp_path):
    env = Go1Locomotion(n_envs=1)
    export_policy(build_ppo_agent(env.info, PPOConfig()), env.cfg, tmp_path)
    policy = LocomotionPolicy.load(tmp_path)
    policy.check_compatible(Go1SimConfig(), CommandRange(vx=(-0.5, 0.5)))
    with pytest.raises(ConfigError, match="kp: policy 35.0 vs env 100.0"):
        policy.check_compatible(Go1SimConfig(kp=100.0))
    with pytest.raises(ConfigError, match="exceeds"):
        policy.check_compatible(Go1SimConfig(), CommandRange(wz=(-2.0, 2.0)))


def test_missing_or_corrupt_policy_is_refused(tmp_path):
    with pytest.raises(CheckpointError, match="lacks policy.msh"):
        LocomotionPolicy.load(tmp_path)
    (tmp_path / "policy.msh").write_bytes(b"not a zip")
    (tmp_path / "env_config.json").write_text(json.dumps({}))
    with pytest.raises(CheckpointError, match="corrupt"):
        LocomotionPolicy.load(tmp_path)


def test_resume_after_kill_and_finished_run_not_redone(tmp_path, monkeypatch):
    cfg = override(TINY, {"total_env_steps": 32 * 32 * 6, "checkpoint_minutes": 1e-6})
    trainer = LocomotionTrainer(cfg, tmp_path)
    calls = {"n": 0}
    original = trainer.run.append_log

    def killed_after_three(row):
        original(row)
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt  # the process dies after logging iteration 3
    monkeypatch.setattr(trainer.run, "append_log", killed_after_three)
    with pytest.raises(KeyboardInterrupt):
        trainer.train(quiet=True)
    _, state = load_checkpoint(tmp_path / "checkpoint.pkl", restore_rng=False)
    assert state["iteration"] == 2  # the checkpoint after iteration 3 was never written
    resumed = LocomotionTrainer(cfg, tmp_path)
    summary = resumed.train(quiet=True)
    assert summary["iterations"] == 6
    rows = read_log(tmp_path / "log.csv")
    assert [int(r["iteration"]) for r in rows] == [1, 2, 3, 4, 5, 6]
    assert (tmp_path / "policy" / "policy.msh").exists()
    # bit for bit the uninterrupted run: in-flight episodes resume where they were
    LocomotionTrainer(cfg, tmp_path / "straight").train(quiet=True)
    straight = read_log(tmp_path / "straight" / "log.csv")
    timing = ("wall_s", "steps_per_s")
    assert [{k: v for k, v in r.items() if k not in timing} for r in rows] == \
        [{k: v for k, v in r.items() if k not in timing} for r in straight]
    a = LocomotionPolicy.load(tmp_path / "policy").policy._gaussian
    b = LocomotionPolicy.load(tmp_path / "straight" / "policy").policy._gaussian
    assert np.array_equal(a.get_weights(), b.get_weights())
    mtime = (tmp_path / "log.csv").stat().st_mtime_ns
    assert LocomotionTrainer(cfg, tmp_path).train(quiet=True) == summary
    assert (tmp_path / "log.csv").stat().st_mtime_ns == mtime


def test_run_folder_of_another_config_is_refused(tmp_path):
    cfg = override(TINY, {"total_env_steps": 32 * 32})
    LocomotionTrainer(cfg, tmp_path).train(quiet=True)
    other = override(cfg, {"ppo.actor_lr": 3e-4})
    with pytest.raises(ConfigError, match="ppo.actor_lr"):
        LocomotionTrainer(other, tmp_path)


def test_corrupt_checkpoint_is_refused(tmp_path):
    cfg = override(TINY, {"total_env_steps": 32 * 32})
    trainer = LocomotionTrainer(cfg, tmp_path)
    (tmp_path / "checkpoint.pkl").write_bytes(b"garbage")
    with pytest.raises(CheckpointError, match="corrupt"):
        trainer.train(quiet=True)


def test_launcher_refuses_bad_input_before_writing(tmp_path, capsys):
    run = tmp_path / "run"
    assert train_locomotion.main(["--config", "quick", "--run-dir", str(run), "ppo.bogus=1"]) == 2
    assert "ppo.bogus" in capsys.readouterr().err
    assert train_locomotion.main(["--config", "huge", "--run-dir", str(run)]) == 2
    assert "'huge'" in capsys.readouterr().err
    assert train_locomotion.main(["--seed", "-1", "--run-dir", str(run)]) == 2
    assert not run.exists()


@pytest.mark.parametrize("folder", ["locomotion", "locomotion-paper-preset"])
def test_shipped_policy_command_resolves_to_its_training_config(folder):
    """A shipped policy's COMMAND, run with today's presets, asks for the config it was trained
    with (presets may change; the command names what differs)."""
    directory = REPO_ROOT / "results" / "pretrained" / folder
    argv = shlex.split((directory / "COMMAND").read_text())
    assert argv[:2] == ["python", "launchers/train_locomotion.py"]
    cfg = train_locomotion.resolve_config(train_locomotion.build_parser().parse_args(argv[2:]))
    assert to_dict(cfg) == json.loads((directory / "train_config.json").read_text())


def test_diagonal_policy_matches_mushroom_gaussian():
    from mushroom_rl.policy import GaussianTorchPolicy

    from agents.networks import MLP
    from agents.ppo import DiagonalGaussianTorchPolicy
    torch.manual_seed(0)
    ours = DiagonalGaussianTorchPolicy(MLP, (5,), (3,), std_0=0.7, hidden=(8,))
    stock = GaussianTorchPolicy(MLP, (5,), (3,), std_0=0.7, hidden=(8,))
    stock.set_weights(ours.get_weights())
    s, a = torch.randn(6, 5), torch.randn(6, 3)
    assert torch.allclose(ours.log_prob_t(s, a), stock.log_prob_t(s, a), atol=1e-5)
    assert float(ours.entropy_t(s)) == pytest.approx(float(stock.entropy_t(s)))
    torch.manual_seed(1)
    draws = np.array([ours.draw_action(np.zeros((1, 5)))[0] for _ in range(4000)])
    mean = ours.mean_t(torch.zeros(1, 5)).detach().numpy()[0]
    assert np.allclose(draws.mean(0), mean, atol=0.05) and np.allclose(draws.std(0), 0.7, atol=0.05)


def test_a_finished_run_can_be_extended_to_a_larger_budget(tmp_path):
    short = override(TINY, {"total_env_steps": 32 * 32 * 2})
    LocomotionTrainer(short, tmp_path).train(quiet=True)
    longer = override(short, {"total_env_steps": 32 * 32 * 4})
    with pytest.raises(ConfigError, match="--extend"):
        LocomotionTrainer(longer, tmp_path)
    with pytest.raises(ConfigError, match="ppo.actor_lr"):
        LocomotionTrainer(override(longer, {"ppo.actor_lr": 1e-4}), tmp_path, extend=True)
    summary = LocomotionTrainer(longer, tmp_path, extend=True).train(quiet=True)
    assert summary["iterations"] == 4
    assert [int(r["iteration"]) for r in read_log(tmp_path / "log.csv")] == [1, 2, 3, 4]


def test_acting_pass_equals_forward_and_follows_optimiser_steps():
    """MLP.act (transposed weight copies) gives forward's actions within float rounding (the
    GEMM of the other layout rounds differently on some CPUs), and never stale ones."""
    import pickle

    from agents.networks import MLP
    torch.manual_seed(0)
    net = MLP((57,), (12,), hidden=(256, 256, 128), activation="relu")
    x = torch.randn(64, 57)
    with torch.no_grad():
        assert torch.equal(net.act(x[0]), net(x[0]))  # one unbatched state: forward's own pass
        for batch in (x, x[:20], x[:3]):  # outputs of about 0.1: rounding is about 1e-8
            assert torch.allclose(net.act(batch), net(batch), rtol=0, atol=1e-6)
    before = net.act(x).clone()
    opt = torch.optim.Adam(net.parameters(), lr=1e-2)
    net(x).square().sum().backward()
    opt.step()
    with torch.no_grad():
        after = net.act(x)
        # a step of lr 1e-2 moves the outputs far more than rounding: stale copies would show
        assert not torch.allclose(after, before, atol=1e-3)
        assert torch.allclose(after, net(x), rtol=0, atol=1e-6)
        net.load_state_dict(MLP((57,), (12,), hidden=(256, 256, 128), activation="relu").state_dict())
        assert torch.allclose(net.act(x), net(x), rtol=0, atol=1e-6)
    copy = pickle.loads(pickle.dumps(net))
    assert copy._acting is None  # the copies are derived, never saved
    assert torch.equal(copy.act(x), net.act(x))


@pytest.mark.parametrize("activation", ["relu", "elu", "tanh"])
def test_acting_pass_with_noise_is_the_eager_gaussian_sample(activation):
    """MLP.act's pass, with each activation, equals forward; with noise it is
    forward + exp(log_std) * randn_like, the same draws of torch's generator; an MLP pickled
    before the activation was recorded gets it back from its layers."""
    import pickle

    from agents.networks import MLP
    torch.manual_seed(0)
    net = MLP((57,), (12,), hidden=(64, 32), activation=activation)
    x, log_std = torch.randn(40, 57), torch.full((12,), -0.5)
    with torch.no_grad():
        assert torch.equal(net.act(x), net(x))
        torch.manual_seed(7)
        sampled = net.act(x, noise_log_std=log_std)
        torch.manual_seed(7)
        mu = net(x)
        assert torch.equal(sampled, mu + torch.exp(log_std) * torch.randn_like(mu))
    old = pickle.loads(pickle.dumps(net))
    state = old.__dict__.copy()
    del state["_activation"]
    old.__setstate__(state)
    assert old._activation == activation and torch.equal(old.act(x), net(x))


def test_observation_normaliser_matches_hand_values_and_merges_exactly():
    """One update worked out by hand; batched updates equal the statistics of all data."""
    from agents.observation_normalizer import BatchObservationNormalizer
    norm = BatchObservationNormalizer(1, clip=5.0, eps=1e-4)
    out = norm(np.array([[1.0], [3.0]]))
    # batch mean 2, var 1, count 2 merged into mean 0, var 1, count 1e-4 (Chan et al.)
    total = 2.0001
    assert norm.count == pytest.approx(total)
    assert norm.mean[0] == pytest.approx(2 * 2 / total, rel=1e-12)
    var = (1e-4 * 1 + 2 * 1 + 2 ** 2 * 1e-4 * 2 / total) / total
    assert norm.var[0] == pytest.approx(var, rel=1e-12)
    assert out[:, 0] == pytest.approx((np.array([1.0, 3.0]) - 2 * 2 / total) / np.sqrt(var + 1e-8))
    assert norm.normalize(np.array([[1e6]]))[0, 0] == 5.0  # clipped

    rng = np.random.default_rng(0)
    data = rng.normal(3.0, 2.0, size=(640, 57)) * rng.uniform(0.1, 10, 57)
    norm = BatchObservationNormalizer(57, eps=1e-12)
    for chunk in np.split(data, 10):
        norm(chunk)
    assert np.allclose(norm.mean, data.mean(axis=0), rtol=1e-9)
    assert np.allclose(norm.var, data.var(axis=0), rtol=1e-9)
    norm.learning = False  # frozen for deployment: normalises, never updates
    mean = norm.mean.copy()
    norm(data[:5] + 100)
    assert np.array_equal(norm.mean, mean)
