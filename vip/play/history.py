"""The per-step history a real-time trial keeps, and policy windows cut from it.

Same rule as the lockstep engine (`vip.sim.engine`), for one trial: rows [θ, ω, d, destab]
(`vip.sim.policy` columns) appended after every 5-ms step; a policy with `sample_rate_hz` r
updates on every `every = round(1/(r·dt))`-th step and sees its `window_samples` newest samples
taken every `every` steps, oldest first. After a reset (trial start or crash) the whole reach of
every window is refilled with the reset state (d = 0), so no model sees the state from before a
crash. Kept separate from the engine because the interactive loop advances one trial step by step
with a person in it, while the engine advances a batch.
"""
from __future__ import annotations

import numpy as np

from vip.sim.policy import D, DESTAB, OMEGA, THETA


class Schedule:
    """When a policy updates and which history rows make its window."""

    def __init__(self, policy, dt_s: float):
        self.every = max(1, int(round(1.0 / (policy.sample_rate_hz * dt_s))))
        self.offsets = self.every * np.arange(policy.window_samples - 1, -1, -1)
        self.span = int(self.offsets[0]) + 1

    def due(self, n: int) -> bool:
        return n % self.every == 0


class History:
    """History of one trial of `n_steps` steps with room for the longest window (`pad` rows)."""

    def __init__(self, n_steps: int, pad: int, theta0_rad: float):
        self.pad = max(1, int(pad))
        self.buf = np.zeros((self.pad + n_steps + 1, 4))
        self.buf[: self.pad + 1, THETA] = theta0_rad

    def window(self, sched: Schedule, n: int) -> np.ndarray:
        """Window at step n (state before step n is row pad + n), shape (1, W, 4)."""
        return self.buf[None, self.pad + n - sched.offsets, :]

    def append(self, n: int, theta_rad: float, omega_rad_s: float, d: float, destab: bool) -> None:
        """The state after step n and the deflection that led to it."""
        self.buf[self.pad + n + 1] = (theta_rad, omega_rad_s, d, float(destab))

    def reset(self, n: int, theta_rad: float) -> None:
        """A reset after step n: the next window reach holds the reset state only."""
        lo = n + 2
        self.buf[lo: self.pad + n + 2, :] = 0.0
        self.buf[lo: self.pad + n + 2, THETA] = theta_rad


__all__ = ["Schedule", "History", "THETA", "OMEGA", "D", "DESTAB"]
