"""The crash predictor as a Policy: the engine's 1-s window → P(crash within the horizon).

The engine hands the predictor windows of shape (B, 50, 4) at 50 Hz with its history columns
(THETA, OMEGA, D, DESTAB); the network was trained on [ω, θ, d, destab] in the same physical
units (rad/s, rad, VIP-sign deflection, 0/1), so `act` only reorders columns. No unit conversion
or scaling happens here: the normalisation lives in the module (REF scaled d by 57.3 and passed
the opposite joystick sign; neither can happen when the caller never touches the numbers).

The destabilizing flag is recomputed from each row's own (θ, ω, d), the definition the training
windows use; the engine's DESTAB column refers to the state *before* that deflection's step.
One forward call per update for the whole batch (or the gated subset): torch eager under
torch.inference_mode, or the runtime `use_runtime` picks (vip.policies.inference).
"""
from __future__ import annotations

import numpy as np

from vip.policies import inference
from vip.registry import load_torch, parse
from vip.sim.policy import D, OMEGA, THETA, StatelessPolicy, unique_rows, window_samples
from vip.sim.physics import is_destabilizing

TRAIN_COMMAND = "python -m vip.train model=crash/gru"


def model_input(window: np.ndarray) -> np.ndarray:
    """Engine window (B, W, 4) [θ, ω, d, destab] → network input (B, W, 4) [ω, θ, d, destab]."""
    theta, omega, d = window[..., THETA], window[..., OMEGA], window[..., D]
    destab = is_destabilizing(theta, omega, d).astype(np.float64)
    return np.stack([omega, theta, d, destab], axis=-1)


class GRUCrashPredictor(StatelessPolicy):
    """Wraps a trained `vip.models.crash_gru.CrashGRU` (window and rate come from the module)."""

    future_s = 0.0
    ARCH = "crash_gru"  # its name in `inference.auto`

    def __init__(self, module, name: str = "gru"):
        self.module = module.eval()
        self.name = name
        self.sample_rate_hz = float(getattr(module, "sample_rate_hz", 50.0))
        self.window_s = float(getattr(module, "window_s", 1.0))
        self.horizon_s = float(getattr(module, "horizon_s", 0.8))
        self.net = self._net(None)

    def use_runtime(self, settings: inference.Inference) -> None:
        """Evaluate the network with `settings`' runtime for the crash GRU from now on."""
        self.net = self._net(settings)

    def _net(self, settings: inference.Inference | None):
        x = np.zeros((2, self.window_samples, 4), dtype=np.float32)
        return inference.net(self.module, self.module, (x,), self.ARCH, settings)

    @property
    def window_samples(self) -> int:
        return window_samples(self.window_s, self.sample_rate_hz, include_current=False)

    def act(self, window: np.ndarray, rows: np.ndarray) -> np.ndarray:
        x = np.ascontiguousarray(model_input(window), dtype=np.float32)
        distinct = unique_rows(x)
        if distinct is not None:
            x = x[distinct[0]]
        p = self.net(x).astype(np.float64)  # torch: under inference_mode, ~15 % cheaper per call than no_grad
        return p if distinct is None else p[distinct[1]]


def train_command(uri_or_name: str) -> str:
    """The command that (re)creates the model a config names (alias = profile when it is one)."""
    _, alias, _ = parse(uri_or_name)
    return f"{TRAIN_COMMAND} profile={alias}" if alias in ("quick", "paper") else TRAIN_COMMAND


def gru_crash_predictor(model: str, name: str = "gru") -> GRUCrashPredictor:
    """Config target: load the registered model (`models:/name@alias`, `models:/name/3` or a name).

    A missing model raises vip.registry.ModelNotRegistered with the command that trains it."""
    return GRUCrashPredictor(load_torch(model, train_command(model)), name=name)
