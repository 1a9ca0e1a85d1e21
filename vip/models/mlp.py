"""MLP deflection regressor (the study's MLP twins and assistants).

Input: the window flattened oldest → newest ([θ, ω, d] per sample, 3·n_steps values; a 0-s
window is the current sample only). Hidden [100, 100, 100] tanh, no dropout, as in the study.
"""
from __future__ import annotations

import torch
from torch import nn

from vip.models.dl_common import N_FEATURES, DeflectionRegressor, fc_stack


class MLPRegressor(DeflectionRegressor):
    arch = "mlp"

    def __init__(self, hidden: list[int] | tuple[int, ...] = (100, 100, 100), activation: str = "tanh",
                 sample_rate_hz: float = 50.0, window_s: float = 0.0, future_s: float = 0.0,
                 subset: str = "", source: str = "", residual: bool = True,
                 head: str = "point", n_components: int = 5):
        super().__init__(sample_rate_hz, window_s, future_s, subset, source, residual, head, n_components)
        self.hidden = [int(h) for h in hidden]
        self.activation = activation
        self.hidden_layers = fc_stack(N_FEATURES * self.n_steps, list(hidden), activation)
        self.output_layer = nn.Linear(list(hidden)[-1] if hidden else N_FEATURES * self.n_steps, self.n_outputs)

    def architecture(self) -> dict:
        return {"hidden": self.hidden, "activation": self.activation, **super().architecture()}

    def core(self, z: torch.Tensor) -> torch.Tensor:
        h = z.reshape(z.shape[0], -1)
        for layer in self.hidden_layers:
            h = layer(h)
        return self.output_layer(h)
