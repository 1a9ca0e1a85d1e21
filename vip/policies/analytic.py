"""Analytic pilots and assistants: real baselines that need no training.

`PDPilot`: a delayed, noisy proportional-derivative pilot. It senses the state `delay_s` ago (the
oldest sample of its window) and outputs d = −(kp·θ + kd·ω) + N(0, noise_sd), clipped to ±1.
With pyvip physics (θ̈ ≈ 7.35 θ + 20 d) it balances for delays well below the critical delay
√(2/a) ≈ 0.52 s and degrades towards it, so one config family spans Good → Bad pilots.

`PDAssistant`: the same law on the current state, without delay or noise: a gentle corrector
(defaults kp 0.3, kd 0.12 s) whose suggestions still stabilize after the pilot's 0.4-s reaction
delay; stiffer gains overshoot once delayed (θ in rad, ω in rad/s).
"""
from __future__ import annotations

import numpy as np

from vip.sim.policy import OMEGA, THETA, StatelessPolicy


class PDPilot(StatelessPolicy):
    def __init__(self, kp: float = 0.6, kd: float = 0.2, delay_s: float = 0.3, noise_sd: float = 0.1,
                 sample_rate_hz: float = 50.0, name: str = "pd"):
        self.kp, self.kd, self.noise_sd = kp, kd, noise_sd
        self.sample_rate_hz = sample_rate_hz
        self.window_s = delay_s
        self.future_s = 0.0
        self.name = name

    def act(self, window: np.ndarray, rows: np.ndarray) -> np.ndarray:
        sensed = window[:, 0, :]
        d = -(self.kp * sensed[:, THETA] + self.kd * sensed[:, OMEGA])
        if self.noise_sd > 0:
            d = d + np.array([self.rngs[r].normal(0.0, self.noise_sd) for r in rows])
        return np.clip(d, -1.0, 1.0)


class PDAssistant(StatelessPolicy):
    pure = True

    def __init__(self, kp: float = 0.3, kd: float = 0.12, sample_rate_hz: float = 50.0, name: str = "pd"):
        self.kp, self.kd = kp, kd
        self.sample_rate_hz = sample_rate_hz
        self.window_s = 0.0
        self.future_s = 0.0
        self.name = name

    def act(self, window: np.ndarray, rows: np.ndarray) -> np.ndarray:
        now = window[:, -1, :]
        return np.clip(-(self.kp * now[:, THETA] + self.kd * now[:, OMEGA]), -1.0, 1.0)
