"""Train the benchmark adversary: a highly rational obstacle, trained against a reference walker.

    python launchers/train_benchmark_adversary.py --episodes 150 --seed 0 \
        --output results/pretrained/benchmark_adversary

How: the adversary is SAC whose temperature is fixed at 1e-3 (the curriculum's target mean, so
nearly rational; :class:`agents.sac.TemperatureSAC` with the temperature in its observation),
trained on the benchmark maze against a reference protagonist that belongs to no compared method:
the scripted go-to-target navigator (:mod:`agents.scripted_navigator`) driving the Go1 through the
shipped locomotion policy. Its reward is Table 5's lateral tracking; it learns every 3 navigation
steps (Table 2 SAC, 500 warm-up transitions). Writes ``agent.msh``, ``config.json``,
``train_log.csv`` and ``COMMAND`` into the output folder.
"""
from __future__ import annotations

import argparse
import csv
import dataclasses
import shlex
import sys
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from agents.locomotion_policy import LocomotionPolicy
from agents.navigation_agents import build_adversary, build_protagonist
from agents.sac import SACConfig
from environments.navigation import Go1Navigation
from hiqarl.benchmark import BENCHMARK_ENV, BenchmarkConfig
from hiqarl.checkpoint import CheckpointError, agent_to_bytes
from hiqarl.config import ConfigError, to_dict
from hiqarl.run_folder import atomic_write, atomic_write_json, atomic_write_text

ROOT = Path(__file__).resolve().parent.parent


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=150)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--episode-s", type=float, default=12.0)
    parser.add_argument("--locomotion", default=str(ROOT / "results" / "pretrained" / "locomotion"))
    parser.add_argument("--output", type=Path, default=ROOT / "results" / "pretrained" / "benchmark_adversary")
    args = parser.parse_args(argv)
    try:
        if args.episodes < 1 or args.seed < 0:
            raise ConfigError(f"--episodes {args.episodes} must be >= 1 and --seed {args.seed} >= 0")
        locomotion = LocomotionPolicy.load(args.locomotion)
    except (ConfigError, CheckpointError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    torch.set_num_threads(1)  # one sample per call: more threads only add overhead
    torch.manual_seed(args.seed)
    np.random.seed(args.seed)
    env_cfg = dataclasses.replace(BENCHMARK_ENV, terminate_on_collision=False,
                                  terminate_on_reach=False, episode_s=args.episode_s)
    env = Go1Navigation(env_cfg, n_envs=1, seed=args.seed)
    sac = dataclasses.replace(SACConfig(), initial_replay_size=256, warmup_transitions=500)
    protagonist = build_protagonist(env, locomotion, "scripted")
    adversary = build_adversary(env, "temperature_sac", sac)
    from hiqarl.two_agent_core import TwoAgentCore
    core = TwoAgentCore(protagonist, adversary, env)
    core.temperature = BenchmarkConfig().temperature
    rows = []
    for episode in tqdm(range(args.episodes), desc="benchmark adversary"):
        r = core.run(n_episodes=1, learners=("adversary",), n_steps_per_fit=3 * env.k)[0]
        rows.append({"episode": episode + 1, "adversary_return": round(r.adversary_return, 4),
                     "collided": int(r.collided), "reached": int(r.reached),
                     "protagonist_success": int(r.success)})
    out = args.output
    blob = agent_to_bytes(adversary, full_save=False)
    atomic_write(out / "agent.msh", lambda tmp: Path(tmp).write_bytes(blob))
    atomic_write_json(out / "config.json", {"env": to_dict(env_cfg), "sac": to_dict(sac),
                                            "temperature": core.temperature,
                                            "episodes": args.episodes, "seed": args.seed,
                                            "reference_protagonist": "scripted go-to-target"})

    def write_log(tmp: str) -> None:
        with open(tmp, "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    atomic_write(out / "train_log.csv", write_log)
    command = ["python", "launchers/train_benchmark_adversary.py"] + (
        argv if argv is not None else sys.argv[1:])
    atomic_write_text(out / "COMMAND", " ".join(shlex.quote(c) for c in command) + "\n")
    last = rows[-20:]
    print(f"wrote {out}; last {len(last)} episodes: reference protagonist success "
          f"{np.mean([r['protagonist_success'] for r in last]):.2f}, collisions "
          f"{np.mean([r['collided'] for r in last]):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
