"""The rate limit on velocity commands between the navigation and the locomotion level.

The navigation policy decides at 10 Hz and may jump anywhere in its command box; the locomotion
policy was trained on commands held for seconds, and falls under such jumps. The limiter moves the
command it passes on towards the requested one by at most ``rate * dt`` per control step (per
component: vx, vy in m/s^2, wz in rad/s^2), from rest at the start of each episode. The paper
does not say how its two levels meet: docs/deviations.md.
"""
from __future__ import annotations

import numpy as np


class CommandRateLimiter:
    """Rate-limited commands for ``n`` robots (rows), ``max_rate`` = (vx, vy, wz) per second."""

    def __init__(self, max_rate: tuple[float, float, float], dt: float, n: int = 1):
        rate = np.asarray(max_rate, dtype=np.float64)
        if rate.shape != (3,) or not np.all(np.isfinite(rate)) or np.any(rate <= 0):
            raise ValueError(f"command rate limit {max_rate} must be three positive numbers "
                             "(vx, vy in m/s^2, wz in rad/s^2)")
        if not dt > 0:
            raise ValueError(f"control period dt={dt} must be > 0")
        self.max_step = rate * dt
        self.command = np.zeros((n, 3))

    def reset(self) -> None:
        """From rest: the next commands start at zero."""
        self.command = np.zeros_like(self.command)

    def __call__(self, requested: np.ndarray) -> np.ndarray:
        """The command passed on this control step, for the ``requested`` one ((n, 3) or (3,))."""
        requested = np.asarray(requested, dtype=np.float64)
        step = np.clip(requested.reshape(self.command.shape) - self.command,
                       -self.max_step, self.max_step)
        self.command = self.command + step
        return self.command.reshape(requested.shape).copy()
