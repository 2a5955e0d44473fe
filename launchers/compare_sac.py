"""Learning parity of FastSAC (fp32, bf16, compiled) and stock MushroomRL SAC on Pendulum-v1.

    python launchers/compare_sac.py [--seeds 0 1 2] [--steps 10000] [--kinds ...] [--output FILE.json]

Same hyper-parameters for all (Table 2 with a 500-step warm-up, 256x256 networks, one gradient
step per environment step); the swing-up task with 200-step episodes; every ``--eval-every``
steps the undiscounted return of 5 episodes with the stochastic policy. Prints the final returns
per seed and their means (a random policy scores about -1200, a solved swing-up about -150).
With ``--kinds`` only those variants run; an existing ``--output`` file keeps the others' results.
"""
from __future__ import annotations

import json
import statistics
from pathlib import Path

import numpy as np
import torch
from mushroom_rl.core import Core
from mushroom_rl.utils.dataset import compute_J

from agents.fast_sac import FastSAC
from agents.sac import build_stock_sac
from agents.sac_config import SACConfig
from environments.gymnasium_env import GymnasiumEnv
from foundation.atomic_io import atomic_write_json
from hiqarl.command_arguments import CommandParser

KINDS = ("stock", "fast", "fast+bf16", "fast+compile", "fast+bf16+compile")


def run(kind: str, seed: int, steps: int, eval_every: int) -> list[float]:
    torch.manual_seed(seed)
    np.random.seed(seed)
    mdp = GymnasiumEnv("Pendulum-v1", horizon=200)
    mdp.seed(seed)
    cfg = SACConfig(initial_replay_size=500, warmup_transitions=500, hidden=(256, 256))
    agent = build_stock_sac(mdp.info, cfg) if kind == "stock" else FastSAC(
        mdp.info, cfg, bf16="bf16" in kind, compile="compile" in kind)
    core = Core(agent, mdp)
    curve = []
    for _ in range(steps // eval_every):
        core.learn(n_steps=eval_every, n_steps_per_fit=1, quiet=True)
        curve.append(float(np.mean(compute_J(core.evaluate(n_episodes=5, quiet=True), 1.0))))
    return curve


def main(argv: list[str] | None = None) -> None:
    parser = CommandParser(__doc__)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--steps", type=int, default=10000)
    parser.add_argument("--eval-every", type=int, default=2000)
    parser.add_argument("--kinds", nargs="+", default=list(KINDS), choices=KINDS)
    parser.add_argument("--output", default=None)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    results = {kind: {seed: run(kind, seed, args.steps, args.eval_every) for seed in args.seeds}
               for kind in args.kinds}
    for kind, curves in results.items():
        finals = [c[-1] for c in curves.values()]
        print(f"{kind:9s} final returns per seed {[round(f, 1) for f in finals]}, "
              f"mean {statistics.mean(finals):.1f}; curves {curves}")
    if args.output:
        stored = json.loads(Path(args.output).read_text()) if Path(args.output).exists() else {}
        stored.update({k: {str(s): c for s, c in v.items()} for k, v in results.items()})
        atomic_write_json(args.output, stored)


if __name__ == "__main__":
    main()
