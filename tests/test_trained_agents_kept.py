"""A finished run keeps its trained protagonist and adversary, small, loadable without the
checkpoint, acting as the checkpoint's agents do."""
import numpy as np
import pytest
import torch

from foundation.checkpoint import load_checkpoint, load_saved_agent
from foundation.config import override
from hiqarl.adversarial_training import AdversarialTrainConfig, AdversarialTrainer


LEARNING_PARTS = {"stock": ("_critic_approximator", "_target_critic_approximator",
                            "_replay_memory", "_optimizer"),
                  "fast": ("critic", "target_critic", "replay", "actor_optim", "critic_optim",
                           "alpha_optim")}


@pytest.mark.parametrize("method, learner", [("hiqarl", "stock"), ("rarl", "stock"),
                                             ("hiqarl", "fast"), ("rarl", "fast")])
def test_finished_runs_keep_both_agents_without_replay_memory(method, learner, locomotion_dir,
                                                              tmp_path):
    small = {"batch_size": 8, "initial_replay_size": 8, "warmup_transitions": 8, "hidden": "(16,)",
             "learner": learner, "compile": "false"}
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
        for part in LEARNING_PARTS[learner]:
            assert getattr(kept.inner, part) is None, part
            assert getattr(agents[role].inner, part) is not None, part
        assert agents[role].inner.replay_size > 0
        kept.deterministic = agents[role].deterministic = True
        state = np.random.default_rng(0).normal(size=agents[role].mdp_info.observation_space.shape[0] + (method == "hiqarl"))
        state[-1] = abs(state[-1])
        for agent in (kept, agents[role]):
            agent.episode_start()
        assert np.array_equal(kept.draw_action(state), agents[role].draw_action(state))
        kept.deterministic = agents[role].deterministic = False  # the same draws, too
        for agent in (kept, agents[role]):
            agent.episode_start()
        torch.manual_seed(3)
        drawn = kept.draw_action(state)
        torch.manual_seed(3)
        assert np.array_equal(drawn, agents[role].draw_action(state))
    (tmp_path / "checkpoint.pkl").unlink()
    assert load_saved_agent(tmp_path, "protagonist") is not None  # no checkpoint needed


def test_a_kept_protagonist_refers_to_its_gait_by_path_and_hash(train_tiny, locomotion_dir,
                                                               tmp_path):
    """The kept protagonist holds its own networks and a reference to the gait's folder, not a
    copy of the gait; it acts as the checkpoint's protagonist does, and refuses to load once the
    gait's files have changed."""
    import shutil
    import zipfile

    from agents.locomotion_policy import POLICY_FILE, LocomotionPolicy, folder_hash
    from foundation.errors import CheckpointError
    gait = tmp_path / "gait"
    shutil.copytree(locomotion_dir, gait)
    run = train_tiny("static", 0, f"locomotion_policy={gait}")
    names = zipfile.ZipFile(run / "protagonist.msh").namelist()
    assert not [n for n in names if n.startswith("locomotion.mushroom")]  # no copy of the gait
    kept = load_saved_agent(run, "protagonist")
    assert kept.locomotion_reference.path == str(gait.resolve())
    assert kept.locomotion_reference.sha256 == folder_hash(gait)
    obs = np.random.default_rng(0).normal(size=(5, 57))
    assert np.array_equal(kept.locomotion.act(obs), LocomotionPolicy.load(gait).act(obs))
    (gait / POLICY_FILE).write_bytes((gait / POLICY_FILE).read_bytes() + b"\0")  # changed
    with pytest.raises(CheckpointError, match="has changed since the agent was saved"):
        load_saved_agent(run, "protagonist")
    shutil.rmtree(gait)
    with pytest.raises(CheckpointError, match="holds no policy.msh"):
        load_saved_agent(run, "protagonist")


def test_a_protagonist_kept_with_a_copy_of_its_gait_still_loads():
    """Agents saved before references carry the gait inside: they load as they were saved."""
    from foundation.paths import RUNS_DIR
    kept = load_saved_agent(RUNS_DIR / "nav200-lanes" / "static" / "seed-100", "protagonist")
    assert kept.locomotion_reference is None and kept.locomotion is not None
