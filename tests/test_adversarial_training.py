"""The adversarial training loop: every method on a tiny run, alternation, resume equivalence."""
import csv
import dataclasses

import numpy as np
import pytest
import torch

from environments.navigation import Go1Navigation
from foundation.checkpoint import load_checkpoint
from foundation.config import ConfigError, override
from hiqarl.adversarial_training import METHODS, AdversarialTrainConfig, AdversarialTrainer
from hiqarl.two_agent_core import TwoAgentCore


def tiny(method, locomotion_dir, **extra):
    small = {"batch_size": 8, "initial_replay_size": 8, "warmup_transitions": 8,
             "hidden": "(16,)", "compile": "false"}
    overrides = {"method": method, "locomotion_policy": locomotion_dir, "iterations": 3,
                 "env.episode_s": 0.4, "schedule.temperatures_per_iteration": 2,
                 "schedule.fit_every": 1, "spdl.buffer_size": 4, "spdl.xi": -1e6}
    overrides.update({f"protagonist.{k}": v for k, v in small.items()})
    overrides.update({f"adversary.{k}": v for k, v in small.items()})
    overrides.update(extra)
    return override(AdversarialTrainConfig(), overrides)


def read_log(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.parametrize("method", sorted(METHODS))
def test_each_method_runs_a_tiny_iteration(method, locomotion_dir, tmp_path, monkeypatch):
    phases = 2 if METHODS[method].adversary_learns else 1
    episodes = 2 * phases  # 2 temperatures per phase; the protagonist's phase comes last
    # the environment's success flag, set on every step of the last episode only: the log's
    # success rates are then 1 / episodes over all episodes and 1 / 2 over the protagonist's
    started = []
    reset, step = Go1Navigation.reset, Go1Navigation.step
    monkeypatch.setattr(Go1Navigation, "reset",
                        lambda self, *a, **k: (started.append(1), reset(self, *a, **k))[1])

    def step_succeeding_in_the_last_episode(self, action):
        obs, reward, absorbing, record = step(self, action)
        return obs, reward, absorbing, dataclasses.replace(record, success=len(started) == episodes)
    monkeypatch.setattr(Go1Navigation, "step", step_succeeding_in_the_last_episode)
    cfg = tiny(method, locomotion_dir, iterations=1)
    summary = AdversarialTrainer(cfg, tmp_path).train(quiet=True)
    rows = read_log(tmp_path / "log.csv")
    assert summary["iterations"] == 1 and len(rows) == 1
    assert int(rows[0]["episodes"]) == episodes == len(started)
    assert float(rows[0]["success_rate"]) == pytest.approx(1 / episodes)
    assert float(rows[0]["success_rate_protagonist_phase"]) == pytest.approx(0.5)
    terms = [float(rows[0]["reward_" + t]) for t in ("moving_to_target", "heading", "reach_target",
                                                       "collision", "stall")]
    assert sum(terms) == pytest.approx(float(rows[0]["protagonist_return"]), rel=1e-4, abs=1e-6)
    agents, state = load_checkpoint(tmp_path / "checkpoint.pkl", restore_rng=False)
    if METHODS[method].adversary_learns:
        assert agents["adversary"].inner.replay_size == 2 * 4  # 2 episodes x 4 navigation steps
    assert agents["protagonist"].inner.replay_size == 2 * 4
    if method == "hiqarl":
        assert float(rows[0]["temperature_mean"]) > 0 and rows[0]["spdl_shape"] != ""
        assert rows[0]["adversary_alpha"] != "" and rows[0]["adversary_entropy"] != ""
    else:
        assert rows[0]["temperature_mean"] == "nan"


def test_alternation_who_fits_when(locomotion_dir, tmp_path, monkeypatch):
    cfg = tiny("rarl", locomotion_dir, iterations=1)
    calls = []
    original = TwoAgentCore.run

    def spy(self, *args, **kwargs):
        calls.append(tuple(kwargs["learners"]))
        return original(self, *args, **kwargs)
    monkeypatch.setattr(TwoAgentCore, "run", spy)
    AdversarialTrainer(cfg, tmp_path).train(quiet=True)
    assert calls == [("adversary",), ("adversary",), ("protagonist",), ("protagonist",)]


def learner_weights(sac) -> dict[str, np.ndarray]:
    """Every network's parameters of a SAC learner (FastSAC or MushroomRL's), flat."""
    if hasattr(sac, "critic"):  # FastSAC
        nets = {"actor": sac.actor, "critic": sac.critic, "target": sac.target_critic}
        out = {k: torch.cat([p.detach().flatten() for p in n.parameters()]).numpy()
               for k, n in nets.items()}
        return {**out, "log_alpha": sac.log_alpha.detach().numpy()}
    return {"actor": sac.policy.get_weights(),
            "critic": np.concatenate([m.get_weights() for m in sac._critic_approximator.model]),
            "target": np.concatenate([m.get_weights()
                                      for m in sac._target_critic_approximator.model]),
            "log_alpha": sac._log_alpha.detach().numpy()}


@pytest.mark.parametrize("learner, compiled", [("stock", "false"), ("fast", "true")])
def test_killed_and_resumed_run_ends_like_an_uninterrupted_one(learner, compiled, locomotion_dir,
                                                                tmp_path, monkeypatch):
    learner_cfg = {f"{role}.{k}": v for role in ("protagonist", "adversary")
                   for k, v in (("learner", learner), ("compile", compiled))}
    cfg = tiny("hiqarl", locomotion_dir, **learner_cfg)
    AdversarialTrainer(cfg, tmp_path / "straight").train(quiet=True)
    AdversarialTrainer(cfg, tmp_path / "resumed").train(quiet=True, stop_after=2)  # "killed"
    assert len(read_log(tmp_path / "resumed" / "log.csv")) == 2
    iterations = []
    original = AdversarialTrainer._iteration
    monkeypatch.setattr(AdversarialTrainer, "_iteration",
                        lambda self, *a: (iterations.append(1), original(self, *a))[1])
    AdversarialTrainer(cfg, tmp_path / "resumed").train(quiet=True)
    assert len(iterations) == 1  # resumed from the checkpoint of iteration 2, not redone
    a_agents, a_state = load_checkpoint(tmp_path / "straight" / "checkpoint.pkl", restore_rng=False)
    b_agents, b_state = load_checkpoint(tmp_path / "resumed" / "checkpoint.pkl", restore_rng=False)
    for name in ("protagonist", "adversary"):
        wa, wb = learner_weights(a_agents[name].inner), learner_weights(b_agents[name].inner)
        assert type(a_agents[name].inner).__name__ == ("FastSAC" if learner == "fast" else
                                                       "TemperatureSAC" if name == "adversary"
                                                       else "SAC")
        for part in wa:
            assert np.array_equal(wa[part], wb[part]), (name, part)
    assert a_state["curriculum"] == b_state["curriculum"]
    assert a_state["env_rng"] == b_state["env_rng"]
    drop_wall = lambda rows: [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]  # noqa
    assert drop_wall(read_log(tmp_path / "straight" / "log.csv")) == \
        drop_wall(read_log(tmp_path / "resumed" / "log.csv"))
    assert a_state["curriculum"]["n_updates"] >= 1


def test_bad_input(locomotion_dir, tmp_path):
    with pytest.raises(ConfigError, match="'hiqarl2'"):
        override(AdversarialTrainConfig(), {"method": "hiqarl2"})
    with pytest.raises(ConfigError, match="eps=-1.0 must be > 0"):
        override(AdversarialTrainConfig(), {"spdl.eps": -1})
    with pytest.raises(ConfigError, match="not a number"):
        override(AdversarialTrainConfig(), {"spdl.xi": "high"})
    cfg = tiny("rarl", locomotion_dir, iterations=1)
    AdversarialTrainer(cfg, tmp_path).train(quiet=True)
    with pytest.raises(ConfigError, match="method: 'rarl' -> 'hiqarl'"):
        AdversarialTrainer(override(cfg, {"method": "hiqarl"}), tmp_path)
    # RARL never reads the curriculum's config: a change there is the same run, finished
    assert AdversarialTrainer(override(cfg, {"spdl.init_rate": 7.0}), tmp_path).finished
    with pytest.raises(ConfigError, match="protagonist.batch_size: 8 -> 16"):
        AdversarialTrainer(override(cfg, {"protagonist.batch_size": 16}), tmp_path)


def test_a_stored_config_without_a_learner_is_a_stock_sac_run(tmp_path):
    import json

    from agents.sac_config import SACConfig
    from foundation.config import from_dict, to_dict
    assert from_dict(SACConfig, {}).learner == "stock"  # stored before the field existed
    assert from_dict(SACConfig, {"learner": "fast"}).learner == "fast"
    stored = to_dict(AdversarialTrainConfig(method="rarl"))
    for role in ("protagonist", "adversary"):
        del stored[role]["learner"]
    (tmp_path / "config.json").write_text(json.dumps(stored))
    with pytest.raises(ConfigError, match="protagonist.learner: 'stock' -> 'fast'"):
        AdversarialTrainer(AdversarialTrainConfig(method="rarl"), tmp_path)  # today's default
    stock = override(AdversarialTrainConfig(method="rarl"),
                     {"protagonist.learner": "stock", "adversary.learner": "stock"})
    AdversarialTrainer(stock, tmp_path)  # the same config


def test_training_learns_with_fastsac_and_evaluation_with_stock_sac():
    """Both training presets learn both agents with FastSAC; SACConfig's own default, which the
    best response and the benchmark adversary's training use, stays MushroomRL's SAC."""
    from agents.sac_config import SACConfig
    from hiqarl.adversarial_training import PRESETS
    from hiqarl.best_response import BestResponseConfig
    for name, cfg in PRESETS.items():
        assert (cfg.protagonist.learner, cfg.adversary.learner) == ("fast", "fast"), name
        assert cfg.protagonist.compile and not cfg.protagonist.bf16
    assert SACConfig().learner == "stock"  # hiqarl/benchmark_adversary.py builds on it
    assert BestResponseConfig().sac.learner == "stock"


def test_every_preset_trains_with_the_lane_drawn_and_the_benchmark_keeps_its_room():
    """The training room draws the moving box's lane at each episode (docs/transfer.md); the
    benchmark's lane, x = 0, lies inside the drawn range."""
    from environments.navigation_layouts import LAYOUTS
    from hiqarl.adversarial_training import PRESETS
    from hiqarl.benchmark import PROTOCOLS
    for name, cfg in PRESETS.items():
        assert cfg.env.layout == "training_lanes", name
    low, high = LAYOUTS["training_lanes"].moving_obstacle_x_range
    assert low < LAYOUTS["benchmark"].moving_obstacle_x < high
    assert {p.cfg.env.layout for name, p in PROTOCOLS.items()
            if "two-moving" not in name} == {"benchmark"}  # docs/many_obstacles.md: its own room


def test_a_stored_environment_without_the_newer_fields_reads_as_it_ran():
    from environments.navigation_config import NavigationEnvConfig
    from foundation.config import from_dict
    old = from_dict(NavigationEnvConfig, {"layout": "training"})  # stored before both fields
    assert old.position_frame == "world" and old.limit_command_rate is False
    new = from_dict(NavigationEnvConfig, {"position_frame": "room", "limit_command_rate": True})
    assert new.position_frame == "room" and new.limit_command_rate is True


def test_xi_follows_the_runs_environment(locomotion_dir, tmp_path):
    """An unset spdl.xi takes the threshold rule of the run's own environment: 20-s episodes
    237.1; 12-s episodes paying 20 at the target 192.2 (worked out by hand: 1.3 per step
    walking, 20.5 at the target, gamma 0.99, 120 steps, reached after 90); a given xi stays."""
    from hiqarl.adversarial_training import trainer_for
    g = 0.99
    by_hand = (1.3 * (1 - g ** 90) / (1 - g) + 20.5 * (g ** 90 - g ** 120) / (1 - g)
               + 1.3 * (1 - g ** 120) / (1 - g)) / 2
    assert by_hand == pytest.approx(192.2, abs=0.05)
    base = [f"locomotion_policy={locomotion_dir}"]
    paper = trainer_for("hiqarl", 0, "paper", base, "x", tmp_path).cfg
    assert paper.spdl.xi == pytest.approx(237.1)
    changed = trainer_for("hiqarl", 0, "paper", base + ["env.episode_s=12",
                          "env.scales.reach_target=20"], "y", tmp_path).cfg
    assert changed.spdl.xi == pytest.approx(by_hand, abs=0.05)
    given = trainer_for("hiqarl", 0, "paper", base + ["env.episode_s=12", "spdl.xi=150"], "z",
                        tmp_path).cfg
    assert given.spdl.xi == 150.0
    assert AdversarialTrainConfig().spdl.xi is None  # unset until a run resolves it
