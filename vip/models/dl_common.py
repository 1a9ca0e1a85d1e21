"""What every digital-twin / assistant regressor shares: its input contract and normalisation.

Why one base: the policy adapter and the trainer must agree on the input columns, the window
length and the units without any caller-side conversion. Each network therefore carries

* `FEATURES` = (theta_rad, omega_rad_s, d) per sample, oldest → newest, in physical units
  (rad, rad/s, VIP-sign deflection) — ω has its own column (REF fed [θ, θ, d], a swap bug);
* per-feature z-score statistics of the inputs and of the target as buffers
  (`fit_normalization`), so a logged module needs nothing else to act;
* what it was trained for: `sample_rate_hz`, `window_s`, `future_s`, `n_steps` (samples per
  window, `vip.sim.policy.window_samples`), and where it came from (`arch`, `subset`,
  `source`), read by the adapter to ask the engine for the right window.

`forward(x)` maps raw windows (B, n_steps, 3) to raw deflections (B,); `forward_normalized`
works in z-units and is what the Huber loss is computed on.

`residual` (default True): the network predicts the change from the window's newest deflection,
and the target statistics are those of that change: forward = d_newest + de-normalised core.
Why: at 50 Hz (and more so at 200 Hz) the next deflection is mostly the current one, and a
network that must rebuild the identity through tanh layers spends the small CPU budget on it
(with direct outputs our budgeted models were worse than "repeat the last deflection"). A core
that outputs 0 is exactly that baseline; the study's direct output is `residual=False`.

`head` (default "point"): what the network says about the next deflection.

* "point": one value, trained with the study's Huber loss (δ = 1) on normalised targets — the
  conditional mean-ish estimate the study's regressors give.
* "mixture": a K-component Gaussian mixture over the (normalised) target, trained by negative
  log-likelihood. Why: people deflect in pulses — the stick rests, then jumps to a held
  amplitude and back. Given a window, whether the next sample starts, holds or ends a pulse is
  uncertain, and a point regressor answers with the average of those futures: a small, smooth
  deflection no person makes (such twins deflect 2-3× less than the people they copy). The
  mixture keeps the alternatives apart; a twin *samples* from it (`sample`, with the trial's
  own generator), an assistant may use its mean (`forward`).
"""
from __future__ import annotations

import numpy as np
import torch
from torch import nn

from vip.sim.policy import window_samples

FEATURES = ("theta_rad", "omega_rad_s", "d")
N_FEATURES = len(FEATURES)
ACTIVATIONS = {"tanh": nn.Tanh, "relu": nn.ReLU}
HEADS = ("point", "mixture")
MIN_LOG_SIGMA = -5.0  # floor of a mixture component's log-SD in z-units (no collapse on a value)


class DeflectionRegressor(nn.Module):
    """Base: normalisation buffers + training metadata; subclasses implement `core(z)`."""

    arch = "base"
    head = "point"  # class defaults: modules saved before heads existed load as point regressors
    n_components = 1

    def __init__(self, sample_rate_hz: float = 50.0, window_s: float = 0.0, future_s: float = 0.0,
                 subset: str = "", source: str = "", residual: bool = True, head: str = "point",
                 n_components: int = 5):
        super().__init__()
        if head not in HEADS:
            raise ValueError(f"head={head!r}: expected one of {', '.join(HEADS)}")
        if head == "mixture" and int(n_components) < 1:
            raise ValueError(f"n_components={n_components!r}: expected a whole number ≥ 1")
        self.head = head
        self.n_components = int(n_components) if head == "mixture" else 1
        self.n_outputs = 3 * self.n_components if head == "mixture" else 1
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
        """Normalised windows (B, n_steps, 3) → raw network outputs (B, n_outputs)."""
        raise NotImplementedError

    def _check(self, x: torch.Tensor) -> None:
        if x.ndim != 3 or x.shape[1] != self.n_steps or x.shape[2] != N_FEATURES:
            raise ValueError(f"{self.arch}: expected input (B, {self.n_steps}, {N_FEATURES}), got {tuple(x.shape)}")

    def mixture(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Raw windows → (log-weights, means, log-SDs), each (B, K), in normalised target units.
        A point head is a one-component mixture with log-SD 0."""
        self._check(x)
        out = self.core(self.normalize_inputs(x))
        if self.head == "point":
            mu = out[:, :1]
            return torch.zeros_like(mu), mu, torch.zeros_like(mu)
        k = self.n_components
        logw = torch.log_softmax(out[:, :k], dim=-1)
        log_sigma = out[:, 2 * k:].clamp(min=MIN_LOG_SIGMA)
        return logw, out[:, k:2 * k], log_sigma

    def forward_normalized(self, x: torch.Tensor) -> torch.Tensor:
        """Raw windows (B, n_steps, 3) → the normalised prediction (B,): the mixture's mean."""
        logw, mu, _ = self.mixture(x)
        return (logw.exp() * mu).sum(-1)

    def _denormalize(self, y: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        y = y * self.t_std + self.t_mean
        return y + x[:, -1, 2] if self.residual else y

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Raw windows (B, n_steps, 3) → expected deflection (B,) in VIP sign (not clipped)."""
        return self._denormalize(self.forward_normalized(x), x)

    def sample(self, x: torch.Tensor, u: torch.Tensor, z: torch.Tensor, spread: float = 1.0) -> torch.Tensor:
        """One draw of the next deflection per window, from given randomness: u ~ U(0, 1) picks
        the component (inverse CDF of the weights), z ~ N(0, 1) the value within it. The caller
        owns the generators, so draws are reproducible whatever the batch (B,) → (B,).

        `spread` scales each component's SD (Graves' sampling bias). Why: a fitted mixture also
        absorbs the network's own errors into its SDs, so a twin drawing at spread 1 is noisier
        than the people it copies, and in closed loop that noise compounds into crashes;
        `vip.select_pilots` picks the spread with the exemplar."""
        logw, mu, log_sigma = self.mixture(x)
        cdf = logw.exp().cumsum(-1)
        # the first component whose CDF reaches u: searchsorted's index, counted as the entries below
        # u (the CDF is non-decreasing) because ONNX has no searchsorted (vip.policies.onnx_runtime)
        k = (cdf < (u * cdf[:, -1]).unsqueeze(-1).to(cdf.dtype)).sum(-1, keepdim=True).clamp(max=mu.shape[1] - 1)
        m = mu.gather(1, k).squeeze(-1)
        s = log_sigma.gather(1, k).squeeze(-1).exp()
        y = m + float(spread) * s * z if self.head == "mixture" else m
        return self._denormalize(y, x)

    def loss(self, x: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        """Training loss on raw windows and raw target deflections: Huber (δ = 1) on normalised
        targets for the point head (the study's), the mixture's mean negative log-likelihood
        (per normalised unit, without the constant ½·log 2π) for the mixture head."""
        tn = self.normalize_target(t, x)
        if self.head == "point":
            return torch.nn.functional.huber_loss(self.forward_normalized(x), tn, delta=1.0)
        logw, mu, log_sigma = self.mixture(x)
        zt = (tn.unsqueeze(-1) - mu) * torch.exp(-log_sigma)
        return -(torch.logsumexp(logw - log_sigma - 0.5 * zt ** 2, dim=-1)).mean()

    def architecture(self) -> dict:
        """The constructor's keyword arguments that rebuild this network (weights aside): what
        vip.models.store keeps instead of a pickled module. Subclasses add their layer sizes."""
        return {"sample_rate_hz": self.sample_rate_hz, "window_s": self.window_s, "future_s": self.future_s,
                "subset": self.subset, "source": self.source, "residual": self.residual, "head": self.head,
                "n_components": self.n_components}

    def describe(self) -> dict:
        return {"arch": self.arch, "sample_rate_hz": self.sample_rate_hz, "window_s": self.window_s,
                "future_s": self.future_s, "n_steps": self.n_steps, "subset": self.subset,
                "source": self.source, "residual": self.residual, "head": self.head,
                "n_components": self.n_components}


class MixtureDraw(nn.Module):
    """`regressor.sample(x, u, z, spread)` as a module's forward(x, u, z), the spread fixed: a
    sampling twin's whole network as one module, which another runtime can export
    (vip.policies.onnx_runtime)."""

    def __init__(self, regressor: DeflectionRegressor, spread: float):
        super().__init__()
        self.regressor = regressor
        self.spread = float(spread)
        self.train(regressor.training)  # a new module trains: take the regressor's mode, not a flip of it

    def forward(self, x: torch.Tensor, u: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
        return self.regressor.sample(x, u, z, self.spread)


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
