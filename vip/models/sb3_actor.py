"""An SB3 SAC or TD3/DDPG actor's deterministic action as one torch module.

Why: the engine evaluates these actors layer by layer (features → mean → tanh), which is what
their `_predict(deterministic=True)` computes, bit for bit, without building a distribution per
call; as a module's forward that computation can also be exported to another runtime
(vip.policies.onnx_runtime). Observations and actions are SB3's: [cos θ, sin θ, ω] → the
actor's output in [−1, 1] (before `unscale_action`).
"""
from __future__ import annotations

import torch
from torch import nn

KINDS = ("sac", "td3")  # DDPG's actor is TD3's


class DeterministicActor(nn.Module):
    def __init__(self, actor: nn.Module, kind: str):
        super().__init__()
        if kind not in KINDS:
            raise ValueError(f"kind={kind!r}: expected one of {', '.join(KINDS)}")
        self.actor = actor
        self.kind = kind
        self.train(actor.training)  # a new module trains: take the actor's mode, not a flip of it

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        a = self.actor
        features = a.extract_features(obs, a.features_extractor)
        if self.kind == "sac":
            return torch.tanh(a.mu(a.latent_pi(features)))
        return a.mu(features)  # TD3's mu ends in tanh
