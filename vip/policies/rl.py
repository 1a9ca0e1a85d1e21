"""RL assistants in the engine: any stable-baselines3 model with the `vip/Balance-v0` contract.

Contract (REF's RL models, `vip.envs`): observation [cos θ, sin θ, ω] (rad, rad/s; float32) from
the current state, action in [−1, 1] in the VIP sign, at 50 Hz. The assistant acts with the
model's deterministic action (REF sampled SAC's stochastic policy; vip's choice: deterministic, so a
cell's numbers depend only on its seeds). The engine calls `act` once per 50-Hz update for the whole batch of trials (1500 times per
30-s cell), so the SB3 policy network is called directly on the batch — torch under
`torch.inference_mode`, or the runtime `use_runtime` picks (vip.policies.inference) — instead of
going through `model.predict` (no per-call space checks or numpy round trips).

Builders for `conf/assistant/*.yaml` (`_target_` + the other keys as keyword arguments):
    registered(model="models:/vip-rl-sac@quick", ...)   a model registered by `python -m vip.train`
    external(path="/path/model.zip", algo="sac")  any SB3 zip with this contract (e.g. REF's)
A registered model that is missing fails at once with `vip.registry.ModelNotRegistered`, whose
message names the command that trains it; one stored with pickles, with `vip.registry.PickledModel`.
`check_external` checks an external zip and its `algo` before anything runs.

Nothing is unpickled: a registered model is rebuilt from its spec and state dicts
(vip.models.store), an external zip from the plain parts of its `data` and its `policy.pth`.
"""
from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

from vip.models.store import sb3_class, sb3_policy_from_zip  # noqa: F401  (sb3_class: the trainers' import)
from vip.mlflow_names import Model
from vip.policies import inference
from vip.registry import load, parse
from vip.sim.policy import OMEGA, THETA, StatelessPolicy


class SB3Actor:
    """Deterministic actions of an SB3 policy for a batch of observations, in one forward call.

    SAC and TD3/DDPG actors are evaluated layer by layer (features → mean → tanh,
    vip.models.sb3_actor), which is what their `_predict(deterministic=True)` computes, bit for
    bit, without building a distribution object per call (~0.1 ms instead of ~0.4 ms for a batch
    of 10); other policies use `_predict`, always with torch (they have no exported form here)."""

    def __init__(self, policy):
        # lazy, as SB3 itself: torch loads with the policy, not with this module
        from stable_baselines3.sac.policies import Actor as SACActor
        from stable_baselines3.td3.policies import Actor as TD3Actor

        from vip.models.sb3_actor import DeterministicActor

        self.policy = policy.to("cpu")
        self.policy.set_training_mode(False)
        actor = getattr(policy, "actor", None)
        self.arch = None  # its name in `inference.auto`; None: no exported form
        self._owner, self._program = policy, (lambda x: policy._predict(x, deterministic=True))
        if isinstance(actor, SACActor) and not actor.use_sde:
            self.arch, self._owner, self._program = "sac_actor", actor, DeterministicActor(actor, "sac")
        elif isinstance(actor, TD3Actor):
            self.arch, self._owner, self._program = "td3_actor", actor, DeterministicActor(actor, "td3")
        self._obs_size = int(np.prod(policy.observation_space.shape))
        self.net = self._net(None)
        space = policy.action_space
        self.low = np.asarray(space.low).reshape(-1)
        self.high = np.asarray(space.high).reshape(-1)

    def use_runtime(self, settings: inference.Inference) -> None:
        """Evaluate the actor with `settings`' runtime for its architecture from now on."""
        self.net = self._net(settings)

    def _net(self, settings: inference.Inference | None):
        obs = np.zeros((2, self._obs_size), dtype=np.float32)
        return inference.net(self._owner, self._program, (obs,), self.arch, settings)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """obs (B, 3) float32 → first action component (B,) float64, in the action space's units."""
        a = self.net(np.asarray(obs, dtype=np.float32)).reshape(len(obs), -1)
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

    def use_runtime(self, settings: inference.Inference) -> None:
        self.actor.use_runtime(settings)

    def act(self, window: np.ndarray, rows: np.ndarray) -> np.ndarray:
        now = window[:, -1, :]
        return self.actor(observation(now[:, THETA], now[:, OMEGA]))


def train_command(registered_name: str) -> str:
    """`vip-rl-sac_bc` → `python -m vip.train model=rl/sac_bc`."""
    kind = registered_name.removeprefix(Model.RL)
    return f"python -m vip.train model=rl/{kind}"


def load_registered_actor(model: str, train_command_: str | None = None) -> SB3Actor:
    """The actor of a registered RL model (`models:/name@alias`, `models:/name/3` or a name)."""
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
    check_external(path, algo)
    return RLAssistant(SB3Actor(sb3_policy_from_zip(path, algo)), name=name, sample_rate_hz=sample_rate_hz)


# The module of the policy class an algorithm's zip names (SB3 saves it in the zip's `data`):
# DDPG and TD3 share TD3's policies, PPO and A2C the common actor-critic policy.
POLICY_MODULES = {"sac": "stable_baselines3.sac.policies", "ddpg": "stable_baselines3.td3.policies",
                  "td3": "stable_baselines3.td3.policies", "ppo": "stable_baselines3.common.policies",
                  "a2c": "stable_baselines3.common.policies"}


def check_external(path: str | None = None, algo: str = "sac", **_) -> None:
    """Preflight of `external` (`vip.config.validate` calls it before anything runs): the file is an
    SB3 zip saved by an algorithm `algo` can load. Reads only the zip's directory and its `data`
    JSON, so a wrong path or algorithm costs one line instead of a failed run."""
    if not path:
        raise ValueError(f"path={path!r} is invalid: expected an SB3 zip "
                         "(assistant=external assistant.path=/path/model.zip assistant.algo=sac)")
    key = str(algo).lower()
    if key not in POLICY_MODULES:
        raise ValueError(f"algo={algo!r} is invalid: expected one of {', '.join(POLICY_MODULES)}")
    p = Path(str(path))
    if not p.is_file():
        raise ValueError(f"path={str(p)!r} is invalid: expected an SB3 zip (no such file)")
    if not zipfile.is_zipfile(p):
        raise ValueError(f"path={str(p)!r} is invalid: expected an SB3 zip (the file is not a zip archive)")
    with zipfile.ZipFile(p) as z:
        if not {"data", "policy.pth"} <= set(z.namelist()):
            raise ValueError(f"path={str(p)!r} is invalid: expected an SB3 zip (the zip holds no SB3 "
                             "'data' and 'policy.pth', as stable-baselines3's model.save writes)")
        try:
            saved = json.loads(z.read("data")).get("policy_class", {}).get("__module__")
        except (ValueError, AttributeError):
            saved = None
    if saved in POLICY_MODULES.values() and saved != POLICY_MODULES[key]:
        fits = " or ".join(a for a, m in POLICY_MODULES.items() if m == saved)
        raise ValueError(f"algo={algo!r} is invalid: expected {fits} ({str(p)!r} holds a {saved} policy)")
