"""Deterministic stand-ins shared by the engine tests (not a test module)."""
import numpy as np

from vip.sim.policy import OMEGA, THETA, StatelessPolicy, window_samples


class AnglePredictor(StatelessPolicy):
    """A deterministic stand-in crash predictor: P(crash) rises with |θ| and |ω| of the newest sample."""

    sample_rate_hz, window_s = 50.0, 1.0

    @property
    def window_samples(self):
        return window_samples(self.window_s, self.sample_rate_hz, include_current=False)

    def act(self, window, rows):
        now = window[:, -1, :]
        return 1.0 / (1.0 + np.exp(-(8 * np.abs(now[:, THETA]) + 2 * np.abs(now[:, OMEGA]) - 3.0)))
