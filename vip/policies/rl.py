"""RL assistants in the engine: any stable-baselines3 model with the `vip/Balance-v0` contract.

Contract (REF's RL models, `vip.envs`): observation [cos θ, sin θ, ω] (rad, rad/s; float32) from
the current state, action in [−1, 1] in the VIP sign, at 50 Hz. The assistant acts with the
model's deterministic action (REF sampled SAC's stochastic policy; DESIGN: deterministic unless
asked). The engine calls `act` once per 50-Hz update for the whole batch of trials (1500 times per
30-s cell), so the SB3 policy network is called directly on the batch under `torch.inference_mode`
instead of going through `model.predict` (no per-call space checks or numpy round trips).

Builders for `conf/assistant/*.yaml` (`_target_` + the other keys as keyword arguments):
    registered(model="models:/vip-rl-sac", ...)   a model registered by `python -m vip.train`
    external(path="/path/model.zip", algo="sac")  any SB3 zip with this contract (e.g. REF's)
A registered model that is missing fails at once with `vip.registry.ModelNotRegistered`, whose
message names the command that trains it; one stored with pickles, with `vip.registry.PickledModel`.

Nothing is unpickled: a registered model is rebuilt from its spec and state dicts
(vip.models.store), an external zip from the plain parts of its `data` and its `policy.pth`.
"""
from __future__ import annotations

import numpy as np

from vip.models.store import sb3_class, sb3_policy_from_zip  # noqa: F401  (sb3_class: the trainers' import)
from vip.policies.base import OMEGA, THETA, StatelessPolicy


class SB3Actor:
    """Deterministic actions of an SB3 policy for a batch of observations, in one forward call.

    SAC and TD3/DDPG actors are evaluated layer by layer (features → mean → tanh), which is what
    their `_predict(deterministic=True)` computes, bit for bit, without building a distribution
    object per call (~0.1 ms instead of ~0.4 ms for a batch of 10); other policies use `_predict`."""

    def __init__(self, policy):
        import torch
        from stable_baselines3.sac.policies import Actor as SACActor
        from stable_baselines3.td3.policies import Actor as TD3Actor

        self._torch = torch
        self.policy = policy.to("cpu")
        self.policy.set_training_mode(False)
        actor = getattr(policy, "actor", None)
        if isinstance(actor, SACActor) and not actor.use_sde:
            self._forward = lambda x: torch.tanh(actor.mu(actor.latent_pi(actor.extract_features(
                x, actor.features_extractor))))
        elif isinstance(actor, TD3Actor):
            self._forward = lambda x: actor.mu(actor.extract_features(x, actor.features_extractor))
        else:
            self._forward = lambda x: policy._predict(x, deterministic=True)
        space = policy.action_space
        self.low = np.asarray(space.low).reshape(-1)
        self.high = np.asarray(space.high).reshape(-1)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """obs (B, 3) float32 → first action component (B,) float64, in the action space's units."""
        with self._torch.inference_mode():
            a = self._forward(self._torch.as_tensor(obs, dtype=self._torch.float32))
        a = a.numpy().reshape(len(obs), -1)
        if getattr(self.policy, "squash_output", False):  # tanh output in [−1, 1] → action bounds,
            a = self.policy.unscale_action(a)              # in float32 exactly as `predict` does
        return np.clip(a, self.low, self.high)[:, 0].astype(np.float64)


def observation(theta_rad: np.ndarray, omega_rad_s: np.ndarray) -> np.ndarray:
    """[cos θ, sin θ, ω] as float32, shape (B, 3): the RL models' input."""
    return np.stack([np.cos(theta_rad), np.sin(theta_rad), omega_rad_s], axis=1).astype(np.float32)


class RLAssistant(StatelessPolicy):
    """An SB3 model as a Policy: window of one 50-Hz sample (the current state) → deflection."""

    pure = True  # the deterministic action

    def __init__(self, actor: SB3Actor, name: str = "rl", sample_rate_hz: float = 50.0):
        self.actor = actor
        self.name = name
        self.sample_rate_hz = float(sample_rate_hz)
        self.window_s = 0.0
        self.future_s = 0.0

    def act(self, window: np.ndarray, rows: np.ndarray) -> np.ndarray:
        now = window[:, -1, :]
        return self.actor(observation(now[:, THETA], now[:, OMEGA]))


def train_command(registered_name: str) -> str:
    """`vip-rl-sac_bc` → `python -m vip.train model=rl/sac_bc`."""
    kind = registered_name[len("vip-rl-"):] if registered_name.startswith("vip-rl-") else registered_name
    return f"python -m vip.train model=rl/{kind}"


def load_registered_actor(model: str, train_command_: str | None = None) -> SB3Actor:
    """The actor of a registered RL model (`models:/name@alias`, `models:/name/3` or a name)."""
    from vip.registry import load, parse

    name, alias, _ = parse(model)
    command = train_command_ or train_command(name)
    if alias in ("quick", "paper") and "profile=" not in command:  # the trainer aliases by profile
        command += f" profile={alias}"
    return SB3Actor(load(model, command))


def registered(model: str, name: str = "rl", sample_rate_hz: float = 50.0,
               train_command: str | None = None) -> RLAssistant:
    """Builder: a model registered by `python -m vip.train model=rl/<kind>`."""
    return RLAssistant(load_registered_actor(model, train_command), name=name, sample_rate_hz=sample_rate_hz)


def external(path: str | None = None, algo: str = "sac", name: str = "external", sample_rate_hz: float = 50.0) -> RLAssistant:
    """Builder: any SB3 zip with the [cos θ, sin θ, ω] → d contract (`assistant.path`, `assistant.algo`)."""
    if not path:
        raise ValueError(f"path={path!r} is invalid: expected an SB3 zip "
                         "(assistant=external assistant.path=/path/model.zip assistant.algo=sac)")
    return RLAssistant(SB3Actor(sb3_policy_from_zip(path, algo)), name=name, sample_rate_hz=sample_rate_hz)
