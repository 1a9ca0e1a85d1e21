"""The fit itself, one function per kind of assistant (`FITS`).

Each takes the study entry, the original assistant as the engine flies it, the coaching samples
and their targets (vip.finetuning.samples) and the fine-tune settings (conf/finetuning/default.yaml),
refits a copy and returns a `Fit`: the assistant after, the fit's figures (logged as metrics)
and how to register it. Nothing is registered here: fine-tuning flies both before registering.
"""
from __future__ import annotations

import copy
import tempfile
from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np
import torch
from imitation.algorithms.adversarial.airl import AIRL
from imitation.data.types import Transitions
from imitation.rewards.reward_nets import BasicShapedRewardNet
from imitation.util import logger as imit_logger
from imitation.util.networks import RunningNorm
from mlflow.entities.model_registry import ModelVersion
from stable_baselines3.common.env_util import make_vec_env

from vip import registry
from vip.config import ConfigError
from vip.envs import BalanceEnv
from vip.finetuning.registration import register_pd, register_sb3, register_torch
from vip.finetuning.samples import CoachingSamples
from vip.models import store
from vip.policies.analytic import PDAssistant
from vip.policies.dl import DLPolicy
from vip.policies.rl import RLAssistant, SB3Actor, observation
from vip.sim.policy import OMEGA, THETA
from vip.study_models import ALIAS


@dataclass(frozen=True)
class Fit:
    policy: object                               # the fine-tuned assistant, ready for the engine
    figures: dict[str, float]                    # the fit's loss before/after (PD: and the gains)
    register: Callable[[str], ModelVersion]      # registers it as a new version of that name


def fit_pd(entry: Mapping, before: PDAssistant, samples: CoachingSamples, t: np.ndarray, cfg: Mapping) -> Fit:
    """Ridge refit of (kp, kd): targets ≈ −[θ, ω]·(kp, kd), shrunk toward the original gains."""
    g0 = np.array([float(before.kp), float(before.kd)])
    X = samples.window[:, -1, [THETA, OMEGA]]
    lam = float(cfg["pd"]["ridge"]) * max(len(t), 1)
    A = X.T @ X + lam * np.eye(2)
    g = np.linalg.solve(A, -X.T @ t + lam * g0) if len(t) else g0
    mse = lambda gg: float(np.mean((np.clip(-(X @ gg), -1, 1) - t) ** 2)) if len(t) else float("nan")  # noqa: E731
    after = PDAssistant(kp=float(g[0]), kd=float(g[1]), sample_rate_hz=float(before.sample_rate_hz),
                        name=f"{before.name}_{ALIAS}")
    figures = {"loss_before": mse(g0), "loss_after": mse(g), "kp_before": g0[0], "kd_before": g0[1],
               "kp_after": float(g[0]), "kd_after": float(g[1])}
    return Fit(after, figures, lambda name: register_pd(name, float(g[0]), float(g[1])))


def _sb3_model(entry: Mapping, lr_override: float | None = None, env=None):
    """(SB3 model, its algo, its training kind) of a registered RL assistant, rebuilt trainable
    from its stored spec and state dicts (vip.models.store; nothing unpickled)."""
    with registry.model_files(str(entry["policy"]["model"]), "python -m vip.train model=rl/<kind>") as (_, local):
        spec_file = store.spec_file(local)
        if spec_file.name != store.SB3_SPEC:
            raise ConfigError(f"policy.model={entry['policy']['model']} is not an SB3 assistant ({spec_file.name})")
        spec_dir = spec_file.parent
        spec = store.read_sb3_spec(spec_dir)
        model = store.load_sb3_algorithm(spec_dir, env=env, learning_rate=0.0 if lr_override is None else lr_override)
    return model, spec["algo"], spec["kind"]


def _sb3_obs(window: np.ndarray) -> np.ndarray:
    return observation(window[:, -1, THETA], window[:, -1, OMEGA])


def minibatch_epochs(module, opt, n: int, schedule: Mapping, seed: int, loss_of) -> None:
    """`schedule.epochs` passes over `n` samples in seeded random minibatches of
    `schedule.batch_size`, one optimiser step each (`loss_of(indices)`); no pass without samples."""
    rng = np.random.default_rng(seed)
    torch.manual_seed(seed)
    for _ in range(int(schedule["epochs"]) if n else 0):
        module.train()
        perm = rng.permutation(n)
        for i in range(0, n, int(schedule["batch_size"])):
            loss = loss_of(torch.as_tensor(perm[i:i + int(schedule["batch_size"])]))
            opt.zero_grad()
            loss.backward()
            opt.step()


def fit_rl(entry: Mapping, before: RLAssistant, samples: CoachingSamples, t: np.ndarray, cfg: Mapping) -> Fit:
    """Behaviour cloning of the SB3 actor (MSE toward the targets), the optimiser and budget of `bc`."""
    model, algo, kind = _sb3_model(entry)
    bc = cfg["bc"]
    actor = model.actor
    obs = torch.as_tensor(_sb3_obs(samples.window))
    tgt = torch.as_tensor(t, dtype=torch.float32).reshape(-1, 1)

    def forward(x):
        return actor(x, deterministic=True) if algo == "sac" else actor(x)

    def loss_now():
        with torch.no_grad():
            return float(torch.nn.functional.mse_loss(forward(obs), tgt)) if len(t) else float("nan")

    loss_before = loss_now()
    opt = getattr(torch.optim, bc["optimizer"])(actor.parameters(), lr=float(bc["learning_rate"]))
    minibatch_epochs(actor, opt, len(t), bc, int(cfg["seed"]),
                     lambda idx: torch.nn.functional.mse_loss(forward(obs[idx]), tgt[idx]))
    actor.set_training_mode(False)
    if hasattr(model, "actor_target"):
        model.actor_target.load_state_dict(actor.state_dict())
    after = RLAssistant(SB3Actor(model.policy), name=f"{before.name}_{ALIAS}")
    return Fit(after, {"loss_before": loss_before, "loss_after": loss_now()},
               lambda name: register_sb3(model, name, kind))


def fit_airl(entry: Mapping, before: RLAssistant, samples: CoachingSamples, t: np.ndarray, cfg: Mapping) -> Fit:
    """More AIRL rounds: the loaded SAC as generator, a fresh shaped reward net, the samples as
    demonstrations (next states from one env step with the target action), the budget of `airl`."""
    a = cfg["airl"]
    env_kwargs = dict(a["env"])
    venv = make_vec_env(BalanceEnv, n_envs=int(a["n_envs"]), seed=int(cfg["seed"]),
                        env_kwargs={"physics_preset": cfg["physics"], **env_kwargs})
    model, algo, kind = _sb3_model(entry, lr_override=float(a["learning_rate"]), env=venv)
    env = BalanceEnv(cfg["physics"], **env_kwargs)
    obs = _sb3_obs(samples.window)
    nxt, dones = [], []
    for w, act in zip(samples.window, t):
        env.theta_rad, env.omega_rad_s, env.steps = float(w[-1, THETA]), float(w[-1, OMEGA]), 0
        o, _, crashed, _, _ = env.step(np.array([act], np.float32))
        nxt.append(o)
        dones.append(crashed)
    demos = Transitions(obs=obs, acts=np.asarray(t, np.float32).reshape(-1, 1), infos=np.array([{}] * len(t)),
                        next_obs=np.asarray(nxt, np.float32), dones=np.asarray(dones, bool))
    reward_net = BasicShapedRewardNet(venv.observation_space, venv.action_space, normalize_input_layer=RunningNorm)
    with tempfile.TemporaryDirectory() as tmp:
        trainer = AIRL(demonstrations=demos, demo_batch_size=min(int(a["demo_batch_size"]), len(t)), venv=venv,
                       gen_algo=model, reward_net=reward_net, n_disc_updates_per_round=int(a["n_disc_updates_per_round"]),
                       gen_train_timesteps=int(a["gen_train_timesteps"]),
                       gen_replay_buffer_capacity=int(a["gen_replay_buffer_capacity"]), allow_variable_horizon=True,
                       log_dir=tmp, custom_logger=imit_logger.configure(folder=tmp, format_strs=[]))
        if len(t):
            trainer.train(total_timesteps=int(a["timesteps"]))
    after = RLAssistant(SB3Actor(model.policy), name=f"{before.name}_{ALIAS}")
    return Fit(after, {"demo_transitions": float(len(t))}, lambda name: register_sb3(model, name, kind))


def fit_dl(entry: Mapping, before: DLPolicy, samples: CoachingSamples, t: np.ndarray, cfg: Mapping) -> Fit:
    """Supervised fine-tuning of the registered torch regressor (its own loss, Adam), the budget of `dl`."""
    module = copy.deepcopy(registry.load_torch(str(entry["policy"]["model"])))
    x = torch.as_tensor(samples.window[:, -module.n_steps:, :3], dtype=torch.float32)
    if x.shape[1] != module.n_steps:
        raise ValueError(f"coaching windows have {x.shape[1]} samples, the model needs {module.n_steps}")
    y = torch.as_tensor(t, dtype=torch.float32)
    f = cfg["dl"]

    def loss_now():
        module.eval()
        with torch.no_grad():
            return float(module.loss(x, y)) if len(t) else float("nan")

    loss_before = loss_now()
    opt = torch.optim.Adam(module.parameters(), lr=float(f["learning_rate"]))
    minibatch_epochs(module, opt, len(t), f, int(cfg["seed"]), lambda idx: module.loss(x[idx], y[idx]))
    module.eval()
    after = DLPolicy(module, name=f"{before.name}_{ALIAS}")
    return Fit(after, {"loss_before": loss_before, "loss_after": loss_now()}, lambda name: register_torch(module, name))


# one per kind of vip.finetuning.config.KINDS
FITS: dict[str, Callable[..., Fit]] = {"pd": fit_pd, "rl": fit_rl, "sac_airl": fit_airl, "dl": fit_dl}
