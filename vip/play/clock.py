"""Clocks for the real-time loop: the wall clock for people, a simulated one for tests and
simulated sessions.

Why injectable: the physics is locked to the clock (200 · time_scale steps per clock second), so a
test of that lock, or a whole simulated study, must be able to run a 30-s trial in well under
30 s. `FakeClock` only advances when the loop sleeps, optionally overshooting each sleep by a
random amount to imitate slow frames and OS scheduling.
"""
from __future__ import annotations

import time

import numpy as np


class RealClock:
    """Monotonic wall clock (seconds)."""

    def now(self) -> float:
        return time.perf_counter()

    def sleep(self, seconds: float) -> None:
        if seconds > 0:
            time.sleep(seconds)


class FakeClock:
    """Simulated time: `sleep` advances it (plus U(0, overshoot_s) if given); nothing else does."""

    def __init__(self, start_s: float = 0.0, overshoot_s: float = 0.0, seed: int = 0):
        self.t = float(start_s)
        self.overshoot_s = float(overshoot_s)
        self.rng = np.random.default_rng(seed)

    def now(self) -> float:
        return self.t

    def sleep(self, seconds: float) -> None:
        self.t += max(0.0, float(seconds))
        if self.overshoot_s > 0:
            self.t += float(self.rng.uniform(0.0, self.overshoot_s))

    def advance(self, seconds: float) -> None:
        """Time passing without a sleep (e.g. a slow frame)."""
        self.t += float(seconds)


def make_clock(kind: str, overshoot_s: float = 0.0, seed: int = 0):
    """'real' | 'fake' (config `clock`)."""
    if kind == "real":
        return RealClock()
    if kind == "fake":
        return FakeClock(overshoot_s=overshoot_s, seed=seed)
    raise ValueError(f"clock={kind!r} is invalid: expected 'real' or 'fake'")
