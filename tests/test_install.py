"""The package installed outside the clone (``pip install .``): without a clone it makes the
Gymnasium task, trains and evaluates from the acting-only copies of the shipped gait and
benchmark adversary that it installs (package data), which act as the shipped folders do and
are named by them; what needs the clone's stored results says so in one line; HIQARL_ROOT
names a clone to read instead."""
import dataclasses
import hashlib
import json
import os
import shutil
import site as site_module
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch

from foundation.paths import PACKAGE_DATA_DIR, PRETRAINED_DIR, REPO_ROOT, SOURCE_FILE

PACKAGES = ("foundation", "environments", "agents", "hiqarl", "launchers")
GAIT, ADVERSARY = PRETRAINED_DIR / "locomotion", PRETRAINED_DIR / "benchmark_adversary"
GAIT_COPY, ADVERSARY_COPY = PACKAGE_DATA_DIR / "locomotion", PACKAGE_DATA_DIR / "benchmark_adversary"


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    """The package's wheel, built (``pip wheel``, no dependencies, no build isolation: offline)
    from a copy of its sources, so that no build folder of the clone leaks into it."""
    pytest.importorskip("setuptools", reason="building the package offline needs setuptools in "
                        "the test environment")
    tmp = tmp_path_factory.mktemp("wheel")
    source = tmp / "source"
    source.mkdir()
    shutil.copy(REPO_ROOT / "setup.py", source)
    for package in PACKAGES:
        shutil.copytree(REPO_ROOT / package, source / package,
                        ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps",
                    "--no-build-isolation", "-w", str(tmp / "dist"), str(source)],
                   check=True, capture_output=True, timeout=300)
    return next((tmp / "dist").glob("hiqarl-*.whl"))


@pytest.fixture(scope="module")
def installed(wheel, tmp_path_factory):
    """The package as pip installs it, into a folder outside the clone (no dependencies: the
    test's own environment provides them)."""
    site = tmp_path_factory.mktemp("installed") / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-compile",
                    "--target", str(site), str(wheel)],
                   check=True, capture_output=True, timeout=300)
    return site


def run_installed(site, code, root=None):
    env = {k: v for k, v in os.environ.items() if k != "HIQARL_ROOT"}
    env["PYTHONPATH"] = str(site)
    if root is not None:
        env["HIQARL_ROOT"] = str(root)
    return subprocess.run([sys.executable, "-c", code], cwd=site.parent, env=env,
                          capture_output=True, text=True, timeout=300)


def test_without_the_clone_what_needs_it_says_so_in_one_line(installed):
    """The paper's stored results, and the shipped folders of which no copy is installed (the
    pool adversary), need a clone: refused in one line before anything is written. (Tables of
    one's own runs in ./runs need none: the wheel's test makes one.)"""
    runs = installed.parent / "runs"
    table = run_installed(installed, "import hiqarl, sys; from launchers.cli import main; "
                          "print(hiqarl.__file__); sys.exit(main(['table', '--experiment', "
                          "'paper']))")
    assert table.returncode == 2
    assert table.stdout.strip().startswith(str(installed))  # the installed copy, not the clone
    lines = table.stderr.strip().splitlines()
    assert len(lines) == 1 and f"{runs / 'paper'} is not a results folder" in lines[0]
    assert "the paper's stored results are read from a clone: set HIQARL_ROOT" in lines[0]
    pool = run_installed(installed, "import sys; from launchers.cli import main; sys.exit(main("
                         "['evaluate', '--experiment', 'x', '--protocol', 'benchmark-pool']))")
    lines = pool.stderr.strip().splitlines()
    assert pool.returncode == 2 and len(lines) == 1
    assert "the shipped adversary results/pretrained/benchmark_adversary_pool" in lines[0]
    assert not runs.exists()


def test_hiqarl_root_names_the_clone(installed, tmp_path):
    out = run_installed(installed, "from hiqarl.adversarial_training import "
                        "AdversarialTrainConfig as C; p = C().locomotion_path; "
                        "print(p, (p / 'policy.msh').is_file())", root=REPO_ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == [str(REPO_ROOT / "results/pretrained/locomotion"), "True"]
    table = run_installed(installed, "import sys; from launchers.cli import main; sys.exit(main("
                          f"['table', '--experiment', 'paper-earlier-code', '--output-dir', {str(tmp_path)!r}]))",
                          root=REPO_ROOT)
    assert table.returncode == 0, table.stderr
    assert "Hi-QARL" in (tmp_path / "table.md").read_text()
    wrong = run_installed(installed, "from hiqarl.adversarial_training import "
                          "AdversarialTrainConfig as C; C().locomotion_path", root=tmp_path)
    assert f"HIQARL_ROOT={tmp_path} is not a clone of hiqarl" in wrong.stderr


def outside_environment() -> dict[str, str]:
    """The test's environment without HIQARL_ROOT or PYTHONPATH (nothing names the clone),
    MENAGERIE_ROOT made absolute (the commands run in another folder)."""
    env = {k: v for k, v in os.environ.items() if k not in ("HIQARL_ROOT", "PYTHONPATH")}
    if "MENAGERIE_ROOT" in env:
        env["MENAGERIE_ROOT"] = str(Path(env["MENAGERIE_ROOT"]).resolve())
    return env


@pytest.fixture(scope="module")
def fresh_env(wheel, tmp_path_factory):
    """A new virtual environment outside the clone with the wheel installed in it. Its
    site-packages sees the test environment's through a ``.pth`` file of plain paths (the
    dependencies come from there; that environment's own ``.pth`` files, an editable install's
    among them, are not run), after the wheel's own files."""
    env = tmp_path_factory.mktemp("venv") / "env"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(env)], check=True,
                   capture_output=True, timeout=120)
    python = env / "bin" / "python"
    purelib = subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_path("
                              "'purelib'))"], check=True, capture_output=True, text=True,
                             timeout=60).stdout.strip()
    seen = site_module.getsitepackages() + [site_module.getusersitepackages()]
    Path(purelib, "test-environment.pth").write_text("".join(f"{p}\n" for p in seen))
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "-q",
                    "--no-deps", "--no-compile", str(wheel)], check=True, capture_output=True,
                   timeout=300)
    return env


GYMNASIUM_STEPS = """
import json, sys
import gymnasium, numpy as np
import hiqarl
from agents.locomotion_policy import PolicyReference
from foundation.errors import CheckpointError
from foundation.paths import RUNS_DIR
out = {"package": hiqarl.__file__, "runs": str(RUNS_DIR)}
for adversary in ("still", "results/pretrained/benchmark_adversary"):
    env = gymnasium.make("hiqarl/Go1Navigation-v0", adversary=adversary)
    env.reset(seed=3)
    out[adversary] = [env.step(np.array([0.8, 0.1 * i, -0.2], dtype=np.float32))[:2]
                      for i in range(4)]
    out[adversary] = [[o.tolist(), r] for o, r in out[adversary]]
reference = env.unwrapped.protagonist.locomotion.reference
out["reference"] = [reference.path, reference.sha256]
try:
    PolicyReference(reference.path, "0" * 64).load()
except CheckpointError as err:
    out["other_hash"] = str(err)
print(json.dumps(out))
"""
"""Four steps of the navigation task, against the still box and the shipped adversary, from
Gymnasium; the gait's reference; a reference to the shipped gait with another hash."""


def test_a_wheel_in_a_fresh_environment_runs_without_a_clone(fresh_env, tmp_path):
    """From a fresh environment, with no HIQARL_ROOT and the working directory outside the
    clone: the navigation task steps from Gymnasium, a tiny run trains into ./runs and is
    evaluated, all on the package's acting-only copies, with the bits, the references and the
    stored settings of the clone's shipped folders."""
    import gymnasium

    import hiqarl  # noqa: F401  (registers the task)
    from agents.locomotion_policy import PolicyReference
    from conftest import TINY_SAC
    from foundation.checkpoint import load_saved_agent
    from hiqarl.benchmark import (BenchmarkConfig, benchmark_settings, evaluate_calibration,
                                  evaluate_run)
    work = tmp_path / "work"
    work.mkdir()
    assert not work.resolve().is_relative_to(REPO_ROOT)

    def run(*command: str) -> subprocess.CompletedProcess:
        out = subprocess.run([str(c) for c in command], cwd=work, env=outside_environment(),
                             capture_output=True, text=True, timeout=300)
        assert out.returncode == 0, out.stderr
        return out

    steps = json.loads(run(fresh_env / "bin" / "python", "-c", GYMNASIUM_STEPS).stdout)
    assert Path(steps["package"]).is_relative_to(fresh_env)  # the wheel's copy, not the clone
    assert steps["runs"] == str(work / "runs")
    for adversary in ("still", str(ADVERSARY)):  # the clone's full folders, the same bits
        env = gymnasium.make("hiqarl/Go1Navigation-v0", adversary=adversary)
        env.reset(seed=3)
        here = [env.step(np.array([0.8, 0.1 * i, -0.2], dtype=np.float32))[:2] for i in range(4)]
        name = adversary if adversary == "still" else "results/pretrained/benchmark_adversary"
        assert steps[name] == [[o.tolist(), r] for o, r in here]
    assert PolicyReference(*steps["reference"]) == PolicyReference.of(GAIT)
    assert "results/pretrained/locomotion has changed since the agent was saved" in steps[
        "other_hash"]

    tiny = ["iterations=1", "env.episode_s=0.4", "schedule.temperatures_per_iteration=1"] + [
        f"{a}.{k}={v}" for a in ("protagonist", "adversary") for k, v in TINY_SAC.items()]
    hiqarl_command = fresh_env / "bin" / "hiqarl"
    run(hiqarl_command, "train", "--method", "static", "--seed", "0", "--config", "quick",
        "--experiment", "exp", "--quiet", *tiny)
    trained = work / "runs" / "exp" / "static" / "seed-0"
    assert (trained / "done.json").is_file()
    assert json.loads((trained / "config.json").read_text())["locomotion_policy"] == \
        "results/pretrained/locomotion"
    kept = load_saved_agent(trained, "protagonist")  # in the clone: the full gait
    assert kept.locomotion_reference == PolicyReference.of(GAIT)

    run(hiqarl_command, "evaluate", "--experiment", "exp", "--methods", "static",
        "--episodes", "1")
    cfg = dataclasses.replace(BenchmarkConfig(), episodes=1)
    stored = json.loads((trained / "benchmark.json").read_text())
    assert stored["settings"] == benchmark_settings(cfg, ADVERSARY)  # named as the clone's
    table = run(hiqarl_command, "table", "--experiment", "exp")  # tables of ./runs, no clone
    assert "| Static |" in table.stdout and (work / "runs/exp/table.md").is_file()
    walker = json.loads((work / "runs/exp/calibration/swerve/benchmark.json").read_text())
    assert walker["settings"]["locomotion_policy"] == "results/pretrained/locomotion"
    assert walker["settings"]["adversary_sha256"] == hashlib.sha256(
        (ADVERSARY / "agent.msh").read_bytes()).hexdigest()

    group = tmp_path / "in-clone"  # the same run and walkers, evaluated in the clone
    shutil.copytree(trained, group / "static" / "seed-0")
    evaluate_run(group / "static" / "seed-0", "static", cfg, ADVERSARY,
                 benchmark_settings(cfg, ADVERSARY))
    again = json.loads((group / "static" / "seed-0" / "benchmark.json").read_text())
    assert again["episodes"] == stored["episodes"]
    list(evaluate_calibration(group, cfg, ADVERSARY, GAIT))
    assert json.loads((group / "calibration/swerve/benchmark.json").read_text()) == walker


def test_the_package_copies_act_as_the_shipped_folders():
    """The acting-only copies hold neither the PPO value network nor the SAC critics and
    optimisers, are a fraction of the size, record the shipped folders' current hashes, and act
    bit-identically: the gait on batches and single rows, the adversary's mean and its drawn
    actions from one torch seed."""
    from agents.decimated import mean_action
    from agents.locomotion_policy import LocomotionPolicy, PolicyReference, folder_hash
    from foundation.paths import copy_source
    from hiqarl.benchmark import BenchmarkConfig, benchmark_settings, load_adversary

    gait_names = zipfile.ZipFile(GAIT_COPY / "policy.msh").namelist()
    assert not [n for n in gait_names if n.startswith(("_V.", "_optimizer"))]
    adversary_names = zipfile.ZipFile(ADVERSARY_COPY / "agent.msh").namelist()
    assert not [n for n in adversary_names if n.startswith("inner.mushroom/") and n.split(
        "/")[1].split(".")[0] in ("_critic_approximator", "_target_critic_approximator",
                                  "_replay_memory", "_optimizer", "_alpha_optim")]
    assert (GAIT_COPY / "policy.msh").stat().st_size < (GAIT / "policy.msh").stat().st_size / 5
    assert (ADVERSARY_COPY / "agent.msh").stat().st_size < (
        ADVERSARY / "agent.msh").stat().st_size / 5
    assert copy_source(GAIT_COPY)["sha256"] == folder_hash(GAIT)
    assert copy_source(ADVERSARY_COPY)["sha256"] == hashlib.sha256(
        (ADVERSARY / "agent.msh").read_bytes()).hexdigest()
    assert copy_source(GAIT) is None

    full, copy = LocomotionPolicy.load(GAIT), LocomotionPolicy.load(GAIT_COPY)
    assert copy.reference == full.reference == PolicyReference.of(GAIT)
    obs = np.random.default_rng(0).normal(size=(64, 57))
    assert np.array_equal(full.act(obs), copy.act(obs))
    assert all(np.array_equal(full.act(row), copy.act(row)) for row in obs[:8])

    full, copy = load_adversary(ADVERSARY).inner, load_adversary(ADVERSARY_COPY).inner
    states = np.random.default_rng(1).normal(size=(32, full.mdp_info.observation_space.shape[0]))
    for state in states:
        assert np.array_equal(mean_action(full, state), mean_action(copy, state))
        torch.manual_seed(7)
        drawn = full.draw_action(state)
        torch.manual_seed(7)
        assert np.array_equal(drawn, copy.draw_action(state))
    cfg = BenchmarkConfig()
    assert benchmark_settings(cfg, ADVERSARY_COPY) == benchmark_settings(cfg, ADVERSARY)


def test_a_changed_copy_is_refused(tmp_path):
    """A copy whose files are not the ones it was made with loads neither as a gait nor as an
    adversary: its record would name bits it no longer holds."""
    from agents.locomotion_policy import LocomotionPolicy
    from foundation.errors import CheckpointError
    from hiqarl.benchmark import load_adversary
    for folder, name, load in ((GAIT_COPY, "policy.msh", LocomotionPolicy.load),
                               (ADVERSARY_COPY, "config.json", load_adversary)):
        changed = tmp_path / folder.name
        shutil.copytree(folder, changed)
        (changed / name).write_bytes((changed / name).read_bytes() + b"\n")
        with pytest.raises(CheckpointError, match=f"{name} is not the file the acting-only copy"):
            load(changed)


def test_the_command_makes_the_copies(tmp_path, capsys):
    """launchers/package_pretrained.py (the COMMAND beside the copies) makes copies with the
    committed records that act as the committed ones; it never writes into results/pretrained."""
    from agents.locomotion_policy import LocomotionPolicy
    from foundation.paths import copy_source
    from launchers.package_pretrained import main
    assert (PACKAGE_DATA_DIR / "COMMAND").read_text().split() == [
        "python", "launchers/package_pretrained.py"]
    assert main(["--output", str(PRETRAINED_DIR / "copies")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "the shipped folders are never written" in err[0]
    assert not (PRETRAINED_DIR / "copies").exists()
    assert main(["--output", str(tmp_path)]) == 0
    for name in ("locomotion", "benchmark_adversary"):
        made, committed = copy_source(tmp_path / name), copy_source(PACKAGE_DATA_DIR / name)
        assert {k: v for k, v in made.items() if k != "files"} == {
            k: v for k, v in committed.items() if k != "files"}
        assert sorted(p.name for p in (tmp_path / name).iterdir()) == sorted(
            [*committed["files"], SOURCE_FILE])
    obs = np.random.default_rng(2).normal(size=(16, 57))
    assert np.array_equal(LocomotionPolicy.load(tmp_path / "locomotion").act(obs),
                          LocomotionPolicy.load(GAIT_COPY).act(obs))
