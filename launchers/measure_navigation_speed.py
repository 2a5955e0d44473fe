"""Speed measurement (not a test): the cost of the navigation layer over plain locomotion.

    hiqarl measure-navigation-speed [--policy DIR] [--steps 2000] [--rounds 3]

In one run, alternating rounds: (a) navigation steps/s of ``Go1Navigation`` (training layout)
driven by ``TwoAgentCore`` with both policies in the loop (the hierarchical agent: navigation SAC
every k steps over the frozen PPO policy every step; the adversary SAC every k steps) and no
learning; (b) control steps/s of ``Go1Locomotion`` with the same PPO policy in a MushroomRL
``Core``, divided by k: the navigation rate the layer would reach if it cost nothing. The printed
ratio (a)/(b) is the navigation layer's overhead (1.0 = free). Both use one environment.
"""
from __future__ import annotations

import statistics
import sys
import time

import torch
from mushroom_rl.core import Core

from agents.locomotion_policy import LocomotionPolicy
from agents.navigation_agents import build_adversary, build_protagonist
from environments.locomotion import Go1Locomotion
from environments.navigation import Go1Navigation
from environments.navigation_config import NavigationEnvConfig
from foundation.paths import REPO_ROOT
from hiqarl.command_arguments import CommandParser
from hiqarl.two_agent_core import TwoAgentCore


def main(argv: list[str] | None = None) -> int:
    parser = CommandParser(__doc__)
    parser.add_argument("--policy", default=str(REPO_ROOT / "results" / "pretrained" / "locomotion"))
    parser.add_argument("--steps", type=int, default=2000, help="control steps per round")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args(argv)
    if args.steps < 1 or args.rounds < 1:
        parser.error(f"--steps {args.steps} and --rounds {args.rounds} must be >= 1")
    torch.set_num_threads(1)
    locomotion = LocomotionPolicy.load(args.policy)
    nav_env = Go1Navigation(NavigationEnvConfig(), n_envs=1, seed=0)
    core = TwoAgentCore(build_protagonist(nav_env, locomotion, "sac"),
                        build_adversary(nav_env, "sac"), nav_env)
    loco_cfg = nav_env.cfg  # the same simulation options, horizon and command handling
    loco_env = Go1Locomotion(loco_cfg, n_envs=1, seed=0)
    loco_core = Core(locomotion, loco_env)
    k = nav_env.k
    core.run(n_steps=100)
    loco_core.evaluate(n_steps=100, quiet=True)
    nav_rates, loco_rates = [], []
    for _ in range(args.rounds):
        start = time.perf_counter()
        core.run(n_steps=args.steps)
        nav_rates.append(args.steps / k / (time.perf_counter() - start))
        start = time.perf_counter()
        loco_core.evaluate(n_steps=args.steps, quiet=True)
        loco_rates.append(args.steps / k / (time.perf_counter() - start))
    nav, loco = statistics.median(nav_rates), statistics.median(loco_rates)
    print(f"k = {k} control steps per navigation step, {args.rounds} rounds of {args.steps} steps")
    print(f"navigation, both policies : {nav:8.1f} navigation steps/s "
          f"({nav * k:.0f} control steps/s)")
    print(f"locomotion control rate/k : {loco:8.1f} navigation steps/s "
          f"({loco * k:.0f} control steps/s)")
    print(f"ratio (navigation layer overhead, 1.0 = free): {nav / loco:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
