"""Any registered deep-learning twin / assistant as an engine Policy.

Why an adapter and not the module itself: the engine speaks in windows of
(theta, omega, d, destab) at the policy's own rate; the networks were trained on
[theta_rad, omega_rad_s, d] per sample at their data's rate. The adapter declares the module's
training rate, window and horizon (`sample_rate_hz`, `window_s`, `future_s`, read from the
module), so the engine resamples for it (a 50-Hz MARS model acts every 4th 5-ms step and sees
samples 20 ms apart), and it selects the three columns by name — omega from the OMEGA column,
never a copy of theta (REF's [theta, theta, d] swap). The whole batch goes through one forward
call under `torch.no_grad`. The output is the predicted deflection (the engine clips it).

Config (`conf/pilot/*_mars.yaml`, `conf/assistant/*.yaml`):
    _target_: vip.policies.dl.dl_policy
    model: models:/vip-dl-lstm-good-w0.2-mars        # or models:/<name>@<alias>, models:/<name>/<version>
A model that is not registered fails at once (`vip.registry.ModelNotRegistered`) with the
command that trains it.
"""
from __future__ import annotations

import numpy as np

from vip.policies.base import D, OMEGA, THETA, window_samples

INPUT_COLUMNS = (THETA, OMEGA, D)  # the order of vip.models.dl_common.FEATURES
SELECT_COMMAND = "python -m vip.select_pilots"


class DLPolicy:
    """Stateless batch policy around a DeflectionRegressor (in eval mode)."""

    def __init__(self, module, name: str = "dl"):
        import torch

        self.module = module.eval()
        self.name = name
        self.sample_rate_hz = float(module.sample_rate_hz)
        self.window_s = float(module.window_s)
        self.future_s = float(module.future_s)
        self.window_samples = window_samples(self.window_s, self.sample_rate_hz)
        if self.window_samples != int(module.n_steps):
            raise ValueError(f"{name}: module expects {module.n_steps} samples but its window is "
                             f"{self.window_samples} at {self.sample_rate_hz:g} Hz")
        self._torch = torch

    def reset(self, n_trials: int, rngs: list[np.random.Generator]) -> None:
        self.n_trials = n_trials

    def on_crash(self, rows: np.ndarray) -> None:
        pass

    def act(self, window: np.ndarray, rows: np.ndarray) -> np.ndarray:
        x = np.ascontiguousarray(window[:, :, INPUT_COLUMNS], dtype=np.float32)
        with self._torch.no_grad():
            y = self.module(self._torch.from_numpy(x))
        return y.numpy().astype(np.float64)


def train_command_for(model: str) -> str:
    """The command that produces `model`: a zoo name → its vip.train line; a twin role → selection."""
    from vip.registry import parse
    from vip.training.dl import command_for

    name, _, _ = parse(model)
    return command_for(name) or SELECT_COMMAND


def dl_policy(model: str, name: str = "dl", train_command: str | None = None) -> DLPolicy:
    """Config target: load `model` from the registry (cached per process) and wrap it."""
    from vip.registry import load_torch

    module = load_torch(model, train_command or train_command_for(model))
    return DLPolicy(module, name=name)
