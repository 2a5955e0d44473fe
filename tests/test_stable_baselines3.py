"""Stable-Baselines3 on both Gymnasium tasks: the block of docs/gymnasium.md, run as it stands.
SB3's checker passes without a warning, and its SAC and PPO train on each task for the steps
the block asks."""
import re
import warnings

import numpy as np
import pytest

from foundation.paths import REPO_ROOT

pytest.importorskip("stable_baselines3", reason="Stable-Baselines3 is not installed (it comes "
                    "with the test extra: pip install -e \".[test]\")")

DOC = REPO_ROOT / "docs" / "gymnasium.md"


def docs_block() -> str:
    """The Python block of docs/gymnasium.md's Stable-Baselines3 section."""
    section = DOC.read_text().split("## Stable-Baselines3", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.DOTALL).group(1)


def test_the_docs_block_checks_and_trains_sac_and_ppo_on_both_tasks():
    namespace = {}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        exec(compile(docs_block(), str(DOC), "exec"), namespace)
    warned = [str(w.message) for w in caught if "stable_baselines3" in w.filename
              or "torch.jit" in str(w.message)]
    assert warned == []  # neither SB3 (its checker included) nor the task's imports warn
    steps, tasks = namespace["STEPS"], namespace["TASKS"]
    models, returns = namespace["models"], namespace["returns"]
    assert set(models) == {(task, name) for task in tasks for name in ("SAC", "PPO")}
    for (task, name), model in models.items():
        assert model.num_timesteps == steps
        if name == "SAC":  # one gradient step per environment step after learning_starts
            assert model.replay_buffer.size() == steps
            assert model._n_updates == steps - model.learning_starts
        else:  # 300 steps: three rollouts of n_steps = 100, each n_epochs = 2 passes
            assert model._n_updates == steps // model.n_steps * model.n_epochs
        assert np.isfinite(returns[task, name])
