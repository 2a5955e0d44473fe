"""The speed of adversarial training: control steps/s of an iteration, by learning path, against
MuJoCo alone.

Each variant is a Hi-QARL training setup of a preset (its environment, SAC settings and
schedule): the two-agent core on one navigation environment, the adversary learning for one
round's first half and the protagonist for its second half, one gradient step every
``fit_every`` navigation steps, as :class:`hiqarl.adversarial_training.AdversarialTrainer`
alternates them. Both replay memories are filled past the warm-up first, so every fit is a full
SAC update (actor, temperature, critics, targets). Variants, each adding one lever:

* ``stock``: MushroomRL's SAC, the locomotion policy through ``nn.Module``'s forward;
* ``lean-inference``: the same, the locomotion policy through :meth:`agents.networks.MLP.infer`
  (the same bits, the lean single-row pass training uses);
* ``fastsac``: FastSAC eager (fp32) as the learner of both agents;
* ``fastsac+compile``: FastSAC with its update compiled (the training default).

The reference is MuJoCo alone: ``mujoco.batch`` stepping the same model one control period at a
time, without any policy. Rounds alternate the variants; the ratios are medians of per-round
ratios, all measured in one run on one core (measurements: docs/performance.md).
"""
from __future__ import annotations

import dataclasses
import statistics
import time
from typing import Callable

import numpy as np
import torch

from agents.locomotion_policy import LocomotionPolicy
from agents.navigation_agents import build_adversary, build_protagonist
from environments.navigation import Go1Navigation
from hiqarl.adversarial_training import AdversarialTrainConfig
from hiqarl.two_agent_core import TwoAgentCore

VARIANTS = ("stock", "lean-inference", "fastsac", "fastsac+compile")


@dataclasses.dataclass
class Variant:
    """One learning path, ready to step."""

    name: str
    core: TwoAgentCore
    fit_steps: int

    def run(self, steps: int) -> float:
        """Control steps/s over ``steps`` steps: the adversary learns the first half, the
        protagonist the second."""
        start = time.perf_counter()
        half = steps // 2
        self.core.run(n_steps=half, learners=("adversary",), n_steps_per_fit=self.fit_steps)
        self.core.run(n_steps=steps - half, learners=("protagonist",),
                      n_steps_per_fit=self.fit_steps)
        return steps / (time.perf_counter() - start)


def _filled(agent, n: int, rng: np.random.Generator) -> None:
    """Store ``n`` random decision-level transitions in the agent's learner (temperature slot
    last, positive), so its fits are full updates from the start."""
    inner = agent.inner
    obs, act = inner.mdp_info.observation_space.shape[0], inner.mdp_info.action_space.shape[0]
    data = []
    for _ in range(n):
        s, ss = rng.standard_normal(obs), rng.standard_normal(obs)
        s[-1] = ss[-1] = rng.uniform(0.01, 1.0)
        data.append((s, rng.uniform(-1, 1, act), float(rng.standard_normal()), ss, False, False))
    inner.store(data)


def build_variant(name: str, cfg: AdversarialTrainConfig, seed: int = 0) -> Variant:
    """The Hi-QARL training setup of ``cfg`` with the learning path ``name``."""
    if name not in VARIANTS:
        raise ValueError(f"unknown variant {name!r}; allowed: {', '.join(VARIANTS)}")
    learner = "stock" if name in ("stock", "lean-inference") else "fast"
    sac = {role: dataclasses.replace(getattr(cfg, role), learner=learner,
                                     compile=name == "fastsac+compile")
           for role in ("protagonist", "adversary")}
    env = Go1Navigation(cfg.env, n_envs=1, seed=seed)
    locomotion = LocomotionPolicy.load(cfg.locomotion_path)
    if name == "stock":  # nn.Module's forward, the path before MLP.infer
        locomotion.policy.__dict__["_mean"] = locomotion.policy._gaussian.mean_t
    protagonist = build_protagonist(env, locomotion, "sac", sac["protagonist"],
                                    with_temperature=True)
    adversary = build_adversary(env, "temperature_sac", sac["adversary"])
    rng = np.random.default_rng(seed)
    for agent, sac_cfg in ((protagonist, sac["protagonist"]), (adversary, sac["adversary"])):
        _filled(agent, sac_cfg.warmup_transitions + sac_cfg.batch_size, rng)
    core = TwoAgentCore(protagonist, adversary, env)
    core.temperature = 0.5
    return Variant(name, core, cfg.schedule.fit_every * env.k)


def mujoco_rate(cfg: AdversarialTrainConfig, steps: int) -> float:
    """Control steps/s of MuJoCo alone on the navigation model (one control period per call)."""
    env = Go1Navigation(cfg.env, n_envs=1, seed=0)
    env.reset()
    n_substeps = env.cfg.sim.n_substeps
    start = time.perf_counter()
    for _ in range(steps):
        env.batch.step(nstep=n_substeps)
    return steps / (time.perf_counter() - start)


def measure(cfg: AdversarialTrainConfig, variants: tuple[str, ...] = VARIANTS,
            steps: int = 1500, rounds: int = 3, warmup_steps: int = 300,
            report: Callable[[str], None] = print) -> dict[str, list[float]]:
    """Steps/s of each variant and of MuJoCo alone, per round (alternating); one torch thread."""
    torch.set_num_threads(1)
    built = [build_variant(name, cfg) for name in variants]
    for variant in built:  # torch.compile compiles here, outside the timing
        variant.run(warmup_steps)
    rates: dict[str, list[float]] = {v.name: [] for v in built}
    rates["mujoco"] = []
    for r in range(rounds):
        for variant in built:
            rates[variant.name].append(variant.run(steps))
        rates["mujoco"].append(mujoco_rate(cfg, steps))
        report(f"round {r + 1}: " + ", ".join(f"{k} {v[-1]:.0f}" for k, v in rates.items()))
    return rates


def ratio_table(rates: dict[str, list[float]], baseline: str = "stock") -> list[str]:
    """Lines: each variant's median steps/s, its median per-round ratio to ``baseline`` and
    the median per-round fraction of MuJoCo alone."""
    lines = []
    for name, values in rates.items():
        line = f"{name:16s} {statistics.median(values):8.0f} control steps/s"
        if name != "mujoco":
            to_base = statistics.median(v / b for v, b in zip(values, rates[baseline]))
            to_mj = statistics.median(v / m for v, m in zip(values, rates["mujoco"]))
            line += f"   x{to_base:5.2f} of {baseline}   {to_mj:5.3f} of MuJoCo alone"
        lines.append(line)
    return lines
