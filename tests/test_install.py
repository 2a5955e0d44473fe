"""A copy of the package installed outside the clone (``pip install .``) finds the shipped
artefacts through HIQARL_ROOT, and says in one line what to do without it."""
import os
import subprocess
import sys

import pytest

from foundation.paths import REPO_ROOT


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """The package as pip installs it, into a folder outside the clone (no dependencies: the
    test's own environment provides them)."""
    pytest.importorskip("setuptools", reason="building the package offline needs setuptools in "
                        "the test environment")
    site = tmp_path_factory.mktemp("installed") / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps",
                    "--no-build-isolation", "--no-compile", "--target", str(site), str(REPO_ROOT)],
                   check=True, capture_output=True, timeout=300)
    return site


def run_installed(site, code, root=None):
    env = {k: v for k, v in os.environ.items() if k != "HIQARL_ROOT"}
    env["PYTHONPATH"] = str(site)
    if root is not None:
        env["HIQARL_ROOT"] = str(root)
    return subprocess.run([sys.executable, "-c", code], cwd=site.parent, env=env,
                          capture_output=True, text=True, timeout=300)


def test_without_the_clone_a_command_says_what_to_do(installed):
    runs = installed.parent / "runs"
    out = run_installed(installed, "import hiqarl, sys; from launchers.cli import main; "
                        "print(hiqarl.__file__); sys.exit(main(['train', '--method', 'rarl', "
                        f"'--runs-dir', {str(runs)!r}]))")
    assert out.returncode == 2
    assert out.stdout.strip().startswith(str(installed))  # the installed copy, not the clone
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "set HIQARL_ROOT to a clone" in lines[0]
    assert "results/pretrained/locomotion" in lines[0] and not runs.exists()
    table = run_installed(installed, "import sys; from launchers.cli import main; "
                          "sys.exit(main(['table', '--experiment', 'paper']))")
    assert table.returncode == 2 and "hiqarl table is read from the repository" in table.stderr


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
