"""Speed measurement (not a test): SAC updates/s of FastSAC against stock MushroomRL SAC.

    hiqarl measure-sac-speed [--updates 300] [--rounds 3]

Identical networks (256x256 actor and twin critics, ReLU), batch 256, one torch thread, the same
replay contents (random transitions of the navigation protagonist's size: 33 observations, 3
actions); each ``fit`` call stores one transition and makes one update, as in training. FastSAC
runs eager, with bf16, and with its update compiled by ``torch.compile`` (compiled during the
untimed warm-up). Rounds alternate the variants; the printed ratios are medians of per-round
ratios, measured in one run.
"""
from __future__ import annotations

import statistics
import sys
import time

import numpy as np
import torch
from mushroom_rl.core import MDPInfo
from mushroom_rl.utils.spaces import Box

from agents.fast_sac import FastSAC
from agents.sac import build_stock_sac
from agents.sac_config import SACConfig
from hiqarl.command_arguments import CommandParser


def transitions(n: int, obs: int, act: int, rng: np.random.Generator) -> list[tuple]:
    return [(rng.standard_normal(obs), rng.uniform(-1, 1, act), float(rng.standard_normal()),
             rng.standard_normal(obs), bool(rng.random() < 0.01), False) for _ in range(n)]


def rate(agent, data: list[tuple]) -> float:
    start = time.perf_counter()
    for sample in data:
        agent.fit([sample])
    return len(data) / (time.perf_counter() - start)


def main(argv: list[str] | None = None) -> int:
    parser = CommandParser(__doc__)
    parser.add_argument("--updates", type=int, default=300)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args(argv)
    if args.updates < 1 or args.rounds < 1:
        parser.error(f"--updates {args.updates} and --rounds {args.rounds} must be >= 1")
    torch.set_num_threads(1)
    obs, act = 33, 3
    info = MDPInfo(Box(-np.inf * np.ones(obs), np.inf * np.ones(obs)), Box(-np.ones(act), np.ones(act)),
                   0.99, 200)
    cfg = SACConfig(initial_replay_size=1000, warmup_transitions=1000, hidden=(256, 256))
    rng = np.random.default_rng(0)
    fill = transitions(5000, obs, act, rng)
    agents = {"stock": build_stock_sac(info, cfg), "fast": FastSAC(info, cfg),
              "fast+bf16": FastSAC(info, cfg, bf16=True),
              "fast+compile": FastSAC(info, cfg, compile=True),
              "fast+bf16+compile": FastSAC(info, cfg, bf16=True, compile=True)}
    for agent in agents.values():
        if isinstance(agent, FastSAC):
            agent._store(fill)
        else:
            agent._replay_memory.add(fill)
        rate(agent, transitions(20, obs, act, rng))  # warm-up (and torch.compile's compilation)
    rates = {name: [] for name in agents}
    for _ in range(args.rounds):
        data = transitions(args.updates, obs, act, rng)
        for name, agent in agents.items():
            rates[name].append(rate(agent, data))
    print(f"SAC updates/s, batch 256, 256x256 networks, 1 thread, {args.rounds} rounds of "
          f"{args.updates} updates")
    for name, values in rates.items():
        print(f"  {name:17s} {statistics.median(values):8.1f} updates/s "
              f"(rounds: {', '.join(f'{v:.1f}' for v in values)})")
    for name in [n for n in agents if n != "stock"]:
        ratios = [f / s for f, s in zip(rates[name], rates["stock"])]
        print(f"ratio {name + '/stock:':24s} {statistics.median(ratios):.2f} (target >= 2.5)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
