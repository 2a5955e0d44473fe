"""The SAC learner a :class:`agents.sac_config.SACConfig` asks for: FastSAC or MushroomRL's SAC."""
from __future__ import annotations

from mushroom_rl.core import Agent

from agents.fast_sac import FastSAC
from agents.sac import build_stock_sac
from agents.sac_config import SACConfig


def build_sac(mdp_info, cfg: SACConfig, per_sample_temperature: bool = False) -> Agent:
    """SAC for ``mdp_info`` (its gamma is the per-decision discount) with ``cfg``'s learner;
    with ``per_sample_temperature`` alpha is read from the observation's temperature slot (the
    paper's equation 1), else learned (Table 2 'learned entropy')."""
    cfg.validate()
    if cfg.learner == "fast":
        return FastSAC(mdp_info, cfg, bf16=cfg.bf16, compile=cfg.compile,
                       per_sample_temperature=per_sample_temperature)
    return build_stock_sac(mdp_info, cfg, per_sample_temperature)
