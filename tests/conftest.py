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
