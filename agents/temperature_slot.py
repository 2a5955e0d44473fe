"""Where the adversary's temperature sits in the observation (Hi-QARL, paper section 3, eq. 1).

The one owner of that contract: the two-agent core appends the episode's temperature alpha after
the environment's observation (:func:`with_temperature`); an agent that reads it (a Hi-QARL
protagonist, the temperature SAC adversary) sees it as the last entry of its own observation
(:func:`observation_index`), and the temperature SAC reads it back per sample
(:func:`temperature_of`).
"""
from __future__ import annotations

import numpy as np


def with_temperature(state: np.ndarray, temperature: float | None) -> np.ndarray:
    """The state both agents see: the environment's observation, then alpha (when set)."""
    return state if temperature is None else np.append(state, temperature)


def observation_index(block: slice, env_obs_dim: int, reads_temperature: bool) -> np.ndarray:
    """Indices of an agent's observation in the state the core passes: its ``block`` of the
    environment's observation, then the temperature slot (right after the environment's
    ``env_obs_dim`` entries) for agents that read it."""
    index = np.arange(block.start, block.stop)
    return np.append(index, env_obs_dim) if reads_temperature else index


def temperature_of(states):
    """The per-sample temperatures of a batch of agent observations (numpy or torch, (B, D))."""
    return states[..., -1]
