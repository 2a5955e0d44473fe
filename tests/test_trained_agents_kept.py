"""A finished run keeps its trained protagonist and adversary, small, loadable without the
checkpoint, acting as the checkpoint's agents do."""
import numpy as np
import pytest

from foundation.checkpoint import load_checkpoint, load_saved_agent
from foundation.config import override
from hiqarl.adversarial_training import AdversarialTrainConfig, AdversarialTrainer


@pytest.mark.parametrize("method", ["hiqarl", "rarl"])
def test_finished_runs_keep_both_agents_without_replay_memory(method, locomotion_dir, tmp_path):
    small = {"batch_size": 8, "initial_replay_size": 8, "warmup_transitions": 8, "hidden": "(16,)"}
    overrides = {"method": method, "locomotion_policy": locomotion_dir, "iterations": 2,
                 "env.episode_s": 0.4, "schedule.temperatures_per_iteration": 2,
                 "schedule.fit_every": 1, "spdl.buffer_size": 4}
    overrides.update({f"{a}.{k}": v for a in ("protagonist", "adversary") for k, v in small.items()})
    trainer = AdversarialTrainer(override(AdversarialTrainConfig(), overrides), tmp_path)
    trainer.train(quiet=True, stop_after=1)
    assert not (tmp_path / "protagonist.msh").exists()  # unfinished: only the checkpoint
    trainer.train(quiet=True)
    agents, _ = load_checkpoint(tmp_path / "checkpoint.pkl", restore_rng=False)
    for role in ("protagonist", "adversary"):
        path = tmp_path / f"{role}.msh"
        assert path.stat().st_size < (tmp_path / "checkpoint.pkl").stat().st_size
        kept = load_saved_agent(tmp_path, role)
        # acting only: no critics, optimisers or replay memory
        assert kept.inner._critic_approximator is None and kept.inner._replay_memory is None
        assert kept.inner._optimizer is None
        assert agents[role].inner._replay_memory.size > 0
        kept.deterministic = agents[role].deterministic = True
        state = np.random.default_rng(0).normal(size=agents[role].mdp_info.observation_space.shape[0] + (method == "hiqarl"))
        state[-1] = abs(state[-1])
        for agent in (kept, agents[role]):
            agent.episode_start()
        assert np.array_equal(kept.draw_action(state), agents[role].draw_action(state))
    (tmp_path / "checkpoint.pkl").unlink()
    assert load_saved_agent(tmp_path, "protagonist") is not None  # no checkpoint needed
