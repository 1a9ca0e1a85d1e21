"""RNN / LSTM / GRU deflection regressors (the study's recurrent twins and assistants).

A stacked recurrent net (default 4 layers × 100 hidden, batch_first, inter-layer dropout, zero
initial state) reads the window oldest → newest ([θ, ω, d] per sample); its last time step goes
through FC [100, 100, 100] (tanh + dropout) to one output. The recurrent submodule is named by
its cell type (`lstm`, `gru`, `rnn`) as in the study's checkpoints. Unidirectional only: the
policy must not look into the future of its own window.
"""
from __future__ import annotations

import torch
from torch import nn

from vip.models.dl_common import N_FEATURES, DeflectionRegressor, fc_stack
from vip.models.mlp import MLPRegressor

CELLS = {"rnn": nn.RNN, "lstm": nn.LSTM, "gru": nn.GRU}


class RecurrentRegressor(DeflectionRegressor):
    def __init__(self, cell: str = "lstm", hidden_size: int = 100, num_layers: int = 4,
                 fc: list[int] | tuple[int, ...] = (100, 100, 100), dropout: float = 0.1,
                 activation: str = "tanh", sample_rate_hz: float = 50.0, window_s: float = 0.2,
                 future_s: float = 0.0, subset: str = "", source: str = "", residual: bool = True,
                 head: str = "point", n_components: int = 5):
        if cell not in CELLS:
            raise ValueError(f"cell={cell!r}: expected one of {', '.join(CELLS)}")
        super().__init__(sample_rate_hz, window_s, future_s, subset, source, residual, head, n_components)
        self.arch = cell
        self.hidden_size, self.num_layers, self.dropout = int(hidden_size), int(num_layers), float(dropout)
        self.fc, self.activation = [int(w) for w in fc], activation
        kwargs = {"nonlinearity": activation} if cell == "rnn" else {}
        setattr(self, cell, CELLS[cell](N_FEATURES, hidden_size, num_layers=num_layers, batch_first=True,
                                        dropout=dropout if num_layers > 1 else 0.0, **kwargs))
        self.hidden_layers = fc_stack(hidden_size, list(fc), activation, dropout)
        self.output_layer = nn.Linear(list(fc)[-1] if fc else hidden_size, self.n_outputs)

    def architecture(self) -> dict:
        return {"cell": self.arch, "hidden_size": self.hidden_size, "num_layers": self.num_layers, "fc": self.fc,
                "dropout": self.dropout, "activation": self.activation, **super().architecture()}

    def core(self, z: torch.Tensor) -> torch.Tensor:
        seq, _ = getattr(self, self.arch)(z)
        h = seq[:, -1, :]
        for layer in self.hidden_layers:
            h = layer(h)
        return self.output_layer(h)


def build(arch: str, **kwargs) -> nn.Module:
    """`mlp` | `rnn` | `lstm` | `gru` → a fresh regressor (kwargs as in the classes)."""
    if arch == "mlp":
        kwargs = {k: v for k, v in kwargs.items() if k not in ("hidden_size", "num_layers", "fc", "dropout")}
        return MLPRegressor(**kwargs)
    kwargs = {k: v for k, v in kwargs.items() if k != "hidden"}
    return RecurrentRegressor(cell=arch, **kwargs)
