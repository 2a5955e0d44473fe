"""Make the package's acting-only copies of the shipped gait and benchmark adversary.

    python launchers/package_pretrained.py [--output DIR]

Reads a clone's results/pretrained/locomotion and results/pretrained/benchmark_adversary and
writes, under ``--output`` (default: :data:`foundation.paths.PACKAGE_DATA_DIR`, the package data
that a package installed without a clone reads in their place):

- ``locomotion/``: ``policy.msh``, the PPO agent without its value network and optimiser (its
  mean network, log-sigma and observation normaliser act), and ``env_config.json``;
- ``benchmark_adversary/``: ``agent.msh``, the adversary's acting copy (its SAC's critics,
  their targets, the optimisers and the replay memory left out:
  :meth:`agents.decimated.DecimatedAgent.acting_copy`), and ``config.json`` (the game it was
  trained in, which evaluations check);
- in each, ``SOURCE.json`` (:func:`foundation.paths.copy_source`): the folder it was made from,
  that folder's hash as references and stored settings name it
  (:func:`agents.locomotion_policy.folder_hash` of the gait, the sha256 of the adversary's
  ``agent.msh``) and the sha256 of each file written.

The copies act bit-identically to the folders they were made from (tests/test_install.py);
every file is written atomically, the source folders are never changed. Rerun it whenever a
shipped folder changes.
"""
from __future__ import annotations

import hashlib
import shutil
import sys
from pathlib import Path

from agents.decimated import DecimatedAgent
from agents.locomotion_policy import (
    CONFIG_FILE,
    POLICY_FILE,
    export_policy,
    folder_hash,
    load_trained_agent,
)
from foundation.atomic_io import atomic_write, atomic_write_json
from foundation.checkpoint import copy_without, load_saved_agent, save_agent
from foundation.errors import CheckpointError, ConfigError
from foundation.paths import (
    PACKAGE_DATA_DIR,
    PRETRAINED_DIR,
    SOURCE_FILE,
    require_clone,
    shown_path,
)
from hiqarl.command_arguments import CommandParser, reports_refusals

PPO_LEARNING_ONLY = ("_V", "_optimizer")
"""What the PPO agent of a gait needs only to learn: its value network and optimiser."""
ADVERSARY_FILE = "agent.msh"
ADVERSARY_CONFIG = "config.json"


def sha256_of(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def write_source(copy: Path, source: Path, sha256: str, sha256_of_what: str,
                 files: tuple[str, ...]) -> None:
    """The copy's :data:`SOURCE_FILE`, written last: what marks ``copy`` as complete."""
    atomic_write_json(copy / SOURCE_FILE, {
        "made_from": shown_path(source), "sha256": sha256, "sha256_of": sha256_of_what,
        "files": {name: sha256_of(copy / name) for name in files}})


def package_gait(source: Path, copy: Path) -> Path:
    """The acting-only copy of the policy folder ``source`` in ``copy``."""
    agent, env_cfg = load_trained_agent(source)
    export_policy(copy_without(agent, PPO_LEARNING_ONLY), env_cfg, copy)
    write_source(copy, source, folder_hash(source),
                 f"{POLICY_FILE} and {CONFIG_FILE} (agents.locomotion_policy.folder_hash)",
                 (POLICY_FILE, CONFIG_FILE))
    return copy


def package_adversary(source: Path, copy: Path) -> Path:
    """The acting-only copy of the exported adversary folder ``source`` in ``copy``."""
    agent = load_saved_agent(source, "adversary")
    if not isinstance(agent, DecimatedAgent):
        raise CheckpointError(f"{source / ADVERSARY_FILE} holds a {type(agent).__name__}, not "
                              "an exported adversary (a DecimatedAgent)")
    save_agent(copy / ADVERSARY_FILE, agent.acting_copy())
    atomic_write(copy / ADVERSARY_CONFIG,
                 lambda tmp: shutil.copyfile(source / ADVERSARY_CONFIG, tmp))
    write_source(copy, source, sha256_of(source / ADVERSARY_FILE), ADVERSARY_FILE,
                 (ADVERSARY_FILE, ADVERSARY_CONFIG))
    return copy


@reports_refusals
def main(argv: list[str] | None = None) -> int:
    parser = CommandParser(__doc__)
    parser.add_argument("--output", type=Path, default=PACKAGE_DATA_DIR,
                        help="folder of the copies (default: the package data)")
    args = parser.parse_args(argv)
    output = args.output.resolve()
    if output.is_relative_to(PRETRAINED_DIR.resolve()):
        raise ConfigError(f"--output {args.output} lies in {shown_path(PRETRAINED_DIR)}: the "
                          "shipped folders are never written; pick a folder outside it")
    require_clone("the shipped gait and benchmark adversary")
    for line in (package_gait(PRETRAINED_DIR / "locomotion", output / "locomotion"),
                 package_adversary(PRETRAINED_DIR / "benchmark_adversary",
                                   output / "benchmark_adversary")):
        print(f"wrote {line}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
