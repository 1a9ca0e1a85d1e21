"""A recurrent network's forward with its RNN / LSTM / GRU layers written out as time steps.

Why: exported to ONNX, an `nn.RNN` becomes ONNX's fused recurrent op, which ONNX Runtime runs
slower than torch eager at the grid's batch sizes (benchmarks/inference.py); the same layer traced
as explicit steps becomes plain MatMul, Add and activation nodes, which it runs in about half of
eager's time, within 1e-6 of eager per call. `inference.auto` picks this form (`onnx_unrolled`)
for the architectures where it is the faster one; torch itself never evaluates it.

Scope: the layers as the zoo uses them — batch-first, one direction, zero initial state, eval
mode (no inter-layer dropout), the caller reading only the output sequence (`seq, _ = rnn(z)`).
"""
from __future__ import annotations

import copy

import torch
from torch import nn

RECURRENT = (nn.RNN, nn.LSTM, nn.GRU)


class Unrolled(nn.Module):
    """A stacked nn.RNN / LSTM / GRU as explicit time steps on its own parameters; forward returns
    (outputs, None), the outputs being those of the wrapped layer (torch's gate order: LSTM i f g o,
    GRU r z n with the reset gate applied to the hidden projection)."""

    def __init__(self, rnn: nn.RNNBase):
        super().__init__()
        if not rnn.batch_first or rnn.bidirectional or getattr(rnn, "proj_size", 0):
            raise ValueError(f"{type(rnn).__name__}: only batch-first, unidirectional layers without projection unroll")
        self.rnn = rnn
        self.kind = type(rnn).__name__

    def _step(self, p: torch.Tensor, h, c, w_hh, b_hh):
        """One time step from the input projection `p`; h, c None at t = 0 (the zero state)."""
        hh = b_hh if h is None else h @ w_hh.T + b_hh
        if self.kind == "RNN":
            act = torch.tanh if self.rnn.nonlinearity == "tanh" else torch.relu
            return act(p + hh), None
        if self.kind == "LSTM":
            i, f, g, o = (p + hh).chunk(4, 1)
            c = torch.sigmoid(i) * torch.tanh(g) + (0 if c is None else torch.sigmoid(f) * c)
            return torch.sigmoid(o) * torch.tanh(c), c
        ir, iz, i_n = p.chunk(3, 1)
        hr, hz, h_n = hh.expand(p.shape[0], -1).chunk(3, 1)
        z = torch.sigmoid(iz + hz)
        n = torch.tanh(i_n + torch.sigmoid(ir + hr) * h_n)
        return (1 - z) * n + (0 if h is None else z * h), None

    def forward(self, x: torch.Tensor):
        seq = x
        for layer in range(self.rnn.num_layers):
            w_ih, w_hh, b_ih, b_hh = (getattr(self.rnn, f"{n}_l{layer}") for n in ("weight_ih", "weight_hh", "bias_ih", "bias_hh"))
            pre = seq @ w_ih.T + b_ih  # every time step's input projection in one product
            h = c = None
            outs = []
            for t in range(pre.shape[1]):
                h, c = self._step(pre[:, t], h, c, w_hh, b_hh)
                outs.append(h)
            seq = torch.stack(outs, 1)
        return seq, None


def unrolled(module: nn.Module) -> nn.Module | None:
    """A copy of `module` (in eval mode) with each recurrent submodule unrolled; None: it has none.
    The copy holds its own weights, so `module` itself is untouched."""
    out = copy.deepcopy(module)
    found = [(parent, name, child) for parent in out.modules() for name, child in parent.named_children()
             if isinstance(child, RECURRENT)]
    for parent, name, child in found:
        setattr(parent, name, Unrolled(child))
    return out.eval() if found else None
