"""Test set-up: the Go1 model comes from ../shared/menagerie when MENAGERIE_ROOT is not set."""
import os
from pathlib import Path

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
