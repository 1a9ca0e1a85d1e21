"""Crash predictor network (Wang et al. 2022): two stacked GRUs over a 1-s window → P(crash soon).

Architecture as in the authors' model: GRU(100, sequences) → GRU(100) → Dropout(0.5) →
Dense(100, ReLU) → Dense(1, sigmoid). Input per sample, oldest → newest, in *physical units*:

    FEATURES = (omega_rad_s, theta_rad, d, destab)   — Wang et al.'s configID 3 order

The z-score statistics of the three continuous features live inside the module as buffers, set
once from the training windows (`fit_normalization`); the 0/1 destabilizing flag is passed raw
(mean 0, std 1). Keeping the statistics with the weights is what removes REF's input bugs: the
caller never converts units or scales anything, so there is no radians→degrees factor to apply
to the wrong column and no separately stored statistics to pair with the wrong model.
"""
from __future__ import annotations

import numpy as np
import torch
from torch import nn

FEATURES = ("omega_rad_s", "theta_rad", "d", "destab")
N_FEATURES = len(FEATURES)
RAW_FEATURES = ("destab",)  # passed un-normalised


class CrashGRU(nn.Module):
    """Stacked-GRU binary classifier over windows of shape (B, W, 4) in physical units.

    `forward` returns probabilities; `logits` is used for training (BCE with logits is stabler)."""

    def __init__(self, hidden: int = 100, layers: int = 2, dropout: float = 0.5, dense: int = 100,
                 sample_rate_hz: float = 50.0, window_s: float = 1.0, horizon_s: float = 0.8):
        super().__init__()
        self.gru = nn.GRU(N_FEATURES, hidden, num_layers=layers, batch_first=True)
        self.dropout = nn.Dropout(dropout)
        self.dense = nn.Linear(hidden, dense)
        self.out = nn.Linear(dense, 1)
        self.register_buffer("feature_mean", torch.zeros(N_FEATURES))
        self.register_buffer("feature_std", torch.ones(N_FEATURES))
        # What the network was trained for; the policy reads them to ask the engine for its window.
        self.sample_rate_hz = float(sample_rate_hz)
        self.window_s = float(window_s)
        self.horizon_s = float(horizon_s)

    def architecture(self) -> dict:
        """The constructor's keyword arguments that rebuild this network (weights aside): what
        vip.models.store keeps instead of a pickled module."""
        return {"hidden": self.gru.hidden_size, "layers": self.gru.num_layers, "dropout": self.dropout.p,
                "dense": self.dense.out_features, "sample_rate_hz": self.sample_rate_hz,
                "window_s": self.window_s, "horizon_s": self.horizon_s}

    @torch.no_grad()
    def fit_normalization(self, windows: np.ndarray) -> None:
        """Set the z-score statistics from training windows (N, W, 4); the flag stays raw."""
        flat = np.asarray(windows, dtype=np.float64).reshape(-1, N_FEATURES)
        mean = flat.mean(axis=0)
        std = flat.std(axis=0)
        std[std < 1e-12] = 1.0
        for i, f in enumerate(FEATURES):
            if f in RAW_FEATURES:
                mean[i], std[i] = 0.0, 1.0
        self.feature_mean.copy_(torch.as_tensor(mean, dtype=torch.float32))
        self.feature_std.copy_(torch.as_tensor(std, dtype=torch.float32))

    def logits(self, x: torch.Tensor) -> torch.Tensor:
        """x: (B, W, 4) physical units → (B,) logits."""
        z = (x - self.feature_mean) / self.feature_std
        seq, _ = self.gru(z)
        h = self.dropout(seq[:, -1, :])
        return self.out(torch.relu(self.dense(h))).squeeze(-1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.sigmoid(self.logits(x))

    @torch.no_grad()
    def predict_proba(self, windows: np.ndarray, batch_size: int = 4096) -> np.ndarray:
        """Probabilities for (N, W, 4) windows, in eval mode, in batches (float64 out)."""
        was_training = self.training
        self.eval()
        out = []
        for i in range(0, len(windows), batch_size):
            xb = torch.as_tensor(np.asarray(windows[i:i + batch_size]), dtype=torch.float32)
            out.append(self(xb).numpy())
        self.train(was_training)
        return np.concatenate(out).astype(np.float64) if out else np.zeros(0)
