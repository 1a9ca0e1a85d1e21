"""What every digital-twin / assistant regressor shares: its input contract and normalisation.

Why one base: the policy adapter and the trainer must agree on the input columns, the window
length and the units without any caller-side conversion. Each network therefore carries

* `FEATURES` = (theta_rad, omega_rad_s, d) per sample, oldest → newest, in physical units
  (rad, rad/s, VIP-sign deflection) — ω has its own column (REF fed [θ, θ, d], a swap bug);
* per-feature z-score statistics of the inputs and of the target as buffers
  (`fit_normalization`), so a logged module needs nothing else to act;
* what it was trained for: `sample_rate_hz`, `window_s`, `future_s`, `n_steps` (samples per
  window, `vip.policies.base.window_samples`), and where it came from (`arch`, `subset`,
  `source`), read by the adapter to ask the engine for the right window.

`forward(x)` maps raw windows (B, n_steps, 3) to raw deflections (B,); `forward_normalized`
works in z-units and is what the Huber loss is computed on.

`residual` (default True): the network predicts the change from the window's newest deflection,
and the target statistics are those of that change: forward = d_newest + de-normalised core.
Why: at 50 Hz (and more so at 200 Hz) the next deflection is mostly the current one, and a
network that must rebuild the identity through tanh layers spends the small CPU budget on it
(with direct outputs our budgeted models were worse than "repeat the last deflection"). A core
that outputs 0 is exactly that baseline; the study's direct output is `residual=False`.
"""
from __future__ import annotations

import numpy as np
import torch
from torch import nn

from vip.policies.base import window_samples

FEATURES = ("theta_rad", "omega_rad_s", "d")
N_FEATURES = len(FEATURES)
ACTIVATIONS = {"tanh": nn.Tanh, "relu": nn.ReLU}


class DeflectionRegressor(nn.Module):
    """Base: normalisation buffers + training metadata; subclasses implement `core(z)`."""

    arch = "base"

    def __init__(self, sample_rate_hz: float = 50.0, window_s: float = 0.0, future_s: float = 0.0,
                 subset: str = "", source: str = "", residual: bool = True):
        super().__init__()
        self.residual = bool(residual)
        self.sample_rate_hz = float(sample_rate_hz)
        self.window_s = float(window_s)
        self.future_s = float(future_s)
        self.n_steps = window_samples(self.window_s, self.sample_rate_hz)
        self.subset = subset
        self.source = source
        self.register_buffer("x_mean", torch.zeros(N_FEATURES))
        self.register_buffer("x_std", torch.ones(N_FEATURES))
        self.register_buffer("t_mean", torch.zeros(()))
        self.register_buffer("t_std", torch.ones(()))

    @torch.no_grad()
    def fit_normalization(self, x_mean, x_std, t_mean: float, t_std: float) -> None:
        """Set the statistics (per feature for the inputs); an SD of 0 becomes 1."""
        xs = np.asarray(x_std, dtype=np.float64).copy()
        xs[~(xs > 1e-12)] = 1.0
        ts = float(t_std) if t_std > 1e-12 else 1.0
        self.x_mean.copy_(torch.as_tensor(np.asarray(x_mean, dtype=np.float64), dtype=torch.float32))
        self.x_std.copy_(torch.as_tensor(xs, dtype=torch.float32))
        self.t_mean.fill_(float(t_mean))
        self.t_std.fill_(ts)

    def normalize_inputs(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.x_mean) / self.x_std

    def normalize_target(self, t: torch.Tensor, x: torch.Tensor | None = None) -> torch.Tensor:
        """Raw target deflections → z-units of what the core predicts (the change from the
        newest deflection of window x when residual)."""
        if self.residual:
            if x is None:
                raise ValueError("a residual regressor needs the windows to normalise its targets")
            t = t - x[:, -1, 2]
        return (t - self.t_mean) / self.t_std

    def core(self, z: torch.Tensor) -> torch.Tensor:  # pragma: no cover - abstract
        raise NotImplementedError

    def forward_normalized(self, x: torch.Tensor) -> torch.Tensor:
        """Raw windows (B, n_steps, 3) → normalised prediction (B,)."""
        if x.ndim != 3 or x.shape[1] != self.n_steps or x.shape[2] != N_FEATURES:
            raise ValueError(f"{self.arch}: expected input (B, {self.n_steps}, {N_FEATURES}), got {tuple(x.shape)}")
        return self.core(self.normalize_inputs(x))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Raw windows (B, n_steps, 3) → deflection (B,) in VIP sign (not clipped)."""
        y = self.forward_normalized(x) * self.t_std + self.t_mean
        return y + x[:, -1, 2] if self.residual else y

    def describe(self) -> dict:
        return {"arch": self.arch, "sample_rate_hz": self.sample_rate_hz, "window_s": self.window_s,
                "future_s": self.future_s, "n_steps": self.n_steps, "subset": self.subset,
                "source": self.source, "residual": self.residual}


def fc_stack(n_in: int, hidden: list[int], activation: str, dropout: float = 0.0) -> nn.ModuleList:
    """REF's `hidden_layers`: Sequential(Linear, activation[, Dropout]) per hidden width."""
    if activation not in ACTIVATIONS:
        raise ValueError(f"activation={activation!r}: expected one of {', '.join(ACTIVATIONS)}")
    layers = nn.ModuleList()
    for width in hidden:
        block = [nn.Linear(n_in, width), ACTIVATIONS[activation]()]
        if dropout > 0:
            block.append(nn.Dropout(dropout))
        layers.append(nn.Sequential(*block))
        n_in = width
    return layers
