"""Running mean/std observation normalisation as a MushroomRL preprocessor that accepts batches."""
from __future__ import annotations

import numpy as np
from mushroom_rl.core.serialization import Serializable


class BatchObservationNormalizer(Serializable):
    """``(obs - mean) / std`` clipped to ``[-clip, clip]``; statistics updated while ``learning``.

    Unlike MushroomRL's ``StandardizationPreprocessor`` (one sample at a time, always updating), this
    takes ``(D,)`` or ``(N, D)`` arrays, merges batch statistics exactly (Chan et al.), and can be
    frozen for evaluation and deployment.
    """

    def __init__(self, obs_dim: int, clip: float = 10.0, eps: float = 1e-4):
        self.mean = np.zeros(obs_dim)
        self.var = np.ones(obs_dim)
        self.count = eps
        self.clip = float(clip)
        self.learning = True
        self._add_save_attr(mean="numpy", var="numpy", count="primitive", clip="primitive",
                            learning="primitive")

    def update(self, batch: np.ndarray) -> None:
        batch = batch if batch.ndim == 2 else np.atleast_2d(batch)
        b_count = batch.shape[0]
        # batch.mean(axis=0) and batch.var(axis=0), bit for bit, with one reduction fewer
        b_mean = np.add.reduce(batch, axis=0) / b_count
        centred = batch - b_mean
        b_var = np.add.reduce(np.multiply(centred, centred, out=centred), axis=0) / b_count
        delta = b_mean - self.mean
        total = self.count + b_count
        self.mean = self.mean + delta * b_count / total
        m2 = self.var * self.count + b_var * b_count + delta ** 2 * self.count * b_count / total
        self.var = m2 / total
        self.count = total

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        # np.clip's result from two ufuncs, without its dispatch (called every step)
        return np.minimum(np.maximum((obs - self.mean) / np.sqrt(self.var + 1e-8), -self.clip),
                          self.clip)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        if self.learning:
            self.update(obs)
        return self.normalize(obs)
