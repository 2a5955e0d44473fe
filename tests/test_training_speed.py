"""The training speed measurement times what training does: both learners take full SAC
updates on their turn; its ratios are per-round medians."""
import numpy as np
import pytest
import torch

from foundation.config import override
from hiqarl.adversarial_training import AdversarialTrainConfig
from hiqarl.training_speed import build_variant, ratio_table


def tiny(locomotion_dir):
    small = {"batch_size": 8, "initial_replay_size": 8, "warmup_transitions": 8,
             "hidden": "(16,)"}
    overrides = {"locomotion_policy": locomotion_dir, "env.episode_s": 0.4,
                 "schedule.fit_every": 1}
    overrides.update({f"{role}.{k}": v for role in ("protagonist", "adversary")
                      for k, v in small.items()})
    return override(AdversarialTrainConfig(), overrides)


def actor_weights(agent):
    sac = agent.inner
    if hasattr(sac, "actor"):
        return torch.cat([p.detach().flatten() for p in sac.actor.parameters()]).numpy()
    return sac.policy.get_weights()


@pytest.mark.parametrize("name, learner", [("lean-inference", "SAC"), ("fastsac", "FastSAC")])
def test_each_agent_learns_on_its_half_of_a_round(name, learner, locomotion_dir):
    variant = build_variant(name, tiny(locomotion_dir))
    core = variant.core
    assert type(core.agents["protagonist"].inner).__name__ == learner
    assert variant.fit_steps == core.mdp.k  # fit_every=1: one update per navigation step
    filled = {role: a.inner.replay_size for role, a in core.agents.items()}
    assert all(n == 8 + 8 for n in filled.values())  # warm-up + one batch: full updates
    before = {role: actor_weights(a) for role, a in core.agents.items()}
    assert variant.run(4 * core.mdp.k) > 0
    for role, agent in core.agents.items():  # each learned on its half (2 navigation steps)
        assert agent.inner.replay_size == filled[role] + 2
        assert not np.array_equal(actor_weights(agent), before[role]), role


def test_ratio_table_by_hand():
    rates = {"stock": [100.0, 200.0, 110.0], "fastsac": [400.0, 500.0, 460.0],
             "mujoco": [1000.0, 1000.0, 1100.0]}
    lines = ratio_table(rates)
    # per-round ratios to stock: 4.0, 2.5, 4.18 -> median 4.0; to MuJoCo: 0.4, 0.5, 0.418 -> 0.418
    assert "x 4.00 of stock" in lines[1] and "0.418 of MuJoCo alone" in lines[1]
    assert lines[1].split()[1] == "460"  # median steps/s
    assert "x 1.00 of stock" in lines[0] and lines[2].split()[1] == "1000"
