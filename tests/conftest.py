"""Test set-up: the Go1 model comes from ../shared/menagerie when MENAGERIE_ROOT is not set;
MuJoCo renders offscreen through EGL unless MUJOCO_GL says otherwise (it reads the variable when
first imported, so it is set here, before any test module imports it)."""
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest
import torch

from foundation.paths import REPO_ROOT

_local = REPO_ROOT.parent / "shared" / "menagerie"
if "MENAGERIE_ROOT" not in os.environ and _local.is_dir():
    os.environ["MENAGERIE_ROOT"] = str(_local)


@pytest.fixture(autouse=True)
def _one_torch_thread():
    torch.set_num_threads(1)
    yield


@pytest.fixture(scope="session")
def locomotion_dir(tmp_path_factory):
    """A freshly initialised (untrained) PPO locomotion policy folder, for runs of tiny tests."""
    from agents.locomotion_policy import export_policy
    from agents.ppo import PPOConfig, build_ppo_agent
    from environments.locomotion import Go1Locomotion
    path = tmp_path_factory.mktemp("loco")
    env = Go1Locomotion(n_envs=1)
    export_policy(build_ppo_agent(env.info, PPOConfig()), env.cfg, path)
    return str(path)


TINY_SAC = {"batch_size": 8, "initial_replay_size": 8, "warmup_transitions": 8,
            "hidden": "(16,)", "compile": "false"}
"""SAC overrides that make a test's run fit and act in milliseconds."""


@pytest.fixture
def train_tiny(tmp_path, locomotion_dir):
    """``train_tiny(method, seed)`` trains one iteration of a tiny run (one 0.4 s episode per
    phase, :data:`TINY_SAC` for both agents, the untrained gait) with ``hiqarl train`` into
    ``tmp_path/exp`` and returns its run folder."""
    from launchers import train

    def run(method: str, seed: int = 0, *extra: str):
        overrides = [f"locomotion_policy={locomotion_dir}", "iterations=1", "env.episode_s=0.4",
                     "schedule.temperatures_per_iteration=1", *extra] + [
            f"{a}.{k}={v}" for a in ("protagonist", "adversary") for k, v in TINY_SAC.items()]
        assert train.main(["--method", method, "--seed", str(seed), "--config", "quick",
                           "--runs-dir", str(tmp_path), "--experiment", "exp", "--quiet",
                           *overrides]) == 0
        return tmp_path / "exp" / method / f"seed-{seed}"
    return run
